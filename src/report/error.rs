//! What can stop a report: the output clashing with an input, the store,
//! a missing test or series, drawing, and the files written.

use std::path::PathBuf;

use crate::output::OutputClash;
use crate::plot::PlotError;
use crate::store::StoreError;

/// A report or figure could not be written.
#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    /// A file to write is the database or an input.
    #[error(transparent)]
    Clash(#[from] OutputClash),
    /// Reading the store failed (boxed: a store error is large).
    #[error(transparent)]
    Store(Box<StoreError>),
    /// The database could not be opened.
    #[error("opening {}", .path.display())]
    Open {
        /// The database file.
        path: PathBuf,
        /// Why.
        #[source]
        source: Box<StoreError>,
    },
    /// No database file at all.
    #[error("no database at {} (run a test first, or give --db)", .0.display())]
    NoDatabase(PathBuf),
    /// No test with this id.
    #[error("no test with id {id} in {}", .db.display())]
    NoTest {
        /// The id asked for.
        id: i64,
        /// The database.
        db: PathBuf,
    },
    /// No series of this name; `recorded` are those the database holds.
    #[error("no series `{name}` in {}; recorded: {}", .db.display(), if .recorded.is_empty() { "none".to_string() } else { .recorded.join(", ") })]
    NoSeries {
        /// The series asked for.
        name: String,
        /// The database.
        db: PathBuf,
        /// The series recorded.
        recorded: Vec<String>,
    },
    /// Fewer than two samples: no curve to draw.
    #[error("test {id} has {n} samples: nothing to draw")]
    FewSamples {
        /// The test.
        id: i64,
        /// Its samples.
        n: usize,
    },
    /// Drawing a figure failed.
    #[error(transparent)]
    Plot(#[from] PlotError),
    /// Reading or writing a file failed (`what`: reading, writing, ...).
    #[error("{what} {}", .path.display())]
    Io {
        /// What was being done.
        what: &'static str,
        /// To which file or folder.
        path: PathBuf,
        /// Why.
        #[source]
        source: std::io::Error,
    },
    /// A definition could not be shown as JSON.
    #[error(transparent)]
    Json(#[from] serde_json::Error),
}

impl From<StoreError> for ReportError {
    fn from(e: StoreError) -> Self {
        ReportError::Store(Box::new(e))
    }
}
