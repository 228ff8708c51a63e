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
//!   committed (`tests/kill.rs`). FULL would add an fsync to every
//!   recorder commit for no gain in consistency;
//! * marks tests left `running` by a process that died as `interrupted`
//!   when the database is next opened read-write;
//! * stores and reads back [`TestHeader`]s, [`TestOutcome`]s and
//!   [`Sample`]s, exports samples as CSV, and runs user SQL that is checked
//!   to be read-only ([`Store::query_readonly`]);
//! * records samples from the control loop on a background thread without
//!   allocating per sample ([`Recorder`]).
//!
//! Integers are SQLite `INTEGER` (i64). Seeds are `u64` and stored as their
//! two's-complement `i64`, so a raw `SELECT seed` shows seeds >= 2^63 as
//! negative; [`Store`] converts them back. SQLite stores NaN as NULL; the
//! store reads NULL reals back as NaN.

mod events;
mod recorder;
mod warm_start;

pub use events::{EVENT_QUEUE, EventWriter};
pub use recorder::{CHUNK_ROWS, FLUSH_INTERVAL, QUEUE_CHUNKS, Recorder, RecorderStats};
pub use warm_start::FinalGains;

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::{Duration, SystemTime, UNIX_EPOCH};

use rusqlite::types::{FromSql, FromSqlError, FromSqlResult, ValueRef};
use rusqlite::{Batch, Connection, OpenFlags, OptionalExtension, Row, TransactionBehavior};
use serde::Serialize;

use crate::record::{CycleRow, Event, ResultValue, Sample, Status, TestHeader, TestOutcome};

/// The migrations, in order: entry `i` brings the schema to version `i + 1`.
const MIGRATIONS: &[&str] = &[
    include_str!("../../db/0001_init.sql"),
    include_str!("../../db/0002_cycles.sql"),
    include_str!("../../db/0003_campaigns.sql"),
    include_str!("../../db/0004_events.sql"),
    include_str!("../../db/0005_decimation.sql"),
];

/// The schema version this build creates and understands (`PRAGMA user_version`).
pub const SCHEMA_VERSION: i64 = MIGRATIONS.len() as i64;

/// Page size of new database files, bytes (SQLite's default is 4096).
///
/// Why 16 KiB: the recorder appends to the `samples` B-tree, a WITHOUT
/// ROWID (index) tree, for which SQLite has no cheap append split, so every
/// full leaf costs a rebalance over its siblings; four times fewer, larger
/// pages mean fewer splits, WAL frame headers and checksums. Measured in CPU
/// time, which the other load of the shared 2-core machine disturbs less
/// than wall time (`cargo bench --bench recorder -- recorder-cpu/recorder-ingest`):
/// 802 ms of CPU per 10^6 rows with 4 KiB pages, 731 ms with 16 KiB (-9 %).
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

