//! The executive: runs one test. It owns the loop (read -> demand ->
//! control -> record -> limits -> fracture -> apply), decides how the test
//! ends, makes the rig safe on every end and returns the outcome. Outputs
//! receive samples through [`SampleSink`], which must not block on a
//! real-time rig.
//!
//! [`run_test`] only orchestrates; each stage is a type of its own:
//! `protect` (specimen protect while the grips close), `modes` (the control
//! loops and bumpless switching), `cycles` (per-cycle rows), `monitor` (the
//! limits), `fracture` (fracture and the stiffness-drop end), `action`
//! (limit, fracture and Ctrl-C actions) and `events` (the event log).
//! `session` turns a request into a stored record; `campaign` runs many.

mod action;
mod amplitude;
mod blocks;
mod campaign;
mod check;
mod cycles;
mod ends;
mod events;
mod fracture;
mod interrupt;
mod modes;
mod monitor;
mod protect;
mod rainflow;
mod retain;
mod series;
mod session;
mod stable;
mod stops;

use std::sync::atomic::AtomicBool;
use std::time::{Duration, Instant};

use crate::analysis::TrackingStats;
use crate::control::{AnyController, Controller, ControllerKind};
use crate::procedure::{BlockPlan, ControlMode, Demand, LimitAction, Procedure, WaveShape};
use crate::record::{CycleRow, Event, EventKind, ResultValue, Sample, Status, TestOutcome};
use crate::rig::{EXTENSOMETER_MM_PER_V, LOAD_KN_PER_V, Reading, Rig, STROKE_MM_PER_V};
use crate::specimen::Specimen;
use action::{Action, ActionTiming, Cause};
use amplitude::AmplitudeLoop;
use blocks::BlockBook;
use check::StiffnessCheck;
use cycles::CycleBook;
use events::EventLog;
use fracture::FractureDetector;
use modes::ModeLoops;
use monitor::LimitMonitor;
use protect::Protect;
use retain::Retention;
use stable::StableCycle;

pub use campaign::{CampaignTest, check_campaign, expand_campaign, run_campaign};
pub use events::MAX_EVENTS;
pub use interrupt::{install_signal_handlers, last_signal_name, note_signal, signals_received};
pub use protect::PROTECT_RELIEF_V_PER_KN;
pub use series::{SeriesEnd, SeriesStop, run_series};
pub use session::{
    SessionError, TestRequest, TestRun, controller_json, default_operator, run_request,
};

pub use crate::record::{NullSink, SampleSink};

/// Run-time options that are not part of the procedure.
#[derive(Debug, Clone, Default)]
pub struct RunOptions {
    /// Pace the loop to the wall clock.
    pub realtime: bool,
}

/// What a run produces: the outcome and, for cyclic tests, one row per completed cycle.
#[derive(Debug, Clone)]
pub struct RunReport {
    /// Status, reason, ticks, duration and the online results.
    pub outcome: TestOutcome,
    /// Per-cycle rows (empty for ramps).
    pub cycles: Vec<CycleRow>,
    /// The rainflow histogram of the measured load (`[rainflow]`; empty when off).
    pub rainflow: Vec<crate::record::RainflowBin>,
    /// What happened during the run (limits, actions, modes, segments), in order.
    pub events: Vec<Event>,
}

/// The shape of one run in ticks, fixed before it starts.
#[derive(Debug, Clone, Copy)]
struct RunPlan {
    /// Control interval D, s.
    d: f64,
    cyclic: bool,
    /// Planned program length (cycles / frequency; infinite for ramps), s.
    planned_s: f64,
    /// Cycles of the program (cyclic), and the cycles it ends at (a runout's).
    cycles: f64,
    end_cycles: f64,
    /// `duration_s`, or its default (none for cyclic tests, 1 h otherwise), s.
    cap_s: f64,
    /// Program ticks at most.
    max_ticks: u64,
    /// Record one sample per cycle instead of per tick.
    per_cycle: bool,
    /// Preallocated cycle rows.
    planned_cycles: usize,
    /// Peak-valley gate of the cycle count, kN.
    gate_kn: f64,
    /// The program ends at `end.runout_cycles` (a runout, not a cycle end).
    runout: bool,
}

