-- 0010_series.sql: tests of a series (issue 15, item 6). A series file
-- (`servotest run tensile --series FILE`) runs each measured specimen in
-- turn; each test records the series (the file's stem), the specimen's own
-- id (its row's `id`) and its row number in the file. Written in the
-- transaction that creates the test, and frozen like the test's identity
-- once it has ended.

CREATE TABLE test_series (
    test_id     INTEGER PRIMARY KEY REFERENCES tests(id) ON DELETE CASCADE,
    series      TEXT NOT NULL,
    specimen_id TEXT NOT NULL,
    row         INTEGER NOT NULL
);
CREATE INDEX test_series_by_name ON test_series(series, row);

CREATE TRIGGER test_series_frozen_update BEFORE UPDATE ON test_series
BEGIN SELECT RAISE(ABORT, 'servotest: a test''s series and specimen id cannot be changed'); END;
CREATE TRIGGER test_series_frozen_insert BEFORE INSERT ON test_series
WHEN (SELECT status FROM tests WHERE id = NEW.test_id) <> 'running'
BEGIN SELECT RAISE(ABORT, 'servotest: test has ended and its record is sealed; its series cannot be set'); END;
