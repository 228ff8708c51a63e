-- db/postgres/0002_calibrations_fast_samples.sql: the frames' calibration
-- records, and samples and cycles without a per-row foreign-key check
-- (issue 19).
--
-- 1. `calibrations`: every frame's verification records (the frame's
--    SQLite `calibrations`, migration 0007), keyed by (frame, local_id).
--    `test_calibrations.calibration_id` of a test names `local_id` of its
--    own frame's row. Append-only, like the local table: `servotest sync`
--    inserts the rows it lacks and never changes one.
--
-- 2. `samples` and `cycles` lose their REFERENCES tests(uuid). A foreign
--    key is checked by a trigger per inserted row, which made the COPY of
--    samples about three times slower than the COPY alone (measured on the
--    test cluster: 200 000 samples in 6.3 s with the key, 2.1 s without,
--    under load). Nothing is lost: `sync` writes a test's `tests` row first
--    and its samples and cycles in the same transaction, so no row can name
--    a test that is not there; the ON DELETE CASCADE of the key is kept by
--    the trigger below (deleting a test deletes its samples and cycles).

CREATE TABLE calibrations (
    frame       text   NOT NULL,
    local_id    bigint NOT NULL,              -- the frame's calibrations.id
    channel     text   NOT NULL,              -- load, strain or stroke
    class       double precision NOT NULL,    -- ISO 7500-1 / ISO 9513 class
    verified    text   NOT NULL,              -- YYYY-MM-DD
    due         text   NOT NULL,              -- YYYY-MM-DD
    certificate text   NOT NULL,
    operator    text   NOT NULL,
    created     text   NOT NULL,              -- UTC ISO-8601 of entry on the frame
    PRIMARY KEY (frame, local_id)
);

ALTER TABLE samples DROP CONSTRAINT samples_test_uuid_fkey;
ALTER TABLE cycles DROP CONSTRAINT cycles_test_uuid_fkey;

CREATE FUNCTION servotest_delete_test_rows() RETURNS trigger LANGUAGE plpgsql AS $$
BEGIN
    DELETE FROM samples WHERE test_uuid = OLD.uuid;
    DELETE FROM cycles WHERE test_uuid = OLD.uuid;
    RETURN OLD;
END
$$;

CREATE TRIGGER tests_delete_samples_and_cycles AFTER DELETE ON tests
FOR EACH ROW EXECUTE FUNCTION servotest_delete_test_rows();
