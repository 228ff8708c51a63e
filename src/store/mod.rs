//! The SQLite test record: schema, migrations, reading and writing tests.
//!
//! This module owns the database file. It
//!
//! * applies the numbered migrations in `db/` (embedded at build time,
//!   tracked with `PRAGMA user_version`) and refuses a database made by a
//!   newer servotest;
//! * opens read-write connections in WAL mode with `synchronous=NORMAL` and
//!   foreign keys on, and read-only connections for ad-hoc queries.
//!   Durability of WAL + NORMAL: a commit is not fsynced (the WAL is synced
//!   at each checkpoint), so a power loss or OS crash may lose the last
//!   commits (at most the last second or so of samples); it never corrupts
//!   the file, and a killed process (SIGKILL) loses nothing that was
//!   committed (`tests/it/kill.rs`). FULL would add an fsync to every
//!   recorder commit for no gain in consistency;
//! * marks tests left `running` by a process that died as `interrupted`
//!   when the database is next opened read-write;
//! * stores and reads back [`TestHeader`]s, [`TestOutcome`]s and
//!   [`Sample`]s, exports samples as CSV, and runs user SQL that is checked
//!   to be read-only ([`Store::query_readonly`]);
//! * records samples from the control loop on a background thread without
//!   allocating per sample ([`Recorder`]).
//!
//! Files: `schema` (migrations), `error`, this file (the `tests` table and
//! connections), `samples` (insert, read back, CSV export), `tables`
//! (cycles, events, campaigns, decimation), `query` (the read-only SQL
//! gateway), `recorder` and `events` (the background writers), `warm_start`.
//!
//! Integers are SQLite `INTEGER` (i64). Seeds are `u64` and stored as their
//! two's-complement `i64`, so a raw `SELECT seed` shows seeds >= 2^63 as
//! negative; [`Store`] converts them back. SQLite stores NaN as NULL; the
//! store reads NULL reals back as NaN.

mod error;
mod events;
mod identification;
mod query;
mod recorder;
mod samples;
mod schema;
mod tables;
mod warm_start;

pub use error::{Result, StoreError};
pub use events::{EVENT_QUEUE, EventWriter};
pub use identification::{IdentificationRow, TuningRef, TuningRow};
pub use query::QueryTable;
pub use recorder::{CHUNK_ROWS, FLUSH_INTERVAL, QUEUE_CHUNKS, Recorder, RecorderStats};
pub use samples::INSERT_BATCH_ROWS;
pub use schema::SCHEMA_VERSION;
use schema::*;
pub use warm_start::FinalGains;

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::{Duration, SystemTime};

use rusqlite::types::{FromSql, FromSqlError, FromSqlResult, ValueRef};
use rusqlite::{Batch, Connection, OpenFlags, OptionalExtension, Row, TransactionBehavior};
use serde::Serialize;

use crate::record::{CycleRow, Event, ResultValue, Sample, Status, TestHeader, TestOutcome};

/// Page size of new database files, bytes (SQLite's default is 4096).
///
/// Why 16 KiB: the recorder appends to the `samples` B-tree, a WITHOUT
/// ROWID (index) tree, for which SQLite has no cheap append split, so every
/// full leaf costs a rebalance over its siblings; four times fewer, larger
/// pages mean fewer splits, WAL frame headers and checksums. Measured in CPU
/// time, which the other load of the shared 2-core machine disturbs less
/// than wall time (`cargo bench --bench recorder -- recorder-cpu/recorder-ingest`;
/// figures in `docs/performance.md`: 9 % less CPU than 4 KiB pages).
/// 64 KiB pages looked worse in wall time (a partly filled page is
/// rewritten whole to the WAL at every commit). Existing files keep their
/// page size (SQLite only applies it to an empty file).
pub const PAGE_SIZE: i64 = 16_384;

/// How long a connection waits for another connection's write lock.
const BUSY_TIMEOUT: Duration = Duration::from_secs(5);

