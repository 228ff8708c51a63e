//! The flow curve of a low-carbon structural steel with a yield point
//! (S355-like): elastic to the upper yield strength ReH, a fall to the
//! lower yield strength ReL, the Lüders plateau at ReL, work hardening to
//! Rm at the uniform elongation Ag, and necking down to the fracture
//! stress at the elongation after fracture A (ISO 6892-1:2019 clauses
//! 3.10.2, 3.7, 3.10, 3.6.5 and 3.4.2 name these values).
//!
//! [`FlowCurve`] is an engineering flow stress R(p) over the plastic strain
//! p that gives exactly the specimen file's `[yield_point]` values on a
//! monotonic test: a linear fall over p_drop = 2 (ReH - ReL) / E, the plateau
//! to p_L = Ae + (ReH - ReL) / E, hardening R = ReL + (Rm - ReL)(1 - (1 -
//! x)^2), x = (p - p_L) / (Ag - p_L), and necking R = Rm - (Rm - Rf) y^2,
//! y = (p - Ag) / (A - Ag), to fracture at p = A. Why each piece is so:
//! docs/guide/tensile.md, "The S355 specimens' flow curve".

use serde::{Deserialize, Serialize};

/// The `[yield_point]` table of a specimen file: the true ISO 6892-1
/// values of the simulated material, all of them what the analysis of a
/// monotonic test should report.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct YieldPoint {
    /// Upper yield strength ReH (3.10.2.1), MPa.
    pub upper_yield_mpa: f64,
    /// Lower yield strength ReL (3.10.2.2), MPa.
    pub lower_yield_mpa: f64,
    /// Percentage yield point extension Ae (3.7), %.
    pub yield_point_extension_pct: f64,
    /// Tensile strength Rm (3.10.1), MPa.
    pub tensile_strength_mpa: f64,
    /// Percentage plastic extension at maximum force Ag (3.6.5), %.
    pub uniform_elongation_pct: f64,
    /// Percentage elongation after fracture A (3.4.2), %.
    pub elongation_after_fracture_pct: f64,
    /// Engineering stress at fracture, MPa (sets At = A + Rf / E).
    pub fracture_stress_mpa: f64,
}

impl YieldPoint {
    /// Total strain at break, %: At = A + Rf / E (the elongation at which
    /// the law breaks the bar, `elongation_at_break_pct` of the file).
    pub fn total_at_break_pct(&self, e_mpa: f64) -> f64 {
        self.elongation_after_fracture_pct + 100.0 * self.fracture_stress_mpa / e_mpa
    }

    /// Why the values do not make a yield-point curve: the field and the rule.
    pub fn check(&self, e_mpa: f64) -> Result<(), (&'static str, String)> {
        let pos = [
            ("yield_point.upper_yield_mpa", self.upper_yield_mpa),
            ("yield_point.lower_yield_mpa", self.lower_yield_mpa),
            (
                "yield_point.yield_point_extension_pct",
                self.yield_point_extension_pct,
            ),
            (
                "yield_point.tensile_strength_mpa",
                self.tensile_strength_mpa,
            ),
            (
                "yield_point.uniform_elongation_pct",
                self.uniform_elongation_pct,
            ),
            (
                "yield_point.elongation_after_fracture_pct",
                self.elongation_after_fracture_pct,
            ),
            ("yield_point.fracture_stress_mpa", self.fracture_stress_mpa),
        ];
        for (k, v) in pos {
            if !(v > 0.0 && v.is_finite()) {
                return Err((k, format!("must be a positive number, got {v}")));
            }
            if k.ends_with("_mpa") && v >= e_mpa {
                return Err((k, format!("must be below E = {e_mpa} MPa, got {v}")));
            }
        }
        let order = |k: &'static str, ok: bool, why: &str| {
            if ok {
                Ok(())
            } else {
                Err((k, why.to_string()))
            }
        };
        order(
            "yield_point.lower_yield_mpa",
            self.lower_yield_mpa < self.upper_yield_mpa,
            "must be below upper_yield_mpa",
        )?;
        order(
            "yield_point.tensile_strength_mpa",
            self.tensile_strength_mpa > self.lower_yield_mpa,
            "must be above lower_yield_mpa",
        )?;
        order(
            "yield_point.fracture_stress_mpa",
            self.fracture_stress_mpa < self.tensile_strength_mpa,
            "must be below tensile_strength_mpa",
        )?;
        let c = FlowCurve::new(self, e_mpa);
        order(
            "yield_point.uniform_elongation_pct",
            c.p_u > c.p_l,
            "must be beyond the end of the Lüders plateau (yield_point_extension_pct plus the fall from ReH to ReL)",
        )?;
        order(
            "yield_point.elongation_after_fracture_pct",
            c.p_f > c.p_u,
            "must be above uniform_elongation_pct",
        )
    }
}

/// The engineering flow stress R(p) of the module doc, MPa over plastic strain.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct FlowCurve {
    /// ReH, MPa.
    pub reh_mpa: f64,
    /// ReL, MPa.
    pub rel_mpa: f64,
    /// Rm, MPa.
    pub rm_mpa: f64,
    /// Fracture stress Rf, MPa.
    pub rf_mpa: f64,
    /// End of the fall from ReH: p_drop = 2 (ReH - ReL) / E.
    pub p_drop: f64,
    /// End of the Lüders plateau p_L = Ae + (ReH - ReL) / E.
    pub p_l: f64,
    /// Plastic strain at the maximum, Ag.
    pub p_u: f64,
    /// Plastic strain at fracture, A.
    pub p_f: f64,
}

