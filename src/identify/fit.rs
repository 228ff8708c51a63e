//! The output-error fit of a continuous second-order model
//! `G(s) = b0 / (s^2 + a1 s + a0)` to one input (valve command, V) and one
//! output (load, V) sampled every `D` (thesis 6.9: Matlab's `oe`, which
//! simulates the model from the input alone and minimises the output error).
//! The model is simulated exactly at the samples (the phase-canonical form of
//! eq. 4.39 through the exact ZOH, `linalg::zoh`, from rest), seeded by the
//! better of an ARX fit and a grid of real pole pairs, and minimised by
//! Levenberg-Marquardt. The report follows `oe`/`compare`/`resid`: the NRMSE
//! fit `100 (1 - |y - y_hat| / |y - mean(y)|)`, standard errors from
//! `sigma^2 (J^T J)^-1`, and the residual's auto- and cross-correlation
//! against the 99 % band `2.58/sqrt(N)`. The details:
//! docs/guide/identification-tuning.md, "How the test and the fit are built".

use nalgebra::{Complex, DMatrix, DVector, Matrix3, Vector3};
use serde::Serialize;

use crate::linalg::zoh;

/// Largest correlation lag of the whiteness report, samples (Matlab's `resid` uses 25).
pub const WHITENESS_LAGS: usize = 25;
/// Two-sided 99 % point of the standard normal, for the correlation band.
const Z_99: f64 = 2.576;
/// Iteration cap of Levenberg-Marquardt (it converges in about 5-20).
const MAX_ITERATIONS: usize = 200;

/// `b0 / (s^2 + a1 s + a0)`: command volts to load volts.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SecondOrder {
    /// Numerator, 1/s^2 (load V per command V times rad^2/s^2).
    pub b0: f64,
    /// s^1 coefficient of the denominator, 1/s.
    pub a1: f64,
    /// s^0 coefficient of the denominator, 1/s^2.
    pub a0: f64,
}

impl SecondOrder {
    /// Roots of s^2 + a1 s + a0, rad/s, the slower (smaller magnitude) first.
    pub fn poles(&self) -> [Complex<f64>; 2] {
        let disc = self.a1 * self.a1 - 4.0 * self.a0;
        if disc >= 0.0 {
            let r = disc.sqrt();
            // The numerically stable pair: q = -(a1 + sign(a1) r)/2, roots q and a0/q.
            let sign = if self.a1 >= 0.0 { 1.0 } else { -1.0 };
            let q = -0.5 * (self.a1 + sign * r);
            let (p1, p2) = if q == 0.0 {
                (0.0, -self.a1)
            } else {
                (q, self.a0 / q)
            };
            let (slow, fast) = if p1.abs() <= p2.abs() {
                (p1, p2)
            } else {
                (p2, p1)
            };
            [Complex::new(slow, 0.0), Complex::new(fast, 0.0)]
        } else {
            let im = (-disc).sqrt() / 2.0;
            [
                Complex::new(-self.a1 / 2.0, -im),
                Complex::new(-self.a1 / 2.0, im),
            ]
        }
    }

    /// b0 / a0, load volts per command volt.
    pub fn dc_gain(&self) -> f64 {
        self.b0 / self.a0
    }

    /// True when both poles are in the open left half-plane (a1 > 0, a0 > 0).
    pub fn is_stable(&self) -> bool {
        self.a1 > 0.0 && self.a0 > 0.0
    }

    /// The load the model gives for commands `u` held `d_s` each, from rest:
    /// y_hat(k) = C x(k), x(k+1) = Phi x(k) + Gamma u(k), x(0) = 0.
    pub fn simulate(&self, u: &[f64], d_s: f64) -> Vec<f64> {
        let mut out = vec![0.0; u.len()];
        self.simulate_into(u, d_s, &mut out);
        out
    }

