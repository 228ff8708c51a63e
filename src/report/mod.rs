//! Reports of recorded tests, written from the store: the HTML report of
//! one test (its ISO 6892-1 clause-22 section for a tensile test), the
//! series report and figure, and the inputs of an S-N campaign's Basquin
//! fit. A PDF report belongs here too. Nothing here prints: each function
//! returns what it wrote, and the caller says so.

mod error;
mod iso;
mod page;
mod series;
mod sn;
mod test;

pub use error::ReportError;
pub use series::{open_series, series_figure, series_report, series_tests};
pub use sn::{SnAssembly, SnRow, assemble_sn};
pub use test::{test_figures_of, test_report};
