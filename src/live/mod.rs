//! What the operator watches while a test runs: the Rerun live view and
//! recording (`run --live`, `run --rrd`) and the terminal progress bar.
//!
//! This module owns the [`LiveSink`], the executive's second output beside
//! the SQLite recorder. The control loop hands it `Copy` samples and cycle
//! rows through one bounded channel ([`CHANNEL_CAPACITY`]) with `try_send`:
//! it never waits for the viewer, never allocates per tick, and counts what
//! it drops. A dedicated thread owns the `RecordingStream` and logs column
//! batches, decimated to one row every [`LivePlan::stride_ticks`] ticks (at
//! most [`MAX_RATE_HZ`] rows per simulated second, [`MAX_ROWS`] per entity;
//! cycles every [`LivePlan::cycle_stride`]), says so in `meta/live`, and
//! after the run logs the dropped cycle rows, the results and the status
//! and closes the `.rrd` before [`LiveSink::finish`] returns. The entities
//! and timelines: see docs/reference/live-view.md, "Entities and timelines".

mod progress;
mod stream;

use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::mpsc::{SyncSender, TrySendError};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use crate::output::AtomicFile;
use crate::procedure::{Demand, RunPlan, TestSpec};
use crate::record::SampleSink;
use crate::record::{CycleRow, Sample, TestHeader};
use crate::specimen::Specimen;
use crate::store::StoredTest;
use stream::Msg;

pub use progress::Progress;

/// Default viewer address for `--live` without a URL.
pub const DEFAULT_URL: &str = "rerun+http://127.0.0.1:9876/proxy";
/// Highest logging rate of the high-rate signals, rows per simulated second.
pub const MAX_RATE_HZ: f64 = 1000.0;
/// Most rows per signal entity in one recording (longer tests are decimated).
pub const MAX_ROWS: u64 = 200_000;
/// Capacity of the loop-to-logger channel, in samples.
pub const CHANNEL_CAPACITY: usize = 16_384;
/// Longest wait at the end of a test for the logger to drain and close.
pub const CLOSE_DEADLINE: Duration = Duration::from_secs(30);

/// What to show while the test runs. `None` of it by default.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct LiveConfig {
    /// Save a Rerun recording to this `.rrd` file (complete when the run returns).
    pub rrd: Option<PathBuf>,
    /// Stream to a Rerun viewer at this `rerun+http://HOST:PORT/proxy` URL.
    pub url: Option<String>,
    /// Draw a progress bar on stderr (the caller decides: a TTY and no `--json`).
    pub progress: bool,
}

impl LiveConfig {
    /// True when the config asks for a Rerun stream (file or viewer).
    pub fn wants_rerun(&self) -> bool {
        self.rrd.is_some() || self.url.is_some()
    }
}

/// What the live sink knows of the test before it starts.
#[derive(Debug, Clone)]
pub struct LivePlan {
    /// Control interval, s.
    pub interval_s: f64,
    /// Ticks the executive will run at most.
    pub planned_ticks: u64,
    /// Demand frequency for cyclic tests, Hz (`None` for ramps).
    pub freq_hz: Option<f64>,
    /// Whether the recorder keeps one sample per cycle only (long cyclic tests).
    pub per_cycle: bool,
    /// Log at most one row every this many ticks (1: every tick).
    pub stride_ticks: u64,
    /// Log the per-cycle rows of cycles 1, 1 + n, 1 + 2n, ... (1: every
    /// cycle): at most [`MAX_ROWS`] per entity over the planned cycles.
    pub cycle_stride: u64,
    /// MCS order (1 or 2), `None` for P+I (no adaptive gains to log).
    pub mcs_order: Option<u8>,
    /// Specimen cross-section, mm^2 (stress = load / area).
    pub area_mm2: f64,
    /// Nominal modulus, MPa (scales the stress-strain view).
    pub modulus_mpa: f64,
    /// Whether the rig is a model (its time is simulated time); false on
    /// the hardware link, whose time is the machine's.
    pub simulated: bool,
    /// kN per unit of the load loop (a sample's `demand_v`, `model_v`).
    pub load_unit_kn: f64,
}

