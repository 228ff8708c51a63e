-- 0002_cycles.sql: one summary row per completed cycle of a cyclic test.
--
-- Written when the test finishes (analysis::record and exec produce them).
-- The stiffness history of a fatigue test, and the per-cycle tracking
-- figures of any cyclic test, live here.

CREATE TABLE cycles (
    test_id            INTEGER NOT NULL REFERENCES tests(id) ON DELETE CASCADE,
    cycle              INTEGER NOT NULL,      -- 1-based
    t_end_s            REAL,                  -- time of the cycle's last tick
    peak_kn            REAL,                  -- highest measured load in the cycle
    valley_kn          REAL,                  -- lowest measured load in the cycle
    demand_peak_kn     REAL,
    demand_valley_kn   REAL,
    peak_error_kn      REAL,                  -- peak_kn - demand_peak_kn
    valley_error_kn    REAL,                  -- valley_kn - demand_valley_kn
    ise_v2s            REAL,                  -- ISE of x_m - y over the cycle
    stiffness_n_per_mm REAL,                  -- (peak - valley) load over specimen extension range
    PRIMARY KEY (test_id, cycle)
) WITHOUT ROWID;