/// The reason stored for tests found `running` when the database is opened.
pub const INTERRUPTED_REASON: &str = "found unfinished when the database was next opened";

/// Header row of [`Store::export_csv`]; also the order of the sample columns.
pub const CSV_HEADER: [&str; 12] = [
    "tick",
    "t_s",
    "demand_v",
    "model_v",
    "load_v",
    "load_kn",
    "stroke_mm",
    "strain",
    "command_v",
    "gain_k1",
    "gain_k2",
    "gain_kr",
];

/// Selects tests in [`Store::list_tests`]; `None` fields match everything.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct TestFilter {
    /// Exact specimen name.
    pub specimen: Option<String>,
    /// Exact procedure name.
    pub procedure: Option<String>,
    /// Exact controller kind (`mcs`, `pi`).
    pub controller: Option<String>,
    /// Status string ([`Status::as_str`]); an unknown one is an error.
    pub status: Option<String>,
}

/// One line of [`Store::list_tests`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TestSummary {
    /// Test id.
    pub id: i64,
    /// Creation time, UTC ISO-8601.
    pub created: String,
    /// Specimen name.
    pub specimen: String,
    /// Procedure name.
    pub procedure: String,
    /// Controller kind.
    pub controller: String,
    /// Rig kind.
    pub rig: String,
    /// Random seed.
    pub seed: u64,
    /// Status.
    pub status: Status,
    /// Reason (empty while running).
    pub reason: String,
    /// Ticks executed (0 while running).
    pub ticks: u64,
}

/// A test as stored: every column of `tests` plus its results.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct StoredTest {
    /// Test id.
    pub id: i64,
    /// Creation time, UTC ISO-8601.
    pub created: String,
    /// Host name given to [`Store::create_test`].
    pub host: String,
    /// Software version given to [`Store::create_test`].
    pub software_version: String,
    /// Git revision given to [`Store::create_test`].
    pub git_revision: String,
    /// Specimen name.
    pub specimen: String,
    /// Procedure name.
    pub procedure: String,
    /// Controller kind.
    pub controller: String,
    /// Rig kind.
    pub rig: String,
    /// Random seed.
    pub seed: u64,
    /// Procedure snapshot.
    pub procedure_json: serde_json::Value,
    /// Specimen snapshot.
    pub specimen_json: serde_json::Value,
    /// Controller snapshot.
    pub controller_json: serde_json::Value,
    /// Rig snapshot.
    pub rig_json: serde_json::Value,
    /// Status.
    pub status: Status,
    /// Reason (empty while running).
    pub reason: String,
    /// Ticks executed. For an interrupted test: last recorded tick + 1.
    pub ticks: u64,
    /// Test duration in seconds. For an interrupted test: last recorded `t_s`.
    pub duration_s: f64,
    /// When the test finished, UTC ISO-8601; `None` while running and for
    /// interrupted tests (nobody saw them end).
    pub finished: Option<String>,
    /// Named results, in the order they were given to [`Store::finish_test`].
    pub results: Vec<ResultValue>,
    /// What the recorder decimated, in tick order; empty: every sample
    /// offered was stored.
    pub decimation: Vec<DecimationRange>,
}

/// One tick range that the [`Recorder`] decimated (a row of `decimation`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct DecimationRange {
    /// First tick offered to the recorder in the range.
    pub first_tick: u64,
    /// Last tick offered in the range.
    pub last_tick: u64,
    /// Every `factor`-th sample offered was kept (counted from the start
    /// of each recorder chunk in the range).
    pub factor: u64,
    /// Rows of the range that are in `samples`.
    pub rows_kept: u64,
    /// Samples offered in the range that were not stored.
    pub rows_skipped: u64,
}

/// A connection to one servotest database.
#[derive(Debug)]
pub struct Store {
    conn: Connection,
    path: PathBuf,
    interrupted: usize,
}