    fn simulate_into(&self, u: &[f64], d_s: f64, out: &mut [f64]) {
        let a = DMatrix::from_row_slice(2, 2, &[0.0, 1.0, -self.a0, -self.a1]);
        let b = DMatrix::from_row_slice(2, 1, &[0.0, 1.0]);
        let (phi, gam) = zoh(&a, &b, d_s);
        let (p00, p01, p10, p11) = (phi[(0, 0)], phi[(0, 1)], phi[(1, 0)], phi[(1, 1)]);
        let (g0, g1) = (gam[(0, 0)], gam[(1, 0)]);
        let (mut x0, mut x1) = (0.0, 0.0);
        for (o, &uk) in out.iter_mut().zip(u) {
            *o = self.b0 * x0;
            (x0, x1) = (p00 * x0 + p01 * x1 + g0 * uk, p10 * x0 + p11 * x1 + g1 * uk);
        }
    }

    fn params(&self) -> Vector3<f64> {
        Vector3::new(self.b0, self.a1, self.a0)
    }

    fn from_params(p: &Vector3<f64>) -> SecondOrder {
        SecondOrder {
            b0: p[0],
            a1: p[1],
            a0: p[2],
        }
    }
}

/// The residual's correlations (Matlab's `resid`), lags 1..=[`WHITENESS_LAGS`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Whiteness {
    /// Lags examined.
    pub lags: usize,
    /// The 99 % band of a white residual, 2.58/sqrt(N).
    pub bound_99: f64,
    /// Largest |normalised autocorrelation| of the residual over lags 1..=lags.
    pub max_abs_autocorr: f64,
    /// Lags whose autocorrelation is outside the band.
    pub autocorr_outside: usize,
    /// Largest |normalised cross-correlation| of the residual with the
    /// input at lags 0..=lags (input leading).
    pub max_abs_crosscorr_u: f64,
    /// Lags whose cross-correlation is outside the band.
    pub crosscorr_outside: usize,
    /// Autocorrelation at lags 1..=lags.
    pub autocorr: Vec<f64>,
}

impl Whiteness {
    /// True when no autocorrelation lag is outside the 99 % band.
    pub fn white(&self) -> bool {
        self.autocorr_outside == 0
    }
}

/// What the fit found.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FitReport {
    /// The model.
    pub model: SecondOrder,
    /// The seed the minimisation started from.
    pub seed_model: SecondOrder,
    /// Standard errors of (b0, a1, a0), from sigma^2 (J^T J)^-1.
    pub std_errors: [f64; 3],
    /// NRMSE fit, percent.
    pub fit_pct: f64,
    /// RMS of the output error, V.
    pub rms_error_v: f64,
    /// Samples fitted.
    pub samples: usize,
    /// Levenberg-Marquardt iterations.
    pub iterations: usize,
    /// True when the relative cost change fell below 1e-12 before the cap.
    pub converged: bool,
    /// The residual's correlations.
    pub whiteness: Whiteness,
}

/// Why no model could be fitted.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FitError {
    /// Too few samples or a flat output.
    #[error("{0}")]
    Data(String),
    /// The minimisation ended on a non-finite model.
    #[error("the output-error fit diverged: {0}")]
    Diverged(String),
}

/// Sum of squared output errors of `m`, or +inf if the simulation is not finite.
fn cost(m: &SecondOrder, u: &[f64], y: &[f64], d_s: f64, buf: &mut [f64]) -> f64 {
    m.simulate_into(u, d_s, buf);
    let c: f64 = buf.iter().zip(y).map(|(a, b)| (b - a) * (b - a)).sum();
    if c.is_finite() { c } else { f64::INFINITY }
}

