//! The P+I design itself: the thesis's continuous root placement (kept for
//! comparison) and the placement in the discrete loop that runs. At the
//! thesis's D = 20 ms the continuous pair (about 80 rad/s on G_p, w D = 1.6)
//! is past where design by emulation holds (Astrom & Wittenmark; Franklin,
//! Powell & Workman), so the targets, mapped by z = exp(s D), are placed with
//! the ZOH plant `G(z) = (n1 z + n0)/(z^2 + d1 z + d0)` and the velocity-form
//! P+I `C(z) = (k_p (z - 1) + k_i D)/(z - 1)`, with no computational delay:
//!
//! `P(z) = (z - 1)(z^2 + d1 z + d0) + (k_p (z - 1) + k_i D)(n1 z + n0)`.
//!
//! P(z1) = 0 at z1 = exp(-sigma D) gives k_i from k_p; k_p is taken where the
//! remaining pair's damping first equals zeta, or at the best damping on
//! that line, with a warning ([`DAMPING_SHORTFALL`]). Why, with the figures:
//! docs/guide/identification-tuning.md, "Why the design is discrete".

use nalgebra::{Complex, DMatrix, Matrix3};

use super::{DesignTargets, TuneError};
use crate::identify::SecondOrder;
use crate::linalg::zoh;

/// How far the achieved discrete damping may fall below the target before
/// the design warns (absolute, damping ratio).
pub const DAMPING_SHORTFALL: f64 = 0.02;

/// The thesis's continuous design, for comparison.
#[derive(Debug, Clone, PartialEq)]
pub struct ContinuousDesign {
    /// k_p of the continuous rule.
    pub kp: f64,
    /// k_i of the continuous rule.
    pub ki: f64,
    /// Natural frequency of the placed pair, rad/s.
    pub pair_natural_rad_s: f64,
    /// Roots of the continuous closed loop, rad/s.
    pub closed_loop_poles: Vec<Complex<f64>>,
    /// What these gains give in the discrete loop as run.
    pub as_run: Achieved,
}

/// What a pair of gains gives in the discrete loop, read from its poles.
#[derive(Debug, Clone, PartialEq)]
pub struct Achieved {
    /// Roots of the discrete loop (ZOH plant, velocity-form P+I), z-plane.
    pub poles_z: Vec<Complex<f64>>,
    /// The same mapped by s = ln(z)/D, rad/s (the structural root at z = 0 left out).
    pub poles_s: Vec<Complex<f64>>,
    /// The real root (the one nearest the target), at -this rad/s.
    pub real_root_rad_s: f64,
    /// Damping of the other two roots as a pair, from their s = ln(z)/D.
    pub damping: f64,
    /// True if the real root is the slowest pole of the loop.
    pub real_root_dominant: bool,
}

/// A P+I design in the discrete loop.
#[derive(Debug, Clone, PartialEq)]
pub struct PiDesign {
    /// k_p, command volts per load volt.
    pub kp: f64,
    /// k_i, command volts per load volt second.
    pub ki: f64,
    /// The controller zero k_i/k_p, rad/s (at -this).
    pub zero_rad_s: f64,
    /// Control interval D, s.
    pub interval_s: f64,
    /// What the gains give in the discrete loop.
    pub achieved: Achieved,
    /// The targets were met (else: the best damping on the line, with a warning).
    pub exact: bool,
    /// The continuous design at the same targets, if the continuous rule allows one.
    pub continuous: Option<ContinuousDesign>,
    /// What the design could not meet.
    pub warnings: Vec<String>,
}

/// Roots of s^3 + c2 s^2 + c1 s + c0 (eigenvalues of the companion matrix).
fn cubic_roots(c2: f64, c1: f64, c0: f64) -> Vec<Complex<f64>> {
    #[rustfmt::skip]
    let m = Matrix3::new(
        -c2, -c1, -c0,
        1.0, 0.0, 0.0,
        0.0, 1.0, 0.0,
    );
    let mut r: Vec<Complex<f64>> = m.complex_eigenvalues().iter().copied().collect();
    r.sort_by(|a, b| a.norm().total_cmp(&b.norm()));
    r
}