impl RunPlan {
    fn new(proc: &Procedure, demand: &Demand) -> RunPlan {
        let d = proc.interval_s;
        // A block program's frequency is its mean (cycles over seconds) and
        // its gate amplitude the smallest block's.
        let (cyclic, freq_hz, amp_kn, cycles) = match (demand.shape, &demand.blocks) {
            (WaveShape::Cyclic { freq_hz, amp_v, .. }, _) => (
                true,
                freq_hz,
                amp_v * LOAD_KN_PER_V,
                proc.cycles.unwrap_or(1.0),
            ),
            (_, Some(b)) => (
                true,
                b.cycles_per_rep() as f64 / b.seconds_per_rep(),
                b.plans
                    .iter()
                    .map(BlockPlan::amplitude_kn)
                    .fold(f64::INFINITY, f64::min),
                b.total_cycles(),
            ),
            _ => (false, 0.0, f64::INFINITY, 1.0),
        };
        let runout = cyclic && proc.end.runout_cycles.is_some_and(|n| n <= cycles);
        let end_cycles = proc.end.runout_cycles.unwrap_or(cycles).min(cycles);
        let planned_s = match (&demand.blocks, &demand.spectrum) {
            (Some(b), _) => b.seconds_to_cycle(end_cycles),
            (_, Some(s)) => s.total_s(),
            _ if cyclic => end_cycles / freq_hz,
            _ => f64::INFINITY,
        };
        let ends_itself = demand.blocks.is_some() || demand.spectrum.is_some();
        let cap_s = proc.duration_s.unwrap_or(if cyclic || ends_itself {
            f64::INFINITY
        } else {
            3600.0
        });
        let run_s = planned_s.min(cap_s);
        let mut max_ticks = (run_s / d).round().max(1.0) as u64;
        if ends_itself && planned_s <= cap_s && !runout {
            // The program ends itself (`Demand::finished`); a margin for
            // the rounding of each block's ticks to the loop's.
            let blocks = demand.blocks.as_ref().map_or(1, |b| b.plans.len() as u64);
            let reps = proc.repeat.unwrap_or(1);
            max_ticks = max_ticks.saturating_add(blocks.saturating_mul(reps).saturating_mul(2) + 2);
        }
        RunPlan {
            d,
            cyclic,
            planned_s,
            cycles,
            end_cycles,
            cap_s,
            max_ticks,
            per_cycle: cyclic && max_ticks > proc.record.per_cycle_above_ticks,
            // Bounded to 10^7 rows.
            planned_cycles: if cyclic {
                (run_s * freq_hz).ceil().min(1e7) as usize + 1
            } else {
                0
            },
            // Gated at 25 % of the demand's peak-to-peak range so that
            // overshoot ringing (P+I rings at about 15 % of the range on the
            // square waves) is not counted.
            gate_kn: 0.5 * amp_kn,
            runout,
        }
    }
}

/// Whether the loop goes on after a tick.
enum Flow {
    Next,
    Stop,
}

/// The measured channels of one tick in engineering units.
#[derive(Debug, Clone, Copy)]
struct Measured {
    reading: Reading,
    t_s: f64,
    load_kn: f64,
    strain: f64,
    /// Specimen extension over its whole length (uniform bar), mm.
    spec_ext_mm: f64,
}

