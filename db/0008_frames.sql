-- 0008_frames.sql: the frame a test ran on and its globally unique id
-- (issue 19), so that the records of many frames can meet in one central
-- store (`servotest sync`) without colliding.
--
-- One row per test, written in the transaction that creates the test
-- (store::Store::create_test_with). `uuid` is a random (version 4) UUID in
-- its lower-case hyphenated text form; `frame` is the frame's id
-- (`--frame`, else `SERVOTEST_FRAME`, else the host name). Tests recorded
-- before this migration get a fresh UUID here and the frame '' ("recorded
-- before frames"): `servotest sync` sends them under the frame it is given.
--
-- A separate table rather than new columns of `tests`: the rows of an ended
-- test are frozen by triggers (0007), and the backfill below must not
-- touch them; the seal (servotest-seal-v1) covers the `tests` row as it
-- was. An identity is written once and never changed.

CREATE TABLE test_identity (
    test_id INTEGER PRIMARY KEY REFERENCES tests(id) ON DELETE CASCADE,
    uuid    TEXT    NOT NULL UNIQUE,       -- e.g. 0b7c3d1e-5f2a-4c68-9a41-2d0f8e6b7c55
    frame   TEXT    NOT NULL               -- e.g. frame-3; '' before frames
);

INSERT INTO test_identity (test_id, uuid, frame)
SELECT id,
       lower(hex(randomblob(4)) || '-' || hex(randomblob(2)) || '-4'
             || substr(hex(randomblob(2)), 2) || '-'
             || substr('89ab', 1 + (abs(random()) % 4), 1)
             || substr(hex(randomblob(2)), 2) || '-' || hex(randomblob(6))),
       ''
FROM tests;

CREATE TRIGGER test_identity_frozen_update BEFORE UPDATE ON test_identity
BEGIN SELECT RAISE(ABORT, 'servotest: a test''s frame and uuid cannot be changed'); END;

CREATE TRIGGER test_identity_frozen_delete BEFORE DELETE ON test_identity
WHEN (SELECT status FROM tests WHERE id = OLD.test_id) <> 'running'
BEGIN SELECT RAISE(ABORT, 'servotest: test has ended and its record is sealed; its identity cannot be deleted'); END;