/// Everything that can go wrong in the store.
#[derive(Debug, thiserror::Error)]
pub enum StoreError {
    /// The parent directory of the database could not be created.
    #[error("cannot create directory {}: {source}", path.display())]
    CreateDir {
        /// The directory.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// `open_readonly` on a path that does not exist.
    #[error("database {} does not exist", path.display())]
    NotFound {
        /// The database path.
        path: PathBuf,
    },
    /// SQLite could not open the file (or set up the connection).
    #[error("cannot open database {}: {source}", path.display())]
    Open {
        /// The database path.
        path: PathBuf,
        /// The SQLite error.
        source: rusqlite::Error,
    },
    /// The database was written by a newer servotest.
    #[error(
        "{}: database schema version {found} is newer than this servotest supports ({supported}); upgrade servotest",
        path.display()
    )]
    SchemaTooNew {
        /// The database path.
        path: PathBuf,
        /// `PRAGMA user_version` of the file.
        found: i64,
        /// [`SCHEMA_VERSION`].
        supported: i64,
    },
    /// A migration failed (the database is left at the version before it).
    #[error("database {}: migration to schema version {version} failed: {source}", path.display())]
    Migration {
        /// The database path.
        path: PathBuf,
        /// The version the failed migration would have produced.
        version: i64,
        /// The SQLite error.
        source: rusqlite::Error,
    },
    /// Any other SQLite error, with what the store was doing.
    #[error("database {}: {op}: {source}", path.display())]
    Sql {
        /// The database path.
        path: PathBuf,
        /// What the store was doing (`"list tests"`, `"insert samples"`, `"sql"`).
        op: &'static str,
        /// The SQLite error.
        source: rusqlite::Error,
    },
    /// No row in `tests` has this id.
    #[error("no test with id {0}")]
    NoSuchTest(i64),
    /// [`Store::query_readonly`] was given a statement that may write.
    #[error(
        "sql: only read-only statements are allowed (SELECT, WITH ... SELECT, EXPLAIN, read-only PRAGMA)"
    )]
    NotReadOnly,
    /// [`Store::query_readonly`] was given ATTACH or DETACH.
    #[error("sql: ATTACH and DETACH are not allowed")]
    Attach,
    /// [`Store::query_readonly`] was given more than one statement.
    #[error("sql: only one statement is allowed")]
    MultipleStatements,
    /// [`Store::query_readonly`] was given no statement at all.
    #[error("sql: no statement given")]
    EmptyQuery,
    /// A stored JSON snapshot could not be parsed.
    #[error("test {id}: column {column} does not hold valid JSON: {source}")]
    Json {
        /// The test id.
        id: i64,
        /// The column (`procedure_json`, ...).
        column: &'static str,
        /// The parse error.
        source: serde_json::Error,
    },
    /// A stored status string is not a known [`Status`].
    #[error("unknown status {0:?} in the database")]
    BadStatus(String),
    /// A [`TestFilter`] asked for a status that does not exist.
    #[error(
        "unknown status {0:?} (expected running, completed, fractured, limit, interrupted or aborted)"
    )]
    UnknownStatus(String),
    /// A [`TestOutcome`] has two results with the same name.
    #[error("test {id}: result {name:?} appears more than once")]
    DuplicateResult {
        /// The test id.
        id: i64,
        /// The repeated name.
        name: String,
    },
    /// A `u64` (ticks) does not fit in SQLite's signed 64-bit INTEGER.
    #[error("{what} = {value} does not fit in a SQLite INTEGER")]
    OutOfRange {
        /// Which value.
        what: &'static str,
        /// The value.
        value: u64,
    },
    /// Writing CSV failed.
    #[error("cannot write CSV: {0}")]
    Csv(#[from] csv::Error),
    /// The recorder's writer thread could not be started.
    #[error("cannot start the sample recorder thread: {0}")]
    Spawn(std::io::Error),
    /// The recorder's writer thread panicked.
    #[error("the sample recorder's writer thread panicked")]
    RecorderPanicked,
}

/// Result with [`StoreError`].
pub type Result<T, E = StoreError> = std::result::Result<T, E>;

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

