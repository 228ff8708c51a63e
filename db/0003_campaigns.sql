-- 0003_campaigns.sql: which tests a campaign run produced, in campaign order.
--
-- One row per test of each `servotest campaign` run; `run_id` groups the
-- rows of one run (the id of its first row's test is not enough once tests
-- run in parallel). `campaign-plot` reads the newest run of a campaign.

CREATE TABLE campaign_tests (
    run_id   INTEGER NOT NULL,               -- one campaign run
    campaign TEXT    NOT NULL,               -- the campaign's `name`
    created  TEXT    NOT NULL,               -- UTC ISO-8601 of the run
    idx      INTEGER NOT NULL,               -- position in the campaign
    label    TEXT    NOT NULL,               -- the set label
    test_id  INTEGER NOT NULL REFERENCES tests(id) ON DELETE CASCADE,
    PRIMARY KEY (run_id, idx)
) WITHOUT ROWID;