/// Attaches the database path and an operation name to SQLite errors.
trait Ctx<T> {
    fn ctx(self, store: &Store, op: &'static str) -> Result<T>;
}

impl<T> Ctx<T> for rusqlite::Result<T> {
    fn ctx(self, store: &Store, op: &'static str) -> Result<T> {
        self.map_err(|source| StoreError::Sql {
            path: store.path.clone(),
            op,
            source,
        })
    }
}

impl Store {
    /// Runs the cached query `sql` with one parameter and maps every row
    /// with `f`; SQL errors carry the path and `op`.
    fn rows_of<T, P: rusqlite::ToSql>(
        &self,
        op: &'static str,
        sql: &str,
        param: P,
        f: impl FnMut(&rusqlite::Row<'_>) -> rusqlite::Result<T>,
    ) -> Result<Vec<T>> {
        let mut stmt = self.conn.prepare_cached(sql).ctx(self, op)?;
        let rows = stmt.query_map([param], f).ctx(self, op)?;
        rows.collect::<rusqlite::Result<Vec<_>>>().ctx(self, op)
    }

    /// Runs `f` in one write transaction; SQL errors carry the path and `op`.
    fn write<T>(
        &mut self,
        op: &'static str,
        f: impl FnOnce(&rusqlite::Transaction<'_>, &dyn Fn(rusqlite::Error) -> StoreError) -> Result<T>,
    ) -> Result<T> {
        let path = self.path.clone();
        let sql_err = move |source| StoreError::Sql {
            path: path.clone(),
            op,
            source,
        };
        let tx = self.conn.transaction().map_err(&sql_err)?;
        let out = f(&tx, &sql_err)?;
        tx.commit().map_err(&sql_err)?;
        Ok(out)
    }
}

const SUMMARY_COLUMNS: &str =
    "id, created, specimen, procedure, controller, rig, seed, status, reason, ticks";

const TEST_COLUMNS: &str = "id, created, host, software_version, git_revision, specimen, \
     procedure, controller, rig, seed, procedure_json, specimen_json, controller_json, \
     rig_json, status, reason, ticks, duration_s, finished";

impl Store {
    /// Opens (creating it and its parent directories if needed) the database
    /// at `path` for reading and writing, applies pending migrations, and
    /// marks tests left `running` as `interrupted`
    /// (see [`Store::interrupted_on_open`]).
    ///
    /// Marking assumes no other process is running a test on this database
    /// right now; if one is, its test shows `interrupted` until it calls
    /// [`Store::finish_test`], which overwrites the status.
    pub fn open(path: &Path) -> Result<Store> {
        Store::open_rw(path, true)
    }

    /// Opens an existing database read-only (`SQLITE_OPEN_READ_ONLY`, plus
    /// `PRAGMA query_only`), as used by the `sql` command. Does not migrate
    /// and does not mark interrupted tests.
    pub fn open_readonly(path: &Path) -> Result<Store> {
        if !path.exists() {
            return Err(StoreError::NotFound { path: path.into() });
        }
        let open_err = |source| StoreError::Open {
            path: path.into(),
            source,
        };
        let flags = OpenFlags::SQLITE_OPEN_READ_ONLY | OpenFlags::SQLITE_OPEN_NO_MUTEX;
        let conn = Connection::open_with_flags(path, flags).map_err(open_err)?;
        conn.busy_timeout(BUSY_TIMEOUT).map_err(open_err)?;
        conn.pragma_update(None, "query_only", true)
            .map_err(open_err)?;
        check_version(&conn, path)?;
        Ok(Store {
            conn,
            path: path.into(),
            interrupted: 0,
        })
    }

    /// Read-write open; `recover` marks `running` tests `interrupted`. The
    /// recorder opens with `recover = false`: its own test is running.
    fn open_rw(path: &Path, recover: bool) -> Result<Store> {
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir).map_err(|source| StoreError::CreateDir {
                path: dir.into(),
                source,
            })?;
        }
        let open_err = |source| StoreError::Open {
            path: path.into(),
            source,
        };
        let mut conn = Connection::open(path).map_err(open_err)?;
        conn.busy_timeout(BUSY_TIMEOUT).map_err(open_err)?;
        // Refuse a newer database before touching it (even its journal mode).
        check_version(&conn, path)?;
        // Only takes effect on a new, empty file (see `PAGE_SIZE`).
        conn.pragma_update(None, "page_size", PAGE_SIZE)
            .map_err(open_err)?;
        conn.pragma_update_and_check(None, "journal_mode", "WAL", |r| r.get::<_, String>(0))
            .map_err(open_err)?;
        conn.pragma_update(None, "synchronous", "NORMAL")
            .map_err(open_err)?;
        conn.pragma_update(None, "foreign_keys", true)
            .map_err(open_err)?;
        migrate(&mut conn, path)?;
        let mut store = Store {
            conn,
            path: path.into(),
            interrupted: 0,
        };
        if recover {
            store.interrupted = store.mark_interrupted()?;
        }
        Ok(store)
    }