/// The answer to [`Store::query_readonly`], every value as text.
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize)]
pub struct QueryTable {
    /// Column names.
    pub columns: Vec<String>,
    /// Rows; NULL is the empty string, reals use Rust's `Display`, blobs are
    /// `x'hex'`.
    pub rows: Vec<Vec<String>>,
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

/// One event row; `OR REPLACE` lets the end-of-test write overwrite the
/// rows the live [`EventWriter`] wrote.
const EVENT_INSERT: &str = "INSERT OR REPLACE INTO events (test_id, seq, tick, t_s, kind, detail) \
     VALUES (?1, ?2, ?3, ?4, ?5, ?6)";

fn insert_event(
    insert: &mut rusqlite::CachedStatement<'_>,
    id: i64,
    seq: u64,
    e: &Event,
    sql_err: &dyn Fn(rusqlite::Error) -> StoreError,
) -> Result<()> {
    insert
        .execute(rusqlite::params![
            id,
            to_i64(seq, "seq")?,
            to_i64(e.tick, "tick")?,
            e.t_s,
            e.kind,
            e.detail,
        ])
        .map_err(sql_err)?;
    Ok(())
}

const SUMMARY_COLUMNS: &str =
    "id, created, specimen, procedure, controller, rig, seed, status, reason, ticks";

const TEST_COLUMNS: &str = "id, created, host, software_version, git_revision, specimen, \
     procedure, controller, rig, seed, procedure_json, specimen_json, controller_json, \
     rig_json, status, reason, ticks, duration_s, finished";

const SAMPLE_SELECT: &str = "SELECT tick, t_s, demand_v, model_v, load_v, load_kn, stroke_mm, \
     strain, command_v, gain_k1, gain_k2, gain_kr FROM samples WHERE test_id = ?1 ORDER BY tick";

const SAMPLE_INSERT: &str = "INSERT INTO samples (test_id, tick, t_s, demand_v, model_v, load_v, \
     load_kn, stroke_mm, strain, command_v, gain_k1, gain_k2, gain_kr) \
     VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11, ?12, ?13)";

/// Rows per multi-row sample `INSERT`: 64 rows are 832 bound parameters,
/// far below SQLite's limit of 32 766, and the statement text stays small
/// (about 4 kB). Not tuned: `perf` shows the time in SQLite's B-tree insert,
/// page rebalancing and commit/checkpoint rather than in per-statement
/// overhead, so other batch sizes were not measured.
pub const INSERT_BATCH_ROWS: usize = 64;

/// Columns of a `samples` row (test_id plus the 12 of [`CSV_HEADER`]).
const SAMPLE_COLUMNS: usize = 13;

/// The multi-row insert of [`INSERT_BATCH_ROWS`] rows, built once.
fn sample_insert_batch_sql() -> &'static str {
    static SQL: std::sync::OnceLock<String> = std::sync::OnceLock::new();
    SQL.get_or_init(|| {
        let mut sql = String::from(
            "INSERT INTO samples (test_id, tick, t_s, demand_v, model_v, load_v, load_kn, \
             stroke_mm, strain, command_v, gain_k1, gain_k2, gain_kr) VALUES ",
        );
        for row in 0..INSERT_BATCH_ROWS {
            if row > 0 {
                sql.push(',');
            }
            sql.push('(');
            for col in 0..SAMPLE_COLUMNS {
                if col > 0 {
                    sql.push(',');
                }
                let _ = write!(sql, "?{}", row * SAMPLE_COLUMNS + col + 1);
            }
            sql.push(')');
        }
        sql
    })
}

/// An error inside [`insert_sample_rows`]: SQLite's, or a tick out of range.
enum InsertError {
    Sql(rusqlite::Error),
    Store(StoreError),
}

impl From<rusqlite::Error> for InsertError {
    fn from(e: rusqlite::Error) -> Self {
        InsertError::Sql(e)
    }
}

/// Binds the 13 columns of `s` (test `id`) at parameters `base + 1 ..= base + 13`.
#[inline]
fn bind_sample(
    stmt: &mut rusqlite::CachedStatement<'_>,
    base: usize,
    id: i64,
    s: &Sample,
) -> Result<(), InsertError> {
    let tick = to_i64(s.tick, "tick").map_err(InsertError::Store)?;
    stmt.raw_bind_parameter(base + 1, id)?;
    stmt.raw_bind_parameter(base + 2, tick)?;
    for (i, v) in sample_reals(s).into_iter().enumerate() {
        stmt.raw_bind_parameter(base + 3 + i, v)?;
    }
    Ok(())
}

