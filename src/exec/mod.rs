//! The executive: runs one test. It owns the loop (read -> demand ->
//! control -> limits -> record -> apply), decides how the test ends, makes
//! the rig safe on every end and returns the outcome. Outputs receive
//! samples through [`SampleSink`], which must not block on a real-time rig.

pub mod campaign;
pub mod modes;
pub mod session;

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use crate::analysis::TrackingStats;
use crate::analysis::tracking::ReversalCounter;
use crate::control::AnyController;
use crate::procedure::limits::Trip;
use crate::procedure::{ControlMode, Demand, LimitAction, Procedure, WaveShape};
use crate::record::{CycleRow, Event, ResultValue, Sample, Status, TestOutcome};
use crate::rig::{EXTENSOMETER_MM_PER_V, LOAD_KN_PER_V, Reading, Rig, STROKE_MM_PER_V};
use crate::specimen::Specimen;
use modes::ModeLoops;

/// Where samples go (the SQLite recorder, a vector in tests, nothing in benches).
pub trait SampleSink {
    /// Takes one sample. Called from the control loop: no allocation, no blocking I/O.
    fn push(&mut self, s: &Sample);
    /// Called once per tick with the wall clock, so a sink can flush on time.
    fn tick(&mut self, _now: Instant) {}
    /// Takes one event, when it happens (rare: limit trips, mode switches,
    /// segment starts). Must not block; may drop (the run's report keeps
    /// every event and the session stores them all at the end).
    fn event(&mut self, _e: &Event) {}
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
    /// What happened during the run (limits, actions, modes, segments), in order.
    pub events: Vec<Event>,
}

/// Specimen protect's valve relief, command volts per kN of load beyond the
/// band: the thesis P+I's k_p = 2 V per load volt (6.11.1), i.e. 0.4 V/kN.
pub const PROTECT_RELIEF_V_PER_KN: f64 = 0.4;

/// Most events a run records (preallocated; later ones are counted only).
pub const MAX_EVENTS: usize = 256;

/// Why an action is running: it decides the final status.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Cause {
    Limit,
    Fracture,
    Interrupt,
}

/// A running limit, fracture or interrupt action (hold, ramp to zero,
/// position hold), after the program has stopped.
#[derive(Debug, Clone, Copy)]
struct Action {
    kind: LimitAction,
    mode: ControlMode,
    /// Demand in the volts of `mode`'s channel.
    r_v: f64,
    /// Unloading rate (ramp to zero), load volts per tick.
    step_v: f64,
    /// The hold ends at this tick (set once a ramp reaches zero).
    hold_end: Option<u64>,
    hold_ticks: u64,
    /// Hard end whatever happens, tick.
    hard_end: u64,
}

impl Action {
    fn start(
        kind: LimitAction,
        k: u64,
        reading: &Reading,
        current: ControlMode,
        hold_s: f64,
        unload_rate_kn_per_s: f64,
        d: f64,
    ) -> Action {
        let hold_ticks = (hold_s / d).round() as u64;
        let mode = match kind {
            LimitAction::PositionHold => ControlMode::Position,
            LimitAction::RampToZero => ControlMode::Load,
            _ => current,
        };
        let r_v = mode.channel_v(reading);
        let step_v = unload_rate_kn_per_s / LOAD_KN_PER_V * d;
        let ramp_ticks = if kind == LimitAction::RampToZero {
            (r_v.abs() / step_v).ceil() as u64
        } else {
            0
        };
        Action {
            kind,
            mode,
            r_v,
            step_v,
            hold_end: (kind != LimitAction::RampToZero).then_some(k + hold_ticks),
            hold_ticks,
            hard_end: k + ramp_ticks + hold_ticks + 1,
        }
    }

    /// Demand at tick `k`, in the channel volts of `self.mode`.
    fn demand(&mut self, k: u64) -> f64 {
        if self.kind == LimitAction::RampToZero && self.hold_end.is_none() {
            if self.r_v.abs() <= self.step_v {
                self.r_v = 0.0;
                self.hold_end = Some(k + self.hold_ticks);
            } else {
                self.r_v -= self.step_v * self.r_v.signum();
            }
        }
        self.r_v
    }