/// One run in progress: the stages and the state the loop carries.
struct Executive<'a, 'c, R: Rig, S: SampleSink> {
    /// Strain per extensometer volt (`EXTENSOMETER_MM_PER_V` over the gauge
    /// length), taken once: a division every tick sat on the tick's
    /// critical path.
    strain_per_v: f64,
    rig: &'a mut R,
    sink: &'a mut S,
    proc: &'a Procedure,
    specimen: &'a Specimen,
    demand: Demand,
    plan: RunPlan,
    loops: ModeLoops<'c>,
    protect: Protect,
    log: EventLog,
    limits: LimitMonitor,
    fracture: FractureDetector,
    cycles: CycleBook,
    /// Peak-valley compensation (`[amplitude_control]`), if on.
    amplitude: Option<AmplitudeLoop>,
    /// The blocks of a block program (`exec::blocks`).
    blocks: Option<BlockBook>,
    /// The rainflow count of the measured load (`exec::rainflow`).
    rainflow: Option<crate::analysis::StreamingRainflow>,
    tracking: TrackingStats,
    /// The specimen check of the first cycles (`check`).
    check: StiffnessCheck,
    action: Option<Action>,
    /// Signals counted ([`interrupt::signals_received`]) when the stop flag
    /// was first seen; a later signal means stop now.
    signals_at_stop: Option<u32>,
    status: Status,
    reason: String,
    peak_load_kn: f64,
    max_strain: f64,
    last_segment: Option<usize>,
    ticks: u64,
    clock_every_tick: bool,
    /// Paced to the wall clock from this instant (`--realtime`).
    paced_from: Option<Instant>,
    /// Full-rate cycles and the ring written out at an end (`exec::retain`).
    retain: Retention,
    /// Complete cycles when a failure ended the program.
    cycles_to_failure: Option<u64>,
    /// The stable cycle and the drops from it (`exec::stable`).
    stable: StableCycle,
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
///
/// Each tick runs the stages in order (OpenHTF's phases, rapier's
/// pipeline): read, the demand of the phase, control, record, the limit
/// monitor, the fracture detector, the stiffness-drop end, apply.
#[allow(clippy::too_many_arguments)]
pub fn run_test<R: Rig, S: SampleSink>(
    rig: &mut R,
    controller: &mut AnyController,
    proc: &Procedure,
    demand: Demand,
    specimen: &Specimen,
    sink: &mut S,
    stop: &AtomicBool,
    opts: &RunOptions,
) -> RunReport {
    let plan = RunPlan::new(proc, &demand);
    let protect = Protect::new(proc.setup, specimen, plan.d);
    let start_mode = if protect.ticks > 0 {
        ControlMode::Position
    } else {
        demand.mode()
    };
    let reason = if plan.cyclic && plan.planned_s <= plan.cap_s && plan.runout {
        format!(
            "runout: {} cycles without failure (end.runout_cycles)",
            plan.end_cycles
        )
    } else if plan.cyclic && plan.planned_s <= plan.cap_s {
        format!("{} cycles done", plan.cycles)
    } else if plan.cyclic {
        format!("duration cap: duration_s = {} reached", plan.cap_s)
    } else {
        String::new()
    };
    let clock_every_tick = opts.realtime || rig.real_time();
    let kind = controller.kind();
    let amplitude = amplitude_loop(proc, &demand, kind);
    let check = StiffnessCheck::new(
        specimen,
        demand.peak_v * LOAD_KN_PER_V,
        plan.cyclic,
        proc.end.stiffness_check_pct,
    );
    let mut ex = Executive {
        strain_per_v: EXTENSOMETER_MM_PER_V / specimen.gauge_length_mm,
        check,
        loops: ModeLoops::new(controller, proc, specimen, start_mode),
        cycles: CycleBook::new(plan.planned_cycles, plan.d, plan.gate_kn),
        blocks: demand.blocks.as_ref().map(BlockBook::new),
        rainflow: rainflow::counter(proc),
        tracking: TrackingStats::new(plan.d).with_command_limit(command_limit_v(proc, kind)),
        amplitude,
        rig,
        sink,
        proc,
        specimen,
        demand,
        plan,
        protect,
        log: EventLog::new(),
        limits: LimitMonitor::default(),
        fracture: FractureDetector::default(),
        action: None,
        signals_at_stop: None,
        status: Status::Completed,
        reason,
        peak_load_kn: 0.0,
        max_strain: 0.0,
        last_segment: None,
        ticks: 0,
        clock_every_tick,
        paced_from: opts.realtime.then(Instant::now),
        retain: Retention::new(
            if plan.per_cycle {
                (proc.record.ring_s / plan.d).ceil() as usize
            } else {
                0
            },
            proc.record.log_cycles,
        ),
        cycles_to_failure: None,
        stable: StableCycle::new(&proc.end),
    };
    let mut k: u64 = 0;
    while let Flow::Next = ex.tick(k, stop) {
        k += 1;
    }
    ex.finish()
}

/// The command limit of the `kind` loop of `proc`, V.
fn command_limit_v(proc: &Procedure, kind: ControllerKind) -> f64 {
    match kind {
        ControllerKind::Pi => proc.pi.command_limit_v,
        ControllerKind::Mcs => proc.mcs.command_limit_v,
        ControllerKind::Pdfb => proc.pdfb.command_limit_v,
    }
}

/// The outer amplitude loop of `proc`, if `[amplitude_control]` is on and
/// the demand is a cyclic load demand; its valve limit is `kind`'s.
fn amplitude_loop(
    proc: &Procedure,
    demand: &Demand,
    kind: ControllerKind,
) -> Option<AmplitudeLoop> {
    let (amp_v, mean_v) = match (demand.shape, &demand.blocks) {
        (WaveShape::Cyclic { amp_v, mean_v, .. }, _) => (amp_v, mean_v),
        (_, Some(b)) => {
            let p = b.plans.first()?;
            (p.amp_kn / LOAD_KN_PER_V, p.mean_kn / LOAD_KN_PER_V)
        }
        _ => return None,
    };
    let limit_v = command_limit_v(proc, kind);
    (proc.amplitude_control.enabled && demand.mode() == ControlMode::Load).then(|| {
        AmplitudeLoop::new(
            proc.amplitude_control,
            amp_v * LOAD_KN_PER_V,
            mean_v * LOAD_KN_PER_V,
            limit_v,
            proc.limits.load_kn.map(|l| l.max),
        )
    })
}

impl<R: Rig, S: SampleSink> Executive<'_, '_, R, S> {
    fn timing(&self, hold_s: f64) -> ActionTiming {
        ActionTiming {
            hold_s,
            unload_rate_kn_per_s: self.proc.limits.unload_rate_kn_per_s,
            interval_s: self.plan.d,
        }
    }

