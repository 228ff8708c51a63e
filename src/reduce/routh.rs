//! The Routh-table family of reductions: Routh approximation (3.6, eqs.
//! 3.22-3.30), Appiah's Padé methods of Hurwitz polynomial approximation
//! (3.7.2; time-moment and Markov-parameter forms) and the impulse-energy
//! approximation (3.12). All work on the integrator-free part `G0`.
//!
//! The alpha and beta tables are the thesis' tables 3.1-3.2, with two
//! corrections from Hutton and Friedland (the thesis' [18]): the expansion is
//! of the reciprocal model `(1/s) G(1/s)`, and the recursion (3.30) starts
//! from `A_{-1} = A_0 = 1`. Keeping a free integrator is the epsilon -> 0
//! limit of the thesis' fix (3.16; the tests compare the two). Why each:
//! docs/model-reduction.md.

use super::{Part, ReduceError, balanced, poly};

/// The first `k` alphas and betas of the expansion of
/// `(b_1 s^{n-1} + .. + b_n) / (a_0 s^n + .. + a_n)` (3.22, tables 3.1-3.2).
/// A zero in the first column is an error unless `eps` replaces it (the
/// thesis' fix, used by the tests).
fn alpha_beta(
    a: &[f64],
    b: &[f64],
    k: usize,
    eps: Option<f64>,
) -> Result<(Vec<f64>, Vec<f64>), ReduceError> {
    let n = a.len() - 1;
    let every = |start: usize, v: &[f64]| -> Vec<f64> {
        v.iter().skip(start).step_by(2).copied().collect()
    };
    let mut rows: Vec<Vec<f64>> = vec![every(0, a), every(1, a)];
    let mut brows: Vec<Vec<f64>> = vec![Vec::new(), every(0, b), every(1, b)];
    let scale = a.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
    let mut alphas = Vec::with_capacity(k);
    let mut betas = Vec::with_capacity(k);
    for j in 1..=n {
        for r in [j - 1, j] {
            if rows[r].first().is_none_or(|v| v.abs() <= 1e-13 * scale) {
                match eps {
                    Some(e) => {
                        if rows[r].is_empty() {
                            rows[r].push(e);
                        } else {
                            rows[r][0] = e;
                        }
                    }
                    None => {
                        return Err(ReduceError::new(
                            "--den",
                            format!(
                                "the Routh table has a zero in its first column (row {}); the denominator, free integrators aside, must be Hurwitz",
                                r + 1
                            ),
                        ));
                    }
                }
            }
        }
        let alpha = rows[j - 1][0] / rows[j][0];
        if eps.is_none() && !(alpha > 0.0) {
            return Err(ReduceError::new(
                "--den",
                format!(
                    "alpha_{j} = {alpha:.6} is not positive: the denominator, free integrators aside, is not Hurwitz (Routh needs a stable part)"
                ),
            ));
        }
        let beta = brows[j].first().copied().unwrap_or(0.0) / rows[j][0];
        let next: Vec<f64> = (0..rows[j - 1].len().saturating_sub(1))
            .map(|i| rows[j - 1][i + 1] - alpha * rows[j].get(i + 1).copied().unwrap_or(0.0))
            .collect();
        let bnext: Vec<f64> = (0..brows[j].len().saturating_sub(1))
            .map(|i| brows[j][i + 1] - beta * rows[j].get(i + 1).copied().unwrap_or(0.0))
            .collect();
        rows.push(next);
        brows.push(bnext);
        if j <= k {
            alphas.push(alpha);
            betas.push(beta);
        }
    }
    Ok((alphas, betas))
}

/// The convergents `A_k`, `B_k` of (3.30), ascending in s:
/// `A_j = alpha_j s A_{j-1} + A_{j-2}`, `B_j = alpha_j s B_{j-1} + B_{j-2} + beta_j`,
/// from `A_{-1} = A_0 = 1`, `B_{-1} = B_0 = 0`.
fn convergents(alphas: &[f64], betas: &[f64]) -> (Vec<f64>, Vec<f64>) {
    let (mut a2, mut a1) = (vec![1.0], vec![1.0]);
    let (mut b2, mut b1) = (vec![0.0], vec![0.0]);
    for (alpha, beta) in alphas.iter().zip(betas) {
        let step = |prev: &[f64], prev2: &[f64], add: f64| -> Vec<f64> {
            let mut p = vec![0.0; prev.len() + 1];
            for (i, c) in prev.iter().enumerate() {
                p[i + 1] += alpha * c;
            }
            for (i, c) in prev2.iter().enumerate() {
                p[i] += c;
            }
            p[0] += add;
            p
        };
        let a = step(&a1, &a2, 0.0);
        let b = step(&b1, &b2, *beta);
        (a2, a1) = (a1, a);
        (b2, b1) = (b1, b);
    }
    (a1, b1)
}

/// The Routh approximant of order `k` of `num/den` (ascending), by the
/// expansion of the reciprocal model; returns (num, den) ascending.
fn reciprocal_routh(
    num: &[f64],
    den: &[f64],
    k: usize,
    eps: Option<f64>,
) -> Result<(Vec<f64>, Vec<f64>), ReduceError> {
    // The reciprocal's denominator, highest power first, is `den` ascending;
    // its numerator likewise.
    let n = den.len() - 1;
    let b: Vec<f64> = (0..n).map(|i| num.get(i).copied().unwrap_or(0.0)).collect();
    let (alphas, betas) = alpha_beta(den, &b, k, eps)?;
    let (a_k, b_k) = convergents(&alphas, &betas);
    // Back from the reciprocal: R(s) = (1/s) R^(1/s) reverses both polynomials.
    let mut rden: Vec<f64> = a_k.iter().rev().copied().collect();
    let mut rnum: Vec<f64> = (0..k)
        .map(|i| b_k.get(k - 1 - i).copied().unwrap_or(0.0))
        .collect();
    poly::monic(&mut rnum, &mut rden);
    Ok((rnum, rden))
}

