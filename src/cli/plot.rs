//! `servotest plot ID|--series NAME --out DIR` and `servotest report
//! ID|--series NAME --out DIR|FILE.html`: the figures and reports are the
//! library's (`servotest::report`); this parses, calls and prints the
//! files written.

use std::path::PathBuf;

use anyhow::Result;
use clap::Args;

use super::common::{default_db, report_error};
use servotest::report::{series_figure, series_report, test_figures_of, test_report};

/// Arguments of `plot` and `report`.
#[derive(Debug, Args)]
pub struct FigureArgs {
    /// Test id.
    #[arg(required_unless_present = "series")]
    pub id: Option<i64>,
    /// A series instead of one test (`run --series FILE` names it after
    /// the file): `plot` draws every specimen's stress-strain curve in one
    /// figure, `report` writes the series' ISO 6892-1 report (each
    /// specimen's results and flags, the statistics, that figure).
    #[arg(long, conflicts_with = "id")]
    pub series: Option<String>,
    /// Output folder (`plot`: the figures; `report`: test-ID-report.html
    /// and its figures). `report --out FILE.html` writes that one file,
    /// its figures inlined.
    #[arg(long)]
    pub out: PathBuf,
    /// The global `--db` (given before or after the subcommand).
    #[arg(skip)]
    pub db: Option<PathBuf>,
}

/// `plot`: PNG and SVG figures of one test or of a series.
pub fn plot(a: FigureArgs) -> Result<()> {
    let db = a.db.clone().unwrap_or_else(default_db);
    let files = match (a.id, &a.series) {
        (Some(id), _) => test_figures_of(&db, id, &a.out),
        (None, Some(name)) => series_figure(&db, name, &a.out),
        (None, None) => anyhow::bail!("give a test id or --series NAME"),
    };
    for f in files.map_err(report_error)? {
        outln!("{}", f.display());
    }
    Ok(())
}

/// `report`: one self-contained HTML file (figures inlined as SVG).
pub fn report(a: FigureArgs) -> Result<()> {
    let db = a.db.clone().unwrap_or_else(default_db);
    let page = match (a.id, &a.series) {
        (Some(id), _) => test_report(&db, id, &a.out),
        (None, Some(name)) => series_report(&db, name, &a.out),
        (None, None) => anyhow::bail!("give a test id or --series NAME"),
    };
    outln!("{}", page.map_err(report_error)?.display());
    Ok(())
}
