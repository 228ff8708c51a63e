//! The executive: runs one test. It owns the loop (read -> demand ->
//! control -> limits -> record -> apply), decides how the test ends, makes
//! the rig safe on every end and returns the outcome. Outputs receive
//! samples through [`SampleSink`], which must not block on a real-time rig.

pub mod campaign;
pub mod session;

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use crate::analysis::TrackingStats;
use crate::analysis::tracking::ReversalCounter;
use crate::control::{AnyController, Controller, ReferenceModel};
use crate::procedure::{Demand, LimitAction, Procedure, WaveShape};
use crate::record::{CycleRow, ResultValue, Sample, Status, TestOutcome};
use crate::rig::{EXTENSOMETER_MM_PER_V, LOAD_KN_PER_V, Rig, STROKE_MM_PER_V};
use crate::specimen::Specimen;

/// Where samples go (the SQLite recorder, a vector in tests, nothing in benches).
pub trait SampleSink {
    /// Takes one sample. Called from the control loop: no allocation, no blocking I/O.
    fn push(&mut self, s: &Sample);
    /// Called once per tick with the wall clock, so a sink can flush on time.
    fn tick(&mut self, _now: Instant) {}
}

/// A sink that keeps everything in memory (tests, analysis).
impl SampleSink for Vec<Sample> {
    fn push(&mut self, s: &Sample) {
        Vec::push(self, *s)
    }
}

/// A sink that drops everything (benchmarks).
pub struct NullSink;
impl SampleSink for NullSink {
    fn push(&mut self, _s: &Sample) {}
}

/// Run-time options that are not part of the procedure.
#[derive(Debug, Clone, Default)]
pub struct RunOptions {
    /// Pace the loop to the wall clock.
    pub realtime: bool,
}

/// Per-cycle peak/valley tracking for cyclic tests; closes one [`CycleRow`] per cycle.
#[derive(Debug, Clone, Copy)]
struct CycleTracker {
    row: CycleRow,
    ext_max: f64,
    ext_min: f64,
    sum_sq_v2: f64,
    reference_n_per_mm: f64,
}

impl CycleTracker {
    fn new() -> Self {
        CycleTracker {
            row: CycleRow {
                cycle: 0,
                ..CycleTracker::open_row()
            },
            ext_max: f64::MIN,
            ext_min: f64::MAX,
            sum_sq_v2: 0.0,
            reference_n_per_mm: 0.0,
        }
    }
    fn open_row() -> CycleRow {
        CycleRow {
            peak_kn: f64::MIN,
            valley_kn: f64::MAX,
            demand_peak_kn: f64::MIN,
            demand_valley_kn: f64::MAX,
            stiffness_n_per_mm: f64::NAN,
            ..CycleRow::default()
        }
    }
    #[inline]
    fn add(&mut self, load_kn: f64, demand_kn: f64, ext_mm: f64, e_v: f64) {
        let r = &mut self.row;
        r.peak_kn = r.peak_kn.max(load_kn);
        r.valley_kn = r.valley_kn.min(load_kn);
        r.demand_peak_kn = r.demand_peak_kn.max(demand_kn);
        r.demand_valley_kn = r.demand_valley_kn.min(demand_kn);
        self.ext_max = self.ext_max.max(ext_mm);
        self.ext_min = self.ext_min.min(ext_mm);
        self.sum_sq_v2 += e_v * e_v;
    }
    /// Closes a cycle ending at `t_end_s`; its stiffness is the peak-valley
    /// load range over the specimen-extension range, N/mm.
    fn close(&mut self, t_end_s: f64, interval_s: f64) -> CycleRow {
        let de = self.ext_max - self.ext_min;
        let mut row = self.row;
        row.cycle += 1;
        row.t_end_s = t_end_s;
        row.ise_v2s = self.sum_sq_v2 * interval_s;
        row.stiffness_n_per_mm = if de > 0.0 {
            (row.peak_kn - row.valley_kn) * 1e3 / de
        } else {
            f64::NAN
        };
        if (1..=10).contains(&row.cycle) && row.stiffness_n_per_mm.is_finite() {
            self.reference_n_per_mm = self.reference_n_per_mm.max(row.stiffness_n_per_mm);
        }
        self.row = CycleRow {
            cycle: row.cycle,
            ..CycleTracker::open_row()
        };
        self.ext_max = f64::MIN;
        self.ext_min = f64::MAX;
        self.sum_sq_v2 = 0.0;
        row
    }
}

/// What a run produces: the outcome and, for cyclic tests, one row per completed cycle.
#[derive(Debug, Clone)]
pub struct RunReport {
    /// Status, reason, ticks, duration and the online results.
    pub outcome: TestOutcome,
    /// Per-cycle rows (empty for ramps).
    pub cycles: Vec<CycleRow>,
}