/// Routh approximation (3.6) of `G0` to order `k`.
pub fn routh(g: &Part, k: usize) -> Result<(Vec<f64>, Vec<f64>), ReduceError> {
    reciprocal_routh(&g.num, &g.den, k, None)
}

/// The low-frequency Hurwitz approximant of `den` of degree `k` (Appiah's
/// time-moment form; the Routh approximant's denominator), ascending, monic.
fn hurwitz_time_moments(g: &Part, k: usize) -> Result<Vec<f64>, ReduceError> {
    Ok(reciprocal_routh(&g.num, &g.den, k, None)?.1)
}

/// Padé-Hurwitz (3.7.2, time moments): the Hurwitz approximant as
/// denominator, the partial Padé numerator (3.33).
pub fn pade_hurwitz(g: &Part, k: usize) -> Result<(Vec<f64>, Vec<f64>), ReduceError> {
    let den = hurwitz_time_moments(g, k)?;
    Ok((poly::pade_numerator(&g.num, &g.den, &den), den))
}

/// Padé-Hurwitz, Markov-parameter form: the high-frequency Hurwitz
/// approximant (the convergent of the model's own Routh table, which keeps
/// the top coefficients), partial Padé numerator.
pub fn pade_hurwitz_markov(g: &Part, k: usize) -> Result<(Vec<f64>, Vec<f64>), ReduceError> {
    let desc: Vec<f64> = g.den.iter().rev().copied().collect();
    let n = desc.len() - 1;
    let (alphas, _) = alpha_beta(&desc, &vec![0.0; n], k, None)?;
    let (mut den, _) = convergents(&alphas, &vec![0.0; alphas.len()]);
    let mut unit = [1.0];
    poly::monic(&mut unit, &mut den);
    Ok((poly::pade_numerator(&g.num, &g.den, &den), den))
}

/// Impulse energy (3.12): the Routh denominator, the partial Padé numerator
/// scaled by one factor so that the reduced model's impulse-response energy
/// `integral g_r(t)^2 dt` equals `G0`'s (the criterion of 3.12; Lucas).
pub fn impulse_energy(g: &Part, k: usize) -> Result<(Vec<f64>, Vec<f64>), ReduceError> {
    let (mut num, den) = pade_hurwitz(g, k)?;
    let target = balanced::impulse_energy(&g.num, &g.den)?;
    let have = balanced::impulse_energy(&num, &den)?;
    if !(have > 0.0) {
        return Err(ReduceError::new(
            "--method",
            "impulse-energy: the Padé numerator is zero for this model; no energy to match",
        ));
    }
    let f = (target / have).sqrt();
    num.iter_mut().for_each(|c| *c *= f);
    Ok((num, den))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The thesis' epsilon fix on the whole model (integrator included)
    /// tends to the reduction of the integrator-free part as epsilon -> 0.
    #[test]
    fn epsilon_fix_is_the_integrator_kept() {
        // A3, A4 and A5 of Table 5.1 ([A], accumulators on), ascending.
        let models: [(&[f64], &[f64]); 3] = [
            (&[2830.0], &[0.0, 333.44, 17.6, 1.0]),
            (&[9.11e4], &[0.0, 9002.56, 813.62, 30.52, 1.0]),
            (&[5.6746e6], &[0.0, 591466.0, 48099.5, 2297.81, 63.8, 1.0]),
        ];
        for (num, den) in models {
            let n = den.len() - 1;
            for k in 2..n {
                let (en, ed) = reciprocal_routh(num, den, k, Some(1e-10)).unwrap();
                let part = Part {
                    num: num.to_vec(),
                    den: den[1..].to_vec(),
                };
                let (pn, mut pd) = routh(&part, k - 1).unwrap();
                pd.insert(0, 0.0);
                for (x, y) in en.iter().zip(&pn) {
                    assert!(
                        (x - y).abs() <= 1e-6 * y.abs().max(1.0),
                        "num {en:?} vs {pn:?}"
                    );
                }
                for (x, y) in ed.iter().zip(&pd) {
                    assert!(
                        (x - y).abs() <= 1e-6 * y.abs().max(1.0),
                        "den {ed:?} vs {pd:?}"
                    );
                }
            }
        }
    }

    #[test]
    fn routh_at_full_order_is_the_model() {
        let part = Part {
            num: vec![2900.0],
            den: vec![2000.0, 110.0, 1.0],
        };
        let (n, d) = reciprocal_routh(&part.num, &part.den, 2, None).unwrap();
        assert!((d[0] - 2000.0).abs() < 1e-9 && (d[1] - 110.0).abs() < 1e-9);
        assert!((n[0] - 2900.0).abs() < 1e-9 && n[1].abs() < 1e-9);
    }

    #[test]
    fn unstable_denominators_are_refused() {
        let part = Part {
            num: vec![1.0],
            den: vec![1.0, -1.0, 1.0],
        };
        assert_eq!(routh(&part, 1).unwrap_err().option, "--den");
    }
}