impl LivePlan {
    /// The plan for `proc` with `demand` on `spec`: the executive's own
    /// [`RunPlan`] ([`LivePlan::of_run`]).
    pub fn new(proc: &TestSpec, demand: &Demand, spec: &Specimen, mcs: bool) -> LivePlan {
        LivePlan::of_run(
            &RunPlan::new(proc, demand),
            spec,
            mcs.then_some(proc.mcs.order),
        )
    }

    /// The live view of the executive's `plan` on `spec` (`mcs_order`:
    /// the MCS order, `None` for a fixed-gain controller): the decimation
    /// follows the ticks the executive runs at most.
    pub fn of_run(plan: &RunPlan, spec: &Specimen, mcs_order: Option<u8>) -> LivePlan {
        let d = plan.d;
        let planned_ticks = plan.max_ticks;
        let freq_hz = plan.cyclic.then_some(plan.freq_hz);
        let planned_cycles = freq_hz.map_or(0, |f| (planned_ticks as f64 * d * f).ceil() as u64);
        LivePlan {
            interval_s: d,
            planned_ticks,
            freq_hz,
            per_cycle: plan.per_cycle,
            stride_ticks: stride(d, planned_ticks),
            cycle_stride: planned_cycles.div_ceil(MAX_ROWS).max(1),
            mcs_order,
            area_mm2: spec.area_mm2(),
            modulus_mpa: spec.modulus_mpa(),
            simulated: true,
            load_unit_kn: plan.load_unit_kn,
        }
    }

    /// Planned cycles of a cyclic test.
    pub fn planned_cycles(&self) -> Option<u64> {
        self.freq_hz
            .map(|f| (self.planned_ticks as f64 * self.interval_s * f).round() as u64)
    }

    /// One line on the decimation, as the recording states it.
    pub fn decimation_note(&self) -> String {
        let rate = 1.0 / (self.interval_s * self.stride_ticks as f64);
        let mut s = if self.stride_ticks == 1 {
            format!(
                "Signals are logged at every control tick ({:.0} rows per simulated second, {} planned ticks).",
                1.0 / self.interval_s,
                self.planned_ticks
            )
        } else {
            format!(
                "Signals are decimated: one row every {} ticks (decimation factor {}), at most {:.1} rows per simulated second \
                 (limits: {MAX_RATE_HZ:.0} rows/s and {MAX_ROWS} rows per entity; {} planned ticks).",
                self.stride_ticks, self.stride_ticks, rate, self.planned_ticks
            )
        };
        if self.per_cycle {
            s.push_str(
                " This long cyclic test is recorded one sample per cycle (procedure `record.per_cycle_above_ticks`), \
                 so the signals show one row per cycle at the cycle's last tick.",
            );
        }
        s
    }
}

/// Checks a `--live` URL (`rerun+http://HOST:PORT/proxy`) and returns it.
pub fn check_url(url: &str) -> Result<String, String> {
    stream::parse_url(url).map(|_| url.to_string())
}

/// The decimation stride: at most [`MAX_RATE_HZ`] rows per simulated second
/// and at most [`MAX_ROWS`] rows over `planned_ticks`.
pub fn stride(interval_s: f64, planned_ticks: u64) -> u64 {
    let by_rate = (1.0 / (interval_s * MAX_RATE_HZ)).ceil().max(1.0) as u64;
    let by_rows = planned_ticks.div_ceil(MAX_ROWS).max(1);
    by_rate.max(by_rows)
}

