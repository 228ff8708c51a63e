-- 0009_identity_sealed.sql: a sealed test's identity (its uuid and frame,
-- migration 0008) is frozen like the rest of its record (issue 19).
--
-- 0008 already refuses every UPDATE of test_identity and the DELETE of an
-- ended test's row. This adds the INSERT: an ended test cannot be given an
-- identity (a second one is refused by the primary key; this refuses a
-- replacement after its row was removed behind the triggers' back), as
-- results_frozen_insert does for results (0007). The identity row is
-- written in the transaction that creates the test, while it is running.
-- `servotest verify` reports any of the three triggers missing
-- (store::seal TRIGGERS). The seal itself (servotest-seal-v1) predates the
-- identity and does not cover it; the triggers do.

CREATE TRIGGER test_identity_frozen_insert BEFORE INSERT ON test_identity
WHEN (SELECT status FROM tests WHERE id = NEW.test_id) <> 'running'
BEGIN SELECT RAISE(ABORT, 'servotest: test has ended and its record is sealed; its identity cannot be replaced'); END;
