//! Reductions that keep the dominant (slowest) poles of `G0`: dominant mode
//! (3.9, Davison: the retained modes with their own residues, i.e. modal
//! truncation), Padé with dominant mode (3.7, generalised Padé: retained
//! poles, partial Padé numerator 3.33) and dominant eigenvalue with
//! frequency matching (3.15: retained poles, numerator fitted to the
//! frequency response).
//!
//! The thesis gives neither a rule for splitting a complex pair nor the
//! frequencies of its matching. Choices, documented in
//! `docs/model-reduction.md`: whole modes only (a real pole or a conjugate
//! pair); an order that would split a pair is refused with the orders that
//! are possible. Frequency matching fits the complex response at s = 0 and
//! at s = j|lambda| of every retained mode, by least squares.

use nalgebra::{Complex, DMatrix, DVector};

use super::{Part, ReduceError, poly};

/// The `k` slowest poles of `G0`, whole modes only.
fn dominant_poles(g: &Part, k: usize, m: usize) -> Result<Vec<Complex<f64>>, ReduceError> {
    let poles = poly::roots(&g.den);
    let scale = poles.iter().fold(1.0_f64, |a, z| a.max(z.norm()));
    for (i, a) in poles.iter().enumerate() {
        if poles[i + 1..]
            .iter()
            .any(|b| (a - b).norm() <= 1e-7 * scale)
        {
            return Err(ReduceError::new(
                "--den",
                "the dominant-pole methods need distinct poles; this denominator has a repeated root",
            ));
        }
    }
    // Modes: a real pole, or a conjugate pair (kept by its upper member).
    let mut modes: Vec<Vec<Complex<f64>>> = poles
        .iter()
        .filter(|z| z.im >= -1e-9 * scale)
        .map(|z| {
            if z.im.abs() <= 1e-9 * scale {
                vec![Complex::new(z.re, 0.0)]
            } else {
                vec![*z, z.conj()]
            }
        })
        .collect();
    modes.sort_by(|a, b| a[0].norm().total_cmp(&b[0].norm()));
    let mut kept = Vec::new();
    let mut possible = Vec::new();
    for mode in &modes {
        if kept.len() == k {
            break;
        }
        if kept.len() + mode.len() > k {
            // Order m (the integrators alone) and every whole-mode prefix below the model's order.
            if m > 0 {
                possible.push(m.to_string());
            }
            let mut total = 0;
            for md in &modes {
                total += md.len();
                if total < g.den.len() - 1 {
                    possible.push((total + m).to_string());
                }
            }
            return Err(ReduceError::new(
                "--order",
                format!(
                    "order {} would split the complex pair {:.4}{:+.4}j; keeping whole modes, slowest first, the orders possible are {}",
                    k + m,
                    mode[0].re,
                    mode[0].im.abs(),
                    possible.join(", ")
                ),
            ));
        }
        kept.extend(mode.iter().copied());
    }
    Ok(kept)
}

/// Dominant mode (Davison): `sum_i r_i / (s - lambda_i)` over the retained
/// poles, `r_i = N(lambda_i) / D'(lambda_i)`.
pub fn dominant_mode(g: &Part, k: usize, m: usize) -> Result<(Vec<f64>, Vec<f64>), ReduceError> {
    let kept = dominant_poles(g, k, m)?;
    let dd = poly::derivative(&g.den);
    let mut num = vec![Complex::new(0.0, 0.0); k];
    for (i, l) in kept.iter().enumerate() {
        let r = poly::eval(&g.num, *l) / poly::eval(&dd, *l);
        // r * prod_{j != i} (s - lambda_j)
        let mut p = vec![r];
        for (j, lj) in kept.iter().enumerate() {
            if j == i {
                continue;
            }
            let mut next = vec![Complex::new(0.0, 0.0); p.len() + 1];
            for (t, c) in p.iter().enumerate() {
                next[t + 1] += c;
                next[t] -= c * lj;
            }
            p = next;
        }
        for (t, c) in p.iter().enumerate() {
            num[t] += c;
        }
    }
    Ok((num.iter().map(|c| c.re).collect(), poly::from_roots(&kept)))
}

/// Padé with dominant mode: the retained poles, the partial Padé numerator.
pub fn pade_dominant(g: &Part, k: usize, m: usize) -> Result<(Vec<f64>, Vec<f64>), ReduceError> {
    let den = poly::from_roots(&dominant_poles(g, k, m)?);
    Ok((poly::pade_numerator(&g.num, &g.den, &den), den))
}

/// Dominant eigenvalue and frequency matching: the retained poles; the
/// numerator `a_0 + .. + a_{k-1} s^{k-1}` minimises the squared error of
/// `N_r(jw) = G0(jw) D_r(jw)` at w = 0 and at w = |lambda| of each retained mode.
pub fn defm(g: &Part, k: usize, m: usize) -> Result<(Vec<f64>, Vec<f64>), ReduceError> {
    let kept = dominant_poles(g, k, m)?;
    let den = poly::from_roots(&kept);
    let mut freqs = vec![0.0];
    for z in kept.iter().filter(|z| z.im >= 0.0) {
        freqs.push(z.norm());
    }
    let mut rows = Vec::new();
    let mut rhs = Vec::new();
    for w in freqs {
        let s = Complex::new(0.0, w);
        let target = poly::eval(&g.num, s) / poly::eval(&g.den, s) * poly::eval(&den, s);
        let powers: Vec<Complex<f64>> = (0..k).map(|j| s.powu(j as u32)).collect();
        rows.push(powers.iter().map(|p| p.re).collect::<Vec<f64>>());
        rhs.push(target.re);
        if w > 0.0 {
            rows.push(powers.iter().map(|p| p.im).collect());
            rhs.push(target.im);
        }
    }
    let a = DMatrix::from_fn(rows.len(), k, |i, j| rows[i][j]);
    let b = DVector::from_vec(rhs);
    let x = a.svd(true, true).solve(&b, 1e-12).map_err(|e| {
        ReduceError::new("--method", format!("defm: the frequency fit failed ({e})"))
    })?;
    Ok((x.iter().copied().collect(), den))
}
