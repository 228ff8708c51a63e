//! Actions that end a test under control: a limit's action, the position
//! hold after a fracture, and the unload on Ctrl-C.

use super::modes::ModeLoops;
use crate::procedure::{ControlMode, LimitAction};
use crate::rig::Reading;

/// Why an action is running: it decides the final status.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) enum Cause {
    Limit,
    Fracture,
    Interrupt,
    Check,
    /// A failure criterion (stiffness or load-amplitude drop) with
    /// `end.on_failure = "unload"`.
    Failure,
}

impl Cause {
    /// How the end of the action is described in its event.
    pub(super) fn what(self) -> &'static str {
        match self {
            Cause::Limit => "limit action",
            Cause::Fracture => "position hold after fracture",
            Cause::Interrupt => "controlled unload",
            Cause::Check => "unload after the failed specimen check",
            Cause::Failure => "unload after the failure criterion",
        }
    }
}

/// A running limit, fracture or interrupt action (hold, ramp to zero,
/// position hold), after the program has stopped.
#[derive(Debug, Clone, Copy)]
pub(super) struct Action {
    pub(super) cause: Cause,
    pub(super) kind: LimitAction,
    pub(super) mode: ControlMode,
    /// Demand in the volts of `mode`'s channel.
    r_v: f64,
    /// Unloading rate (ramp to zero), load volts per tick.
    step_v: f64,
    /// A `hold` beyond its limit ramps its demand to this level (channel
    /// volts) at the unload rate, then holds it ([`Action::hold_within`]).
    hold_to_v: Option<f64>,
    /// The hold ends at this tick (set once a ramp reaches zero).
    hold_end: Option<u64>,
    hold_ticks: u64,
    /// Hard end whatever happens, tick.
    hard_end: u64,
}

/// How long actions hold and how fast they unload.
#[derive(Debug, Clone, Copy)]
pub(super) struct ActionTiming {
    pub(super) hold_s: f64,
    pub(super) unload_rate_kn_per_s: f64,
    pub(super) interval_s: f64,
    /// The frame's load cell, kN per volt.
    pub(super) load_kn_per_v: f64,
}

impl Action {
    /// Starts an action at tick `k`: the load and strain loops hand over to
    /// the fixed-gain P+I ([`ModeLoops::engage_safe`]) and the action's
    /// demand starts from `reading`.
    pub(super) fn start(
        loops: &mut ModeLoops,
        cause: Cause,
        kind: LimitAction,
        k: u64,
        reading: &Reading,
        timing: ActionTiming,
    ) -> Action {
        loops.engage_safe(reading);
        let d = timing.interval_s;
        let hold_ticks = (timing.hold_s / d).round() as u64;
        let mode = match kind {
            LimitAction::PositionHold => ControlMode::Position,
            LimitAction::RampToZero => ControlMode::Load,
            _ => loops.mode(),
        };
        let r_v = mode.channel_v(reading);
        let step_v = timing.unload_rate_kn_per_s / timing.load_kn_per_v * d;
        let ramp_ticks = if kind == LimitAction::RampToZero {
            (r_v.abs() / step_v).ceil() as u64
        } else {
            0
        };
        Action {
            cause,
            kind,
            mode,
            r_v,
            step_v,
            hold_to_v: None,
            hold_end: (kind != LimitAction::RampToZero).then_some(k + hold_ticks),
            hold_ticks,
            hard_end: k + ramp_ticks + hold_ticks + 1,
        }
    }

    /// A `hold` tripped by the limit of the held channel holds at that
    /// limit, `max_v` in the channel's volts, when it tripped beyond it: it
    /// unloads to the limit by a ramp at the procedure's unload rate from the
    /// load it tripped on (a step makes the fixed-gain P+I sag and come back
    /// above the limit; measured: docs/guide/limits-modes-interruption.md,
    /// "How the modes run"), and never holds above it.
    pub(super) fn hold_within(&mut self, max_v: f64) {
        if self.kind == LimitAction::Hold && self.r_v.abs() > max_v {
            self.hold_to_v = Some(max_v * self.r_v.signum());
        }
    }

    /// Demand at tick `k`, in the channel volts of `self.mode`.
    pub(super) fn demand(&mut self, k: u64) -> f64 {
        if let Some(to) = self.hold_to_v {
            if (self.r_v - to).abs() <= self.step_v {
                self.r_v = to;
                self.hold_to_v = None;
            } else {
                self.r_v -= self.step_v * (self.r_v - to).signum();
            }
        }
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

    pub(super) fn done(&self, k: u64) -> bool {
        k >= self.hard_end || self.hold_end.is_some_and(|e| k >= e)
    }
}

/// Severity order of limit actions: the most severe tripped limit acts.
pub(super) fn severity(a: LimitAction) -> u8 {
    match a {
        LimitAction::Indicate => 0,
        LimitAction::Hold => 1,
        LimitAction::RampToZero => 2,
        LimitAction::PositionHold => 3,
        LimitAction::HydraulicsOff => 4,
    }
}