    fn mark_interrupted(&self) -> Result<usize> {
        self.conn
            .execute(
                "UPDATE tests SET status = 'interrupted', reason = ?1, \
                 ticks = COALESCE((SELECT max(tick) + 1 FROM samples WHERE test_id = tests.id), 0), \
                 duration_s = COALESCE((SELECT max(t_s) FROM samples WHERE test_id = tests.id), 0) \
                 WHERE status = 'running'",
                [INTERRUPTED_REASON],
            )
            .ctx(self, "mark unfinished tests interrupted")
    }

    /// How many `running` tests [`Store::open`] marked `interrupted`
    /// (always 0 for [`Store::open_readonly`]).
    pub fn interrupted_on_open(&self) -> usize {
        self.interrupted
    }

    /// The database path this store was opened with.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Inserts a new test with status `running` and returns its id.
    pub fn create_test(
        &self,
        header: &TestHeader,
        host: &str,
        software_version: &str,
        git_revision: &str,
    ) -> Result<i64> {
        let json = |v: &serde_json::Value| v.to_string();
        self.conn
            .execute(
                "INSERT INTO tests (created, host, software_version, git_revision, specimen, \
                 procedure, controller, rig, seed, procedure_json, specimen_json, \
                 controller_json, rig_json, status, reason, ticks, duration_s, finished) \
                 VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11, ?12, ?13, 'running', '', 0, 0, NULL)",
                rusqlite::params![
                    utc_iso8601(SystemTime::now()),
                    host,
                    software_version,
                    git_revision,
                    header.specimen,
                    header.procedure,
                    header.controller,
                    header.rig,
                    header.seed as i64, // two's complement, see module doc
                    json(&header.procedure_json),
                    json(&header.specimen_json),
                    json(&header.controller_json),
                    json(&header.rig_json),
                ],
            )
            .ctx(self, "create test")?;
        Ok(self.conn.last_insert_rowid())
    }

    /// Records how test `id` ended: status, reason, ticks, duration, the
    /// finish time, and its results (replacing any stored before), in one
    /// transaction.
    pub fn finish_test(&self, id: i64, outcome: &TestOutcome) -> Result<()> {
        let ticks = to_i64(outcome.ticks, "ticks")?;
        let tx = self.conn.unchecked_transaction().ctx(self, "begin")?;
        let n = tx
            .execute(
                "UPDATE tests SET status = ?2, reason = ?3, ticks = ?4, duration_s = ?5, \
                 finished = ?6 WHERE id = ?1",
                rusqlite::params![
                    id,
                    outcome.status.as_str(),
                    outcome.reason,
                    ticks,
                    outcome.duration_s,
                    utc_iso8601(SystemTime::now()),
                ],
            )
            .ctx(self, "finish test")?;
        if n == 0 {
            return Err(StoreError::NoSuchTest(id));
        }
        tx.execute("DELETE FROM results WHERE test_id = ?1", [id])
            .ctx(self, "replace results")?;
        {
            let mut insert = tx
                .prepare_cached(
                    "INSERT INTO results (test_id, name, value, unit) VALUES (?1, ?2, ?3, ?4)",
                )
                .ctx(self, "insert results")?;
            for (i, r) in outcome.results.iter().enumerate() {
                if outcome.results[..i].iter().any(|p| p.name == r.name) {
                    return Err(StoreError::DuplicateResult {
                        id,
                        name: r.name.clone(),
                    });
                }
                insert
                    .execute(rusqlite::params![id, r.name, r.value, r.unit])
                    .ctx(self, "insert results")?;
            }
        }
        tx.commit().ctx(self, "commit finished test")
    }

