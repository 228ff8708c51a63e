//! The session: one test from request to stored record, above the
//! executive (`exec`, the loop and its stages) and the store. It prepares
//! a test (`prepare`: definitions, tuning, warm start, calibrations,
//! provenance, rig, controller, live view), opens the record, runs the
//! executive and finishes the record (`finish`: analysis, verdict, seal).
//! The CLI's `run`, the campaign runner (`campaign`) and the identification
//! call [`run_request`].

mod campaign;
mod finish;
mod prepare;
mod series;

use std::path::PathBuf;
use std::sync::atomic::AtomicBool;

use crate::control::Controller;
use crate::error::DefinitionError;
use crate::exec::{RunOptions, run_test};
use crate::live::LiveConfig;
use crate::record::ResultValue;
use crate::results as res;
use crate::store::{CHUNK_ROWS, CycleWriter, Recorder, Store, StoreError, StoredTest, TuningRef};
use finish::{RecorderSink, end_aborted, recorder_results, store_outcome};
use prepare::{Prepared, prepare};

pub use campaign::{CampaignTest, check_campaign, expand_campaign, run_campaign};
pub use prepare::{check_request, controller_json};
pub use series::{SeriesEnd, SeriesStop, run_series};

use crate::control::ControllerKind;
use crate::rig::RigChoice;

/// Everything that defines one run.
#[derive(Debug, Clone)]
pub struct TestRequest {
    /// Procedure name (in `procedures/`) or path.
    pub procedure: String,
    /// Specimen name (in `specimens/`) or path.
    pub specimen: String,
    /// Controller.
    pub controller: ControllerKind,
    /// Rig.
    pub rig: RigChoice,
    /// Noise seed.
    pub seed: u64,
    /// `KEY=VALUE` overrides of the procedure.
    pub sets: Vec<String>,
    /// `KEY=VALUE` overrides of the specimen (campaign sweeps, e.g. `modulus_gpa=18`).
    pub specimen_sets: Vec<String>,
    /// Pace to the wall clock.
    pub realtime: bool,
    /// Database file.
    pub db: PathBuf,
    /// Where the definitions are looked up (`locate::Roots`: the current
    /// folder, `SERVOTEST_HOME`, the shipped ones; or one folder).
    pub definitions: crate::locate::Roots,
    /// Live view (Rerun file and/or viewer, progress bar); `None`: none.
    pub live: Option<LiveConfig>,
    /// P+I gains from a stored tuning (`servotest tune`); `None`: the procedure's `[pi]`.
    pub tuning: Option<TuningRef>,
    /// Who runs it (recorded with the test).
    pub operator: String,
    /// The frame definition it runs on (a name in the frames folders, or a path); `None`: `store::station_frame` (`SERVOTEST_FRAME`, else esh-thesis).
    pub frame: Option<String>,
    /// The series and specimen id the test is recorded under (`run --series`).
    pub series: Option<crate::store::SeriesTag>,
}

/// The operator recorded when none is given: `SERVOTEST_OPERATOR`, else
/// the login name (`USER`, `LOGNAME`), else `unknown`.
pub fn default_operator() -> String {
    ["SERVOTEST_OPERATOR", "USER", "LOGNAME"]
        .iter()
        .filter_map(|v| std::env::var(v).ok())
        .map(|v| v.trim().to_string())
        .find(|v| !v.is_empty())
        .unwrap_or_else(|| "unknown".into())
}

/// Why a run could not produce a record.
#[derive(Debug, thiserror::Error)]
pub enum SessionError {
    /// A definition or override is wrong (exit code 2).
    #[error(transparent)]
    Definition(#[from] DefinitionError),
    /// The database failed.
    #[error(transparent)]
    Store(#[from] StoreError),
    /// An output would overwrite the database or an input (exit code 2).
    #[error(transparent)]
    Output(#[from] crate::output::OutputClash),
    /// Anything else.
    #[error("{0}")]
    Other(String),
}

/// A finished run: its stored record and what it warned about.
#[derive(Debug, Clone)]
pub struct TestRun {
    /// The record as stored.
    pub stored: StoredTest,
    /// Warnings about the definitions (not fatal).
    pub warnings: Vec<String>,
    /// Unfinished tests found (and marked interrupted) when the database was opened.
    pub interrupted_on_open: usize,
    /// What happened during the run (as stored in `events`).
    pub events: Vec<crate::record::Event>,
}

/// Runs one test into the database and returns its stored record.
pub fn run_request(req: &TestRequest, stop: &AtomicBool) -> Result<TestRun, SessionError> {
    let Prepared {
        spec,
        loaded,
        tuning,
        demand,
        verdict,
        mut controller,
        warm,
        mut rig,
        header,
        live,
        provenance,
        mut warnings,
        store,
        frame: _frame,
    } = prepare(req)?;
    let proc = &loaded.procedure;
    let mut store = match store {
        Some(s) => s,
        None => Store::open(&req.db)?,
    };
    let interrupted_on_open = store.interrupted_on_open();
    let id = store.create_test_with(&header, &provenance)?;
    let (rec, events) = Recorder::start_with_events(&req.db, id, CHUNK_ROWS)?;
    if let Some(live) = &live {
        live.begin(id, &header);
    }
    let cycles = CycleWriter::start(&req.db, id)?;
    let mut sink = RecorderSink {
        rec,
        lossless: !req.realtime && !crate::rig::Rig::real_time(&rig),
        events,
        cycles,
        live,
    };
    let report = run_test(
        &mut rig,
        &mut controller,
        proc,
        demand,
        &spec,
        &mut sink,
        stop,
        &RunOptions {
            realtime: req.realtime,
        },
    );
    let mut outcome = report.outcome.clone();
    outcome
        .results
        .extend(warm.results(controller.adaptive_gains()));
    if let Some(t) = &tuning {
        outcome
            .results
            .push(ResultValue::of(&res::PI_TUNING_ID, t.id as f64));
    }
    let live = sink.live.take();
    // Closed before the recorder finishes, whose writer stores what is
    // queued; the events it did not store are stored below.
    sink.events.finish();
    let cycles_stored = sink.cycles.finish();
    let (finished, samples_digest) = match sink.rec.finish_with_digest() {
        Ok((stats, digest)) => (Ok(stats), digest),
        Err(e) => (Err(e), None),
    };
    let per_tick = recorder_results(finished, &mut outcome);
    let stored_ok = store_outcome(
        &mut store,
        id,
        &report,
        &mut outcome,
        per_tick,
        &spec,
        proc,
        &verdict,
        cycles_stored,
        samples_digest,
    );
    if let Err(e) = stored_ok {
        end_aborted(&mut store, id, &mut outcome, e, &req.db, &mut warnings)?;
    }
    let stored = store
        .get_test(id)?
        .ok_or_else(|| SessionError::Other(format!("test {id} vanished from the database")))?;
    if let Some(live) = live {
        let summary = live.finish(&stored, &report.cycles);
        if summary.rows_dropped > 0 {
            warnings.push(format!(
                "live view: {} of {} samples dropped (the logger fell behind; the SQLite record is complete)",
                summary.rows_dropped,
                summary.rows_dropped + summary.rows_logged
            ));
        }
    }
    Ok(TestRun {
        stored,
        warnings,
        interrupted_on_open,
        events: report.events,
    })
}