    fn done(&self, k: u64) -> bool {
        k >= self.hard_end || self.hold_end.is_some_and(|e| k >= e)
    }
}

/// Starts an action: the load and strain loops hand over to the fixed-gain
/// P+I ([`ModeLoops::engage_safe`]) and the action's demand starts from
/// `reading`.
#[allow(clippy::too_many_arguments)]
fn start_action(
    loops: &mut ModeLoops,
    cause: Cause,
    kind: LimitAction,
    k: u64,
    reading: &Reading,
    hold_s: f64,
    unload_rate_kn_per_s: f64,
    d: f64,
) -> Option<(Cause, Action)> {
    loops.engage_safe(reading);
    let a = Action::start(
        kind,
        k,
        reading,
        loops.mode(),
        hold_s,
        unload_rate_kn_per_s,
        d,
    );
    Some((cause, a))
}

/// Severity order of limit actions: the most severe tripped limit acts.
fn severity(a: LimitAction) -> u8 {
    match a {
        LimitAction::Indicate => 0,
        LimitAction::Hold => 1,
        LimitAction::RampToZero => 2,
        LimitAction::PositionHold => 3,
        LimitAction::HydraulicsOff => 4,
    }
}

/// Records an event if there is room (the vector never reallocates).
fn note(
    events: &mut Vec<Event>,
    dropped: &mut u64,
    tick: u64,
    t_s: f64,
    kind: &str,
    detail: String,
) {
    if events.len() < events.capacity() {
        events.push(Event {
            tick,
            t_s,
            kind: kind.into(),
            detail,
        });
    } else {
        *dropped += 1;
    }
}