    /// Ends the program with `status` and `reason`: its event, and an
    /// action of `kind` for `cause` that takes over from the next tick.
    fn start_action(&mut self, cause: Cause, kind: LimitAction, k: u64, m: &Measured, hold_s: f64) {
        let timing = self.timing(hold_s);
        self.action = Some(Action::start(
            &mut self.loops,
            cause,
            kind,
            k,
            &m.reading,
            timing,
        ));
    }

    /// One tick `k`; `Flow::Stop` ends the loop before `rig.apply`.
    fn tick(&mut self, k: u64, stop: &AtomicBool) -> Flow {
        let d = self.plan.d;
        let in_setup = k < self.protect.ticks;
        let kp = k.saturating_sub(self.protect.ticks); // program tick
        if let Some(a) = &self.action {
            if a.done(k) {
                return Flow::Stop;
            }
        } else if !in_setup && kp >= self.plan.max_ticks {
            return Flow::Stop;
        }
        if let Some(t0) = self.paced_from {
            let due = t0 + Duration::from_secs_f64(k as f64 * d);
            let now = Instant::now();
            if due > now {
                std::thread::sleep(due - now);
            }
        }
        let reading = match self.rig.read() {
            Ok(r) => r,
            Err(e) => return self.abort(e),
        };
        let strain = reading.strain_v * self.strain_per_v;
        let m = Measured {
            reading,
            t_s: k as f64 * d,
            load_kn: reading.load_v * LOAD_KN_PER_V,
            strain,
            spec_ext_mm: strain * self.specimen.length_mm,
        };
        if let Some(flow) = self.stops(k, &m, stop) {
            return flow;
        }
        let (mode, r, relief_v) = self.demand_of_phase(k, kp, in_setup, &m);
        let from = self.loops.mode();
        if self.loops.switch(mode, &reading) {
            self.fracture.mode_switched();
            self.log.note(
                k,
                m.t_s,
                EventKind::Mode,
                format!(
                    "{} -> {} control (bumpless: from the last command {:.4} V, reference model at the measured value)",
                    from.as_str(),
                    mode.as_str(),
                    self.loops.last_command_v()
                ),
            );
        }
        let u = if relief_v != 0.0 {
            self.loops.step_trimmed(r, &reading, relief_v)
        } else {
            self.loops.step(r, &reading)
        };
        let sample = self.sample(k, r, u, &m);
        let in_program = !in_setup && self.action.is_none();
        if let Some(a) = self.amplitude.as_mut().filter(|_| in_program) {
            a.observe(u);
        }
        if in_program && mode != ControlMode::Position {
            self.tracking.add(self.loops.error_v());
            self.tracking.add_command(u);
            self.check.add(r, m.load_kn, m.strain);
        }
        if let Some(rf) = self.rainflow.as_mut().filter(|_| in_program)
            && mode == ControlMode::Load
        {
            rf.add(m.load_kn);
        }
        self.peak_load_kn = self.peak_load_kn.max(m.load_kn.abs());
        self.fracture.track_demand(r);
        self.max_strain = self.max_strain.max(strain.abs());
        self.ticks = k + 1;
        let open_cycle = self.cycles.last.cycle + 1;
        let cycle_closed = self.plan.cyclic
            && in_program
            && self.cycles.add(
                self.demand.closes_cycle(kp),
                m.t_s,
                m.load_kn,
                r * LOAD_KN_PER_V,
                m.spec_ext_mm,
                self.loops.error_v(),
            );
        if cycle_closed {
            self.sink.cycle(&self.cycles.last);
            if let (Some(b), Some(c)) = (
                &mut self.blocks,
                self.demand.blocks.as_ref().and_then(|p| p.closed),
            ) {
                b.on_cycle(c, &self.cycles.last);
            }
        }
        if cycle_closed && let Some(a) = &mut self.amplitude {
            let reference = self.cycles.tracker.reference_n_per_mm;
            a.on_cycle(&self.cycles.last, reference, k, m.t_s, &mut self.log);
        }
        let mut recorded = !self.plan.per_cycle
            || !in_program
            || kp == 0
            || cycle_closed
            || self.retain.keeps_cycle(open_cycle);
        if recorded {
            self.sink.push(&sample);
        }
        // The sink's flush clock: every tick when paced (real time), every
        // 64th otherwise; a simulated tick takes well under a microsecond, so
        // the 0.5 s commit cadence is kept while clock reads stop costing 3 %.
        if self.clock_every_tick || k.is_multiple_of(64) {
            self.sink.tick(Instant::now());
        }
        self.log.send(self.sink);
        let end_now = self.end_checks(
            k,
            in_program,
            cycle_closed,
            mode,
            r,
            &m,
            &sample,
            &mut recorded,
        );
        self.fracture.remember(m.load_kn, r);
        self.retain.remember(&sample, recorded);
        if end_now {
            return Flow::Stop;
        }
        if in_program && self.action.is_none() && self.demand.finished() {
            self.reason = match self.demand.shape {
                WaveShape::Segments => format!("all {} segments done", self.proc.segment.len()),
                WaveShape::Blocks => std::mem::take(&mut self.reason),
                WaveShape::Spectrum => format!(
                    "spectrum: {} repetition(s) of the history done",
                    self.proc.repeat.unwrap_or(1)
                ),
                WaveShape::Sweep { sweep, .. } => format!(
                    "sweep {}-{} Hz over {} s done",
                    sweep.start_hz, sweep.end_hz, sweep.sweep_s
                ),
                _ => "ramp, stop criterion and unload done".into(),
            };
            return Flow::Stop;
        }
        match self.rig.apply(u) {
            Ok(()) => Flow::Next,
            Err(e) => self.abort(e),
        }
    }