/// Runs one test to its end and returns the outcome. Every end makes the
/// rig safe first. `stop` is polled each tick (Ctrl-C).
#[allow(clippy::too_many_arguments)]
pub fn run_test<R: Rig, S: SampleSink>(
    rig: &mut R,
    controller: &mut AnyController,
    proc: &Procedure,
    mut demand: Demand,
    specimen: &Specimen,
    sink: &mut S,
    stop: &AtomicBool,
    opts: &RunOptions,
) -> RunReport {
    let d = proc.interval_s;
    let cyclic = matches!(demand.shape, WaveShape::Cyclic { .. });
    let freq_hz = match demand.shape {
        WaveShape::Cyclic { freq_hz, .. } => freq_hz,
        _ => 0.0,
    };
    let planned_s = if cyclic {
        proc.cycles.unwrap_or(1.0) / freq_hz
    } else {
        f64::INFINITY
    };
    let cap_s = proc
        .duration_s
        .unwrap_or(if cyclic { f64::INFINITY } else { 3600.0 });
    let run_s = planned_s.min(cap_s);
    let max_ticks = (run_s / d).round().max(1.0) as u64;
    let per_cycle = cyclic && max_ticks > proc.record.per_cycle_above_ticks;

    let mut reference = ReferenceModel::new(proc.mcs.order, proc.mcs.ts_s, d);
    let mut tracking = TrackingStats::new(d);
    let mut cycles = CycleTracker::new();
    // Cycle count from the measured load by peak and valley detection
    // (independent of the demand clock), gated at 25 % of the demand's
    // peak-to-peak range so that overshoot ringing (P+I rings at about
    // 15 % of the range on the square waves) is not counted.
    let amp_kn = match demand.shape {
        WaveShape::Cyclic { amp_v, .. } => amp_v * LOAD_KN_PER_V,
        _ => f64::INFINITY,
    };
    let mut reversals = ReversalCounter::new(0.5 * amp_kn);
    // Preallocated so the loop does not allocate per cycle (bounded to 10^7 rows).
    let planned_cycles = if cyclic {
        (run_s * freq_hz).ceil().min(1e7) as usize + 1
    } else {
        0
    };
    let mut cycle_rows: Vec<CycleRow> = Vec::with_capacity(planned_cycles);
    let mut last_cycle = CycleRow {
        stiffness_n_per_mm: f64::NAN,
        ..CycleRow::default()
    };
    let mut peak_load_kn: f64 = 0.0;
    let mut max_strain: f64 = 0.0;
    let mut low_load_s = 0.0;
    // First trip time of each limit (fixed size: nothing allocated per tick).
    let mut first_trip_s: [Option<f64>; 4] = [None; 4];
    let confirm_s = proc.end.fracture_confirm_s;
    let t0 = Instant::now();

    let mut status = Status::Completed;
    let mut reason = if cyclic && planned_s <= cap_s {
        format!("{} cycles done", proc.cycles.unwrap_or(1.0))
    } else if cyclic {
        format!("duration_s = {cap_s} reached")
    } else {
        String::new()
    };
    let mut ticks = 0u64;
    for k in 0..max_ticks {
        if stop.load(Ordering::Relaxed) {
            status = Status::Interrupted;
            reason = "interrupted by the operator (Ctrl-C)".into();
            break;
        }
        if opts.realtime {
            let due = t0 + Duration::from_secs_f64(k as f64 * d);
            let now = Instant::now();
            if due > now {
                std::thread::sleep(due - now);
            }
        }
        let reading = match rig.read() {
            Ok(r) => r,
            Err(e) => {
                status = Status::Aborted;
                reason = format!("rig fault: {e}");
                break;
            }
        };
        let t_s = k as f64 * d;
        let y = reading.load_v;
        let load_kn = y * LOAD_KN_PER_V;
        let ext_mm = reading.strain_v * EXTENSOMETER_MM_PER_V;
        let strain = ext_mm / specimen.gauge_length_mm;
        // Specimen extension over its whole length (uniform bar), mm.
        let spec_ext_mm = strain * specimen.length_mm;
        let r = demand.value(t_s, strain, y);
        let u = controller.step(r, y);
        let xm = match controller {
            AnyController::Mcs(c) => c.model_output_v(),
            AnyController::Pi(_) => reference.step(r)[0],
        };
        let [k1, k2, kr] = controller.gains();
        let sample = Sample {
            tick: k,
            t_s,
            demand_v: r,
            model_v: xm,
            load_v: y,
            load_kn,
            stroke_mm: reading.stroke_v * STROKE_MM_PER_V,
            strain,
            command_v: u,
            gain_k1: k1,
            gain_k2: k2,
            gain_kr: kr,
        };
        tracking.add(xm - y);
        peak_load_kn = peak_load_kn.max(load_kn.abs());
        max_strain = max_strain.max(strain.abs());
        ticks = k + 1;

        // Cycle bookkeeping and per-cycle recording.
        let mut cycle_closed = false;
        if cyclic {
            cycles.add(load_kn, r * LOAD_KN_PER_V, spec_ext_mm, xm - y);
            reversals.add(load_kn);
            let cycle_of = |k: u64| (freq_hz * k as f64 * d + 1e-9).floor();
            if cycle_of(k + 1) > cycle_of(k) {
                last_cycle = cycles.close(t_s, d);
                if cycle_rows.len() < cycle_rows.capacity() {
                    cycle_rows.push(last_cycle);
                }
                cycle_closed = true;
            }
        }
        if !per_cycle || k == 0 || cycle_closed {
            sink.push(&sample);
        }
        sink.tick(Instant::now());

        if let Some(trip) = proc.limits.check(&sample) {
            let slot = &mut first_trip_s[trip.index];
            if slot.is_none() {
                *slot = Some(t_s);
            }
            if proc.limits.action == LimitAction::Stop {
                if per_cycle && !cycle_closed && k != 0 {
                    sink.push(&sample);
                }
                status = Status::Limit;
                reason = format!(
                    "limit {} tripped: |{}| = {:.4} > {} at t = {:.3} s; valve to zero",
                    trip.limit, trip.limit, trip.value, trip.threshold, t_s
                );
                break;
            }
        }
        // Fracture: load collapsed while the demand asks for load.
        let e = &proc.end;
        if peak_load_kn >= e.fracture_min_peak_kn
            && load_kn.abs() < e.fracture_load_fraction * peak_load_kn
            && r.abs() > 0.5 * demand.peak_v.max(peak_load_kn / LOAD_KN_PER_V)
        {
            low_load_s += d;
            if low_load_s >= confirm_s {
                if per_cycle && !cycle_closed {
                    sink.push(&sample);
                }
                status = Status::Fractured;
                reason = format!(
                    "fracture: load {:.3} kN below {:.0} % of the peak {:.3} kN for {:.3} s at t = {:.3} s",
                    load_kn,
                    e.fracture_load_fraction * 100.0,
                    peak_load_kn,
                    low_load_s,
                    t_s
                );
                break;
            }
        } else {
            low_load_s = 0.0;
        }
        if cycle_closed {
            if let Some(drop) = e.stiffness_drop_fraction {
                let kc = last_cycle.stiffness_n_per_mm;
                if last_cycle.cycle > 10
                    && cycles.reference_n_per_mm > 0.0
                    && kc < (1.0 - drop) * cycles.reference_n_per_mm
                {
                    status = Status::Fractured;
                    reason = format!(
                        "failure: cycle {} stiffness {:.0} N/mm is {:.1} % below the reference {:.0} N/mm (criterion {:.0} %)",
                        last_cycle.cycle,
                        kc,
                        (1.0 - kc / cycles.reference_n_per_mm) * 100.0,
                        cycles.reference_n_per_mm,
                        drop * 100.0
                    );
                    break;
                }
            }
        }
        if demand.finished() {
            reason = "ramp, stop criterion and unload done".into();
            break;
        }
        if let Err(e) = rig.apply(u) {
            status = Status::Aborted;
            reason = format!("rig fault: {e}");
            break;
        }
    }
    if status == Status::Completed && !cyclic && !demand.finished() {
        reason = format!("duration_s = {cap_s} reached before the ramp finished");
    }
    rig.make_safe();
    let rig_results = rig.results();

    let mut results = tracking.results();
    let r = |name: &str, value: f64, unit: &str| ResultValue {
        name: name.into(),
        value,
        unit: unit.into(),
    };
    results.push(r("peak_load_kn", peak_load_kn, "kN"));
    results.push(r("max_abs_strain", max_strain, "1"));
    if cyclic {
        results.push(r("cycles_completed", last_cycle.cycle as f64, "1"));
        results.push(r("cycles_counted_peak_valley", reversals.cycles(), "1"));
        if cycles.reference_n_per_mm > 0.0 {
            results.push(r(
                "cycle_stiffness_reference_n_per_mm",
                cycles.reference_n_per_mm,
                "N/mm",
            ));
        }
        if last_cycle.stiffness_n_per_mm.is_finite() {
            results.push(r(
                "cycle_stiffness_last_n_per_mm",
                last_cycle.stiffness_n_per_mm,
                "N/mm",
            ));
        }
    }
    if let AnyController::Mcs(_) = controller {
        let [k1, k2, kr] = controller.gains();
        results.push(r("final_gain_k1", k1, "1"));
        if proc.mcs.order == 2 {
            results.push(r("final_gain_k2", k2, "s"));
        }
        results.push(r("final_gain_kr", kr, "1"));
    }
    for (name, t) in crate::procedure::limits::LIMIT_NAMES
        .iter()
        .zip(first_trip_s)
    {
        if let Some(t) = t {
            results.push(r(&format!("limit_{name}_first_tripped_at_s"), t, "s"));
        }
    }
    results.extend(rig_results);
    RunReport {
        outcome: TestOutcome {
            status,
            reason,
            ticks,
            duration_s: ticks as f64 * d,
            results,
        },
        cycles: cycle_rows,
    }
}