/// Roots of the discrete loop: plant ZOH at `d_s`, P+I in its velocity form
/// u(k) = u(k-1) + k_p e(k) - (k_p - k_i D) e(k-1) (6.11.1), r = 0; state
/// (x1, x2, u(k-1), e(k-1)). Largest |z| first.
pub fn discrete_roots(m: &SecondOrder, kp: f64, ki: f64, d_s: f64) -> Vec<Complex<f64>> {
    let (phi, gam) = plant_zoh(m, d_s);
    let u = [-kp * m.b0, 0.0, 1.0, -(kp - ki * d_s)];
    let mut cl = DMatrix::zeros(4, 4);
    for j in 0..4 {
        let x_part = |r: usize| if j < 2 { phi[(r, j)] } else { 0.0 };
        cl[(0, j)] = x_part(0) + gam[(0, 0)] * u[j];
        cl[(1, j)] = x_part(1) + gam[(1, 0)] * u[j];
        cl[(2, j)] = u[j];
    }
    cl[(3, 0)] = -m.b0;
    let mut r: Vec<Complex<f64>> = cl.complex_eigenvalues().iter().copied().collect();
    r.sort_by(|a, b| b.norm().total_cmp(&a.norm()));
    r
}

fn plant_zoh(m: &SecondOrder, d_s: f64) -> (DMatrix<f64>, DMatrix<f64>) {
    let a = DMatrix::from_row_slice(2, 2, &[0.0, 1.0, -m.a0, -m.a1]);
    let b = DMatrix::from_row_slice(2, 1, &[0.0, 1.0]);
    zoh(&a, &b, d_s)
}

/// The ZOH plant as a pulse transfer function `(n1 z + n0)/(z^2 + d1 z + d0)`.
struct Pulse {
    n1: f64,
    n0: f64,
    d1: f64,
    d0: f64,
}

impl Pulse {
    fn new(m: &SecondOrder, d_s: f64) -> Pulse {
        let (p, g) = plant_zoh(m, d_s);
        // y = b0 x1: C adj(zI - Phi) Gamma.
        Pulse {
            n1: m.b0 * g[(0, 0)],
            n0: m.b0 * (p[(0, 1)] * g[(1, 0)] - p[(1, 1)] * g[(0, 0)]),
            d1: -(p[(0, 0)] + p[(1, 1)]),
            d0: p[(0, 0)] * p[(1, 1)] - p[(0, 1)] * p[(1, 0)],
        }
    }
}

/// Damping of a pair of discrete roots read by s = ln(z)/D: for a
/// conjugate pair -Re(s)/|s|; for two positive real roots that of the
/// quadratic they make, -(s_a + s_b)/(2 sqrt(s_a s_b)) (1 and above); a
/// negative real root counts by its own -Re(s)/|s|. Continuous across
/// the pair's splitting, so the design can search along it.
pub fn pair_damping(a: Complex<f64>, b: Complex<f64>) -> f64 {
    let one = |z: Complex<f64>| {
        let s = z.ln();
        -s.re / s.norm()
    };
    let real_pos = |z: Complex<f64>| z.im.abs() < 1e-12 && z.re > 0.0;
    if real_pos(a) && real_pos(b) {
        let (sa, sb) = (a.re.ln(), b.re.ln());
        -(sa + sb) / (2.0 * (sa * sb).sqrt())
    } else {
        one(a).min(one(b))
    }
}

/// Roots of z^2 + q1 z + q0.
fn quadratic_roots(q1: f64, q0: f64) -> [Complex<f64>; 2] {
    let disc = Complex::new(q1 * q1 - 4.0 * q0, 0.0).sqrt();
    let h = Complex::new(-q1 / 2.0, 0.0);
    [h + disc / 2.0, h - disc / 2.0]
}

/// What gains `kp`, `ki` give in the discrete loop at `d_s`; the real root
/// is the real pole nearest `z_near`.
pub fn achieved(m: &SecondOrder, kp: f64, ki: f64, d_s: f64, z_near: f64) -> Achieved {
    let poles_z = discrete_roots(m, kp, ki, d_s);
    // The structural root at z = 0 (the stored error) is the smallest.
    let three: Vec<Complex<f64>> = poles_z[..3].to_vec();
    let real = (0..3)
        .filter(|&i| three[i].im.abs() < 1e-9 && three[i].re > 0.0)
        .min_by(|&i, &j| {
            (three[i].re - z_near)
                .abs()
                .total_cmp(&(three[j].re - z_near).abs())
        });
    let (real_root_rad_s, damping, real_root_dominant) = match real {
        Some(i) => {
            let rest: Vec<_> = (0..3).filter(|&j| j != i).map(|j| three[j]).collect();
            let slowest = rest.iter().all(|r| r.norm() <= three[i].re + 1e-12);
            (
                -three[i].re.ln() / d_s,
                pair_damping(rest[0], rest[1]),
                slowest,
            )
        }
        None => (f64::NAN, f64::NAN, false),
    };
    Achieved {
        poles_s: poles_z
            .iter()
            .filter(|r| r.norm() > 1e-9)
            .map(|r| r.ln() / d_s)
            .collect(),
        poles_z,
        real_root_rad_s,
        damping,
        real_root_dominant,
    }
}

