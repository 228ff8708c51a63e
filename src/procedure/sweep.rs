//! The swept-sine demand of an identification test (`waveform = "sweep"`,
//! `[sweep]`): the thesis identified the ESH machine from "a swept
//! sinusoid input signal" under proportional load control (6.9). It owns
//! the sweep's settings, their validation and the phase of the sweep.
//!
//! The thesis gives neither the band nor the sweep law for the ESH machine
//! (for the actuator rig, 5.5.1: 1 to 12 Hz). A logarithmic (exponential)
//! sweep is the default: it spends equal time per octave, so the low band
//! around the slow pole (3.7 Hz for al-d10) is excited as long as the high
//! band near the fast one (13.8 Hz).

use std::f64::consts::TAU;

use serde::{Deserialize, Serialize};

/// How the frequency moves from `start_hz` to `end_hz`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum SweepLaw {
    /// f(t) = f0 (f1/f0)^(t/T): equal time per octave (default).
    #[default]
    Log,
    /// f(t) = f0 + (f1 - f0) t/T.
    Linear,
}

/// The `[sweep]` table of `waveform = "sweep"`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SweepSettings {
    /// Frequency at t = 0, Hz.
    pub start_hz: f64,
    /// Frequency at the end of the sweep, Hz (below the Nyquist frequency 1/(2 D)).
    pub end_hz: f64,
    /// Length of the sweep, s; the test ends when it is done.
    pub sweep_s: f64,
    /// Sweep law. Default `log`.
    #[serde(default)]
    pub law: SweepLaw,
}

impl SweepSettings {
    /// Phase of the sweep at `t_s`, in cycles (the integral of f(t)).
    #[inline]
    pub fn phase_cycles(&self, t_s: f64) -> f64 {
        let (f0, f1, tt) = (self.start_hz, self.end_hz, self.sweep_s);
        match self.law {
            SweepLaw::Linear => f0 * t_s + 0.5 * (f1 - f0) / tt * t_s * t_s,
            SweepLaw::Log => {
                let l = (f1 / f0).ln();
                if l.abs() < 1e-12 {
                    f0 * t_s
                } else {
                    f0 * tt / l * ((t_s / tt * l).exp() - 1.0)
                }
            }
        }
    }

    /// The sweep's unit value sin(2 pi phase(t)) at `t_s`.
    #[inline]
    pub fn unit_value(&self, t_s: f64) -> f64 {
        (TAU * self.phase_cycles(t_s)).sin()
    }
}

impl SweepSettings {
    /// Checks the band (positive, rising, below the Nyquist frequency of
    /// `interval_s`) and the length (at least 10 intervals); an error is
    /// the field under `[sweep]` and what is allowed.
    pub(super) fn check(&self, interval_s: f64) -> Result<(), (&'static str, String)> {
        for (f, v) in [
            ("sweep.start_hz", self.start_hz),
            ("sweep.end_hz", self.end_hz),
            ("sweep.sweep_s", self.sweep_s),
        ] {
            if !(v > 0.0 && v.is_finite()) {
                return Err((f, format!("must be a positive number, got {v}")));
            }
        }
        if self.end_hz <= self.start_hz {
            return Err((
                "sweep.end_hz",
                format!(
                    "must be above sweep.start_hz = {}, got {}",
                    self.start_hz, self.end_hz
                ),
            ));
        }
        let nyquist_hz = 0.5 / interval_s;
        if self.end_hz >= nyquist_hz {
            return Err((
                "sweep.end_hz",
                format!(
                    "must be below the Nyquist frequency 1/(2 interval_s) = {nyquist_hz} Hz, got {}",
                    self.end_hz
                ),
            ));
        }
        if self.sweep_s < 10.0 * interval_s {
            return Err((
                "sweep.sweep_s",
                format!(
                    "must last at least 10 control intervals ({} s), got {}",
                    10.0 * interval_s,
                    self.sweep_s
                ),
            ));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn log_sweep_frequency_is_the_phase_derivative() {
        let s = SweepSettings {
            start_hz: 0.2,
            end_hz: 12.0,
            sweep_s: 30.0,
            law: SweepLaw::Log,
        };
        let h = 1e-6;
        let f = |t: f64| (s.phase_cycles(t + h) - s.phase_cycles(t - h)) / (2.0 * h);
        assert!((f(h) - 0.2).abs() < 1e-4);
        assert!((f(15.0) - (0.2f64 * 12.0).sqrt()).abs() < 1e-4);
        assert!((f(30.0 - h) - 12.0).abs() < 1e-3);
        let lin = SweepSettings {
            law: SweepLaw::Linear,
            ..s
        };
        let fl = |t: f64| (lin.phase_cycles(t + h) - lin.phase_cycles(t - h)) / (2.0 * h);
        assert!((fl(15.0) - 6.1).abs() < 1e-4);
        assert_eq!(s.unit_value(0.0), 0.0);
    }
}
