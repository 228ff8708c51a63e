//! Failure detection during the program: a fracture (the load collapses
//! while the demand asks for it) and the fatigue end on a stiffness drop.

use crate::procedure::{ControlMode, EndCriteria};
use crate::record::CycleRow;

/// What the fracture criteria need to remember between ticks.
#[derive(Debug, Default)]
pub(super) struct FractureDetector {
    prev_load_kn: f64,
    prev_r_v: f64,
    /// A one-tick collapse seen at (time, load before it), awaiting confirmation.
    drop_armed: Option<(f64, f64)>,
    /// How long the load has been below its fraction of the peak, s.
    low_load_s: f64,
    /// Largest |demand| in the current mode's channel volts.
    peak_r_mode_v: f64,
}

/// One tick as the fracture criteria see it.
#[derive(Debug, Clone, Copy)]
pub(super) struct FractureInput {
    pub(super) mode: ControlMode,
    /// Demand in the mode's channel volts.
    pub(super) r_v: f64,
    pub(super) load_kn: f64,
    /// Largest |load| of the test so far, kN.
    pub(super) peak_load_kn: f64,
    /// The program's peak demand, load volts.
    pub(super) demand_peak_v: f64,
    /// Load volts per kN (the frame's load cell).
    pub(super) load_v_per_kn: f64,
    pub(super) t_s: f64,
    pub(super) interval_s: f64,
}

impl FractureDetector {
    /// A mode switch: the demand's peak is measured afresh in the new channel.
    pub(super) fn mode_switched(&mut self) {
        self.peak_r_mode_v = 0.0;
    }

    /// Every tick, before [`FractureDetector::check`]: the demand's peak.
    pub(super) fn track_demand(&mut self, r_v: f64) {
        self.peak_r_mode_v = self.peak_r_mode_v.max(r_v.abs());
    }

    /// Every tick, after any check: the values the next tick compares with.
    pub(super) fn remember(&mut self, load_kn: f64, r_v: f64) {
        self.prev_load_kn = load_kn;
        self.prev_r_v = r_v;
    }

    /// The fracture criteria of `e` on this tick (call during the program
    /// only): the load falls by more than `fracture_drop_fraction` in one
    /// tick and stays down for `fracture_confirm_s`, or stays below
    /// `fracture_load_fraction` of the peak for `fracture_confirm_s` while
    /// the demand asks for load. Returns the description of a fracture.
    #[inline]
    pub(super) fn check(&mut self, e: &EndCriteria, x: FractureInput) -> Option<String> {
        let confirm_s = e.fracture_confirm_s;
        let (r, load_kn, t_s) = (x.r_v, x.load_kn, x.t_s);
        let prev_load_kn = self.prev_load_kn;
        let mut fracture: Option<String> = None;
        let s = prev_load_kn.signum();
        let demand_holds = if x.mode == ControlMode::Load {
            r.signum() == s && (r - self.prev_r_v) * s >= -1e-12
        } else {
            (r - self.prev_r_v) * r.signum() >= -1e-12
        };
        // A one-tick collapse arms the criterion; the load must then stay
        // collapsed for fracture_confirm_s (sampled ringing of the
        // resonance, or a chattering loop, passes through zero too).
        if let Some((t_drop, pre_kn)) = self.drop_armed {
            if load_kn.abs() >= (1.0 - e.fracture_drop_fraction) * pre_kn.abs() {
                self.drop_armed = None;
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
            self.drop_armed = Some((t_s, prev_load_kn));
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
        let asks = if x.mode == ControlMode::Load {
            r.abs() > 0.5 * x.demand_peak_v.max(x.peak_load_kn * x.load_v_per_kn)
        } else {
            r.abs() >= 0.5 * self.peak_r_mode_v && r != 0.0
        };
        if x.peak_load_kn >= e.fracture_min_peak_kn
            && load_kn.abs() < e.fracture_load_fraction * x.peak_load_kn
            && asks
        {
            self.low_load_s += x.interval_s;
            if self.low_load_s >= confirm_s && fracture.is_none() {
                fracture = Some(format!(
                    "fracture: load {:.3} kN below {:.0} % of the peak {:.3} kN for {:.3} s at t = {:.3} s",
                    load_kn,
                    e.fracture_load_fraction * 100.0,
                    x.peak_load_kn,
                    self.low_load_s,
                    t_s
                ));
            }
        } else {
            self.low_load_s = 0.0;
        }
        fracture
    }
}

/// The fatigue end: the cycle just closed has a stiffness more than
/// `stiffness_drop_fraction` below the reference (the largest of cycles
/// 1-10, [`super::cycles::CycleTracker`]). Returns the description.
pub(super) fn stiffness_failure(
    e: &EndCriteria,
    last: &CycleRow,
    reference_n_per_mm: f64,
) -> Option<String> {
    let drop = e.stiffness_drop_fraction?;
    let kc = last.stiffness_n_per_mm;
    (last.cycle > 10 && reference_n_per_mm > 0.0 && kc < (1.0 - drop) * reference_n_per_mm).then(
        || {
            format!(
                "failure: cycle {} stiffness {:.0} N/mm is {:.1} % below the reference {:.0} N/mm (criterion {:.0} %)",
                last.cycle,
                kc,
                (1.0 - kc / reference_n_per_mm) * 100.0,
                reference_n_per_mm,
                drop * 100.0
            )
        },
    )
}
