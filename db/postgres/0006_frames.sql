-- db/postgres/0006_frames.sql: the lab store syncs frames (issue 33, item 7).
--
-- 1. `frames`: each distinct frame definition any frame's tests ran on,
--    once, keyed by the SHA-256 of its exact text (the frame's SQLite
--    `frames`, db/0012): `frame` is the definition's id (the label of its
--    tests), `text` the file. `servotest sync` inserts a definition with
--    the first test that ran on it, in that test's transaction, and never
--    changes one (a changed file is another hash, another row).
-- 2. `tests.frame_sha256`: the definition each test ran on (NULL: a test
--    recorded before tests recorded their frame definition, "not recorded").
-- 3. `calibrations.serial` and `test_calibrations.serial`: the transducer
--    a calibration is of, and the one a test's frame had on each channel
--    ('' before db/0012: not recorded; see store::calibration). A
--    calibration's `frame` is now the frame it was entered against.

CREATE TABLE frames (
    sha256 text PRIMARY KEY,                  -- SHA-256 of `text`, lower-case hex
    frame  text NOT NULL,                     -- the definition's id
    text   text NOT NULL,                     -- the file's exact text
    synced timestamptz NOT NULL DEFAULT now()
);
CREATE INDEX frames_by_frame ON frames (frame);

ALTER TABLE tests ADD COLUMN frame_sha256 text REFERENCES frames(sha256);
ALTER TABLE calibrations ADD COLUMN serial text NOT NULL DEFAULT '';
ALTER TABLE test_calibrations ADD COLUMN serial text NOT NULL DEFAULT '';
