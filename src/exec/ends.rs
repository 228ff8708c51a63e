//! The end stages of a tick, methods of the executive in their own file:
//! the limit monitor's action, the fracture detector, the per-cycle failure
//! ends (the stiffness drop from the reference, the stable cycle and the
//! drops from it, `exec::stable`), with `end.on_failure` deciding how a
//! failure ends (a controlled unload by default), and the specimen check.

use super::action::Cause;
use super::check::CheckFailure;
use super::fracture::{self, FractureInput};
use super::{Executive, Measured};
use crate::procedure::{ControlMode, FailureAction, FractureAction, LimitAction, Trip};
use crate::record::{EventKind, Sample, SampleSink, Status};
use crate::rig::Rig;

impl<R: Rig, S: SampleSink> Executive<'_, '_, R, S> {
    /// The end stages of a tick, in order: the limit monitor, the fracture
    /// detector, the stiffness-drop end. A stage that ends the program makes
    /// sure the tick's sample is recorded (per-cycle recording keeps it too).
    /// Returns true when the test ends at once.
    #[allow(clippy::too_many_arguments)]
    pub(super) fn end_checks(
        &mut self,
        k: u64,
        in_program: bool,
        cycle_closed: bool,
        mode: ControlMode,
        r: f64,
        m: &Measured,
        sample: &Sample,
        recorded: &mut bool,
    ) -> bool {
        let err_kn = self.loops.error_v() * self.proc.scales.load_unit_kn;
        let worst = self
            .limits
            .check(&self.proc.limits, sample, err_kn, &mut self.log);
        if let Some(t) = worst
            && self.limit_acts(t, k, m, sample, recorded)
        {
            return true;
        }
        let e = &self.proc.end;
        if in_program && self.action.is_none() {
            let input = FractureInput {
                mode,
                r_v: r,
                load_kn: m.load_kn,
                peak_load_kn: self.peak_load_kn,
                demand_peak_v: self.demand.peak_v,
                load_v_per_kn: 1.0 / self.proc.scales.load.per_v,
                t_s: m.t_s,
                interval_s: self.plan.d,
            };
            if let Some(msg) = self.fracture.check(e, input) {
                self.keep(sample, recorded);
                self.failed();
                self.status = Status::Fractured;
                let hold = e.on_fracture == FractureAction::PositionHold;
                self.reason = if hold {
                    format!(
                        "{msg}; switched to position control and held {} s, then hydraulics off",
                        e.fracture_hold_s
                    )
                } else {
                    format!("{msg}; valve to zero, hydraulics off")
                };
                self.log
                    .note(k, m.t_s, EventKind::Fracture, self.reason.clone());
                if !hold {
                    return true;
                }
                self.start_action(
                    Cause::Fracture,
                    LimitAction::PositionHold,
                    k,
                    m,
                    e.fracture_hold_s,
                );
            }
        }
        if cycle_closed
            && in_program
            && self.action.is_none()
            && let Some(msg) = self.cycle_failure(k, m)
            && self.failure_acts(msg, k, m, sample, recorded)
        {
            return true;
        }
        if in_program && self.action.is_none() {
            let failed = if cycle_closed {
                self.check
                    .on_cycle(self.cycles.last.cycle)
                    .map(|f| (f, format!("at cycle {}", self.cycles.last.cycle)))
            } else {
                self.check
                    .on_ramp_tick(m.load_kn, m.strain)
                    .map(|f| (f, format!("at {:.2} kN", m.load_kn)))
            };
            if let Some((f, when)) = failed {
                self.specimen_check_failed(f, &when, k, m, sample, recorded);
            }
        }
        false
    }

    /// The specimen check failed: the test ends `aborted` with the reason,
    /// the load ramped to zero under the fixed-gain loop.
    fn specimen_check_failed(
        &mut self,
        f: CheckFailure,
        when: &str,
        k: u64,
        m: &Measured,
        sample: &Sample,
        recorded: &mut bool,
    ) {
        self.keep(sample, recorded);
        let l = &self.proc.limits;
        self.status = Status::Aborted;
        self.reason = format!(
            "{}; load ramped to zero at {} kN/s and held {} s, then hydraulics off",
            f.describe(&self.specimen.name, when),
            l.unload_rate_kn_per_s,
            l.hold_s
        );
        self.log
            .note(k, m.t_s, EventKind::Check, self.reason.clone());
        let hold_s = l.hold_s;
        self.start_action(Cause::Check, LimitAction::RampToZero, k, m, hold_s);
    }

    /// A failure ends the program: the ring is written out and the
    /// complete cycles are kept as `cycles_to_failure`.
    pub(super) fn failed(&mut self) {
        self.retain.flush(self.sink);
        if self.plan.cyclic {
            self.cycles_to_failure = Some(self.cycles.last.cycle);
        }
    }

    /// Pushes the tick's sample if per-cycle recording skipped it.
    fn keep(&mut self, sample: &Sample, recorded: &mut bool) {
        if !*recorded {
            self.sink.push(sample);
            *recorded = true;
        }
        self.retain.flush(self.sink);
    }

