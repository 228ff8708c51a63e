//! Tracking error e = x_m - y, accumulated online as the loop runs so the
//! figures hold for per-cycle records too.

use crate::record::ResultValue;
use crate::results as res;

/// Online tracking statistics of e = x_m - y, in the load loop's units
/// (`frame::Tuning::load_unit_kn`; load volts on esh-thesis, as the thesis's
/// ISE in V^2 s).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct TrackingStats {
    sum_sq_v2: f64,
    max_abs_v: f64,
    n: u64,
    interval_s: f64,
    /// kN per loop unit.
    kn_per_unit: f64,
    /// The controller's command limit, V (0: not counted), and the ticks
    /// whose command reached it.
    command_limit_v: f64,
    at_limit: u64,
}

impl TrackingStats {
    /// Statistics for a loop at `interval_s` whose unit is `kn_per_unit`.
    pub fn new(interval_s: f64, kn_per_unit: f64) -> TrackingStats {
        TrackingStats {
            interval_s,
            kn_per_unit,
            ..Default::default()
        }
    }

    /// Also counts the ticks whose valve command reaches `limit_v` (within
    /// 0.1 %, as the amplitude loop judges saturation).
    pub fn with_command_limit(self, limit_v: f64) -> TrackingStats {
        TrackingStats {
            command_limit_v: limit_v,
            ..self
        }
    }

    /// Adds one tick's error x_m(k) - y(k), volts.
    #[inline]
    pub fn add(&mut self, e_v: f64) {
        self.sum_sq_v2 += e_v * e_v;
        self.max_abs_v = self.max_abs_v.max(e_v.abs());
        self.n += 1;
    }

    /// Adds the command u(k) of the tick just added, volts.
    #[inline]
    pub fn add_command(&mut self, u_v: f64) {
        if self.command_limit_v > 0.0 && u_v.abs() >= 0.999 * self.command_limit_v {
            self.at_limit += 1;
        }
    }

    /// Share of the counted ticks whose command was at its limit, percent.
    pub fn at_limit_pct(&self) -> f64 {
        if self.n == 0 {
            0.0
        } else {
            100.0 * self.at_limit as f64 / self.n as f64
        }
    }

    /// ISE = sum e(k)^2 D (rectangle rule of the integral of (x_m - y)^2 dt), V^2 s.
    pub fn ise_v2s(&self) -> f64 {
        self.sum_sq_v2 * self.interval_s
    }

    /// RMS error, kN.
    pub fn rms_kn(&self) -> f64 {
        if self.n == 0 {
            0.0
        } else {
            (self.sum_sq_v2 / self.n as f64).sqrt() * self.kn_per_unit
        }
    }

    /// Results named with their units.
    pub fn results(&self) -> Vec<ResultValue> {
        let r = ResultValue::of;
        vec![
            r(&res::ISE, self.ise_v2s()),
            r(
                &res::ISE_KN,
                self.ise_v2s() * self.kn_per_unit * self.kn_per_unit,
            ),
            r(&res::RMS_ERROR, self.rms_kn()),
            r(&res::MAX_ABS_ERROR, self.max_abs_v * self.kn_per_unit),
            r(&res::COMMAND_AT_LIMIT, self.at_limit_pct()),
        ]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ise_rms_max() {
        let mut t = TrackingStats::new(0.5, 5.0);
        for e in [1.0, -2.0, 0.0, 1.0] {
            t.add(e);
        }
        assert!((t.ise_v2s() - 3.0).abs() < 1e-12);
        assert!((t.rms_kn() - (6.0f64 / 4.0).sqrt() * 5.0).abs() < 1e-12);
        let r = t.results();
        assert_eq!(r[0].name, "ise_v2s");
        assert!((r[1].value - 75.0).abs() < 1e-9);
        assert!((r[3].value - 10.0).abs() < 1e-12);
    }
}

/// Counts cycles of a signal by peak and valley detection: a reversal is
/// recorded when the signal has moved back from its running extreme by more
/// than `hysteresis`; two reversals make a cycle. Online and allocation-free.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReversalCounter {
    hysteresis: f64,
    extreme: f64,
    rising: Option<bool>,
    start: Option<f64>,
    reversals: u64,
}

impl ReversalCounter {
    /// A counter ignoring excursions smaller than `hysteresis` (same unit as the signal).
    pub fn new(hysteresis: f64) -> ReversalCounter {
        ReversalCounter {
            hysteresis,
            extreme: 0.0,
            rising: None,
            start: None,
            reversals: 0,
        }
    }

    /// Adds one sample.
    #[inline]
    pub fn add(&mut self, v: f64) {
        match self.rising {
            None => {
                let s = *self.start.get_or_insert(v);
                if (v - s).abs() > self.hysteresis {
                    self.rising = Some(v > s);
                    self.extreme = v;
                }
            }
            Some(true) => {
                if v > self.extreme {
                    self.extreme = v;
                } else if v < self.extreme - self.hysteresis {
                    self.reversals += 1;
                    self.rising = Some(false);
                    self.extreme = v;
                }
            }
            Some(false) => {
                if v < self.extreme {
                    self.extreme = v;
                } else if v > self.extreme + self.hysteresis {
                    self.reversals += 1;
                    self.rising = Some(true);
                    self.extreme = v;
                }
            }
        }
    }

    /// Full cycles: reversals / 2.
    pub fn cycles(&self) -> f64 {
        self.reversals as f64 / 2.0
    }
}

#[cfg(test)]
mod reversal_tests {
    use super::*;

    #[test]
    fn counts_sine_cycles_and_ignores_noise() {
        let mut c = ReversalCounter::new(0.1);
        for k in 0..10_000 {
            let t = k as f64 / 1000.0;
            // 5 cycles of a unit sine plus a small fast wiggle below the hysteresis.
            let v = (std::f64::consts::TAU * 0.5 * t).sin()
                + 0.03 * (std::f64::consts::TAU * 40.0 * t).sin();
            c.add(v);
        }
        assert_eq!(c.cycles(), 5.0, "{c:?}");
        assert_eq!(c.cycles(), 5.0);
    }
}