    /// The tests matching `filter`, oldest first.
    pub fn list_tests(&self, filter: &TestFilter) -> Result<Vec<TestSummary>> {
        if let Some(s) = &filter.status
            && Status::parse(s).is_none()
        {
            return Err(StoreError::UnknownStatus(s.clone()));
        }
        let mut sql = format!("SELECT {SUMMARY_COLUMNS} FROM tests WHERE 1");
        let mut args: Vec<&str> = Vec::new();
        for (column, value) in [
            ("specimen", &filter.specimen),
            ("procedure", &filter.procedure),
            ("controller", &filter.controller),
            ("status", &filter.status),
        ] {
            if let Some(v) = value {
                args.push(v);
                let _ = write!(sql, " AND {column} = ?{}", args.len());
            }
        }
        sql.push_str(" ORDER BY id");
        let mut stmt = self.conn.prepare(&sql).ctx(self, "list tests")?;
        let mut rows = stmt
            .query(rusqlite::params_from_iter(args))
            .ctx(self, "list tests")?;
        let mut out = Vec::new();
        while let Some(row) = rows.next().ctx(self, "list tests")? {
            out.push(summary_from_row(row).ctx(self, "list tests")?);
        }
        Ok(out)
    }

    /// Test `id` with all its columns and results, or `None` if there is none.
    pub fn get_test(&self, id: i64) -> Result<Option<StoredTest>> {
        let sql = format!("SELECT {TEST_COLUMNS} FROM tests WHERE id = ?1");
        let raw = self
            .conn
            .query_row(&sql, [id], RawTest::from_row)
            .optional()
            .ctx(self, "get test")?;
        let Some(raw) = raw else { return Ok(None) };
        let mut stmt = self
            .conn
            .prepare_cached(
                "SELECT name, value, unit FROM results WHERE test_id = ?1 ORDER BY rowid",
            )
            .ctx(self, "get results")?;
        let results = stmt
            .query_map([id], |r| {
                Ok(ResultValue {
                    name: r.get(0)?,
                    value: real(r, 1)?,
                    unit: r.get(2)?,
                })
            })
            .and_then(|rows| rows.collect::<rusqlite::Result<Vec<_>>>())
            .ctx(self, "get results")?;
        let decimation = self.decimation(id)?;
        raw.into_stored(results, decimation).map(Some)
    }

    fn require_test(&self, id: i64) -> Result<()> {
        let found = self
            .conn
            .query_row("SELECT 1 FROM tests WHERE id = ?1", [id], |_| Ok(()))
            .optional()
            .ctx(self, "find test")?;
        found.ok_or(StoreError::NoSuchTest(id))
    }
}

/// `tests` row as read, before JSON and status parsing.
struct RawTest {
    id: i64,
    created: String,
    host: String,
    software_version: String,
    git_revision: String,
    specimen: String,
    procedure: String,
    controller: String,
    rig: String,
    seed: i64,
    json: [String; 4],
    status: Status,
    reason: String,
    ticks: u64,
    duration_s: f64,
    finished: Option<String>,
}

impl RawTest {
    fn from_row(r: &Row<'_>) -> rusqlite::Result<RawTest> {
        Ok(RawTest {
            id: r.get(0)?,
            created: r.get(1)?,
            host: r.get(2)?,
            software_version: r.get(3)?,
            git_revision: r.get(4)?,
            specimen: r.get(5)?,
            procedure: r.get(6)?,
            controller: r.get(7)?,
            rig: r.get(8)?,
            seed: r.get(9)?,
            json: [r.get(10)?, r.get(11)?, r.get(12)?, r.get(13)?],
            status: r.get(14)?,
            reason: r.get(15)?,
            ticks: r.get(16)?,
            duration_s: real(r, 17)?,
            finished: r.get(18)?,
        })
    }