/// What the live view did, for the operator.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct LiveSummary {
    /// Samples handed to the logger thread.
    pub rows_logged: u64,
    /// Samples dropped because the channel was full (the logger fell behind).
    pub rows_dropped: u64,
    /// Cycle rows handed to the logger thread as their cycles closed.
    pub cycles_logged: u64,
    /// Cycle rows the full channel dropped (logged at the end instead).
    pub cycles_dropped: u64,
    /// The decimation stride, ticks.
    pub stride_ticks: u64,
    /// Problems met (viewer lost, file error); already printed once on stderr.
    pub warnings: Vec<String>,
}

/// The executive's live output: Rerun (file and/or viewer) and progress.
pub struct LiveSink {
    tx: Option<SyncSender<Msg>>,
    worker: Option<JoinHandle<stream::WorkerReport>>,
    rec: Option<::rerun::RecordingStream>,
    /// The temporary `.rrd` file and its destination, renamed at the end.
    rrd: Option<(AtomicFile, PathBuf)>,
    plan: LivePlan,
    next_tick: u64,
    last: Option<Sample>,
    last_queued: bool,
    queued: u64,
    dropped: u64,
    cycles_queued: u64,
    cycles_dropped: u64,
    ticks: u64,
    counter: Option<Arc<AtomicU64>>,
    progress: Option<Progress>,
    warnings: Vec<String>,
}

impl LiveSink {
    /// Opens what `cfg` asks for. Fails only if the `.rrd` file cannot be
    /// created; a viewer that does not answer is warned about once on
    /// stderr and the test goes on without it.
    pub fn start(cfg: &LiveConfig, plan: LivePlan, name: &str) -> Result<LiveSink, String> {
        let mut warnings = Vec::new();
        // The recording goes to a temporary file beside `--rrd`, renamed
        // over it once closed (`output::AtomicFile`).
        let rrd = match &cfg.rrd {
            Some(p) => Some((
                AtomicFile::create(p).map_err(|e| format!("--rrd {}: {e}", p.display()))?,
                p.clone(),
            )),
            None => None,
        };
        let mut to_open = cfg.clone();
        to_open.rrd = rrd.as_ref().map(|(f, _)| f.path().to_path_buf());
        let (tx, worker, rec) = if cfg.wants_rerun() {
            let opened = stream::open(&to_open, name, &plan, &mut warnings)?;
            match opened {
                Some(rec) => {
                    let (tx, rx) = std::sync::mpsc::sync_channel(CHANNEL_CAPACITY);
                    let worker_rec = rec.clone();
                    let worker_plan = plan.clone();
                    let handle = std::thread::Builder::new()
                        .name("servotest-live".into())
                        .spawn(move || stream::worker(rx, worker_rec, worker_plan))
                        .map_err(|e| format!("live view: cannot start the logger thread: {e}"))?;
                    (Some(tx), Some(handle), Some(rec))
                }
                None => (None, None, None),
            }
        } else {
            (None, None, None)
        };
        let (counter, progress) = if cfg.progress {
            let c = Arc::new(AtomicU64::new(0));
            let p = Progress::start(c.clone(), &plan);
            (Some(c), Some(p))
        } else {
            (None, None)
        };
        Ok(LiveSink {
            tx,
            worker,
            rec,
            rrd,
            plan,
            next_tick: 0,
            last: None,
            last_queued: false,
            queued: 0,
            dropped: 0,
            cycles_queued: 0,
            cycles_dropped: 0,
            ticks: 0,
            counter,
            progress,
            warnings,
        })
    }

    /// Logs the test's identity once the record exists (static `meta`).
    pub fn begin(&self, record_id: i64, header: &TestHeader) {
        if let Some(rec) = &self.rec {
            stream::log_meta_start(rec, record_id, header, &self.plan);
        }
    }

