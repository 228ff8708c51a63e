-- 0007_integrity.sql: a record a lab can trust (issue 18).
--
-- * `application_id` marks the file as a servotest database, so that
--   another application's SQLite file is refused rather than migrated.
-- * Provenance of every test: the operator, the exact procedure and
--   specimen texts with their SHA-256, the `--set` overrides, and the
--   warnings the run gave (calibration overdue or missing, ...).
-- * Calibration records of the frame's transducers (ISO 7500-1 for the
--   load cell, ISO 9513 for the extensometer) and, per test, the ones in
--   force when it ran.
-- * Seals: a SHA-256 per table of a test and a seal over them, chained to
--   the previous seal (store::seal explains the exact bytes hashed).
-- * Corrections: new rows citing what they correct; the record itself is
--   never edited.
-- * Triggers: once a test has ended (status is no longer 'running') its
--   rows cannot be updated or deleted, from servotest or from `sqlite3`;
--   calibrations, seals and corrections are append-only.

PRAGMA application_id = 1397904980; -- 0x53525654, 'SRVT'

ALTER TABLE tests ADD COLUMN operator         TEXT NOT NULL DEFAULT '';
ALTER TABLE tests ADD COLUMN procedure_text   TEXT NOT NULL DEFAULT '';
ALTER TABLE tests ADD COLUMN procedure_sha256 TEXT NOT NULL DEFAULT '';
ALTER TABLE tests ADD COLUMN specimen_text    TEXT NOT NULL DEFAULT '';
ALTER TABLE tests ADD COLUMN specimen_sha256  TEXT NOT NULL DEFAULT '';
ALTER TABLE tests ADD COLUMN overrides_json   TEXT NOT NULL DEFAULT '[]';
ALTER TABLE tests ADD COLUMN warnings_json    TEXT NOT NULL DEFAULT '[]';

-- Verification records of the frame's transducers, append-only: a new
-- verification is a new row; the newest verified one of a channel is in force.
CREATE TABLE calibrations (
    id          INTEGER PRIMARY KEY,
    channel     TEXT    NOT NULL CHECK (channel IN ('load', 'strain', 'stroke')),
    class       REAL    NOT NULL,               -- ISO 7500-1 / ISO 9513 class (0.2 .. 3)
    verified    TEXT    NOT NULL,               -- date of verification, YYYY-MM-DD
    due         TEXT    NOT NULL,               -- next verification due, YYYY-MM-DD
    certificate TEXT    NOT NULL DEFAULT '',    -- certificate number, laboratory
    operator    TEXT    NOT NULL DEFAULT '',
    created     TEXT    NOT NULL                -- UTC ISO-8601 of entry
);

-- The calibration in force for each channel when the test ran ('missing':
-- none on record; 'overdue': its due date had passed).
CREATE TABLE test_calibrations (
    test_id        INTEGER NOT NULL REFERENCES tests(id) ON DELETE CASCADE,
    channel        TEXT    NOT NULL,
    calibration_id INTEGER REFERENCES calibrations(id),
    class          REAL,
    verified       TEXT,
    due            TEXT,
    certificate    TEXT,
    state          TEXT    NOT NULL CHECK (state IN ('ok', 'overdue', 'missing')),
    PRIMARY KEY (test_id, channel)
) WITHOUT ROWID;

-- One seal per ended test; `prev_seal` chains each seal to the one before.
CREATE TABLE seals (
    seq                INTEGER PRIMARY KEY,     -- order of sealing
    test_id            INTEGER NOT NULL UNIQUE REFERENCES tests(id),
    created            TEXT    NOT NULL,
    algorithm          TEXT    NOT NULL,        -- servotest-seal-v1
    definitions_sha256 TEXT    NOT NULL,        -- the tests row and its calibrations in force
    samples_sha256     TEXT    NOT NULL,
    results_sha256     TEXT    NOT NULL,
    events_sha256      TEXT    NOT NULL,
    cycles_sha256      TEXT    NOT NULL,        -- cycles and decimation
    prev_seal          TEXT    NOT NULL,        -- seal of seq - 1 ('' for the first)
    seal               TEXT    NOT NULL         -- SHA-256 over all of the above
);

-- Corrections: what a later entry says about a result of an ended test.
CREATE TABLE corrections (
    id        INTEGER PRIMARY KEY,
    test_id   INTEGER NOT NULL REFERENCES tests(id),
    created   TEXT    NOT NULL,
    operator  TEXT    NOT NULL,
    target    TEXT    NOT NULL,                 -- e.g. result rp02_mpa
    old_value TEXT    NOT NULL,                 -- as stored
    new_value TEXT    NOT NULL,
    reason    TEXT    NOT NULL,
    prev_hash TEXT    NOT NULL,                 -- hash of the test's previous correction, or its seal
    hash      TEXT    NOT NULL                  -- SHA-256 over this row and prev_hash
);

CREATE TRIGGER tests_frozen_update BEFORE UPDATE ON tests
WHEN OLD.status <> 'running'
BEGIN SELECT RAISE(ABORT, 'servotest: test has ended and its record is sealed; record a correction instead'); END;