/// The thesis's continuous rule (module doc of `tune`), `None` where it
/// cannot place the targets (a1 <= sigma, or k_p <= 0).
pub fn continuous(m: &SecondOrder, t: &DesignTargets, d_s: f64) -> Option<ContinuousDesign> {
    let (sigma, zeta) = (t.dominant_root_rad_s, t.damping);
    if m.a1 <= sigma {
        return None;
    }
    let w = (m.a1 - sigma) / (2.0 * zeta);
    let kp = (w * w + 2.0 * zeta * w * sigma - m.a0) / m.b0;
    let ki = sigma * w * w / m.b0;
    (kp > 0.0).then(|| ContinuousDesign {
        kp,
        ki,
        pair_natural_rad_s: w,
        closed_loop_poles: cubic_roots(m.a1, m.a0 + m.b0 * kp, m.b0 * ki),
        as_run: achieved(m, kp, ki, d_s, (-sigma * d_s).exp()),
    })
}

/// The line of gains that puts a real root at `z1`, and the pair it leaves.
struct Line {
    p: Pulse,
    z1: f64,
    d_s: f64,
}

impl Line {
    /// k_i from P(z1) = 0.
    fn ki(&self, kp: f64) -> f64 {
        let p = &self.p;
        let (den, num) = (
            self.z1 * self.z1 + p.d1 * self.z1 + p.d0,
            p.n1 * self.z1 + p.n0,
        );
        (1.0 - self.z1) * (den + kp * num) / (self.d_s * num)
    }

    /// The other two roots: P(z) = (z - z1)(z^2 + q1 z + q0).
    fn pair(&self, kp: f64) -> [Complex<f64>; 2] {
        let (p, di) = (&self.p, self.ki(kp) * self.d_s);
        let c2 = p.d1 - 1.0 + kp * p.n1;
        let c0 = -p.d0 - kp * p.n0 + di * p.n0;
        quadratic_roots(c2 + self.z1, -c0 / self.z1)
    }

    /// The pair's damping if the loop is stable with positive gains.
    fn damping(&self, kp: f64) -> Option<f64> {
        let pair = self.pair(kp);
        (self.ki(kp) > 0.0 && pair.iter().all(|r| r.norm() < 1.0))
            .then(|| pair_damping(pair[0], pair[1]))
    }
}