    /// Ends the live view: stops the progress bar, drains the channel, logs
    /// the cycle rows, results and status, flushes and closes the recording.
    pub fn finish(mut self, stored: &StoredTest, cycles: &[CycleRow]) -> LiveSummary {
        if let Some(p) = self.progress.take() {
            p.finish();
        }
        // The last sample, if decimation skipped it, so the plots reach the end.
        if let (Some(tx), Some(s), false) = (&self.tx, self.last, self.last_queued) {
            match tx.try_send(Msg::Sample(s)) {
                Ok(()) => self.queued += 1,
                Err(_) => self.dropped += 1,
            }
        }
        drop(self.tx.take());
        let mut warnings = std::mem::take(&mut self.warnings);
        if let Some(rec) = self.rec.take() {
            // Drain, log the end and close on a helper thread: a viewer that
            // stays connected but stops reading would block the SDK, and
            // `run` must not hang on it.
            let (done_tx, done_rx) = std::sync::mpsc::channel();
            let worker = self.worker.take();
            let (stored, cycles, plan) = (stored.clone(), cycles.to_vec(), self.plan.clone());
            let counts = stream::Counts {
                rows: self.queued,
                rows_dropped: self.dropped,
                cycles: self.cycles_queued,
                cycles_dropped: self.cycles_dropped,
            };
            let closer = std::thread::Builder::new()
                .name("servotest-live-close".into())
                .spawn(move || {
                    let report: stream::WorkerReport =
                        worker.and_then(|h| h.join().ok()).unwrap_or_default();
                    stream::log_end(&rec, &stored, &cycles, &plan, &report, &counts);
                    let closed = stream::close(rec);
                    let _ = done_tx.send((report, closed));
                });
            match closer.ok().map(|_| done_rx.recv_timeout(CLOSE_DEADLINE)) {
                Some(Ok((report, closed))) => {
                    warnings.extend(report.warnings);
                    if let Err(w) = closed {
                        crate::error::say(format_args!("servotest: warning: {w}"));
                        warnings.push(w);
                    }
                }
                _ => {
                    let w = format!(
                        "live view: the viewer stopped taking data; gave up after {} s (a --rrd file written at the same time may be incomplete)",
                        CLOSE_DEADLINE.as_secs()
                    );
                    crate::error::say(format_args!("servotest: warning: {w}"));
                    warnings.push(w);
                }
            }
        }
        if let Some((file, dest)) = self.rrd.take() {
            // Renamed even after a timed-out close: what was written is kept
            // (the warning above says it may be incomplete).
            if let Err(e) = file.commit() {
                let w = format!("--rrd {}: {e}", dest.display());
                crate::error::say(format_args!("servotest: warning: {w}"));
                warnings.push(w);
            }
        }
        LiveSummary {
            rows_logged: self.queued,
            rows_dropped: self.dropped,
            cycles_logged: self.cycles_queued,
            cycles_dropped: self.cycles_dropped,
            stride_ticks: self.plan.stride_ticks,
            warnings,
        }
    }
}

impl SampleSink for LiveSink {
    #[inline]
    fn push(&mut self, s: &Sample) {
        self.last = Some(*s);
        self.last_queued = false;
        let Some(tx) = &self.tx else { return };
        if s.tick < self.next_tick {
            return;
        }
        self.next_tick = s.tick + self.plan.stride_ticks;
        match tx.try_send(Msg::Sample(*s)) {
            Ok(()) => {
                self.queued += 1;
                self.last_queued = true;
            }
            Err(TrySendError::Full(_)) | Err(TrySendError::Disconnected(_)) => self.dropped += 1,
        }
    }

    /// A closed cycle's row, to the logger as it closes (every
    /// `cycle_stride`-th); dropped and counted when the channel is full.
    #[inline]
    fn cycle(&mut self, row: &CycleRow) {
        let Some(tx) = &self.tx else { return };
        if !(row.cycle.max(1) - 1).is_multiple_of(self.plan.cycle_stride) {
            return;
        }
        match tx.try_send(Msg::Cycle(*row)) {
            Ok(()) => self.cycles_queued += 1,
            Err(_) => self.cycles_dropped += 1,
        }
    }

