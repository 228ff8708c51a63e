//! What can go wrong in the store, with the path and the operation.

use super::*;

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
    /// The database file was deleted (or replaced) while a test was recorded.
    #[error(
        "database {} was deleted or replaced during the run: nothing more could be stored (what was committed before is gone with the file unless another link to it exists)",
        path.display()
    )]
    Deleted {
        /// The database path.
        path: PathBuf,
    },
    /// The recorder's writer thread panicked.
    #[error("the sample recorder's writer thread panicked")]
    RecorderPanicked,
    /// Another connection held the write lock longer than the busy timeout.
    #[error(
        "database {} is locked: another process held its write lock for more than {:.1} s while this one tried to {op} (SERVOTEST_BUSY_TIMEOUT_MS sets the wait)",
        path.display(), timeout.as_secs_f64()
    )]
    Locked {
        /// The database path.
        path: PathBuf,
        /// What the store was doing.
        op: &'static str,
        /// The wait that ran out.
        timeout: Duration,
    },
    /// The file is not a SQLite database at all.
    #[error("{} is not a SQLite database ({source})", path.display())]
    NotADatabase {
        /// The file.
        path: PathBuf,
        /// SQLite's error.
        source: rusqlite::Error,
    },
    /// The file is a damaged (truncated or corrupt) SQLite database.
    #[error("database {} is damaged (truncated or corrupt): {source}", path.display())]
    Damaged {
        /// The file.
        path: PathBuf,
        /// SQLite's error.
        source: rusqlite::Error,
    },
    /// A SQLite file that another application made.
    #[error("{} is not a servotest database: {detail}", path.display())]
    Foreign {
        /// The file.
        path: PathBuf,
        /// What gave it away.
        detail: String,
    },
    /// The database (or its folder) cannot be written.
    #[error(
        "database {} is read-only ({why}): it cannot record; results, show, export, sql and verify can read it",
        path.display()
    )]
    ReadOnly {
        /// The file.
        path: PathBuf,
        /// Why.
        why: String,
    },
    /// The disk, or the database's size limit, is full.
    #[error(
        "database {} is full (the disk, or its size limit): {op} failed; everything committed before is kept",
        path.display()
    )]
    Full {
        /// The file.
        path: PathBuf,
        /// What the store was doing.
        op: &'static str,
    },
    /// An older schema on a database this process cannot upgrade.
    #[error(
        "database {} has schema version {found} (this servotest reads {}) and cannot be upgraded here: {why}",
        path.display(), SCHEMA_VERSION
    )]
    NeedsUpgrade {
        /// The file.
        path: PathBuf,
        /// Its `user_version`.
        found: i64,
        /// Why the upgrade failed.
        why: String,
    },
    /// The run lock file could not be made or taken.
    #[error("run lock {}: {source}", path.display())]
    Lock {
        /// The lock file.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// A test that has ended cannot be finished again or edited.
    #[error(
        "test {id} has ended ({status}) and its record is sealed: it cannot be changed; record a correction (servotest correct)"
    )]
    Sealed {
        /// The test id.
        id: i64,
        /// Its status.
        status: String,
    },
    /// A calibration record is not valid.
    #[error("calibration add: {0}")]
    BadCalibration(String),
    /// A correction is not valid.
    #[error("correct: {0}")]
    BadCorrection(String),
}

impl StoreError {
    /// A SQLite error at `op` on `path`, as the most telling variant: a
    /// lock held past the busy timeout, a full disk, a file that is not a
    /// database or is damaged, a read-only file; else [`StoreError::Sql`].
    pub fn classify(path: &Path, op: &'static str, source: rusqlite::Error) -> StoreError {
        use rusqlite::ErrorCode as C;
        let path = path.to_path_buf();
        match source.sqlite_error_code() {
            Some(C::DatabaseBusy) | Some(C::DatabaseLocked) => StoreError::Locked {
                path,
                op,
                timeout: busy_timeout(),
            },
            Some(C::DiskFull) => StoreError::Full { path, op },
            Some(C::NotADatabase) => StoreError::NotADatabase { path, source },
            Some(C::DatabaseCorrupt) => StoreError::Damaged { path, source },
            Some(C::ReadOnly) => StoreError::ReadOnly {
                path,
                why: source.to_string(),
            },
            _ => StoreError::Sql { path, op, source },
        }
    }

    /// [`StoreError::classify`] for errors while opening (plain ones stay
    /// [`StoreError::Open`]).
    pub fn classify_open(path: &Path, source: rusqlite::Error) -> StoreError {
        match StoreError::classify(path, "open", source) {
            StoreError::Sql { path, source, .. } => StoreError::Open { path, source },
            e => e,
        }
    }

    /// Whether the disk or the size limit was full.
    pub fn is_full(&self) -> bool {
        matches!(self, StoreError::Full { .. })
    }
}

/// Result with [`StoreError`].
pub type Result<T, E = StoreError> = std::result::Result<T, E>;
