-- 0001_init.sql: the initial servotest test-record schema.
--
-- Applied by `store::Store::open` (embedded with include_str!), in one
-- transaction together with `PRAGMA user_version = 1`. Never edit a migration
-- that has shipped: add `db/0002_*.sql` and list it in `store::MIGRATIONS`.
--
-- REAL columns are nullable on purpose: SQLite stores NaN as NULL, and the
-- store reads NULL back as NaN.

-- One row per test run: identity, configuration snapshots and outcome.
CREATE TABLE tests (
    id               INTEGER PRIMARY KEY,
    created          TEXT    NOT NULL,           -- UTC ISO-8601, 2026-12-13T02:40:00Z
    host             TEXT    NOT NULL,
    software_version TEXT    NOT NULL,
    git_revision     TEXT    NOT NULL,
    specimen         TEXT    NOT NULL,
    procedure        TEXT    NOT NULL,
    controller       TEXT    NOT NULL,
    rig              TEXT    NOT NULL,
    seed             INTEGER NOT NULL,           -- u64 stored as its two's-complement i64
    procedure_json   TEXT    NOT NULL,
    specimen_json    TEXT    NOT NULL,
    controller_json  TEXT    NOT NULL,
    rig_json         TEXT    NOT NULL,
    status           TEXT    NOT NULL,           -- record::Status::as_str
    reason           TEXT    NOT NULL DEFAULT '',
    ticks            INTEGER NOT NULL DEFAULT 0,
    duration_s       REAL,
    finished         TEXT                        -- NULL while running and for interrupted tests
);

-- One row per recorded control tick (or per cycle for long tests).
CREATE TABLE samples (
    test_id   INTEGER NOT NULL REFERENCES tests(id) ON DELETE CASCADE,
    tick      INTEGER NOT NULL,
    t_s       REAL,
    demand_v  REAL,
    model_v   REAL,
    load_v    REAL,
    load_kn   REAL,
    stroke_mm REAL,
    strain    REAL,
    command_v REAL,
    gain_k1   REAL,
    gain_k2   REAL,
    gain_kr   REAL,
    PRIMARY KEY (test_id, tick)
) WITHOUT ROWID;

-- Named results of a finished test. A rowid table (the primary key is a unique
-- index) so results read back in insertion order.
CREATE TABLE results (
    test_id INTEGER NOT NULL REFERENCES tests(id) ON DELETE CASCADE,
    name    TEXT    NOT NULL,
    value   REAL,
    unit    TEXT    NOT NULL,
    PRIMARY KEY (test_id, name)
);
