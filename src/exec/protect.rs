//! Specimen protect while the grips close (`[setup]`): position control
//! that keeps the grip load inside a band, and, once the grips are closed,
//! settles the load into the band before the program starts (or says in
//! the `grips closed` event that it could not, and why).

use super::events::EventLog;
use crate::frame::ChannelScale;
use crate::procedure::Setup;
use crate::record::EventKind;
use crate::rig::Rig;
use crate::specimen::Specimen;

/// Specimen protect's valve relief, command volts per kN of load beyond the
/// band: the thesis P+I's k_p = 2 V per load volt (6.11.1), i.e. 0.4 V/kN.
pub const PROTECT_RELIEF_V_PER_KN: f64 = 0.4;

/// Longest settle after the grips have closed, s. While the grips close the
/// position demand only relieves the load beyond the band, so the load
/// lags at the band's edge plus the misfit rate times the 0.1 s relief
/// time constant (0.9 kN on al-d10 with the default 0.2 mm over 2 s). The
/// source is silent on how long a machine may settle; 2 s (the default
/// grip-closing time, twenty relief time constants) is our choice.
pub const PROTECT_SETTLE_MAX_S: f64 = 2.0;

/// How long the load must stay within the band before the program starts,
/// s: the relief time constant, so that one noisy sample is not "settled".
pub const PROTECT_IN_BAND_S: f64 = 0.1;

/// The set-up phase of a run.
#[derive(Debug)]
pub(super) struct Protect {
    setup: Setup,
    /// Length of the set-up, ticks (0: none): the grip closing, then the
    /// settle ticks added one by one while the load is outside the band.
    pub(super) ticks: u64,
    /// Ticks of the grip closing.
    close_ticks: u64,
    /// Most set-up ticks (closing plus [`PROTECT_SETTLE_MAX_S`]).
    max_ticks: u64,
    /// Consecutive ticks with |load| within the band.
    in_band: u64,
    /// Ticks within the band needed to start ([`PROTECT_IN_BAND_S`]).
    in_band_needed: u64,
    /// The load one count of the stroke converter is on this specimen, kN
    /// (its nominal stiffness times the LVDT's mm/V over its counts/V: 5 / 204.8 on esh-thesis).
    kn_per_stroke_count: f64,
    /// Position demand, stroke volts (NaN until the first set-up tick).
    r_v: f64,
    /// Stroke volts per second per kN beyond the band.
    gain: f64,
    interval_s: f64,
}

impl Protect {
    /// The set-up of `setup` (none: zero ticks) for `specimen` at interval `d`.
    /// Beyond the band, the position demand moves to relieve the load with a
    /// time constant of 0.1 s (from the specimen's stiffness), and the valve gets
    /// a proportional relief at once ([`PROTECT_RELIEF_V_PER_KN`]): position
    /// alone is too coarse (docs/guide/limits-modes-interruption.md, "How the
    /// modes run").
    /// `stroke` is the frame's stroke LVDT.
    pub(super) fn new(
        setup: Option<Setup>,
        specimen: &Specimen,
        stroke: &ChannelScale,
        d: f64,
    ) -> Protect {
        let k_spec_kn_per_stroke_v = specimen.stiffness_n_per_mm() * stroke.per_v / 1e3;
        let close_ticks = setup.map_or(0, |s| (s.grip_close_s / d).round().max(1.0) as u64);
        let settle_ticks = if setup.is_some_and(|s| s.protect) {
            (PROTECT_SETTLE_MAX_S / d).round() as u64
        } else {
            0
        };
        Protect {
            setup: setup.unwrap_or_default(),
            ticks: close_ticks,
            close_ticks,
            max_ticks: close_ticks + settle_ticks,
            in_band: 0,
            in_band_needed: (PROTECT_IN_BAND_S / d).round().max(1.0) as u64,
            kn_per_stroke_count: k_spec_kn_per_stroke_v / stroke.counts_per_v,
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
            // Closing: relieve what is beyond the band. Settling (grips
            // closed): bring the load to the band's middle, zero.
            let settling = k >= self.close_ticks;
            let error_kn = if settling { load_kn } else { excess };
            self.r_v -= self.gain * error_kn * self.interval_s;
            relief_v = -PROTECT_RELIEF_V_PER_KN * excess;
            self.in_band = if load_kn.abs() <= s.protect_kn {
                self.in_band + 1
            } else {
                0
            };
            // The last set-up tick: one more while the load has not settled
            // and the settle time is not used up.
            if k + 1 == self.ticks
                && self.in_band < self.in_band_needed
                && self.ticks < self.max_ticks
            {
                self.ticks += 1;
            }
        }
        (self.r_v, relief_v)
    }

    /// The `grips closed` event's text at the program's first tick, with
    /// the load then: within the band (and how long it settled), or outside
    /// it and why.
    pub(super) fn closed_note(&self, load_kn: f64) -> String {
        let s = self.setup;
        if !s.protect {
            return format!("grips closed; load {load_kn:.3} kN; program starts");
        }
        let settled_s = (self.ticks - self.close_ticks) as f64 * self.interval_s;
        let band = s.protect_kn;
        let count = self.kn_per_stroke_count;
        if load_kn.abs() <= band {
            format!(
                "grips closed; load {load_kn:.3} kN, within the specimen-protect band of ±{band} kN (settled {settled_s:.2} s after closing); program starts"
            )
        } else if self.in_band >= self.in_band_needed {
            format!(
                "grips closed; load {load_kn:.3} kN, OUTSIDE the specimen-protect band of ±{band} kN at the program's first tick, although it stayed within it for {PROTECT_IN_BAND_S} s up to the last set-up tick: position control moves in steps of one stroke-converter count, {count:.2} kN on this specimen; program starts"
            )
        } else {
            format!(
                "grips closed; load {load_kn:.3} kN, OUTSIDE the specimen-protect band of ±{band} kN: it did not stay within the band for {PROTECT_IN_BAND_S} s in the {settled_s:.2} s of settling allowed (one count of the stroke converter is {count:.2} kN on this specimen); program starts"
            )
        }
    }
}
