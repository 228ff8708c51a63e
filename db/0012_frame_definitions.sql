-- 0012_frame_definitions.sql: the frame definition a test ran on, and
-- calibrations that belong to transducers (issue 33, item 7).
--
-- * `frames`: each distinct frame definition (frames/NAME.toml) a test of
--   this database ran on, once: its SHA-256 (of the exact text), its `id`
--   (the lab store's frame id, the label in `test_identity.frame`) and its
--   exact text. Append-only: a changed file is a new row (another hash).
-- * `test_frame`: the definition of each test, by hash, written in the
--   transaction that creates the test and frozen like its identity. Tests
--   recorded before this migration have no row ("not recorded"); their
--   seals (v1, v2) do not cover one, and servotest-seal-v3 covers the label
--   and the definition (store::seal).
-- * A calibration names its transducer: the frame whose channel it was
--   entered against (`frame`, that frame's id) and the transducer's
--   `serial` (the channel's `serial` in the frame file). Rows entered
--   before this migration keep '' in both: they count as calibrations of
--   esh-thesis's transducers (store::calibration explains why).
-- * `test_calibrations.serial`: the transducer of the frame's channel the
--   test ran with ('' before this migration: not recorded).

CREATE TABLE frames (
    sha256 TEXT PRIMARY KEY,                -- SHA-256 of `text`, lower-case hex
    frame  TEXT NOT NULL,                   -- the definition's id, e.g. esh-thesis
    text   TEXT NOT NULL                    -- the file's exact text
) WITHOUT ROWID;

CREATE TABLE test_frame (
    test_id      INTEGER PRIMARY KEY REFERENCES tests(id) ON DELETE CASCADE,
    frame_sha256 TEXT    NOT NULL REFERENCES frames(sha256)
);

ALTER TABLE calibrations ADD COLUMN frame  TEXT NOT NULL DEFAULT '';
ALTER TABLE calibrations ADD COLUMN serial TEXT NOT NULL DEFAULT '';
ALTER TABLE test_calibrations ADD COLUMN serial TEXT NOT NULL DEFAULT '';

CREATE TRIGGER frames_append_only_update BEFORE UPDATE ON frames
BEGIN SELECT RAISE(ABORT, 'servotest: frame definitions are append-only'); END;

CREATE TRIGGER frames_append_only_delete BEFORE DELETE ON frames
BEGIN SELECT RAISE(ABORT, 'servotest: frame definitions are append-only'); END;

CREATE TRIGGER test_frame_frozen_update BEFORE UPDATE ON test_frame
BEGIN SELECT RAISE(ABORT, 'servotest: a test''s frame definition cannot be changed'); END;

CREATE TRIGGER test_frame_frozen_delete BEFORE DELETE ON test_frame
WHEN (SELECT status FROM tests WHERE id = OLD.test_id) <> 'running'
BEGIN SELECT RAISE(ABORT, 'servotest: test has ended and its record is sealed; its frame definition cannot be deleted'); END;

CREATE TRIGGER test_frame_frozen_insert BEFORE INSERT ON test_frame
WHEN (SELECT status FROM tests WHERE id = NEW.test_id) <> 'running'
BEGIN SELECT RAISE(ABORT, 'servotest: test has ended and its record is sealed; its frame definition cannot be set'); END;