/// The P+I for `m` placed in the discrete loop at `interval_s` (module doc).
/// Refuses an unstable or sign-inverted model, and targets no stable loop
/// with positive gains can approach.
pub fn design(m: &SecondOrder, t: &DesignTargets, interval_s: f64) -> Result<PiDesign, TuneError> {
    check_model(m)?;
    let (sigma, zeta, d) = (t.dominant_root_rad_s, t.damping, interval_s);
    if !(sigma > 0.0 && sigma.is_finite() && zeta > 0.0 && zeta.is_finite()) {
        return Err(TuneError::Refused(format!(
            "the targets must be positive: dominant root {sigma} rad/s, damping {zeta}"
        )));
    }
    if !(d > 0.0 && d.is_finite() && sigma * d < 20.0) {
        return Err(TuneError::Refused(format!(
            "the control interval {d} s cannot carry a root at -{sigma} rad/s"
        )));
    }
    let line = Line {
        p: Pulse::new(m, d),
        z1: (-sigma * d).exp(),
        d_s: d,
    };
    // k_p over six decades of loop gain k_p b0/a0, geometric.
    let dc = m.b0 / m.a0;
    let grid: Vec<f64> = (0..=1200)
        .map(|i| 1e-3 / dc * 10f64.powf(i as f64 / 200.0))
        .collect();
    let g: Vec<Option<f64>> = grid.iter().map(|&kp| line.damping(kp)).collect();
    // The first fall through zeta from the low-gain side.
    let cross = (1..grid.len())
        .find(|&i| matches!((g[i - 1], g[i]), (Some(a), Some(b)) if a >= zeta && b < zeta));
    let (kp, exact) = match cross {
        Some(i) => {
            let (mut lo, mut hi) = (grid[i - 1], grid[i]);
            for _ in 0..80 {
                let mid = 0.5 * (lo + hi);
                match line.damping(mid) {
                    Some(v) if v >= zeta => lo = mid,
                    _ => hi = mid,
                }
            }
            (0.5 * (lo + hi), true)
        }
        None => {
            let best = (0..grid.len())
                .filter_map(|i| g[i].map(|v| (i, v)))
                .max_by(|a, b| a.1.total_cmp(&b.1));
            match best {
                Some((i, _)) => (grid[i], false),
                None => {
                    return Err(TuneError::Refused(format!(
                        "no positive k_p, k_i put a closed-loop root at -{sigma} rad/s with the discrete loop at D = {d} s stable: choose a slower dominant root"
                    )));
                }
            }
        }
    };
    let ki = line.ki(kp);
    let a = achieved(m, kp, ki, d, line.z1);
    let mut warnings = Vec::new();
    if a.damping < zeta - DAMPING_SHORTFALL {
        warnings.push(format!(
            "the discrete loop at D = {d} s cannot reach damping {zeta} with a root at -{sigma} rad/s: the best it reaches is {:.3} (k_p = {kp:.4}), more than {DAMPING_SHORTFALL} below the target; choose a slower dominant root or a lower damping",
            a.damping
        ));
    }
    if !a.real_root_dominant {
        warnings.push(format!(
            "the real root at -{:.3} rad/s is not the slowest pole of the discrete loop ({}): the response is not first-order-like",
            a.real_root_rad_s,
            super::fmt_poles(&a.poles_s)
        ));
    }
    Ok(PiDesign {
        kp,
        ki,
        zero_rad_s: ki / kp,
        interval_s: d,
        exact,
        continuous: continuous(m, t, d),
        achieved: a,
        warnings,
    })
}