/// Inserts `samples` of test `id` inside the caller's transaction.
fn insert_sample_rows(
    tx: &rusqlite::Transaction<'_>,
    id: i64,
    samples: &[Sample],
) -> Result<(), InsertError> {
    let mut batches = samples.chunks_exact(INSERT_BATCH_ROWS);
    if batches.len() > 0 {
        let mut insert = tx.prepare_cached(sample_insert_batch_sql())?;
        for batch in batches.by_ref() {
            for (row, s) in batch.iter().enumerate() {
                bind_sample(&mut insert, row * SAMPLE_COLUMNS, id, s)?;
            }
            insert.raw_execute()?;
        }
    }
    let rest = batches.remainder();
    if !rest.is_empty() {
        let mut insert = tx.prepare_cached(SAMPLE_INSERT)?;
        for s in rest {
            bind_sample(&mut insert, 0, id, s)?;
            insert.raw_execute()?;
        }
    }
    Ok(())
}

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

    /// The decimated tick ranges of test `id`, in tick order (empty: none).
    pub fn decimation(&self, id: i64) -> Result<Vec<DecimationRange>> {
        self.rows_of(
            "read decimation",
            "SELECT first_tick, last_tick, factor, rows_kept, rows_skipped FROM decimation \
             WHERE test_id = ?1 ORDER BY first_tick",
            id,
            |r| {
                Ok(DecimationRange {
                    first_tick: r.get(0)?,
                    last_tick: r.get(1)?,
                    factor: r.get(2)?,
                    rows_kept: r.get(3)?,
                    rows_skipped: r.get(4)?,
                })
            },
        )
    }

    /// All samples of test `id`, ordered by tick.
    pub fn samples(&self, id: i64) -> Result<Vec<Sample>> {
        let mut out = Vec::new();
        self.for_each_sample(id, |s| out.push(*s))?;
        Ok(out)
    }

    /// Calls `f` for every sample of test `id` in tick order, without
    /// loading them all into memory.
    pub fn for_each_sample(&self, id: i64, mut f: impl FnMut(&Sample)) -> Result<()> {
        self.try_for_each_sample(id, |s| {
            f(s);
            Ok(())
        })
    }

    fn try_for_each_sample(&self, id: i64, mut f: impl FnMut(&Sample) -> Result<()>) -> Result<()> {
        self.require_test(id)?;
        let mut stmt = self
            .conn
            .prepare_cached(SAMPLE_SELECT)
            .ctx(self, "read samples")?;
        let mut rows = stmt.query([id]).ctx(self, "read samples")?;
        while let Some(row) = rows.next().ctx(self, "read samples")? {
            f(&sample_from_row(row).ctx(self, "read samples")?)?;
        }
        Ok(())
    }

    fn require_test(&self, id: i64) -> Result<()> {
        let found = self
            .conn
            .query_row("SELECT 1 FROM tests WHERE id = ?1", [id], |_| Ok(()))
            .optional()
            .ctx(self, "find test")?;
        found.ok_or(StoreError::NoSuchTest(id))
    }

    /// Appends `samples` to test `id` in one transaction. A tick already
    /// stored for this test is an error (and nothing of this call is kept).
    ///
    /// Speed (the recorder's writer spends its time here): rows go in
    /// [`INSERT_BATCH_ROWS`] at a time through one cached multi-row
    /// `INSERT ... VALUES (...), (...), ...` whose parameters are bound one
    /// by one (`raw_bind_parameter`, no parameter slice per row). Compared with
    /// one single-row statement per sample this saves a `sqlite3_step` and
    /// `sqlite3_reset` and the statement's setup per row. The rest of a
    /// chunk (fewer than [`INSERT_BATCH_ROWS`] rows) uses the single-row
    /// statement.
    pub fn insert_samples(&mut self, id: i64, samples: &[Sample]) -> Result<()> {
        if samples.is_empty() {
            return Ok(());
        }
        self.write("insert samples", |tx, sql_err| {
            insert_sample_rows(tx, id, samples).map_err(|e| match e {
                InsertError::Sql(e) => sql_err(e),
                InsertError::Store(e) => e,
            })
        })
    }

    /// The recorder's write: `samples` of test `id` and, if given, the
    /// decimation range they belong to, in one transaction (so the record
    /// never has rows without the note of what was skipped around them).
    /// `merge`: the first tick of the stored range to extend with `dec`
    /// (same factor, the chunk before); `None` inserts `dec` as a new range.
    pub(crate) fn insert_chunk(
        &mut self,
        id: i64,
        samples: &[Sample],
        dec: Option<&DecimationRange>,
        merge: Option<u64>,
    ) -> Result<()> {
        if samples.is_empty() && dec.is_none() {
            return Ok(());
        }
        self.write("insert samples", |tx, sql_err| {
            insert_sample_rows(tx, id, samples).map_err(|e| match e {
                InsertError::Sql(e) => sql_err(e),
                InsertError::Store(e) => e,
            })?;
            let Some(d) = dec else { return Ok(()) };
            let first = to_i64(d.first_tick, "tick")?;
            let last = to_i64(d.last_tick, "tick")?;
            let factor = to_i64(d.factor, "factor")?;
            let kept = to_i64(d.rows_kept, "rows")?;
            let skipped = to_i64(d.rows_skipped, "rows")?;
            let key = merge.map(|k| to_i64(k, "tick")).transpose()?;
            match key {
                Some(key) => tx
                    .prepare_cached(
                        "UPDATE decimation SET last_tick = ?3, rows_kept = rows_kept + ?4, \
                         rows_skipped = rows_skipped + ?5 WHERE test_id = ?1 AND first_tick = ?2",
                    )
                    .and_then(|mut u| u.execute(rusqlite::params![id, key, last, kept, skipped]))
                    .map_err(sql_err)?,
                None => tx
                    .prepare_cached(
                        "INSERT INTO decimation (test_id, first_tick, last_tick, factor, \
                         rows_kept, rows_skipped) VALUES (?1, ?2, ?3, ?4, ?5, ?6)",
                    )
                    .and_then(|mut i| {
                        i.execute(rusqlite::params![id, first, last, factor, kept, skipped])
                    })
                    .map_err(sql_err)?,
            };
            Ok(())
        })
    }

    /// Connection settings for the recorder's writer, which only appends.
    ///
    /// * `cache_size = -16384` (16 MiB instead of SQLite's 2 MiB): the pages
    ///   of the B-tree's right edge stay cached across commits.
    /// * `foreign_keys = OFF` on this connection only: otherwise every row
    ///   looks its parent up in `tests` (about 4 % of the insert time in
    ///   `perf`). [`Recorder::start`] checks once that the test exists, the
    ///   writer inserts nothing else, and the cascade on deleting a test is
    ///   done by the connection that deletes.
    fn tune_for_bulk_insert(&self) -> Result<()> {
        self.conn
            .pragma_update(None, "cache_size", -16_384)
            .ctx(self, "set cache_size")?;
        self.conn
            .pragma_update(None, "foreign_keys", false)
            .ctx(self, "set foreign_keys")
    }

    /// Records that campaign `campaign` ran `tests` (index, label, test id);
    /// returns the run id.
    pub fn record_campaign(
        &mut self,
        campaign: &str,
        tests: &[(usize, String, i64)],
    ) -> Result<i64> {
        self.write("record campaign", |tx, sql_err| {
        let run_id: i64 = tx
            .query_row(
                "SELECT coalesce(max(run_id), 0) + 1 FROM campaign_tests",
                [],
                |r| r.get(0),
            )
            .map_err(sql_err)?;
        let created = utc_iso8601(SystemTime::now());
        {
            let mut ins = tx
                .prepare_cached("INSERT INTO campaign_tests (run_id, campaign, created, idx, label, test_id) VALUES (?1, ?2, ?3, ?4, ?5, ?6)")
                .map_err(sql_err)?;
            for (idx, label, id) in tests {
                ins.execute(rusqlite::params![
                    run_id,
                    campaign,
                    created,
                    *idx as i64,
                    label,
                    id
                ])
                .map_err(sql_err)?;
            }
        }
        Ok(run_id)
        })
    }

    /// The tests of the newest run of campaign `campaign`: (index, label, test id), in campaign order.
    pub fn latest_campaign(&self, campaign: &str) -> Result<Vec<(usize, String, i64)>> {
        self.rows_of(
            "read campaign",
            "SELECT idx, label, test_id FROM campaign_tests WHERE run_id = \
             (SELECT max(run_id) FROM campaign_tests WHERE campaign = ?1) ORDER BY idx",
            campaign,
            |r| Ok((r.get::<_, i64>(0)? as usize, r.get(1)?, r.get(2)?)),
        )
    }

    /// Stores the per-cycle summary rows of test `id` (replacing any), in one transaction.
    pub fn insert_cycles(&mut self, id: i64, cycles: &[CycleRow]) -> Result<()> {
        self.require_test(id)?;
        self.write("insert cycles", |tx, sql_err| {
        tx.execute("DELETE FROM cycles WHERE test_id = ?1", [id])
            .map_err(sql_err)?;
        {
            let mut insert = tx
                .prepare_cached(
                    "INSERT INTO cycles (test_id, cycle, t_end_s, peak_kn, valley_kn, demand_peak_kn, \
                     demand_valley_kn, peak_error_kn, valley_error_kn, ise_v2s, stiffness_n_per_mm) \
                     VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11)",
                )
                .map_err(sql_err)?;
            for c in cycles {
                insert
                    .execute(rusqlite::params![
                        id,
                        to_i64(c.cycle, "cycle")?,
                        c.t_end_s,
                        c.peak_kn,
                        c.valley_kn,
                        c.demand_peak_kn,
                        c.demand_valley_kn,
                        c.peak_error_kn(),
                        c.valley_error_kn(),
                        c.ise_v2s,
                        c.stiffness_n_per_mm,
                    ])
                    .map_err(sql_err)?;
            }
        }
        Ok(())
        })
    }

    /// Stores the events of test `id` (replacing any), in one transaction.
    pub fn insert_events(&mut self, id: i64, events: &[Event]) -> Result<()> {
        self.require_test(id)?;
        self.write("insert events", |tx, sql_err| {
            tx.execute("DELETE FROM events WHERE test_id = ?1", [id])
                .map_err(sql_err)?;
            let mut insert = tx.prepare_cached(EVENT_INSERT).map_err(sql_err)?;
            for (seq, e) in events.iter().enumerate() {
                insert_event(&mut insert, id, seq as u64, e, sql_err)?;
            }
            Ok(())
        })
    }

    /// Appends one event of test `id` at position `seq` (replacing one
    /// already there), in its own transaction: the executive's events reach
    /// the database while the test runs, so a killed process keeps them.
    pub fn append_event(&mut self, id: i64, seq: u64, e: &Event) -> Result<()> {
        self.write("append event", |tx, sql_err| {
            let mut insert = tx.prepare_cached(EVENT_INSERT).map_err(sql_err)?;
            insert_event(&mut insert, id, seq, e, sql_err)
        })
    }

    /// The events of test `id`, in order.
    pub fn events(&self, id: i64) -> Result<Vec<Event>> {
        self.require_test(id)?;
        self.rows_of(
            "read events",
            "SELECT tick, t_s, kind, detail FROM events WHERE test_id = ?1 ORDER BY seq",
            id,
            |r| {
                Ok(Event {
                    tick: r.get::<_, i64>(0)? as u64,
                    t_s: real(r, 1)?,
                    kind: r.get(2)?,
                    detail: r.get(3)?,
                })
            },
        )
    }

    /// The per-cycle rows of test `id`, in cycle order.
    pub fn cycles(&self, id: i64) -> Result<Vec<CycleRow>> {
        self.require_test(id)?;
        self.rows_of(
            "read cycles",
            "SELECT cycle, t_end_s, peak_kn, valley_kn, demand_peak_kn, demand_valley_kn, ise_v2s, \
             stiffness_n_per_mm FROM cycles WHERE test_id = ?1 ORDER BY cycle",
            id,
            |r| {
                Ok(CycleRow {
                    cycle: r.get::<_, i64>(0)? as u64,
                    t_end_s: real(r, 1)?,
                    peak_kn: real(r, 2)?,
                    valley_kn: real(r, 3)?,
                    demand_peak_kn: real(r, 4)?,
                    demand_valley_kn: real(r, 5)?,
                    ise_v2s: real(r, 6)?,
                    stiffness_n_per_mm: real(r, 7)?,
                })
            },
        )
    }

    /// Writes the samples of test `id` as CSV (header [`CSV_HEADER`], floats
    /// in Rust's shortest round-trip `Display`, so equal samples give
    /// byte-identical files) and returns the number of data rows.
    pub fn export_csv(&self, id: i64, writer: impl std::io::Write) -> Result<u64> {
        let mut w = csv::Writer::from_writer(writer);
        w.write_record(CSV_HEADER)?;
        let mut fields: [String; 12] = Default::default();
        let mut n = 0u64;
        self.try_for_each_sample(id, |s| {
            for f in &mut fields {
                f.clear();
            }
            let _ = write!(fields[0], "{}", s.tick);
            for (field, v) in fields[1..].iter_mut().zip(sample_reals(s)) {
                let _ = write!(field, "{v}");
            }
            w.write_record(&fields)?;
            n += 1;
            Ok(())
        })?;
        w.flush().map_err(csv::Error::from)?;
        Ok(n)
    }

    /// Runs one read-only SQL statement and returns its result as text.
    ///
    /// Refused before anything executes: more than one statement, ATTACH and
    /// DETACH, statements not starting with SELECT, WITH, VALUES, EXPLAIN or
    /// PRAGMA, statements SQLite does not report read-only
    /// (`sqlite3_stmt_readonly`), and PRAGMA assignments (`PRAGMA x = v`).
    /// Use it on a store from [`Store::open_readonly`] so that the connection
    /// itself cannot write either.
    pub fn query_readonly(&self, sql: &str) -> Result<QueryTable> {
        let mut batch = Batch::new(&self.conn, sql);
        let Some(mut stmt) = batch.next().ctx(self, "sql")? else {
            return Err(StoreError::EmptyQuery);
        };
        // Anything after the first statement but whitespace, `;` and comments.
        if !matches!(batch.next(), Ok(None)) {
            return Err(StoreError::MultipleStatements);
        }
        let (keyword, rest) = first_keyword(sql);
        match keyword.as_str() {
            "ATTACH" | "DETACH" => return Err(StoreError::Attach),
            "SELECT" | "WITH" | "VALUES" | "EXPLAIN" => {}
            "PRAGMA" if !rest.contains('=') => {}
            _ => return Err(StoreError::NotReadOnly),
        }
        if !stmt.readonly() {
            return Err(StoreError::NotReadOnly);
        }
        let columns: Vec<String> = stmt.column_names().into_iter().map(String::from).collect();
        let mut rows = stmt.query([]).ctx(self, "sql")?;
        let mut out = Vec::new();
        while let Some(row) = rows.next().ctx(self, "sql")? {
            let mut cells = Vec::with_capacity(columns.len());
            for i in 0..columns.len() {
                cells.push(match row.get_ref(i).ctx(self, "sql")? {
                    ValueRef::Null => String::new(),
                    ValueRef::Integer(v) => v.to_string(),
                    ValueRef::Real(v) => v.to_string(),
                    ValueRef::Text(t) => String::from_utf8_lossy(t).into_owned(),
                    ValueRef::Blob(b) => {
                        let mut s = String::with_capacity(3 + 2 * b.len());
                        s.push_str("x'");
                        for byte in b {
                            let _ = write!(s, "{byte:02x}");
                        }
                        s.push('\'');
                        s
                    }
                });
            }
            out.push(cells);
        }
        Ok(QueryTable { columns, rows: out })
    }
}