    fn abort(&mut self, e: crate::rig::RigError) -> Flow {
        self.retain.flush(self.sink);
        self.status = Status::Aborted;
        self.reason = format!("rig fault: {e}");
        Flow::Stop
    }

    /// The mode, demand (channel volts) and valve relief of tick `k`: the
    /// running action's, the set-up's, or the program's.
    fn demand_of_phase(
        &mut self,
        k: u64,
        kp: u64,
        in_setup: bool,
        m: &Measured,
    ) -> (ControlMode, f64, f64) {
        if let Some(a) = &mut self.action {
            return (a.mode, a.demand(k), 0.0);
        }
        if in_setup {
            let (r, relief) = self.protect.demand(
                k,
                m.t_s,
                m.reading.stroke_v,
                m.load_kn,
                self.rig,
                &mut self.log,
            );
            return (ControlMode::Position, r, relief);
        }
        if kp == 0 && self.protect.ticks > 0 {
            self.log.note(
                k,
                m.t_s,
                EventKind::Setup,
                self.protect.closed_note(m.load_kn),
            );
        }
        let mut r = self
            .demand
            .value(kp as f64 * self.plan.d, &m.reading, m.strain);
        if let (Some(b), Some((i, rep))) = (
            &mut self.blocks,
            self.demand.blocks.as_ref().and_then(|p| p.started),
        ) {
            b.on_start(i, rep, self.amplitude.as_mut(), k, m.t_s, &mut self.log);
        }
        if let Some(a) = &mut self.amplitude {
            r = a.command_kn(r * LOAD_KN_PER_V) / LOAD_KN_PER_V;
        }
        if let Some(p) = &self.demand.program {
            let cur = p.current().map(|(i, _)| i);
            if cur != self.last_segment {
                if let Some((i, name)) = p.current() {
                    self.log.note(
                        k,
                        m.t_s,
                        EventKind::Segment,
                        format!(
                            "segment {} `{name}` starts in {} control",
                            i + 1,
                            self.demand.mode().as_str()
                        ),
                    );
                }
                self.last_segment = cur;
            }
        }
        (self.demand.mode(), r, 0.0)
    }