fn check_model(m: &SecondOrder) -> Result<(), TuneError> {
    let refuse = |s: String| Err(TuneError::Refused(s));
    if !(m.b0.is_finite() && m.a1.is_finite() && m.a0.is_finite()) {
        return refuse(format!("the model {m:?} is not finite"));
    }
    if !m.is_stable() {
        return refuse(format!(
            "the identified model is unstable (a1 = {:.4}, a0 = {:.4}: poles {}); a P+I designed on it would be meaningless: repeat the identification",
            m.a1,
            m.a0,
            super::fmt_poles(&m.poles())
        ));
    }
    if !(m.b0 > 0.0) {
        return refuse(format!(
            "the identified gain is not positive (b0 = {:.4}, DC gain {:.4}): load falls as the command rises, a non-minimum-phase or inverted fit that no positive P+I can control; check the valve and load-cell polarity and repeat the identification",
            m.b0,
            m.dc_gain()
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    const GP: SecondOrder = SecondOrder {
        b0: 2900.0,
        a1: 110.0,
        a0: 2000.0,
    };
    const D: f64 = 0.02;

    #[test]
    fn discrete_design_on_gp_achieves_its_targets_in_the_loop_as_run() {
        let p = design(&GP, &DesignTargets::default(), D).unwrap();
        let a = &p.achieved;
        // Read from the eigenvalues of the state-space loop, not from the
        // polynomial the design solved.
        assert!((a.damping - 0.6).abs() < 1e-6, "{p:?}");
        assert!((a.real_root_rad_s - 11.0).abs() < 1e-6, "{p:?}");
        assert!(
            a.real_root_dominant && p.exact && p.warnings.is_empty(),
            "{p:?}"
        );
        assert!(a.poles_z.iter().all(|z| z.norm() < 1.0));
        assert_eq!(a.poles_s.len(), 3);
        // About half the continuous design's gains (k_p = 2.03, k_i = 25.8).
        assert!(
            (p.kp - 1.0453).abs() < 1e-3 && (p.ki - 13.094).abs() < 1e-2,
            "{p:?}"
        );
        // The continuous rule at the same targets gives the thesis's gains,
        // and has about half the damping in the loop as run.
        let c = p.continuous.as_ref().unwrap();
        assert!(
            (c.kp - 2.0).abs() / 2.0 < 0.1 && (c.ki - 24.0).abs() / 24.0 < 0.1,
            "{c:?}"
        );
        let pair = c.closed_loop_poles.iter().find(|s| s.im > 1e-6).unwrap();
        assert!((-pair.re / pair.norm() - 0.6).abs() < 1e-9);
        let real = c
            .closed_loop_poles
            .iter()
            .find(|s| s.im.abs() < 1e-6)
            .unwrap();
        assert!((real.re + 11.0).abs() < 1e-6);
        assert!((c.as_run.damping - 0.327).abs() < 2e-3, "{c:?}");
        assert!((c.as_run.real_root_rad_s - 12.99).abs() < 1e-2, "{c:?}");
        // So have the thesis's own k_p = 2, k_i = 24.
        let fixed = achieved(&GP, 2.0, 24.0, D, (-11.0f64 * D).exp());
        assert!((fixed.damping - 0.333).abs() < 2e-3, "{fixed:?}");
    }

    #[test]
    fn other_targets_are_met_too() {
        for (sigma, zeta) in [
            (11.0, 0.3),
            (11.0, 0.8),
            (11.0, 1.0),
            (5.0, 0.6),
            (20.0, 0.7),
        ] {
            let t = DesignTargets {
                dominant_root_rad_s: sigma,
                damping: zeta,
            };
            let p = design(&GP, &t, D).unwrap();
            let a = &p.achieved;
            assert!((a.damping - zeta).abs() < 1e-6, "{t:?}: {p:?}");
            assert!((a.real_root_rad_s - sigma).abs() < 1e-6, "{t:?}: {p:?}");
            assert!(p.warnings.is_empty(), "{t:?}: {p:?}");
        }
    }

    #[test]
    fn a_damping_the_loop_cannot_reach_is_warned_of() {
        // A lightly damped plant (0.1 at 50 rad/s): with a root at -5 rad/s
        // the pair's damping only falls as k_p rises from zero.
        let light = SecondOrder {
            b0: 2500.0,
            a1: 10.0,
            a0: 2500.0,
        };
        let t = DesignTargets {
            dominant_root_rad_s: 5.0,
            damping: 0.6,
        };
        let p = design(&light, &t, D).unwrap();
        assert!(!p.exact);
        assert!(p.achieved.damping < 0.6 - DAMPING_SHORTFALL, "{p:?}");
        assert!((p.achieved.real_root_rad_s - 5.0).abs() < 1e-6, "{p:?}");
        assert!(
            p.warnings
                .iter()
                .any(|w| w.contains("cannot reach damping 0.6")
                    && w.contains(&format!("{:.3}", p.achieved.damping))),
            "{:?}",
            p.warnings
        );
    }

    #[test]
    fn pair_damping_reads_mapped_roots() {
        let (zeta, w) = (0.6f64, 40.0f64);
        let s = Complex::new(-zeta * w, w * (1.0 - zeta * zeta).sqrt());
        let (a, b) = ((s * D).exp(), (s.conj() * D).exp());
        assert!((pair_damping(a, b) - 0.6).abs() < 1e-12);
        // Two equal real roots: critical damping, continuous with the pair.
        let z = Complex::new((-w * D).exp(), 0.0);
        assert!((pair_damping(z, z) - 1.0).abs() < 1e-12);
        // Real roots at -10 and -40 rad/s: (s + 10)(s + 40), damping 1.25.
        let (z1, z2) = (
            Complex::new((-10.0 * D).exp(), 0.0),
            Complex::new((-40.0 * D).exp(), 0.0),
        );
        assert!((pair_damping(z1, z2) - 1.25).abs() < 1e-12);
    }

    #[test]
    fn refuses_unstable_inverted_and_infeasible() {
        let unstable = SecondOrder { a1: -5.0, ..GP };
        assert!(design(&unstable, &DesignTargets::default(), D).is_err());
        let inverted = SecondOrder { b0: -2900.0, ..GP };
        let e = design(&inverted, &DesignTargets::default(), D).unwrap_err();
        assert!(e.to_string().contains("non-minimum-phase"), "{e}");
        let fast = DesignTargets {
            dominant_root_rad_s: 200.0,
            damping: 0.6,
        };
        let e = design(&GP, &fast, D).unwrap_err();
        assert!(
            e.to_string().contains("choose a slower dominant root"),
            "{e}"
        );
        assert!(continuous(&GP, &fast, D).is_none());
    }
}
