//! The stops that do not come from the program: an operator's signal
//! (the first unloads under control, a second stops now) and a recorder
//! that cannot write any more. Methods of the executive, in their own file.

use std::sync::atomic::{AtomicBool, Ordering};

use super::action::{self, Cause};
use super::{Executive, Flow, Measured, interrupt};
use crate::procedure::LimitAction;
use crate::record::{EventKind, SampleSink, Status};
use crate::rig::Rig;

impl<R: Rig, S: SampleSink> Executive<'_, '_, R, S> {
    /// Checks the stop flag and the recorder at tick `k` (two atomic loads
    /// when nothing happens); returns the flow when the loop ends at once.
    pub(super) fn stops(&mut self, k: u64, m: &Measured, stop: &AtomicBool) -> Option<Flow> {
        if stop.load(Ordering::Relaxed) {
            let n = interrupt::signals_received();
            match self.signals_at_stop {
                None => {
                    self.signals_at_stop = Some(n);
                    if self.action.is_none() {
                        self.interrupt(k, m);
                    }
                }
                Some(first) if n > first => {
                    if let Some(flow) = self.stop_now(k, m) {
                        return Some(flow);
                    }
                }
                Some(_) => {}
            }
        }
        if self.action.is_none() && self.sink.failed() {
            self.recorder_failed(k, m);
        }
        None
    }

    /// The first stop (SIGINT, SIGTERM, SIGHUP or a stop request): a
    /// controlled unload to zero load, then `interrupted`.
    fn interrupt(&mut self, k: u64, m: &Measured) {
        self.retain.flush(self.sink);
        self.status = Status::Interrupted;
        self.reason = format!(
            "interrupted by {} at t = {:.3} s; controlled unload to zero load at {} kN/s, hydraulics off",
            interrupt::last_signal_name(),
            m.t_s,
            self.proc.limits.unload_rate_kn_per_s
        );
        self.log
            .note(k, m.t_s, EventKind::Interrupt, self.reason.clone());
        self.start_action(
            Cause::Interrupt,
            LimitAction::RampToZero,
            k,
            m,
            self.proc.limits.hold_s,
        );
    }

    /// A second signal while the test is already ending: stop now. The
    /// valve goes to zero; then the procedure's most severe limit action
    /// decides: `position-hold` holds the stroke for `limits.hold_s`,
    /// anything else ends at once with the hydraulics off. Returns the
    /// flow when the loop ends at once.
    fn stop_now(&mut self, k: u64, m: &Measured) -> Option<Flow> {
        let worst = self
            .proc
            .limits
            .actions()
            .max_by_key(|a| action::severity(*a))
            .unwrap_or(LimitAction::HydraulicsOff);
        let hold = worst == LimitAction::PositionHold
            && self
                .action
                .is_none_or(|a| a.kind != LimitAction::PositionHold);
        let then = if hold {
            format!(
                "position hold for {} s, then hydraulics off",
                self.proc.limits.hold_s
            )
        } else {
            "hydraulics off".to_string()
        };
        let note = format!(
            "stop now: second signal ({}) at t = {:.3} s; valve to zero, {then}",
            interrupt::last_signal_name(),
            m.t_s
        );
        self.signals_at_stop = Some(interrupt::signals_received());
        if self.status == Status::Completed {
            self.status = Status::Interrupted;
        }
        self.reason = if self.reason.is_empty() {
            note.clone()
        } else {
            format!("{}; {note}", self.reason)
        };
        self.log.note(k, m.t_s, EventKind::Interrupt, note);
        if hold {
            self.start_action(
                Cause::Interrupt,
                LimitAction::PositionHold,
                k,
                m,
                self.proc.limits.hold_s,
            );
            None
        } else {
            self.action = None;
            Some(Flow::Stop)
        }
    }

    /// The recorder cannot store any more: a controlled unload to zero load
    /// (the limit-action path), then `aborted`. The session puts the
    /// recorder's error (which names the database) in front of the reason.
    fn recorder_failed(&mut self, k: u64, m: &Measured) {
        self.status = Status::Aborted;
        self.reason = format!(
            "the recorder could not write to the database at t = {:.3} s; controlled unload to zero load at {} kN/s, hydraulics off",
            m.t_s, self.proc.limits.unload_rate_kn_per_s
        );
        self.log
            .note(k, m.t_s, EventKind::Action, self.reason.clone());
        self.start_action(
            Cause::Limit,
            LimitAction::RampToZero,
            k,
            m,
            self.proc.limits.hold_s,
        );
    }
}