/// For poles fixed by (a1, a0), the b0 that minimises the output error (the
/// output is linear in b0), with its cost.
fn best_b0(a1: f64, a0: f64, u: &[f64], y: &[f64], d_s: f64, buf: &mut [f64]) -> (f64, f64) {
    let unit = SecondOrder { b0: 1.0, a1, a0 };
    unit.simulate_into(u, d_s, buf);
    let (num, den) = buf
        .iter()
        .zip(y)
        .fold((0.0, 0.0), |(n, d), (s, y)| (n + s * y, d + s * s));
    if !(den > 0.0 && den.is_finite()) {
        return (0.0, f64::INFINITY);
    }
    let m = SecondOrder {
        b0: num / den,
        a1,
        a0,
    };
    (m.b0, cost(&m, u, y, d_s, buf))
}

/// Equation-error seed: y(k) = -d1 y(k-1) - d2 y(k-2) + n1 u(k-1) + n2 u(k-2)
/// by least squares, its discrete poles mapped by s = ln(z)/D. `None` when
/// the poles do not map to a stable continuous pair.
fn arx_poles(u: &[f64], y: &[f64], d_s: f64) -> Option<(f64, f64)> {
    let n = y.len().checked_sub(2)?;
    let phi = DMatrix::from_fn(n, 4, |i, j| match j {
        0 => -y[i + 1],
        1 => -y[i],
        2 => u[i + 1],
        _ => u[i],
    });
    let rhs = DVector::from_fn(n, |i, _| y[i + 2]);
    let theta = phi.svd(true, true).solve(&rhs, 1e-12).ok()?;
    let (d1, d2) = (theta[0], theta[1]);
    let disc = d1 * d1 - 4.0 * d2;
    let (s1, s2) = if disc >= 0.0 {
        let (z1, z2) = ((-d1 + disc.sqrt()) / 2.0, (-d1 - disc.sqrt()) / 2.0);
        if !(z1 > 0.0 && z1 < 1.0 && z2 > 0.0 && z2 < 1.0) {
            return None;
        }
        (
            Complex::new(z1.ln() / d_s, 0.0),
            Complex::new(z2.ln() / d_s, 0.0),
        )
    } else {
        let z = Complex::new(-d1 / 2.0, (-disc).sqrt() / 2.0);
        if z.norm() >= 1.0 {
            return None;
        }
        let s = z.ln() / d_s;
        (s, s.conj())
    };
    let a1 = -(s1 + s2).re;
    let a0 = (s1 * s2).re;
    (a1 > 0.0 && a0 > 0.0).then_some((a1, a0))
}

/// The seed: the ARX poles or the best pair of a coarse grid of real poles
/// (2-500 rad/s), whichever has the lower output error.
fn seed(u: &[f64], y: &[f64], d_s: f64, buf: &mut [f64]) -> SecondOrder {
    let grid = [2.0, 5.0, 10.0, 20.0, 50.0, 100.0, 200.0, 500.0];
    let mut candidates: Vec<(f64, f64)> = Vec::new();
    for (i, p) in grid.iter().enumerate() {
        for q in &grid[i..] {
            candidates.push((p + q, p * q));
        }
    }
    candidates.extend(arx_poles(u, y, d_s));
    let mut best = (f64::INFINITY, SecondOrder::default());
    for (a1, a0) in candidates {
        let (b0, c) = best_b0(a1, a0, u, y, d_s, buf);
        if c < best.0 {
            best = (c, SecondOrder { b0, a1, a0 });
        }
    }
    best.1
}

impl Default for SecondOrder {
    fn default() -> Self {
        SecondOrder {
            b0: 0.0,
            a1: 1.0,
            a0: 1.0,
        }
    }
}

/// Central-difference Jacobian of the simulated output with respect to
/// (b0, a1, a0), N x 3.
fn jacobian(
    m: &SecondOrder,
    u: &[f64],
    d_s: f64,
    plus: &mut [f64],
    minus: &mut [f64],
) -> DMatrix<f64> {
    let p = m.params();
    let mut j = DMatrix::zeros(u.len(), 3);
    for c in 0..3 {
        let h = 1e-6 * p[c].abs().max(1e-3);
        let (mut pp, mut pm) = (p, p);
        pp[c] += h;
        pm[c] -= h;
        SecondOrder::from_params(&pp).simulate_into(u, d_s, plus);
        SecondOrder::from_params(&pm).simulate_into(u, d_s, minus);
        for k in 0..u.len() {
            j[(k, c)] = (plus[k] - minus[k]) / (2.0 * h);
        }
    }
    j
}