    fn sample(&self, k: u64, r: f64, u: f64, m: &Measured) -> Sample {
        let [k1, k2, kr] = self.loops.gains();
        Sample {
            tick: k,
            t_s: m.t_s,
            demand_v: self.loops.demand_loop_v(r),
            model_v: self.loops.model_v(),
            load_v: m.reading.load_v,
            load_kn: m.load_kn,
            stroke_mm: m.reading.stroke_v * STROKE_MM_PER_V,
            strain: m.strain,
            command_v: u,
            gain_k1: k1,
            gain_k2: k2,
            gain_kr: kr,
        }
    }

    /// After the last tick: the action's end event, the remaining events,
    /// the rig made safe, the online results.
    fn finish(mut self) -> RunReport {
        let d = self.plan.d;
        if let Some(a) = &self.action {
            let last = self.ticks.saturating_sub(1);
            self.log.note(
                last,
                last as f64 * d,
                EventKind::Action,
                format!(
                    "{} ({}) done; hydraulics off",
                    a.cause.what(),
                    a.kind.as_str()
                ),
            );
        }
        self.log.send(self.sink);
        if self.status == Status::Completed && !self.plan.cyclic && !self.demand.finished() {
            self.reason = format!(
                "duration_s = {} reached before the program finished",
                self.plan.cap_s
            );
        }
        self.rig.make_safe();
        let mut results = self.results();
        let mut bins = Vec::new();
        if let Some(rf) = &mut self.rainflow {
            bins = rf.finish();
            rainflow::results(rf, &bins, self.proc, self.specimen, &mut results);
        }
        RunReport {
            outcome: TestOutcome {
                status: self.status,
                reason: self.reason,
                ticks: self.ticks,
                duration_s: self.ticks as f64 * d,
                results,
            },
            cycles: self.cycles.rows,
            rainflow: bins
                .iter()
                .map(|c| crate::record::RainflowBin {
                    range_kn: c.range,
                    mean_kn: c.mean,
                    count: c.count,
                })
                .collect(),
            events: self.log.into_events(),
        }
    }

    fn results(&self) -> Vec<ResultValue> {
        let r = ResultValue::new;
        let mut results = self.tracking.results();
        results.push(r("peak_load_kn", self.peak_load_kn, "kN"));
        results.push(r("max_abs_strain", self.max_strain, "1"));
        if self.plan.cyclic {
            let (c, last) = (&self.cycles, &self.cycles.last);
            results.push(r("cycles_completed", last.cycle as f64, "1"));
            results.push(r("cycles_counted_peak_valley", c.reversals.cycles(), "1"));
            if let Some(n) = self.cycles_to_failure {
                results.push(r("cycles_to_failure", n as f64, "1"));
            }
            if let Some(v) = self.stable.found {
                results.push(r("stable_found_cycle", v.cycle as f64, "1"));
                results.push(r("stable_found_amplitude_kn", v.load_amplitude_kn, "kN"));
                if v.stiffness_n_per_mm.is_finite() {
                    results.push(r(
                        "stable_found_stiffness_n_per_mm",
                        v.stiffness_n_per_mm,
                        "N/mm",
                    ));
                }
            }
            if self.plan.runout && self.status == Status::Completed {
                results.push(r("runout", 1.0, "1"));
            }
            if c.tracker.reference_n_per_mm > 0.0 {
                results.push(r(
                    "cycle_stiffness_reference_n_per_mm",
                    c.tracker.reference_n_per_mm,
                    "N/mm",
                ));
            }
            if last.stiffness_n_per_mm.is_finite() {
                results.push(r(
                    "cycle_stiffness_last_n_per_mm",
                    last.stiffness_n_per_mm,
                    "N/mm",
                ));
            }
        }
        let gains = self.loops.gains();
        for s in self.loops.main().adaptive_gains() {
            results.push(r(&format!("final_gain_{}", s.name), gains[s.index], s.unit));
        }
        if let Some(a) = &self.amplitude {
            a.results(&mut results);
        }
        if let Some(b) = &self.blocks {
            b.results(&mut results);
        }
        if let Some(k) = self.check.measured_n_per_mm {
            results.push(r("specimen_check_stiffness_n_per_mm", k, "N/mm"));
        }
        self.limits.results(&mut results);
        if self.log.dropped() > 0 {
            results.push(r("events_not_recorded", self.log.dropped() as f64, "1"));
        }
        results.extend(self.rig.results());
        results
    }
}
