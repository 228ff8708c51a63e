//! Finishing a test: the sink that feeds the recorder, the writers and the
//! live view while the loop runs, then the results the recorder adds, the
//! rows the live writers did not store, the analysis, the verdict and the
//! seal.

use std::time::Instant;

use super::SessionError;
use crate::exec::{RunReport, SampleSink};
use crate::live::LiveSink;
use crate::procedure;
use crate::record::{ResultValue, Sample, Status};
use crate::results as res;
use crate::specimen;
use crate::store::{CycleWriter, EventWriter, Recorder, Store, StoreError};

// The event queue holds every event a test records: the live writer drops none.
const _: () = assert!(crate::store::EVENT_QUEUE >= crate::exec::MAX_EVENTS);

/// Adapts the recorder to the executive's sink. The loop never waits for
/// the writer, on any rig: when the writer falls behind the recorder
/// decimates and the record says so (the `decimation` table, the
/// `rows_skipped` result); its queue is sized so that short tests are never
/// decimated and stay deterministic (see [`Recorder`]). The optional live
/// sink (Rerun, progress) gets the same samples and never waits (see
/// [`crate::live`]).
pub(super) struct RecorderSink {
    pub(super) rec: Recorder,
    /// Wait for the writer rather than decimate (a simulated rig not paced
    /// to the wall clock: nothing is lost, and a seed gives one record).
    pub(super) lossless: bool,
    pub(super) events: EventWriter,
    /// The per-cycle rows, stored while the test runs.
    pub(super) cycles: CycleWriter,
    pub(super) live: Option<LiveSink>,
}

impl SampleSink for RecorderSink {
    #[inline]
    fn push(&mut self, s: &Sample) {
        if self.lossless {
            self.rec.push_blocking(*s);
        } else {
            self.rec.push(*s);
        }
        if let Some(live) = &mut self.live {
            live.push(s);
        }
    }
    #[inline]
    fn tick(&mut self, now: Instant) {
        self.rec.tick_flush(now);
        if let Some(live) = &mut self.live {
            live.tick(now);
        }
    }
    fn event(&mut self, e: &crate::record::Event) {
        self.events.send(e);
    }
    #[inline]
    fn cycle(&mut self, row: &crate::record::CycleRow) {
        self.cycles.push(row);
        if let Some(live) = &mut self.live {
            live.cycle(row);
        }
    }
    #[inline]
    fn failed(&self) -> bool {
        self.rec.failed()
    }
}

/// What the recorder kept, as results (`rows_recorded`, and `rows_dropped`,
/// `rows_skipped`, `decimation_factor_max` when it had to); a recorder that
/// failed aborts the outcome. Returns true when every tick was stored.
pub(super) fn recorder_results(
    finished: Result<crate::store::RecorderStats, StoreError>,
    outcome: &mut crate::record::TestOutcome,
) -> bool {
    match finished {
        Ok(st) => {
            let r = |d: &res::Declared, value: u64| ResultValue::of(d, value as f64);
            outcome
                .results
                .push(r(&res::ROWS_RECORDED, st.rows_written));
            if st.rows_dropped > 0 {
                outcome.results.push(r(&res::ROWS_DROPPED, st.rows_dropped));
            }
            if st.rows_skipped > 0 {
                outcome.results.push(r(&res::ROWS_SKIPPED, st.rows_skipped));
                outcome
                    .results
                    .push(r(&res::DECIMATION_FACTOR_MAX, st.max_factor));
            }
            st.rows_written == outcome.ticks && st.rows_dropped == 0
        }
        Err(e) => {
            outcome.status = Status::Aborted;
            outcome.reason = format!("recorder failed: {e}; {}", outcome.reason);
            false
        }
    }
}

/// The database refused the end of the record (full, locked): ends it
/// `aborted` with the reason `e` and no results, keeping every sample
/// committed. If even that fails the test reads `interrupted` once this
/// process is gone (its run lock is released).
pub(super) fn end_aborted(
    store: &mut Store,
    id: i64,
    outcome: &mut crate::record::TestOutcome,
    e: StoreError,
    db: &std::path::Path,
    warnings: &mut Vec<String>,
) -> Result<(), SessionError> {
    outcome.status = Status::Aborted;
    outcome.reason = format!("the record could not be completed: {e}; {}", outcome.reason);
    outcome.results.clear();
    match store.finish_test(id, outcome) {
        Ok(()) => Ok(()),
        // Finished, but the seal could not be written: the next
        // writable open (or reader) seals it.
        Err(StoreError::Sealed { .. }) => {
            warnings.push(format!(
                "the record of test {id} is finished but not sealed yet ({e}); the next servotest command on {} seals it",
                db.display()
            ));
            Ok(())
        }
        Err(_) => Err(e.into()),
    }
}

/// Stores the cycles the live writer did not (`cycles_stored`: cycles
/// 1..=n are stored already, and read back for the seal, as the recorder
/// read back its samples into `samples_digest`) and the events the live
/// writer did not, analyses the stored samples (only when
/// every tick was kept), turns a completed test whose own checks fail
/// `suspect` (`analysis::suspect_reasons`) and finishes (and seals) the record.
#[allow(clippy::too_many_arguments)]
pub(super) fn store_outcome(
    store: &mut Store,
    id: i64,
    report: &RunReport,
    outcome: &mut crate::record::TestOutcome,
    per_tick: bool,
    spec: &specimen::Specimen,
    proc: &procedure::TestSpec,
    verdict: &crate::analysis::VerdictInput,
    cycles_stored: crate::store::CyclesWritten,
    samples_digest: Option<crate::store::PartDigest>,
) -> Result<(), StoreError> {
    // The report's rows are cycles 1, 2, ... in order (`exec::cycles`).
    let through = cycles_stored.through;
    let all = report.cycles.len();
    match usize::try_from(through).map_or(all, |n| n.min(all)) {
        0 => store.insert_cycles(id, &report.cycles)?,
        n => store.append_cycles(id, &report.cycles[n..])?,
    }
    store.insert_rainflow(id, &report.rainflow)?;
    store.complete_events(id, &report.events)?;
    let samples = if per_tick {
        store.samples(id)?
    } else {
        Vec::new()
    };
    let mut out = outcome.clone();
    let (results, notes) =
        crate::analysis::analyze_record_with_notes(&samples, &report.cycles, spec, proc);
    out.results.extend(results);
    out.results.extend(crate::analysis::rate_results(
        &samples,
        &report.events,
        proc,
        spec.length_mm,
    ));
    out.results.extend(crate::analysis::switch_results(
        &samples,
        &report.events,
        verdict.ramp,
    ));
    // Square waves only: a sine's or a sweep's peaks past the demand are
    // its frequency response (the amplitude control's business), not an
    // edge's overshoot.
    if proc.waveform() == procedure::Waveform::Square {
        out.results.extend(crate::analysis::overshoot_results(
            &samples,
            &report.events,
            proc.scales.load_unit_kn,
        ));
    }
    if matches!(out.status, Status::Completed | Status::Fractured) {
        let why = crate::analysis::suspect_reasons(&out.results, &notes, out.status, verdict);
        if !why.is_empty() {
            out.status = Status::Suspect;
            out.reason = format!("suspect: {} (ended: {})", why.join("; "), out.reason);
        }
    }
    let digest = cycles_stored
        .digest
        .filter(|d| d.through() == Some(through));
    let prefixes = crate::store::SealPrefixes {
        samples: samples_digest.as_ref(),
        cycles: digest.as_ref(),
    };
    store.finish_test_with(id, &out, prefixes)?;
    *outcome = out;
    Ok(())
}