/// Refuses a database whose schema is newer than this build.
fn check_version(conn: &Connection, path: &Path) -> Result<i64> {
    let found: i64 = conn
        .pragma_query_value(None, "user_version", |r| r.get(0))
        .map_err(|source| StoreError::Open {
            path: path.into(),
            source,
        })?;
    if found > SCHEMA_VERSION {
        return Err(StoreError::SchemaTooNew {
            path: path.into(),
            found,
            supported: SCHEMA_VERSION,
        });
    }
    Ok(found)
}

/// Applies the pending migrations in one immediate transaction (so two
/// processes opening a new file at once do not both migrate it).
fn migrate(conn: &mut Connection, path: &Path) -> Result<()> {
    let mig_err = |version| {
        move |source| StoreError::Migration {
            path: path.into(),
            version,
            source,
        }
    };
    if check_version(conn, path)? == SCHEMA_VERSION {
        return Ok(());
    }
    let tx = conn
        .transaction_with_behavior(TransactionBehavior::Immediate)
        .map_err(mig_err(SCHEMA_VERSION))?;
    let current = check_version(&tx, path)?;
    for version in current + 1..=SCHEMA_VERSION {
        let sql = MIGRATIONS[(version - 1) as usize];
        tx.execute_batch(sql).map_err(mig_err(version))?;
        tx.pragma_update(None, "user_version", version)
            .map_err(mig_err(version))?;
    }
    tx.commit().map_err(mig_err(SCHEMA_VERSION))
}

