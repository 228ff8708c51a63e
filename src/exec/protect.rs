//! Specimen protect while the grips close (`[setup]`): position control
//! that keeps the grip load inside a band.

use super::events::EventLog;
use crate::procedure::Setup;
use crate::record::EventKind;
use crate::rig::{Rig, STROKE_MM_PER_V};
use crate::specimen::Specimen;

/// Specimen protect's valve relief, command volts per kN of load beyond the
/// band: the thesis P+I's k_p = 2 V per load volt (6.11.1), i.e. 0.4 V/kN.
pub const PROTECT_RELIEF_V_PER_KN: f64 = 0.4;

/// The set-up phase of a run.
#[derive(Debug)]
pub(super) struct Protect {
    setup: Setup,
    /// Length of the set-up, ticks (0: none).
    pub(super) ticks: u64,
    /// Position demand, stroke volts (NaN until the first set-up tick).
    r_v: f64,
    /// Stroke volts per second per kN beyond the band.
    gain: f64,
    interval_s: f64,
}

impl Protect {
    /// The set-up of `setup` (none: zero ticks) for `specimen` at interval `d`.
    ///
    /// Two terms act on the load beyond the band: the position demand moves
    /// to relieve it with a time constant of 0.1 s (from the specimen's
    /// nominal stiffness, kN per stroke volt), and the valve gets a
    /// proportional relief at once ([`PROTECT_RELIEF_V_PER_KN`]): the load
    /// cell resolves 0.024 kN per count, the stroke LVDT 0.024 mm, i.e.
    /// 1.2 kN on al-d10 and 3.4 kN on en24t-d10, too coarse to hold the load
    /// near zero through position alone.
    pub(super) fn new(setup: Option<Setup>, specimen: &Specimen, d: f64) -> Protect {
        let k_spec_kn_per_stroke_v = specimen.stiffness_n_per_mm() * STROKE_MM_PER_V / 1e3;
        Protect {
            setup: setup.unwrap_or_default(),
            ticks: setup.map_or(0, |s| (s.grip_close_s / d).round().max(1.0) as u64),
            r_v: f64::NAN,
            gain: 1.0 / (0.1 * k_spec_kn_per_stroke_v),
            interval_s: d,
        }
    }

    /// Set-up tick `k`: the position demand (stroke volts) and the valve
    /// relief (volts) for measured `stroke_v` and `load_kn`; closes the
    /// grips on `rig` by one tick's share of the misfit.
    pub(super) fn demand<R: Rig>(
        &mut self,
        k: u64,
        t_s: f64,
        stroke_v: f64,
        load_kn: f64,
        rig: &mut R,
        log: &mut EventLog,
    ) -> (f64, f64) {
        let s = self.setup;
        if self.r_v.is_nan() {
            self.r_v = stroke_v;
            log.note(
                k,
                t_s,
                EventKind::Setup,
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
        rig.set_grip_misfit_mm(s.grip_misfit_mm * ((k + 1) as f64 / self.ticks as f64).min(1.0));
        let mut relief_v = 0.0;
        if s.protect {
            let excess = load_kn - load_kn.clamp(-s.protect_kn, s.protect_kn);
            self.r_v -= self.gain * excess * self.interval_s;
            relief_v = -PROTECT_RELIEF_V_PER_KN * excess;
        }
        (self.r_v, relief_v)
    }
}