    /// The most severe tripped limit `t` acts (the first action wins; an
    /// `indicate` only notes). Returns true when the test ends at once.
    fn limit_acts(
        &mut self,
        t: Trip,
        k: u64,
        m: &Measured,
        sample: &Sample,
        recorded: &mut bool,
    ) -> bool {
        let describe = |what: &str| {
            format!(
                "limit {} tripped: {} at t = {:.3} s; {what}",
                t.limit,
                t.comparison(),
                m.t_s
            )
        };
        let l = &self.proc.limits;
        match t.action {
            LimitAction::Indicate => false,
            LimitAction::HydraulicsOff => {
                self.keep(sample, recorded);
                if self.status == Status::Fractured && self.action.is_some() {
                    // A limit trips while a failed or broken specimen is
                    // being unloaded or held: the failure stands, the
                    // hydraulics go off.
                    self.reason = format!(
                        "{}; then {}",
                        self.reason,
                        describe("valve to zero, hydraulics off")
                    );
                } else {
                    self.status = Status::Limit;
                    self.reason = describe("valve to zero, hydraulics off");
                }
                true
            }
            kind if self.action.is_none() => {
                self.keep(sample, recorded);
                self.status = Status::Limit;
                self.reason = describe(&match kind {
                    LimitAction::Hold if self.holds_at_limit(&t) => format!(
                        "held in load control at the limit {} kN (reached at {} kN/s) for {} s, then hydraulics off",
                        t.threshold, l.unload_rate_kn_per_s, l.hold_s
                    ),
                    LimitAction::Hold => format!(
                        "held in {} control for {} s, then hydraulics off",
                        self.loops.mode().as_str(),
                        l.hold_s
                    ),
                    LimitAction::RampToZero => format!(
                        "load ramped to zero at {} kN/s and held {} s, then hydraulics off",
                        l.unload_rate_kn_per_s, l.hold_s
                    ),
                    _ => format!(
                        "switched to position control and held {} s, then hydraulics off",
                        l.hold_s
                    ),
                });
                self.log
                    .note(k, m.t_s, EventKind::Action, self.reason.clone());
                let at_limit = self.holds_at_limit(&t);
                self.start_action(Cause::Limit, kind, k, m, l.hold_s);
                if let (true, Some(a)) = (at_limit, &mut self.action) {
                    a.hold_within(self.proc.scales.load.to_v(t.threshold));
                }
                false
            }
            _ => false,
        }
    }

    /// Whether a `hold` for the trip `t` holds at the limit: a load limit
    /// tripped in load control (the hold then holds the load at the limit,
    /// not at the overshoot it tripped on). A hold of another channel, or in
    /// another mode, holds the active channel where it tripped.
    fn holds_at_limit(&self, t: &Trip) -> bool {
        t.action == LimitAction::Hold
            && t.limit == "load_kn"
            && self.loops.mode() == ControlMode::Load
    }

    /// The cycle just closed (in the program): notes the stable cycle when
    /// it is found, and returns the description of a failure end: the
    /// stiffness drop from the reference (`end.stiffness_drop_fraction`),
    /// or a drop from the stable cycle's load amplitude or stiffness.
    fn cycle_failure(&mut self, k: u64, m: &Measured) -> Option<String> {
        let last = self.cycles.last;
        let ramped = self.amplitude.as_ref().is_none_or(|a| a.ramped());
        if ramped && let Some(v) = self.stable.on_cycle(&last) {
            let note = self.stable.describe(&v, &self.proc.end);
            self.log.note(k, m.t_s, EventKind::Stable, note);
        }
        fracture::stiffness_failure(
            &self.proc.end,
            &last,
            self.cycles.tracker.reference_n_per_mm,
        )
        .or_else(|| self.stable.drop_end(&last))
    }

    /// A failure end `msg` acts by `end.on_failure`: the status is
    /// `fractured`, the ring is written out, and either the load is ramped
    /// to zero under control (`unload`) or the test ends at once
    /// (`hydraulics-off`, returns true).
    fn failure_acts(
        &mut self,
        msg: String,
        k: u64,
        m: &Measured,
        sample: &Sample,
        recorded: &mut bool,
    ) -> bool {
        self.keep(sample, recorded);
        self.failed();
        self.status = Status::Fractured;
        let l = &self.proc.limits;
        let unload = self.proc.end.on_failure == FailureAction::Unload;
        self.reason = if unload {
            format!(
                "{msg}; load ramped to zero at {} kN/s and held {} s, then hydraulics off",
                l.unload_rate_kn_per_s, l.hold_s
            )
        } else {
            format!("{msg}; valve to zero, hydraulics off")
        };
        let hold_s = l.hold_s;
        self.log
            .note(k, m.t_s, EventKind::Fracture, self.reason.clone());
        if !unload {
            return true;
        }
        self.start_action(Cause::Failure, LimitAction::RampToZero, k, m, hold_s);
        false
    }
}
