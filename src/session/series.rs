//! A series run: each measured specimen of a series file in turn, one test
//! each with that specimen's measured dimensions and its place in the
//! series, stopping after an interrupted test or when the caller (the
//! technician between specimens) says stop.

use crate::record::Status;
use crate::specimen::{Series, SeriesRow};
use crate::store::SeriesTag;

use super::TestRequest;

/// Why a series stopped before its last specimen.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SeriesStop {
    /// The specimen's test was interrupted (a signal).
    Interrupted,
    /// The caller declined the next specimen.
    ByTechnician,
}

/// How a series run ended.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SeriesEnd {
    /// Tests run.
    pub ran: usize,
    /// Why it stopped early, and after which specimen id; none when every
    /// row ran.
    pub stopped: Option<(SeriesStop, String)>,
}

/// Runs every row of `series` with the request `base` (its specimen, its
/// measured dimensions and its series tag replaced per row): `run` runs
/// one test (`k` counts rows from 0) and gives its status; `next` is asked
/// before each further specimen whether to go on. An error of `run` ends
/// the series with that error.
pub fn run_series<E>(
    series: &Series,
    base: &TestRequest,
    mut run: impl FnMut(usize, &SeriesRow, &TestRequest) -> Result<Status, E>,
    mut next: impl FnMut(&SeriesRow) -> bool,
) -> Result<SeriesEnd, E> {
    let mut ran = 0;
    for (k, row) in series.rows.iter().enumerate() {
        let mut req = base.clone();
        req.specimen.clone_from(&row.specimen);
        req.specimen_sets.clone_from(&row.sets);
        req.series = Some(SeriesTag {
            series: series.name.clone(),
            specimen_id: row.id.clone(),
            row: row.row,
        });
        let status = run(k, row, &req)?;
        ran += 1;
        let stop = if status == Status::Interrupted {
            Some(SeriesStop::Interrupted)
        } else if series.rows.get(k + 1).is_some_and(|r| !next(r)) {
            Some(SeriesStop::ByTechnician)
        } else {
            None
        };
        if let Some(s) = stop {
            return Ok(SeriesEnd {
                ran,
                stopped: Some((s, row.id.clone())),
            });
        }
    }
    Ok(SeriesEnd { ran, stopped: None })
}