    fn into_stored(
        self,
        results: Vec<ResultValue>,
        decimation: Vec<DecimationRange>,
    ) -> Result<StoredTest> {
        let id = self.id;
        let [procedure, specimen, controller, rig] = self.json;
        let parse = |column: &'static str, text: String| {
            serde_json::from_str(&text).map_err(|source| StoreError::Json { id, column, source })
        };
        Ok(StoredTest {
            id,
            created: self.created,
            host: self.host,
            software_version: self.software_version,
            git_revision: self.git_revision,
            specimen: self.specimen,
            procedure: self.procedure,
            controller: self.controller,
            rig: self.rig,
            seed: self.seed as u64,
            procedure_json: parse("procedure_json", procedure)?,
            specimen_json: parse("specimen_json", specimen)?,
            controller_json: parse("controller_json", controller)?,
            rig_json: parse("rig_json", rig)?,
            status: self.status,
            reason: self.reason,
            ticks: self.ticks,
            duration_s: self.duration_s,
            finished: self.finished,
            results,
            decimation,
        })
    }
}

impl FromSql for crate::record::EventKind {
    fn column_result(value: ValueRef<'_>) -> FromSqlResult<Self> {
        let s = value.as_str()?;
        crate::record::EventKind::parse(s)
            .ok_or_else(|| FromSqlError::Other(format!("unknown event kind {s:?}").into()))
    }
}

impl FromSql for Status {
    fn column_result(value: ValueRef<'_>) -> FromSqlResult<Status> {
        let text = value.as_str()?;
        Status::parse(text)
            .ok_or_else(|| FromSqlError::Other(Box::new(StoreError::BadStatus(text.to_string()))))
    }
}

fn summary_from_row(r: &Row<'_>) -> rusqlite::Result<TestSummary> {
    Ok(TestSummary {
        id: r.get(0)?,
        created: r.get(1)?,
        specimen: r.get(2)?,
        procedure: r.get(3)?,
        controller: r.get(4)?,
        rig: r.get(5)?,
        seed: r.get::<_, i64>(6)? as u64,
        status: r.get(7)?,
        reason: r.get(8)?,
        ticks: r.get(9)?,
    })
}

/// A REAL column; NULL (how SQLite stores NaN) reads as NaN.
fn real(r: &Row<'_>, i: usize) -> rusqlite::Result<f64> {
    Ok(r.get::<_, Option<f64>>(i)?.unwrap_or(f64::NAN))
}

fn to_i64(value: u64, what: &'static str) -> Result<i64> {
    i64::try_from(value).map_err(|_| StoreError::OutOfRange { what, value })
}

/// `t` as UTC ISO-8601 with whole seconds, e.g. `2026-12-13T02:40:00Z`.
fn utc_iso8601(t: SystemTime) -> String {
    chrono::DateTime::<chrono::Utc>::from(t)
        .format("%Y-%m-%dT%H:%M:%SZ")
        .to_string()
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::UNIX_EPOCH;

    #[test]
    fn iso8601_known_instants() {
        let at = |s| utc_iso8601(UNIX_EPOCH + Duration::from_secs(s));
        assert_eq!(at(0), "1970-01-01T00:00:00Z");
        assert_eq!(at(951_868_799), "2000-02-29T23:59:59Z");
        assert_eq!(at(1_797_129_600), "2026-12-13T02:40:00Z");
    }
}