CREATE TRIGGER tests_frozen_delete BEFORE DELETE ON tests
WHEN OLD.status <> 'running'
BEGIN SELECT RAISE(ABORT, 'servotest: test has ended and its record is sealed; it cannot be deleted'); END;

CREATE TRIGGER samples_frozen_update BEFORE UPDATE ON samples
WHEN (SELECT status FROM tests WHERE id = OLD.test_id) <> 'running'
BEGIN SELECT RAISE(ABORT, 'servotest: test has ended and its record is sealed; samples cannot be changed'); END;

CREATE TRIGGER samples_frozen_delete BEFORE DELETE ON samples
WHEN (SELECT status FROM tests WHERE id = OLD.test_id) <> 'running'
BEGIN SELECT RAISE(ABORT, 'servotest: test has ended and its record is sealed; samples cannot be deleted'); END;

CREATE TRIGGER results_frozen_insert BEFORE INSERT ON results
WHEN (SELECT status FROM tests WHERE id = NEW.test_id) <> 'running'
BEGIN SELECT RAISE(ABORT, 'servotest: test has ended and its record is sealed; record a correction instead'); END;

CREATE TRIGGER results_frozen_update BEFORE UPDATE ON results
WHEN (SELECT status FROM tests WHERE id = OLD.test_id) <> 'running'
BEGIN SELECT RAISE(ABORT, 'servotest: test has ended and its record is sealed; record a correction instead'); END;

CREATE TRIGGER results_frozen_delete BEFORE DELETE ON results
WHEN (SELECT status FROM tests WHERE id = OLD.test_id) <> 'running'
BEGIN SELECT RAISE(ABORT, 'servotest: test has ended and its record is sealed; results cannot be deleted'); END;

CREATE TRIGGER events_frozen_update BEFORE UPDATE ON events
WHEN (SELECT status FROM tests WHERE id = OLD.test_id) <> 'running'
BEGIN SELECT RAISE(ABORT, 'servotest: test has ended and its record is sealed; events cannot be changed'); END;

CREATE TRIGGER events_frozen_delete BEFORE DELETE ON events
WHEN (SELECT status FROM tests WHERE id = OLD.test_id) <> 'running'
BEGIN SELECT RAISE(ABORT, 'servotest: test has ended and its record is sealed; events cannot be deleted'); END;

CREATE TRIGGER cycles_frozen_update BEFORE UPDATE ON cycles
WHEN (SELECT status FROM tests WHERE id = OLD.test_id) <> 'running'
BEGIN SELECT RAISE(ABORT, 'servotest: test has ended and its record is sealed; cycles cannot be changed'); END;

CREATE TRIGGER cycles_frozen_delete BEFORE DELETE ON cycles
WHEN (SELECT status FROM tests WHERE id = OLD.test_id) <> 'running'
BEGIN SELECT RAISE(ABORT, 'servotest: test has ended and its record is sealed; cycles cannot be deleted'); END;

CREATE TRIGGER decimation_frozen_update BEFORE UPDATE ON decimation
WHEN (SELECT status FROM tests WHERE id = OLD.test_id) <> 'running'
BEGIN SELECT RAISE(ABORT, 'servotest: test has ended and its record is sealed; decimation cannot be changed'); END;

CREATE TRIGGER decimation_frozen_delete BEFORE DELETE ON decimation
WHEN (SELECT status FROM tests WHERE id = OLD.test_id) <> 'running'
BEGIN SELECT RAISE(ABORT, 'servotest: test has ended and its record is sealed; decimation cannot be deleted'); END;

CREATE TRIGGER test_calibrations_frozen_update BEFORE UPDATE ON test_calibrations
BEGIN SELECT RAISE(ABORT, 'servotest: the calibrations in force of a test cannot be changed'); END;

CREATE TRIGGER test_calibrations_frozen_delete BEFORE DELETE ON test_calibrations
WHEN (SELECT status FROM tests WHERE id = OLD.test_id) <> 'running'
BEGIN SELECT RAISE(ABORT, 'servotest: the calibrations in force of a test cannot be deleted'); END;

CREATE TRIGGER calibrations_append_only_update BEFORE UPDATE ON calibrations
BEGIN SELECT RAISE(ABORT, 'servotest: calibration records are append-only; add a new verification'); END;

CREATE TRIGGER calibrations_append_only_delete BEFORE DELETE ON calibrations
BEGIN SELECT RAISE(ABORT, 'servotest: calibration records are append-only; add a new verification'); END;

CREATE TRIGGER seals_append_only_update BEFORE UPDATE ON seals
BEGIN SELECT RAISE(ABORT, 'servotest: seals cannot be changed'); END;

CREATE TRIGGER seals_append_only_delete BEFORE DELETE ON seals
BEGIN SELECT RAISE(ABORT, 'servotest: seals cannot be deleted'); END;

CREATE TRIGGER corrections_append_only_update BEFORE UPDATE ON corrections
BEGIN SELECT RAISE(ABORT, 'servotest: corrections are append-only'); END;

CREATE TRIGGER corrections_append_only_delete BEFORE DELETE ON corrections
BEGIN SELECT RAISE(ABORT, 'servotest: corrections are append-only'); END;
