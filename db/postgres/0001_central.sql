-- db/postgres/0001_central.sql: the lab's central record store (issue 19).
--
-- Applied by `servotest sync` (store::central, embedded with include_str!)
-- in one transaction, under an advisory lock, together with its row in
-- `servotest_migrations`. Never edit a migration that has shipped: add
-- `db/postgres/0002_*.sql` and list it in `store::central` `MIGRATIONS`.
--
-- The central store mirrors the frames' SQLite records: one row of `tests`
-- per test of any frame, keyed by the test's UUID; every other table names
-- its test by `test_uuid`. `local_id` is the test's id in its frame's
-- database (what `servotest show ID --frame F` looks up). Columns keep the
-- SQLite types' meaning: times are UTC ISO-8601 text, the JSON snapshots are
-- the exact text the frame stored (cast with ::jsonb to query them), NaN is
-- NULL, seeds are u64 as their two's-complement bigint. A test arrives in
-- one transaction with all its rows, so readers never see part of one.

CREATE TABLE tests (
    uuid             uuid    PRIMARY KEY,
    frame            text    NOT NULL,
    local_id         bigint  NOT NULL,
    created          text    NOT NULL,
    host             text    NOT NULL,
    software_version text    NOT NULL,
    git_revision     text    NOT NULL,
    specimen         text    NOT NULL,
    procedure        text    NOT NULL,
    controller       text    NOT NULL,
    rig              text    NOT NULL,
    seed             bigint  NOT NULL,
    procedure_json   text    NOT NULL,
    specimen_json    text    NOT NULL,
    controller_json  text    NOT NULL,
    rig_json         text    NOT NULL,
    status           text    NOT NULL,
    reason           text    NOT NULL,
    ticks            bigint  NOT NULL,
    duration_s       double precision,
    finished         text,
    operator         text    NOT NULL,
    procedure_text   text    NOT NULL,
    procedure_sha256 text    NOT NULL,
    specimen_text    text    NOT NULL,
    specimen_sha256  text    NOT NULL,
    overrides_json   text    NOT NULL,
    warnings_json    text    NOT NULL,
    synced           timestamptz NOT NULL DEFAULT now()
);
CREATE INDEX tests_by_frame ON tests (frame, local_id);

CREATE TABLE samples (
    test_uuid uuid   NOT NULL REFERENCES tests(uuid) ON DELETE CASCADE,
    tick      bigint NOT NULL,
    t_s       double precision,
    demand_v  double precision,
    model_v   double precision,
    load_v    double precision,
    load_kn   double precision,
    stroke_mm double precision,
    strain    double precision,
    command_v double precision,
    gain_k1   double precision,
    gain_k2   double precision,
    gain_kr   double precision,
    PRIMARY KEY (test_uuid, tick)
);

CREATE TABLE results (
    test_uuid uuid    NOT NULL REFERENCES tests(uuid) ON DELETE CASCADE,
    seq       bigint  NOT NULL,               -- order within the test, from 0
    name      text    NOT NULL,
    value     double precision,
    unit      text    NOT NULL,
    PRIMARY KEY (test_uuid, name)
);

CREATE TABLE events (
    test_uuid uuid    NOT NULL REFERENCES tests(uuid) ON DELETE CASCADE,
    seq       bigint  NOT NULL,
    tick      bigint  NOT NULL,
    t_s       double precision NOT NULL,
    kind      text    NOT NULL,
    detail    text    NOT NULL,
    PRIMARY KEY (test_uuid, seq)
);

CREATE TABLE cycles (
    test_uuid          uuid   NOT NULL REFERENCES tests(uuid) ON DELETE CASCADE,
    cycle              bigint NOT NULL,
    t_end_s            double precision,
    peak_kn            double precision,
    valley_kn          double precision,
    demand_peak_kn     double precision,
    demand_valley_kn   double precision,
    peak_error_kn      double precision,
    valley_error_kn    double precision,
    ise_v2s            double precision,
    stiffness_n_per_mm double precision,
    PRIMARY KEY (test_uuid, cycle)
);

CREATE TABLE decimation (
    test_uuid    uuid   NOT NULL REFERENCES tests(uuid) ON DELETE CASCADE,
    first_tick   bigint NOT NULL,
    last_tick    bigint NOT NULL,
    factor       bigint NOT NULL,
    rows_kept    bigint NOT NULL,
    rows_skipped bigint NOT NULL,
    PRIMARY KEY (test_uuid, first_tick)
);

-- A campaign run is (frame, run_id); run_id is the frame's own number.
CREATE TABLE campaign_tests (
    test_uuid uuid   NOT NULL REFERENCES tests(uuid) ON DELETE CASCADE,
    run_id    bigint NOT NULL,
    campaign  text   NOT NULL,
    created   text   NOT NULL,
    idx       bigint NOT NULL,
    label     text   NOT NULL,
    PRIMARY KEY (test_uuid, run_id, idx)
);

CREATE TABLE test_calibrations (
    test_uuid      uuid   NOT NULL REFERENCES tests(uuid) ON DELETE CASCADE,
    channel        text   NOT NULL,
    calibration_id bigint,                    -- the frame's calibrations.id
    class          double precision,
    verified       text,
    due            text,
    certificate    text,
    state          text   NOT NULL,
    PRIMARY KEY (test_uuid, channel)
);

CREATE TABLE seals (
    test_uuid          uuid   PRIMARY KEY REFERENCES tests(uuid) ON DELETE CASCADE,
    seq                bigint NOT NULL,       -- the frame's seal order
    created            text   NOT NULL,
    algorithm          text   NOT NULL,
    definitions_sha256 text   NOT NULL,
    samples_sha256     text   NOT NULL,
    results_sha256     text   NOT NULL,
    events_sha256      text   NOT NULL,
    cycles_sha256      text   NOT NULL,
    prev_seal          text   NOT NULL,
    seal               text   NOT NULL
);

CREATE TABLE corrections (
    test_uuid uuid   NOT NULL REFERENCES tests(uuid) ON DELETE CASCADE,
    local_id  bigint NOT NULL,                -- the frame's corrections.id
    created   text   NOT NULL,
    operator  text   NOT NULL,
    target    text   NOT NULL,
    old_value text   NOT NULL,
    new_value text   NOT NULL,
    reason    text   NOT NULL,
    prev_hash text   NOT NULL,
    hash      text   NOT NULL,
    PRIMARY KEY (test_uuid, local_id)
);

CREATE TABLE identifications (
    test_uuid   uuid   PRIMARY KEY REFERENCES tests(uuid) ON DELETE CASCADE,
    local_id    bigint NOT NULL,              -- the frame's identifications.id
    created     text   NOT NULL,
    specimen    text   NOT NULL,
    rig         text   NOT NULL,
    seed        bigint NOT NULL,
    b0          double precision NOT NULL,
    a1          double precision NOT NULL,
    a0          double precision NOT NULL,
    dc_gain     double precision NOT NULL,
    fit_pct     double precision NOT NULL,
    report_json text   NOT NULL
);

-- A tuning names its identification by the identification's test.
CREATE TABLE tunings (
    test_uuid   uuid   NOT NULL REFERENCES identifications(test_uuid) ON DELETE CASCADE,
    local_id    bigint NOT NULL,              -- the frame's tunings.id
    created     text   NOT NULL,
    specimen    text   NOT NULL,
    rig         text   NOT NULL,
    rule        text   NOT NULL,
    kp          double precision NOT NULL,
    ki          double precision NOT NULL,
    report_json text   NOT NULL,
    PRIMARY KEY (test_uuid, local_id)
);
