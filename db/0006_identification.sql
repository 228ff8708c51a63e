-- 0006_identification.sql: identifications of the machine and the P+I
-- tunings designed from them (`servotest identify`, `servotest tune`).
--
-- An identification is a record of its own, linked to the test that
-- measured it: the swept-sine test's samples stay in `samples` under
-- `test_id`, the fitted model b0/(s^2 + a1 s + a0) and its report are
-- here. A tuning names the identification it was designed from; a test run
-- with `--tuning` names the tuning in its `pi_tuning_id` result.

CREATE TABLE IF NOT EXISTS identifications (
    id          INTEGER PRIMARY KEY,
    test_id     INTEGER NOT NULL UNIQUE REFERENCES tests(id) ON DELETE CASCADE,
    created     TEXT    NOT NULL,             -- UTC ISO-8601
    specimen    TEXT    NOT NULL,
    rig         TEXT    NOT NULL,
    seed        INTEGER NOT NULL,             -- u64 as its two's-complement i64
    b0          REAL    NOT NULL,             -- numerator, load V per command V s^-2
    a1          REAL    NOT NULL,             -- s^1 coefficient, 1/s
    a0          REAL    NOT NULL,             -- s^0 coefficient, 1/s^2
    dc_gain     REAL    NOT NULL,             -- b0/a0, load V per command V
    fit_pct     REAL    NOT NULL,             -- NRMSE fit, percent
    report_json TEXT    NOT NULL              -- poles, whiteness, standard errors, the test's settings
);

CREATE TABLE IF NOT EXISTS tunings (
    id                INTEGER PRIMARY KEY,
    identification_id INTEGER NOT NULL REFERENCES identifications(id) ON DELETE CASCADE,
    created           TEXT    NOT NULL,       -- UTC ISO-8601
    specimen          TEXT    NOT NULL,
    rig               TEXT    NOT NULL,
    rule              TEXT    NOT NULL,       -- the design rule and its targets
    kp                REAL    NOT NULL,       -- command V per load V
    ki                REAL    NOT NULL,       -- command V per load V s
    report_json       TEXT    NOT NULL        -- closed-loop poles, targets
);

CREATE INDEX IF NOT EXISTS tunings_by_specimen ON tunings (specimen, id);