/// Fits `b0/(s^2 + a1 s + a0)` to commands `u` and loads `y` (volts,
/// sampled every `d_s`, from rest) by output error.
pub fn fit_output_error(u: &[f64], y: &[f64], d_s: f64) -> Result<FitReport, FitError> {
    let n = y.len().min(u.len());
    if n < 20 {
        return Err(FitError::Data(format!(
            "{n} samples: at least 20 are needed to fit three parameters"
        )));
    }
    let (u, y) = (&u[..n], &y[..n]);
    let mean = y.iter().sum::<f64>() / n as f64;
    let spread: f64 = y.iter().map(|v| (v - mean) * (v - mean)).sum();
    if !(spread > 0.0 && spread.is_finite()) {
        return Err(FitError::Data(
            "the measured load does not vary: nothing to fit".into(),
        ));
    }
    let (mut b1, mut b2, mut b3) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
    let seed_model = seed(u, y, d_s, &mut b1);
    let mut m = seed_model;
    let mut c = cost(&m, u, y, d_s, &mut b1);
    let mut lambda = 1e-3;
    let (mut iterations, mut converged) = (0, false);
    let mut jtj = Matrix3::zeros();
    while iterations < MAX_ITERATIONS {
        iterations += 1;
        let j = jacobian(&m, u, d_s, &mut b2, &mut b3);
        m.simulate_into(u, d_s, &mut b1);
        let r = DVector::from_fn(n, |k, _| y[k] - b1[k]);
        let jt = j.transpose();
        jtj = Matrix3::from_iterator((&jt * &j).iter().copied());
        let g = Vector3::from_iterator((&jt * r).iter().copied());
        let mut improved = false;
        for _ in 0..30 {
            let mut lhs = jtj;
            for i in 0..3 {
                lhs[(i, i)] += lambda * jtj[(i, i)].max(1e-300);
            }
            let Some(step) = lhs.lu().solve(&g) else {
                lambda *= 10.0;
                continue;
            };
            let trial = SecondOrder::from_params(&(m.params() + step));
            let ct = cost(&trial, u, y, d_s, &mut b1);
            if ct < c {
                let rel = (c - ct) / c.max(f64::MIN_POSITIVE);
                m = trial;
                c = ct;
                lambda = (lambda / 3.0).max(1e-12);
                improved = true;
                converged = rel < 1e-12;
                break;
            }
            lambda *= 4.0;
        }
        if !improved || converged {
            converged = true;
            break;
        }
    }
    if !(m.b0.is_finite() && m.a1.is_finite() && m.a0.is_finite() && c.is_finite()) {
        return Err(FitError::Diverged(format!("{m:?}")));
    }
    m.simulate_into(u, d_s, &mut b1);
    let resid: Vec<f64> = y.iter().zip(&b1).map(|(y, s)| y - s).collect();
    let sigma2 = c / (n as f64 - 3.0);
    let cov = jtj.try_inverse().map(|inv| inv * sigma2);
    let std_errors = [0, 1, 2].map(|i| cov.map_or(f64::NAN, |cv| cv[(i, i)].max(0.0).sqrt()));
    Ok(FitReport {
        model: m,
        seed_model,
        std_errors,
        fit_pct: 100.0 * (1.0 - (c / spread).sqrt()),
        rms_error_v: (c / n as f64).sqrt(),
        samples: n,
        iterations,
        converged,
        whiteness: whiteness(&resid, u),
    })
}

