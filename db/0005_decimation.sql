-- 0005_decimation.sql: what the recorder decimated, per test.
--
-- The recorder never makes the control loop wait for the database. When
-- its queue is full it keeps only every `factor`-th sample offered
-- (store::Recorder explains the scheme). Each row says, for one tick range,
-- which factor was used and how many rows were kept and skipped; it is
-- committed in the same transaction as the rows it describes. For every
-- test: count(samples) + sum(rows_skipped) = samples offered to the
-- recorder (every tick, or one per cycle for long cyclic tests). A test
-- without rows here was recorded completely.

CREATE TABLE IF NOT EXISTS decimation (
    test_id      INTEGER NOT NULL REFERENCES tests(id) ON DELETE CASCADE,
    first_tick   INTEGER NOT NULL,     -- first tick offered in the range
    last_tick    INTEGER NOT NULL,     -- last tick offered in the range
    factor       INTEGER NOT NULL,     -- every factor-th offered sample kept (> 1)
    rows_kept    INTEGER NOT NULL,     -- rows of the range in `samples`
    rows_skipped INTEGER NOT NULL,     -- offered samples not stored
    PRIMARY KEY (test_id, first_tick)
) WITHOUT ROWID;
