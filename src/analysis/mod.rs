//! Results computed from a test: tracking error (online, as the loop runs,
//! so they hold for per-cycle records too). The tensile and fatigue analyses
//! of a later issue live here as well.

use crate::record::ResultValue;
use crate::rig::LOAD_KN_PER_V;

/// Online tracking statistics of e = x_m - y (load volts).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct TrackingStats {
    sum_sq_v2: f64,
    max_abs_v: f64,
    n: u64,
    interval_s: f64,
}

impl TrackingStats {
    /// Statistics for a loop at `interval_s`.
    pub fn new(interval_s: f64) -> TrackingStats {
        TrackingStats {
            interval_s,
            ..Default::default()
        }
    }

    /// Adds one tick's error x_m(k) - y(k), volts.
    #[inline]
    pub fn add(&mut self, e_v: f64) {
        self.sum_sq_v2 += e_v * e_v;
        self.max_abs_v = self.max_abs_v.max(e_v.abs());
        self.n += 1;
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
            (self.sum_sq_v2 / self.n as f64).sqrt() * LOAD_KN_PER_V
        }
    }

    /// Results named with their units.
    pub fn results(&self) -> Vec<ResultValue> {
        let r = |name: &str, value: f64, unit: &str| ResultValue {
            name: name.into(),
            value,
            unit: unit.into(),
        };
        vec![
            r("ise_v2s", self.ise_v2s(), "V^2 s"),
            r(
                "ise_kn2s",
                self.ise_v2s() * LOAD_KN_PER_V * LOAD_KN_PER_V,
                "kN^2 s",
            ),
            r("rms_error_kn", self.rms_kn(), "kN"),
            r("max_abs_error_kn", self.max_abs_v * LOAD_KN_PER_V, "kN"),
        ]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ise_rms_max() {
        let mut t = TrackingStats::new(0.5);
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