/// The residual's autocorrelation and its cross-correlation with `u`
/// (both normalised, means removed), lags up to [`WHITENESS_LAGS`].
pub fn whiteness(e: &[f64], u: &[f64]) -> Whiteness {
    let n = e.len();
    let centre = |v: &[f64]| {
        let m = v.iter().sum::<f64>() / v.len().max(1) as f64;
        v.iter().map(|x| x - m).collect::<Vec<f64>>()
    };
    let (e, u) = (centre(e), centre(&u[..n]));
    let r = |a: &[f64], b: &[f64], lag: usize| -> f64 {
        a[lag..].iter().zip(b).map(|(x, y)| x * y).sum::<f64>()
    };
    let ree0 = r(&e, &e, 0);
    let ruu0 = r(&u, &u, 0);
    let lags = WHITENESS_LAGS.min(n.saturating_sub(1));
    let bound = Z_99 / (n as f64).sqrt();
    let autocorr: Vec<f64> = (1..=lags)
        .map(|l| if ree0 > 0.0 { r(&e, &e, l) / ree0 } else { 0.0 })
        .collect();
    let norm = (ree0 * ruu0).sqrt();
    let cross: Vec<f64> = (0..=lags)
        .map(|l| if norm > 0.0 { r(&e, &u, l) / norm } else { 0.0 })
        .collect();
    let max_abs = |v: &[f64]| v.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    Whiteness {
        lags,
        bound_99: bound,
        max_abs_autocorr: max_abs(&autocorr),
        autocorr_outside: autocorr.iter().filter(|x| x.abs() > bound).count(),
        max_abs_crosscorr_u: max_abs(&cross),
        crosscorr_outside: cross.iter().filter(|x| x.abs() > bound).count(),
        autocorr,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn chirp(n: usize, d: f64) -> Vec<f64> {
        (0..n)
            .map(|k| {
                let t = k as f64 * d;
                (std::f64::consts::TAU * (0.2 * t + 0.2 * t * t)).sin()
            })
            .collect()
    }

    #[test]
    fn recovers_gp_from_noise_free_data() {
        let gp = SecondOrder {
            b0: 2900.0,
            a1: 110.0,
            a0: 2000.0,
        };
        let u = chirp(1500, 0.02);
        let y = gp.simulate(&u, 0.02);
        let f = fit_output_error(&u, &y, 0.02).unwrap();
        for (got, want) in [
            (f.model.b0, 2900.0),
            (f.model.a1, 110.0),
            (f.model.a0, 2000.0),
        ] {
            assert!((got / want - 1.0).abs() < 1e-6, "{:?}", f.model);
        }
        assert!(f.fit_pct > 99.99);
        let p = f.model.poles();
        assert!((p[0].re + 22.984).abs() < 1e-2 && (p[1].re + 87.016).abs() < 1e-2);
    }

    #[test]
    fn complex_poles_and_flat_data() {
        let m = SecondOrder {
            b0: 1.0,
            a1: 2.0,
            a0: 5.0,
        };
        let p = m.poles();
        assert!((p[0].re + 1.0).abs() < 1e-12 && (p[1].im - 2.0).abs() < 1e-12);
        assert!(matches!(
            fit_output_error(&[1.0; 50], &[0.5; 50], 0.02),
            Err(FitError::Data(_))
        ));
    }

    #[test]
    fn whiteness_of_white_and_of_coloured_noise() {
        use rand::SeedableRng;
        use rand_distr::{Distribution, StandardNormal};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let e: Vec<f64> = (0..4000).map(|_| StandardNormal.sample(&mut rng)).collect();
        let u: Vec<f64> = (0..4000).map(|_| StandardNormal.sample(&mut rng)).collect();
        assert!(whiteness(&e, &u).max_abs_autocorr < 0.06);
        let coloured: Vec<f64> = e.windows(5).map(|w| w.iter().sum()).collect();
        let w = whiteness(&coloured, &u);
        assert!(!w.white() && w.autocorr[0] > 0.7);
    }
}