impl FlowCurve {
    /// The curve of the stated values for a modulus `e_mpa`.
    pub fn new(y: &YieldPoint, e_mpa: f64) -> FlowCurve {
        let dr = y.upper_yield_mpa - y.lower_yield_mpa;
        FlowCurve {
            reh_mpa: y.upper_yield_mpa,
            rel_mpa: y.lower_yield_mpa,
            rm_mpa: y.tensile_strength_mpa,
            rf_mpa: y.fracture_stress_mpa,
            p_drop: 2.0 * dr / e_mpa,
            p_l: y.yield_point_extension_pct / 100.0 + dr / e_mpa,
            p_u: y.uniform_elongation_pct / 100.0,
            p_f: y.elongation_after_fracture_pct / 100.0,
        }
    }

    /// R(p) and dR/dp.
    #[inline]
    pub fn flow(&self, p: f64) -> (f64, f64) {
        if p < self.p_drop {
            let slope = -(self.reh_mpa - self.rel_mpa) / self.p_drop;
            (self.reh_mpa + slope * p, slope)
        } else if p < self.p_l {
            (self.rel_mpa, 0.0)
        } else if p < self.p_u {
            let w = self.p_u - self.p_l;
            let q = 1.0 - (p - self.p_l) / w;
            let span = self.rm_mpa - self.rel_mpa;
            (self.rel_mpa + span * (1.0 - q * q), 2.0 * span * q / w)
        } else {
            let w = self.p_f - self.p_u;
            let y = (p - self.p_u) / w;
            let span = self.rm_mpa - self.rf_mpa;
            (self.rm_mpa - span * y * y, -2.0 * span * y / w)
        }
    }

    /// Return mapping: the plastic increment dp >= 0 with
    /// |sig_tr| - e dp = R(p + dp) (isotropic flow), by Newton kept inside
    /// a bracket (g(dp) = |sig_tr| - e dp - R(p + dp) falls monotonically
    /// because R' >= -E/2 > -e for an undamaged bar; bisection takes over
    /// where Newton would leave the bracket). Returns 0 when elastic.
    pub fn plastic_increment(&self, sig_tr_abs: f64, p: f64, e: f64) -> f64 {
        let g = |dp: f64| sig_tr_abs - e * dp - self.flow(p + dp).0;
        if g(0.0) <= 0.0 {
            return 0.0;
        }
        let (mut lo, mut hi) = (0.0, sig_tr_abs / e);
        let mut dp = 0.5 * (lo + hi);
        for _ in 0..80 {
            let gv = g(dp);
            // Converged at this dp: return it (not the next trial).
            if gv.abs() < 1e-10 {
                break;
            }
            if gv > 0.0 {
                lo = dp;
            } else {
                hi = dp;
            }
            let dg = -e - self.flow(p + dp).1;
            let next = dp - gv / dg;
            dp = if dg < 0.0 && next > lo && next < hi {
                next
            } else {
                0.5 * (lo + hi)
            };
            if hi - lo < 1e-15 {
                break;
            }
        }
        dp
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    pub(crate) fn s355() -> YieldPoint {
        YieldPoint {
            upper_yield_mpa: 400.0,
            lower_yield_mpa: 380.0,
            yield_point_extension_pct: 1.5,
            tensile_strength_mpa: 540.0,
            uniform_elongation_pct: 16.0,
            elongation_after_fracture_pct: 22.0,
            fracture_stress_mpa: 430.0,
        }
    }

    #[test]
    fn the_curve_passes_through_the_stated_values() {
        let c = FlowCurve::new(&s355(), 210_000.0);
        assert_eq!(c.flow(0.0).0, 400.0);
        assert!((c.flow(c.p_drop).0 - 380.0).abs() < 1e-9);
        assert_eq!(c.flow(0.01).0, 380.0);
        assert!((c.flow(0.16).0 - 540.0).abs() < 1e-9);
        assert!(c.flow(0.16 - 1e-9).1.abs() < 1e-3);
        assert!((c.flow(0.22 - 1e-12).0 - 430.0).abs() < 1e-6);
        assert!(s355().check(210_000.0).is_ok());
        let bad = YieldPoint {
            uniform_elongation_pct: 1.0,
            ..s355()
        };
        assert_eq!(
            bad.check(210_000.0).unwrap_err().0,
            "yield_point.uniform_elongation_pct"
        );
    }

    #[test]
    fn return_mapping_solves_the_consistency_condition() {
        let c = FlowCurve::new(&s355(), 210_000.0);
        let e = 210_000.0;
        for (p, sig_tr) in [(0.0, 401.0), (0.0001, 420.0), (0.05, 600.0), (0.17, 700.0)] {
            let dp = c.plastic_increment(sig_tr, p, e);
            let r = c.flow(p + dp).0;
            assert!((sig_tr - e * dp - r).abs() < 1e-6, "p {p}: {dp}");
        }
        assert_eq!(c.plastic_increment(300.0, 0.0, e), 0.0);
    }
}
