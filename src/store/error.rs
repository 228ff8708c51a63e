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
    /// The recorder's writer thread panicked.
    #[error("the sample recorder's writer thread panicked")]
    RecorderPanicked,
}

/// Result with [`StoreError`].
pub type Result<T, E = StoreError> = std::result::Result<T, E>;
