//! The lab's central record store on PostgreSQL.
//!
//! Each frame keeps its SQLite record as the source of truth; `sync`
//! copies every ended test, with all its rows, to one PostgreSQL database
//! that every frame shares. This module owns that copy and the queries on
//! it: `connect` (the URL, its password never shown: [`redact_url`];
//! `PGPASSWORD`, `~/.pgpass`; the migrations of `db/postgres/`), `tls`
//! (libpq's `sslmode` through rustls), `push` ([`sync`], one transaction
//! per test, keyed by its UUID), `chunks` (1024 samples to a row of
//! arrays, migration 0003, behind the view `samples`) and `read`
//! ([`Central`]: `results`, `show`, `export`, `sql`). Why the client is
//! rust-postgres: see docs/reference/record-internals.md, "The central
//! store".

mod chunks;
mod connect;
mod push;
mod read;
mod tls;

pub use connect::{CENTRAL_SCHEMA_VERSION, is_central_url, redact_url};
pub use push::{SyncReport, sync};
pub use read::Central;

/// What can go wrong with the central store. Every message names the
/// server by its redacted URL.
#[derive(Debug, thiserror::Error)]
pub enum CentralError {
    /// The URL does not parse.
    #[error("bad PostgreSQL URL {url}: {reason}")]
    Url {
        /// The redacted URL.
        url: String,
        /// What is wrong.
        reason: String,
    },
    /// No connection.
    #[error("cannot connect to {url}: {source}")]
    Connect {
        /// The redacted URL.
        url: String,
        /// The client's error.
        #[source]
        source: postgres::Error,
    },
    /// TLS could not be set up.
    #[error("TLS setup failed: {0}")]
    Tls(String),
    /// The central schema is newer than this build.
    #[error(
        "the central store at {url} has schema version {found}, newer than the {supported} this servotest understands; upgrade servotest"
    )]
    SchemaTooNew {
        /// The redacted URL.
        url: String,
        /// Version found.
        found: i32,
        /// Newest version this build knows.
        supported: i32,
    },
    /// The central store has no servotest schema yet.
    #[error("{url} holds no servotest central store yet (run `servotest sync --to` first)")]
    Empty {
        /// The redacted URL.
        url: String,
    },
    /// A statement failed.
    #[error("{op} on {url}: {source}")]
    Sql {
        /// The redacted URL.
        url: String,
        /// What was being done.
        op: &'static str,
        /// The client's error.
        #[source]
        source: postgres::Error,
    },
    /// A statement of a sync failed (the report names the server).
    #[error("{op}: {source}")]
    Statement {
        /// What was being done.
        op: &'static str,
        /// The client's error.
        #[source]
        source: postgres::Error,
    },
    /// Sending the rows of a COPY failed (the connection broke).
    #[error("copy to the central store: {0}")]
    Copy(#[source] std::io::Error),
    /// Reading the local record failed.
    #[error(transparent)]
    Local(#[from] super::StoreError),
    /// A query or lookup found nothing, or something ambiguous.
    #[error("{0}")]
    Lookup(String),
}

impl CentralError {
    fn sql(url: &str, op: &'static str, source: postgres::Error) -> CentralError {
        CentralError::Sql {
            url: redact_url(url),
            op,
            source,
        }
    }
}