    #[inline]
    fn tick(&mut self, _now: Instant) {
        self.ticks += 1;
        if let Some(c) = &self.counter {
            c.store(self.ticks, Ordering::Relaxed);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stride_limits_rate_and_rows() {
        // 50 Hz, short: every tick.
        assert_eq!(stride(0.02, 1250), 1);
        // 1 kHz, 100 s: rate limit met, rows 100 000 < MAX_ROWS.
        assert_eq!(stride(0.001, 100_000), 1);
        // 10 kHz: rate-limited to 1 kHz.
        assert_eq!(stride(0.0001, 10_000), 10);
        // 1 kHz fatigue of 10^7 ticks: row-limited.
        assert_eq!(stride(0.001, 10_000_000), 50);
    }

    fn sink(capacity: usize, stride_ticks: u64) -> (LiveSink, std::sync::mpsc::Receiver<Msg>) {
        let (tx, rx) = std::sync::mpsc::sync_channel(capacity);
        let plan = LivePlan {
            interval_s: 0.001,
            planned_ticks: 100,
            freq_hz: None,
            per_cycle: false,
            stride_ticks,
            cycle_stride: 1,
            mcs_order: Some(1),
            area_mm2: 38.5,
            modulus_mpa: 200e3,
            simulated: true,
            load_unit_kn: 5.0,
        };
        let s = LiveSink {
            tx: Some(tx),
            worker: None,
            rec: None,
            rrd: None,
            plan,
            next_tick: 0,
            last: None,
            last_queued: false,
            queued: 0,
            dropped: 0,
            cycles_queued: 0,
            cycles_dropped: 0,
            ticks: 0,
            counter: None,
            progress: None,
            warnings: Vec::new(),
        };
        (s, rx)
    }

    #[test]
    fn push_decimates_by_tick_and_drops_instead_of_waiting() {
        // Nobody drains: the channel fills and the sink counts drops, never blocks.
        let (mut s, rx) = sink(4, 3);
        for k in 0..30 {
            s.push(&Sample {
                tick: k,
                ..Sample::default()
            });
        }
        // Ticks 0, 3, ..., 27 are due (10); 4 fit, 6 are dropped.
        assert_eq!((s.queued, s.dropped), (4, 6));
        let got: Vec<u64> = rx
            .try_iter()
            .filter_map(|m| match m {
                Msg::Sample(x) => Some(x.tick),
                Msg::Cycle(_) => None,
            })
            .collect();
        assert_eq!(got, [0, 3, 6, 9]);
    }

    #[test]
    fn per_cycle_pushes_are_all_kept_under_a_smaller_stride() {
        let (mut s, rx) = sink(64, 40);
        for c in 0..10u64 {
            s.push(&Sample {
                tick: c * 100,
                ..Sample::default()
            });
        }
        assert_eq!((s.queued, s.dropped), (10, 0));
        assert_eq!(rx.try_iter().count(), 10);
    }

    #[test]
    fn cycle_rows_keep_the_cycle_stride_and_drop_when_full() {
        let (mut s, rx) = sink(3, 1);
        s.plan.cycle_stride = 2;
        for c in 1..=9u64 {
            s.cycle(&CycleRow {
                cycle: c,
                ..CycleRow::default()
            });
        }
        // Cycles 1, 3, 5, 7, 9 are due; 3 fit, 2 are dropped (never waited for).
        assert_eq!((s.cycles_queued, s.cycles_dropped), (3, 2));
        let got: Vec<u64> = rx
            .try_iter()
            .filter_map(|m| match m {
                Msg::Cycle(c) => Some(c.cycle),
                Msg::Sample(_) => None,
            })
            .collect();
        assert_eq!(got, [1, 3, 5]);
    }

    /// The logger sends closed cycles to the recording while the test runs
    /// (the sender still open), on the `cycle`, `tick` and `time` timelines:
    /// rerun's in-memory sink, no viewer, no network.
    #[test]
    fn cycle_rows_reach_the_recording_before_the_test_ends() {
        use ::rerun::log::{Chunk, LogMsg};
        use std::collections::BTreeMap;
        let (rec, storage) = ::rerun::RecordingStreamBuilder::new("servotest-live-test")
            .memory()
            .unwrap();
        let mut plan = sink(1, 1).0.plan;
        plan.freq_hz = Some(10.0);
        let (tx, rx) = std::sync::mpsc::sync_channel(64);
        let worker_rec = rec.clone();
        let worker = std::thread::spawn(move || stream::worker(rx, worker_rec, plan));
        let row = |c: u64| CycleRow {
            cycle: c,
            t_end_s: c as f64 * 0.1,
            peak_kn: 8.0 + c as f64,
            valley_kn: 1.0 - c as f64,
            demand_peak_kn: 8.0,
            demand_valley_kn: 1.0,
            ise_v2s: 0.0,
            stiffness_n_per_mm: 47_000.0 + c as f64,
        };
        for c in 1..=5 {
            tx.send(Msg::Cycle(row(c))).unwrap();
        }
        // entity -> (cycle timeline values, scalar values)
        let mut got: BTreeMap<String, (Vec<i64>, Vec<f64>)> = BTreeMap::new();
        fn collect(got: &mut BTreeMap<String, (Vec<i64>, Vec<f64>)>, msgs: Vec<LogMsg>) {
            for m in msgs {
                let LogMsg::ArrowMsg(_, arrow) = m else {
                    continue;
                };
                let chunk = Chunk::from_arrow_msg(&arrow).unwrap();
                let path = chunk.entity_path().to_string();
                let path = path.trim_start_matches('/').to_string();
                if !path.starts_with("cycles/") || chunk.is_static() {
                    continue;
                }
                let e = got.entry(path).or_default();
                for (name, col) in chunk.timelines() {
                    if name.as_str() == "cycle" {
                        e.0.extend(col.times_raw().iter().copied());
                    }
                }
                let scalars = ::rerun::Scalars::descriptor_scalars().component;
                for v in chunk.iter_component::<::rerun::components::Scalar>(scalars) {
                    e.1.extend(v.iter().map(|x| x.0.0));
                }
            }
        }
        let entities = [
            "cycles/peak_kn",
            "cycles/valley_kn",
            "cycles/stiffness_n_per_mm",
            "cycles/peak_error_kn",
            "cycles/valley_error_kn",
            "cycles/amplitude_kn",
        ];
        // Bounded wait (the logger flushes every 0.1 s); the sender stays
        // open. Every entity's rows, which may come in separate chunks.
        let deadline = Instant::now() + Duration::from_secs(30);
        while entities
            .iter()
            .any(|e| got.get(*e).map_or(0, |r| r.0.len()) < 5)
            && Instant::now() < deadline
        {
            collect(&mut got, storage.take());
            std::thread::sleep(Duration::from_millis(20));
        }
        for e in entities {
            let (cycles, values) = got.get(e).cloned().unwrap_or_default();
            assert_eq!(cycles, [1, 2, 3, 4, 5], "{e}: {got:?}");
            assert_eq!(values.len(), 5, "{e}");
        }
        assert_eq!(got["cycles/peak_kn"].1, [9.0, 10.0, 11.0, 12.0, 13.0]);
        assert_eq!(got["cycles/valley_kn"].1, [0.0, -1.0, -2.0, -3.0, -4.0]);
        assert_eq!(got["cycles/stiffness_n_per_mm"].1[4], 47_005.0);
        assert_eq!(got["cycles/amplitude_kn"].1[0], 4.5);
        drop(tx);
        let report = worker.join().unwrap();
        assert_eq!(report.cycles_logged, [1, 2, 3, 4, 5]);
    }
}
