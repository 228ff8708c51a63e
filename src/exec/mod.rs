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
//! Turning a request into a stored record is the `session`'s, above this.

mod action;
mod amplitude;
mod blocks;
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
mod stable;
mod stops;

use std::sync::atomic::AtomicBool;
use std::time::{Duration, Instant};

use crate::analysis::TrackingStats;
use crate::control::{AnyController, Controller, ControllerKind};
use crate::procedure::{ControlMode, Demand, LimitAction, RunPlan, TestSpec, WaveShape};
use crate::record::{CycleRow, Event, EventKind, ResultValue, Sample, Status, TestOutcome};
use crate::results as res;
use crate::rig::{Reading, Rig};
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

pub use events::MAX_EVENTS;
pub use interrupt::{install_signal_handlers, last_signal_name, note_signal, signals_received};
pub use protect::PROTECT_RELIEF_V_PER_KN;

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
    /// Strain per extensometer volt (the frame's mm per volt over the
    /// gauge length), taken once: a division every tick sat on the tick's
    /// critical path.
    strain_per_v: f64,
    rig: &'a mut R,
    sink: &'a mut S,
    proc: &'a TestSpec,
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
/// controlled unload, after which the test is `interrupted`. Phases: the
/// specimen protect (`[setup]`), the program, and the action a limit, a
/// fracture or Ctrl-C asks for. Each tick runs the stages in order: read,
/// demand, control, record, limits, fracture, stiffness-drop end, apply.
/// More: docs/guide/limits-modes-interruption.md, "How the modes run".
#[allow(clippy::too_many_arguments)]
pub fn run_test<R: Rig, S: SampleSink>(
    rig: &mut R,
    controller: &mut AnyController,
    proc: &TestSpec,
    demand: Demand,
    specimen: &Specimen,
    sink: &mut S,
    stop: &AtomicBool,
    opts: &RunOptions,
) -> RunReport {
    let plan = RunPlan::new(proc, &demand);
    let protect = Protect::new(proc.setup, specimen, &proc.scales.stroke, plan.d);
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
        &proc.scales.strain,
        proc.scales.load.to_unit(demand.peak_v),
        plan.cyclic,
        proc.end.stiffness_check_pct,
    );
    let mut ex = Executive {
        strain_per_v: proc.scales.strain.per_v / specimen.gauge_length_mm,
        check,
        loops: ModeLoops::new(controller, proc, specimen, start_mode),
        cycles: CycleBook::new(plan.planned_cycles, plan.d, plan.gate_kn),
        blocks: demand.blocks().map(BlockBook::new),
        rainflow: rainflow::counter(proc),
        tracking: TrackingStats::new(plan.d, proc.scales.load_unit_kn)
            .with_command_limit(command_limit_v(proc, kind)),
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
fn command_limit_v(proc: &TestSpec, kind: ControllerKind) -> f64 {
    match kind {
        ControllerKind::Pi => proc.pi.command_limit_v,
        ControllerKind::Mcs => proc.mcs.command_limit_v,
        ControllerKind::Pdfb => proc.pdfb.command_limit_v,
    }
}

/// The outer amplitude loop of `proc`, if `[amplitude_control]` is on and
/// the demand is a cyclic load demand; its valve limit is `kind`'s.
fn amplitude_loop(proc: &TestSpec, demand: &Demand, kind: ControllerKind) -> Option<AmplitudeLoop> {
    let load = proc.scales.load;
    let (amp_v, mean_v) = match &demand.shape {
        &WaveShape::Cyclic { amp_v, mean_v, .. } => (amp_v, mean_v),
        WaveShape::Blocks(b) => {
            let p = b.plans.first()?;
            (load.to_v(p.amp_kn), load.to_v(p.mean_kn))
        }
        _ => return None,
    };
    let limit_v = command_limit_v(proc, kind);
    (proc.amplitude_control.enabled && demand.mode() == ControlMode::Load).then(|| {
        AmplitudeLoop::new(
            proc.amplitude_control,
            load.to_unit(amp_v),
            load.to_unit(mean_v),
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
            load_kn_per_v: self.proc.scales.load.per_v,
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
            load_kn: self.proc.scales.load.to_unit(reading.load_v),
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
                self.proc.scales.load.to_unit(r),
                m.spec_ext_mm,
                self.loops.error_v(),
            );
        if cycle_closed {
            self.sink.cycle(&self.cycles.last);
            if let (Some(b), Some(c)) = (
                &mut self.blocks,
                self.demand.blocks().and_then(|p| p.closed),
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
            if let Some(reason) = self.proc.program.done_reason() {
                self.reason = reason;
            }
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
            self.demand.blocks().and_then(|p| p.started),
        ) {
            b.on_start(i, rep, self.amplitude.as_mut(), k, m.t_s, &mut self.log);
        }
        if let Some(a) = &mut self.amplitude {
            let load = self.proc.scales.load;
            r = load.to_v(a.command_kn(load.to_unit(r)));
        }
        if let Some(p) = self.demand.segments() {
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
            stroke_mm: self.proc.scales.stroke.to_unit(m.reading.stroke_v),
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
        let r = ResultValue::of;
        let mut results = self.tracking.results();
        results.push(r(&res::PEAK_LOAD, self.peak_load_kn));
        results.push(r(&res::MAX_ABS_STRAIN, self.max_strain));
        if self.plan.cyclic {
            let (c, last) = (&self.cycles, &self.cycles.last);
            results.push(r(&res::CYCLES_COMPLETED, last.cycle as f64));
            results.push(r(&res::CYCLES_COUNTED_PEAK_VALLEY, c.reversals.cycles()));
            if let Some(n) = self.cycles_to_failure {
                results.push(r(&res::CYCLES_TO_FAILURE, n as f64));
            }
            if let Some(v) = self.stable.found {
                results.push(r(&res::STABLE_FOUND_CYCLE, v.cycle as f64));
                results.push(r(&res::STABLE_FOUND_AMPLITUDE, v.load_amplitude_kn));
                if v.stiffness_n_per_mm.is_finite() {
                    results.push(r(&res::STABLE_FOUND_STIFFNESS, v.stiffness_n_per_mm));
                }
            }
            if self.plan.runout && self.status == Status::Completed {
                results.push(r(&res::RUNOUT, 1.0));
            }
            if c.tracker.reference_n_per_mm > 0.0 {
                results.push(r(
                    &res::CYCLE_STIFFNESS_REFERENCE,
                    c.tracker.reference_n_per_mm,
                ));
            }
            if last.stiffness_n_per_mm.is_finite() {
                results.push(r(&res::CYCLE_STIFFNESS_LAST, last.stiffness_n_per_mm));
            }
        }
        let gains = self.loops.gains();
        for s in self.loops.main().adaptive_gains() {
            results.push(res::FINAL_GAIN.of_unit(s.name, gains[s.index], s.unit));
        }
        if let Some(a) = &self.amplitude {
            a.results(&mut results);
        }
        if let Some(b) = &self.blocks {
            b.results(&mut results);
        }
        if let Some(k) = self.check.measured_n_per_mm {
            results.push(r(&res::SPECIMEN_CHECK_STIFFNESS, k));
        }
        self.limits.results(&mut results);
        if self.log.dropped() > 0 {
            results.push(r(&res::EVENTS_NOT_RECORDED, self.log.dropped() as f64));
        }
        results.extend(self.rig.results());
        results
    }
}