/// Runs one test to its end and returns the outcome. Every end makes the
/// rig safe first. `stop` is polled each tick (Ctrl-C): it starts a
/// controlled unload (ramp to zero load at `limits.unload_rate_kn_per_s`,
/// hold `limits.hold_s`), after which the test is `interrupted`.
///
/// Phases: specimen protect while the grips close (`[setup]`, position
/// control), the program (the procedure's demand, in its modes), and, when
/// a limit, a fracture or Ctrl-C asks for it, an action (hold, ramp to
/// zero, position hold) that ends the test. Tracking statistics and cycles
/// are taken over the program only, in load and strain control.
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
    let setup = proc.setup;
    let setup_ticks = setup.map_or(0, |s| (s.grip_close_s / d).round().max(1.0) as u64);
    // Specimen protect, two terms on the load beyond the band: the position
    // demand moves to relieve it with a time constant of 0.1 s (from the
    // specimen's nominal stiffness, kN per stroke volt), and the valve gets
    // a proportional relief at once (`PROTECT_RELIEF_V_PER_KN`): the load
    // cell resolves 0.024 kN per count, the stroke LVDT 0.024 mm, i.e.
    // 1.2 kN on al-d10 and 3.4 kN on en24t-d10, too coarse to hold the load
    // near zero through position alone.
    let k_spec_kn_per_stroke_v = specimen.stiffness_n_per_mm() * STROKE_MM_PER_V / 1e3;
    let protect_gain = 1.0 / (0.1 * k_spec_kn_per_stroke_v); // stroke V/s per kN

    let start_mode = if setup_ticks > 0 {
        ControlMode::Position
    } else {
        demand.mode()
    };
    let mut loops = ModeLoops::new(controller, proc, specimen, start_mode);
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
    let mut events: Vec<Event> = Vec::with_capacity(MAX_EVENTS);
    let mut events_dropped = 0u64;
    // Events handed to the sink so far (the rest go at the next tick or the end).
    let mut events_sent = 0usize;
    let mut last_cycle = CycleRow {
        stiffness_n_per_mm: f64::NAN,
        ..CycleRow::default()
    };
    let mut peak_load_kn: f64 = 0.0;
    let mut max_strain: f64 = 0.0;
    let mut low_load_s = 0.0;
    let mut prev_load_kn: f64 = 0.0;
    let mut prev_r_v: f64 = 0.0;
    let mut drop_armed: Option<(f64, f64)> = None;
    let mut peak_r_mode_v: f64 = 0.0;
    // Per limit: first trip time, trips counted (onsets), tripped last tick.
    let mut first_trip_s: [Option<f64>; 4] = [None; 4];
    let mut trip_count = [0u64; 4];
    let mut tripped_before = [false; 4];
    let confirm_s = proc.end.fracture_confirm_s;
    let t0 = Instant::now();
    let clock_every_tick = opts.realtime || rig.real_time();

    let mut status = Status::Completed;
    let mut reason = if cyclic && planned_s <= cap_s {
        format!("{} cycles done", proc.cycles.unwrap_or(1.0))
    } else if cyclic {
        format!("duration_s = {cap_s} reached")
    } else {
        String::new()
    };
    let mut action: Option<(Cause, Action)> = None;
    let mut setup_r_v = f64::NAN;
    let mut relief_v = 0.0;
    let mut last_segment: Option<usize> = None;
    let mut ticks = 0u64;
    let mut k: u64 = 0;
    loop {
        let in_setup = k < setup_ticks;
        let kp = k.saturating_sub(setup_ticks); // program tick
        if let Some((_, a)) = &action {
            if a.done(k) {
                break;
            }
        } else if !in_setup && kp >= max_ticks {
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
        let load_kn = reading.load_v * LOAD_KN_PER_V;
        let ext_mm = reading.strain_v * EXTENSOMETER_MM_PER_V;
        let strain = ext_mm / specimen.gauge_length_mm;
        // Specimen extension over its whole length (uniform bar), mm.
        let spec_ext_mm = strain * specimen.length_mm;

        if action.is_none() && stop.load(Ordering::Relaxed) {
            status = Status::Interrupted;
            reason = format!(
                "interrupted by the operator (Ctrl-C) at t = {t_s:.3} s; controlled unload to zero load at {} kN/s, hydraulics off",
                proc.limits.unload_rate_kn_per_s
            );
            note(
                &mut events,
                &mut events_dropped,
                k,
                t_s,
                "interrupt",
                reason.clone(),
            );
            action = start_action(
                &mut loops,
                Cause::Interrupt,
                LimitAction::RampToZero,
                k,
                &reading,
                proc.limits.hold_s,
                proc.limits.unload_rate_kn_per_s,
                d,
            );
        }

        // The demand and its mode for this tick.
        let (mode, r) = if let Some((_, a)) = &mut action {
            (a.mode, a.demand(k))
        } else if in_setup {
            let s = setup.unwrap_or_default();
            if setup_r_v.is_nan() {
                setup_r_v = reading.stroke_v;
                note(
                    &mut events,
                    &mut events_dropped,
                    k,
                    t_s,
                    "setup",
                    format!(
                        "grips closing for {} s, {}",
                        s.grip_close_s,
                        if s.protect {
                            format!(
                                "specimen protect on: position control keeps |load| within {} kN",
                                s.protect_kn
                            )
                        } else {
                            "specimen protect off: position held".into()
                        }
                    ),
                );
            }
            rig.set_grip_misfit_mm(
                s.grip_misfit_mm * ((k + 1) as f64 / setup_ticks as f64).min(1.0),
            );
            if s.protect {
                let excess = load_kn - load_kn.clamp(-s.protect_kn, s.protect_kn);
                setup_r_v -= protect_gain * excess * d;
                relief_v = -PROTECT_RELIEF_V_PER_KN * excess;
            }
            (ControlMode::Position, setup_r_v)
        } else {
            if kp == 0 && setup_ticks > 0 {
                note(
                    &mut events,
                    &mut events_dropped,
                    k,
                    t_s,
                    "setup",
                    format!("grips closed; load {load_kn:.3} kN; program starts"),
                );
            }
            let r = demand.value(kp as f64 * d, &reading, strain);
            if let Some(p) = &demand.program {
                let cur = p.current().map(|(i, _)| i);
                if cur != last_segment {
                    if let Some((i, name)) = p.current() {
                        note(
                            &mut events,
                            &mut events_dropped,
                            k,
                            t_s,
                            "segment",
                            format!(
                                "segment {} `{name}` starts in {} control",
                                i + 1,
                                demand.mode().as_str()
                            ),
                        );
                    }
                    last_segment = cur;
                }
            }
            (demand.mode(), r)
        };
        let from = loops.mode();
        if loops.switch(mode, &reading) {
            peak_r_mode_v = 0.0;
            note(
                &mut events,
                &mut events_dropped,
                k,
                t_s,
                "mode",
                format!(
                    "{} -> {} control (bumpless: from the last command {:.4} V, reference model at the measured value)",
                    from.as_str(),
                    mode.as_str(),
                    loops.last_command_v()
                ),
            );
        }
        let u = if relief_v != 0.0 {
            loops.step_trimmed(r, &reading, relief_v)
        } else {
            loops.step(r, &reading)
        };
        relief_v = 0.0;
        let xm = loops.model_v();
        let [k1, k2, kr] = loops.gains();
        let sample = Sample {
            tick: k,
            t_s,
            demand_v: loops.demand_loop_v(r),
            model_v: xm,
            load_v: reading.load_v,
            load_kn,
            stroke_mm: reading.stroke_v * STROKE_MM_PER_V,
            strain,
            command_v: u,
            gain_k1: k1,
            gain_k2: k2,
            gain_kr: kr,
        };
        let in_program = !in_setup && action.is_none();
        if in_program && mode != ControlMode::Position {
            tracking.add(loops.error_v());
        }
        peak_load_kn = peak_load_kn.max(load_kn.abs());
        peak_r_mode_v = peak_r_mode_v.max(r.abs());
        max_strain = max_strain.max(strain.abs());
        ticks = k + 1;

        // Cycle bookkeeping and per-cycle recording (program only).
        let mut cycle_closed = false;
        if cyclic && in_program {
            cycles.add(load_kn, r * LOAD_KN_PER_V, spec_ext_mm, loops.error_v());
            reversals.add(load_kn);
            let cycle_of = |k: u64| (freq_hz * k as f64 * d + 1e-9).floor();
            if cycle_of(kp + 1) > cycle_of(kp) {
                last_cycle = cycles.close(t_s, d);
                if cycle_rows.len() < cycle_rows.capacity() {
                    cycle_rows.push(last_cycle);
                }
                cycle_closed = true;
            }
        }
        let recorded = !per_cycle || !in_program || kp == 0 || cycle_closed;
        if recorded {
            sink.push(&sample);
        }
        // The sink's flush clock: every tick when paced (real time), every
        // 64th otherwise; a simulated tick takes well under a microsecond, so
        // the 0.5 s commit cadence is kept while clock reads stop costing 3 %.
        if clock_every_tick || k.is_multiple_of(64) {
            sink.tick(Instant::now());
        }
        let mut end_now = false;
        if events_sent < events.len() {
            for e in &events[events_sent..] {
                sink.event(e);
            }
            events_sent = events.len();
        }

        // Limits: every onset is an event; the most severe tripped action acts.
        let err_kn = loops.error_v() * LOAD_KN_PER_V;
        let trips = proc.limits.check_all(&sample, err_kn);
        let mut worst: Option<Trip> = None;
        for (i, t) in trips.iter().enumerate() {
            let Some(t) = t else {
                tripped_before[i] = false;
                continue;
            };
            if !tripped_before[i] {
                trip_count[i] += 1;
                first_trip_s[i].get_or_insert(t_s);
                note(
                    &mut events,
                    &mut events_dropped,
                    k,
                    t_s,
                    "limit",
                    format!(
                        "limit {} tripped: |{}| = {:.4} > {}; action {}",
                        t.limit,
                        t.limit,
                        t.value,
                        t.threshold,
                        t.action.as_str()
                    ),
                );
            }
            tripped_before[i] = true;
            if worst.is_none_or(|w| severity(t.action) > severity(w.action)) {
                worst = Some(*t);
            }
        }
        if let Some(t) = worst {
            let describe = |what: &str| {
                format!(
                    "limit {} tripped: |{}| = {:.4} > {} at t = {:.3} s; {what}",
                    t.limit, t.limit, t.value, t.threshold, t_s
                )
            };
            match t.action {
                LimitAction::HydraulicsOff => {
                    if per_cycle && !recorded {
                        sink.push(&sample);
                    }
                    status = Status::Limit;
                    reason = describe("valve to zero, hydraulics off");
                    end_now = true;
                }
                LimitAction::Indicate => {}
                kind if action.is_none() => {
                    if per_cycle && !recorded {
                        sink.push(&sample);
                    }
                    status = Status::Limit;
                    reason = describe(&match kind {
                        LimitAction::Hold => format!(
                            "held in {} control for {} s, then hydraulics off",
                            loops.mode().as_str(),
                            proc.limits.hold_s
                        ),
                        LimitAction::RampToZero => format!(
                            "load ramped to zero at {} kN/s and held {} s, then hydraulics off",
                            proc.limits.unload_rate_kn_per_s, proc.limits.hold_s
                        ),
                        _ => format!(
                            "switched to position control and held {} s, then hydraulics off",
                            proc.limits.hold_s
                        ),
                    });
                    note(
                        &mut events,
                        &mut events_dropped,
                        k,
                        t_s,
                        "action",
                        reason.clone(),
                    );
                    action = start_action(
                        &mut loops,
                        Cause::Limit,
                        kind,
                        k,
                        &reading,
                        proc.limits.hold_s,
                        proc.limits.unload_rate_kn_per_s,
                        d,
                    );
                }
                _ => {}
            }
        }

        // Fracture (program only): the load collapses while the demand asks
        // for it, either in one tick or below a fraction of the peak for a while.
        let e = &proc.end;
        let mut fracture: Option<String> = None;
        if in_program && !end_now && action.is_none() {
            let s = prev_load_kn.signum();
            let demand_holds = if mode == ControlMode::Load {
                r.signum() == s && (r - prev_r_v) * s >= -1e-12
            } else {
                (r - prev_r_v) * r.signum() >= -1e-12
            };
            // A one-tick collapse arms the criterion; the load must then
            // stay collapsed for fracture_confirm_s (sampled ringing of the
            // resonance, or a chattering loop, passes through zero too).
            if let Some((t_drop, pre_kn)) = drop_armed {
                if load_kn.abs() >= (1.0 - e.fracture_drop_fraction) * pre_kn.abs() {
                    drop_armed = None;
                } else if t_s - t_drop >= confirm_s - 1e-9 {
                    fracture = Some(format!(
                        "fracture: load fell from {:.3} kN by more than {:.0} % in one tick at t = {:.3} s and stayed below {:.3} kN for {:.3} s",
                        pre_kn,
                        e.fracture_drop_fraction * 100.0,
                        t_drop,
                        (1.0 - e.fracture_drop_fraction) * pre_kn.abs(),
                        t_s - t_drop
                    ));
                }
            } else if prev_load_kn.abs() >= e.fracture_min_peak_kn
                && demand_holds
                && e.fracture_drop_fraction < 1.0
                && load_kn.abs() < (1.0 - e.fracture_drop_fraction) * prev_load_kn.abs()
            {
                drop_armed = Some((t_s, prev_load_kn));
                if confirm_s <= 0.0 {
                    fracture = Some(format!(
                        "fracture: load fell from {:.3} kN to {:.3} kN in one tick (more than {:.0} %) at t = {:.3} s",
                        prev_load_kn,
                        load_kn,
                        e.fracture_drop_fraction * 100.0,
                        t_s
                    ));
                }
            }
            let asks = if mode == ControlMode::Load {
                r.abs() > 0.5 * demand.peak_v.max(peak_load_kn / LOAD_KN_PER_V)
            } else {
                r.abs() >= 0.5 * peak_r_mode_v && r != 0.0
            };
            if peak_load_kn >= e.fracture_min_peak_kn
                && load_kn.abs() < e.fracture_load_fraction * peak_load_kn
                && asks
            {
                low_load_s += d;
                if low_load_s >= confirm_s && fracture.is_none() {
                    fracture = Some(format!(
                        "fracture: load {:.3} kN below {:.0} % of the peak {:.3} kN for {:.3} s at t = {:.3} s",
                        load_kn,
                        e.fracture_load_fraction * 100.0,
                        peak_load_kn,
                        low_load_s,
                        t_s
                    ));
                }
            } else {
                low_load_s = 0.0;
            }
        }
        if let Some(msg) = fracture {
            if per_cycle && !recorded {
                sink.push(&sample);
            }
            status = Status::Fractured;
            let hold = e.on_fracture == LimitAction::PositionHold;
            reason = if hold {
                format!(
                    "{msg}; switched to position control and held {} s, then hydraulics off",
                    e.fracture_hold_s
                )
            } else {
                format!("{msg}; valve to zero, hydraulics off")
            };
            note(
                &mut events,
                &mut events_dropped,
                k,
                t_s,
                "fracture",
                reason.clone(),
            );
            if hold {
                action = start_action(
                    &mut loops,
                    Cause::Fracture,
                    LimitAction::PositionHold,
                    k,
                    &reading,
                    e.fracture_hold_s,
                    proc.limits.unload_rate_kn_per_s,
                    d,
                );
            } else {
                end_now = true;
            }
        }
        prev_load_kn = load_kn;
        prev_r_v = r;
        if cycle_closed
            && in_program
            && !end_now
            && action.is_none()
            && let Some(drop) = e.stiffness_drop_fraction
        {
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
                end_now = true;
            }
        }
        if end_now {
            break;
        }
        if in_program && action.is_none() && demand.finished() {
            reason = match demand.shape {
                WaveShape::Segments => format!("all {} segments done", proc.segment.len()),
                _ => "ramp, stop criterion and unload done".into(),
            };
            break;
        }
        if let Err(e) = rig.apply(u) {
            status = Status::Aborted;
            reason = format!("rig fault: {e}");
            break;
        }
        k += 1;
    }
    if let Some((cause, a)) = &action {
        let what = match cause {
            Cause::Limit => "limit action",
            Cause::Fracture => "position hold after fracture",
            Cause::Interrupt => "controlled unload",
        };
        note(
            &mut events,
            &mut events_dropped,
            ticks.saturating_sub(1),
            ticks.saturating_sub(1) as f64 * d,
            "action",
            format!("{what} ({}) done; hydraulics off", a.kind.as_str()),
        );
    }
    for e in &events[events_sent..] {
        sink.event(e);
    }
    if status == Status::Completed && !cyclic && !demand.finished() {
        reason = format!("duration_s = {cap_s} reached before the program finished");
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
    let [k1, k2, kr] = loops.gains();
    if let AnyController::Mcs(_) = loops.main() {
        results.push(r("final_gain_k1", k1, "1"));
        if proc.mcs.order == 2 {
            results.push(r("final_gain_k2", k2, "s"));
        }
        results.push(r("final_gain_kr", kr, "1"));
    }
    for (i, name) in crate::procedure::limits::LIMIT_NAMES.iter().enumerate() {
        if let Some(t) = first_trip_s[i] {
            results.push(r(&format!("limit_{name}_first_tripped_at_s"), t, "s"));
            results.push(r(&format!("limit_{name}_trips"), trip_count[i] as f64, "1"));
        }
    }
    if events_dropped > 0 {
        results.push(r("events_not_recorded", events_dropped as f64, "1"));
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
        events,
    }
}
