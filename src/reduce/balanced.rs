//! Balanced truncation (3.11, eqs. 3.42-3.51; Moore) of the stable part of
//! a model, with its free integrators added back, and the impulse-response
//! energy the impulse-energy method matches (3.12).
//!
//! With a free integrator the Gramians (3.43-3.44) do not exist. The
//! thesis balanced "antigrammians" instead (3.16) and printed
//! 74.71/(s(s+8.8)) for the rig (Table 3.4). This module does the textbook
//! alternative: the additive split `G = Q(s)/s^m + R(s)/D0(s)` (Q from the
//! first m Taylor coefficients of `s^m G`), Moore's square-root balanced
//! truncation of the stable `R/D0` (Gramians from the Lyapunov equations
//! 3.50 by `linalg::solve_continuous_lyapunov`), then `Q/s^m` added back
//! (its result on G_p3, with the Hankel singular values:
//! docs/model-reduction.md).

use nalgebra::DMatrix;

use super::{Part, ReduceError, poly};
use crate::linalg::solve_continuous_lyapunov;

/// The controllable canonical realisation of the strictly proper `num/den`
/// (ascending, `den` of degree n).
fn realise(num: &[f64], den: &[f64]) -> (DMatrix<f64>, DMatrix<f64>, DMatrix<f64>) {
    let n = den.len() - 1;
    let lead = den[n];
    let mut a = DMatrix::<f64>::zeros(n, n);
    for i in 0..n - 1 {
        a[(i, i + 1)] = 1.0;
    }
    for j in 0..n {
        a[(n - 1, j)] = -den[j] / lead;
    }
    let mut b = DMatrix::<f64>::zeros(n, 1);
    b[(n - 1, 0)] = 1.0;
    let c = DMatrix::from_fn(1, n, |_, j| num.get(j).copied().unwrap_or(0.0) / lead);
    (a, b, c)
}

/// The transfer function of `(a, b, c)` by Faddeev-LeVerrier, ascending.
fn transfer(a: &DMatrix<f64>, b: &DMatrix<f64>, c: &DMatrix<f64>) -> (Vec<f64>, Vec<f64>) {
    let n = a.nrows();
    let eye = DMatrix::<f64>::identity(n, n);
    let mut m = eye.clone();
    let mut den = vec![1.0];
    let mut num = Vec::with_capacity(n);
    for k in 1..=n {
        num.push((c * &m * b)[(0, 0)]);
        let am = a * &m;
        let ck = -am.trace() / k as f64;
        den.push(ck);
        m = am + &eye * ck;
    }
    num.reverse();
    den.reverse();
    (num, den)
}

fn stable(den: &[f64]) -> Result<(), ReduceError> {
    if let Some(z) = poly::roots(den).iter().find(|z| !(z.re < 0.0)) {
        return Err(ReduceError::new(
            "--den",
            format!(
                "the denominator, free integrators aside, has the pole {:.6}{:+.6}j; balancing and impulse energy need a stable part",
                z.re, z.im
            ),
        ));
    }
    Ok(())
}

/// The controllability and observability Gramians of `(a, b, c)` (3.50).
fn gramians(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    c: &DMatrix<f64>,
) -> Result<(DMatrix<f64>, DMatrix<f64>), ReduceError> {
    let fail = || ReduceError::new("--den", "the Lyapunov equation of the Gramians is singular");
    // solve_continuous_lyapunov(X, Q) solves X^T P + P X = -Q.
    let wc = solve_continuous_lyapunov(&a.transpose(), &(b * b.transpose())).ok_or_else(fail)?;
    let wo = solve_continuous_lyapunov(a, &(c.transpose() * c)).ok_or_else(fail)?;
    Ok((wc, wo))
}

/// The impulse-response energy `integral_0^inf g(t)^2 dt = C Wc C^T` of the
/// stable, strictly proper `num/den` (ascending).
pub fn impulse_energy(num: &[f64], den: &[f64]) -> Result<f64, ReduceError> {
    stable(den)?;
    let (a, b, c) = realise(num, den);
    let (wc, _) = gramians(&a, &b, &c)?;
    Ok((&c * wc * c.transpose())[(0, 0)])
}

/// A balanced truncation: the reduced model (ascending, integrators
/// included) and the Hankel singular values of the stable part.
pub struct Balanced {
    /// Numerator, ascending.
    pub num: Vec<f64>,
    /// Denominator, ascending, with the `m` integrators.
    pub den: Vec<f64>,
    /// Hankel singular values of the stable part, largest first.
    pub hankel_singular_values: Vec<f64>,
}

/// Balanced truncation of `G0 / s^m` to order `k + m` (k states of the stable part kept).
pub fn balanced(g: &Part, k: usize, m: usize) -> Result<Balanced, ReduceError> {
    let n0 = g.den.len() - 1;
    // G = Q/s^m + R/D0 with N = Q D0 + R s^m.
    let q = poly::moments(&g.num, &g.den, m);
    let mut rem = g.num.clone();
    rem.resize(rem.len().max(n0 + m), 0.0);
    if !q.is_empty() {
        for (i, c) in poly::mul(&q, &g.den).iter().enumerate() {
            if i < rem.len() {
                rem[i] -= c;
            }
        }
    }
    let r: Vec<f64> = rem[m..].iter().take(n0).copied().collect();
    stable(&g.den)?;
    let (a, b, c) = realise(&r, &g.den);
    let (wc, wo) = gramians(&a, &b, &c)?;
    let not_minimal = || {
        ReduceError::new(
            "--num",
            "balanced: the stable part is not minimal (a zero cancels a pole); cancel it first",
        )
    };
    let lc = wc.cholesky().ok_or_else(not_minimal)?.l();
    let lo = wo.cholesky().ok_or_else(not_minimal)?.l();
    let svd = (lo.transpose() * &lc).svd(true, true);
    let (u, vt) = (
        svd.u.ok_or_else(not_minimal)?,
        svd.v_t.ok_or_else(not_minimal)?,
    );
    let sig = svd.singular_values;
    if sig.iter().any(|s| !(*s > 1e-14 * sig[0])) {
        return Err(not_minimal());
    }
    let s_half = DMatrix::from_diagonal(&sig.map(|s| 1.0 / s.sqrt()));
    let t = &lc * vt.transpose() * &s_half;
    let ti = &s_half * u.transpose() * lo.transpose();
    let ab = &ti * &a * &t;
    let bb = &ti * &b;
    let cb = &c * &t;
    let (nr, dr) = if k == 0 {
        (vec![0.0], vec![1.0])
    } else {
        transfer(
            &ab.view((0, 0), (k, k)).into_owned(),
            &bb.view((0, 0), (k, 1)).into_owned(),
            &cb.view((0, 0), (1, k)).into_owned(),
        )
    };
    // G_r = (Q D_r + N_r s^m) / (s^m D_r)
    let mut num = if q.is_empty() {
        vec![0.0]
    } else {
        poly::mul(&q, &dr)
    };
    num.resize(num.len().max(nr.len() + m), 0.0);
    for (i, c) in nr.iter().enumerate() {
        num[i + m] += c;
    }
    let mut den = vec![0.0; m];
    den.extend_from_slice(&dr);
    Ok(Balanced {
        num,
        den,
        hankel_singular_values: sig.iter().copied().collect(),
    })
}