/// The first keyword of `sql` (upper case) after whitespace, `;` and
/// comments, and the text after it.
fn first_keyword(sql: &str) -> (String, &str) {
    let mut s = sql;
    loop {
        s = s.trim_start_matches(|c: char| c.is_whitespace() || c == ';');
        if let Some(rest) = s.strip_prefix("--") {
            s = rest.split_once('\n').map_or("", |(_, r)| r);
        } else if let Some(rest) = s.strip_prefix("/*") {
            s = rest.split_once("*/").map_or("", |(_, r)| r);
        } else {
            break;
        }
    }
    let end = s
        .find(|c: char| !c.is_ascii_alphabetic())
        .unwrap_or(s.len());
    (s[..end].to_ascii_uppercase(), &s[end..])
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

fn sample_from_row(r: &Row<'_>) -> rusqlite::Result<Sample> {
    Ok(Sample {
        tick: r.get(0)?,
        t_s: real(r, 1)?,
        demand_v: real(r, 2)?,
        model_v: real(r, 3)?,
        load_v: real(r, 4)?,
        load_kn: real(r, 5)?,
        stroke_mm: real(r, 6)?,
        strain: real(r, 7)?,
        command_v: real(r, 8)?,
        gain_k1: real(r, 9)?,
        gain_k2: real(r, 10)?,
        gain_kr: real(r, 11)?,
    })
}

/// The real-valued columns of a sample, in [`CSV_HEADER`] order.
fn sample_reals(s: &Sample) -> [f64; 11] {
    [
        s.t_s,
        s.demand_v,
        s.model_v,
        s.load_v,
        s.load_kn,
        s.stroke_mm,
        s.strain,
        s.command_v,
        s.gain_k1,
        s.gain_k2,
        s.gain_kr,
    ]
}

fn to_i64(value: u64, what: &'static str) -> Result<i64> {
    i64::try_from(value).map_err(|_| StoreError::OutOfRange { what, value })
}

/// `t` as UTC ISO-8601 with whole seconds, e.g. `2026-12-13T02:40:00Z`.
fn utc_iso8601(t: SystemTime) -> String {
    let secs = match t.duration_since(UNIX_EPOCH) {
        Ok(d) => d.as_secs() as i64,
        Err(e) => -(e.duration().as_secs() as i64),
    };
    let (days, sod) = (secs.div_euclid(86_400), secs.rem_euclid(86_400));
    // Civil date from days since 1970-01-01 (H. Hinnant, "chrono-Compatible
    // Low-Level Date Algorithms").
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let day = doy - (153 * mp + 2) / 5 + 1;
    let month = if mp < 10 { mp + 3 } else { mp - 9 };
    let year = yoe + era * 400 + i64::from(month <= 2);
    format!(
        "{year:04}-{month:02}-{day:02}T{:02}:{:02}:{:02}Z",
        sod / 3600,
        sod / 60 % 60,
        sod % 60
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn iso8601_known_instants() {
        let at = |s| utc_iso8601(UNIX_EPOCH + Duration::from_secs(s));
        assert_eq!(at(0), "1970-01-01T00:00:00Z");
        assert_eq!(at(951_868_799), "2000-02-29T23:59:59Z");
        assert_eq!(at(1_797_129_600), "2026-12-13T02:40:00Z");
    }

    #[test]
    fn first_keyword_skips_comments() {
        assert_eq!(first_keyword(" -- x\n /* y */ select 1").0, "SELECT");
        assert_eq!(first_keyword(";attach 'x' as y").0, "ATTACH");
        assert_eq!(
            first_keyword("PRAGMA user_version=5"),
            ("PRAGMA".into(), " user_version=5")
        );
    }
}
