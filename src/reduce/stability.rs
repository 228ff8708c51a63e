//! The stability-equation method (3.8, eqs. 3.34-3.41; Chen, Chang and
//! Han): the even and odd parts of numerator and denominator are factored
//! in `s^2` (3.38-3.39), the factors of largest magnitude dropped and their
//! magnitudes kept as constants (3.40), so the reduced model keeps the
//! steady state. A Hurwitz polynomial's even and odd parts have real,
//! non-positive, interlaced roots in `s^2` (Hermite-Biehler); anything else
//! is refused.

use nalgebra::Complex;

use super::{Part, ReduceError, poly};

/// `p` (a polynomial in w = s^2, ascending) reduced to degree `keep`: its
/// `keep` roots of smallest magnitude kept, the others replaced by their
/// magnitudes (`s^2 + p_i^2 -> p_i^2`, 3.40). `option` names the input in errors.
fn reduce_part(p: &[f64], keep: usize, option: &'static str) -> Result<Vec<f64>, ReduceError> {
    let mut p = p.to_vec();
    poly::trim(&mut p);
    if p.iter().all(|&c| c == 0.0) {
        return Ok(vec![0.0]);
    }
    let deg = p.len() - 1;
    if keep >= deg {
        return Ok(p);
    }
    let lead = p[deg];
    let mut w: Vec<Complex<f64>> = poly::roots(&p);
    let scale = w.iter().fold(1.0_f64, |m, z| m.max(z.norm()));
    if let Some(z) = w
        .iter()
        .find(|z| z.im.abs() > 1e-9 * scale || z.re > 1e-9 * scale)
    {
        return Err(ReduceError::new(
            option,
            format!(
                "stability-equation: a root of an even or odd part in s^2 is {:.6}{:+.6}j; the method needs real non-positive roots (a Hurwitz polynomial)",
                z.re, z.im
            ),
        ));
    }
    w.sort_by(|a, b| a.re.abs().total_cmp(&b.re.abs()));
    let kept: Vec<Complex<f64>> = w[..keep]
        .iter()
        .map(|z| Complex::new(z.re.min(0.0), 0.0))
        .collect();
    let dropped: f64 = w[keep..].iter().map(|z| -z.re).product();
    Ok(poly::from_roots(&kept)
        .iter()
        .map(|c| c * lead * dropped)
        .collect())
}

/// Splits `p` (ascending in s) into its even and odd parts as polynomials in s^2.
fn even_odd(p: &[f64]) -> (Vec<f64>, Vec<f64>) {
    let e = p.iter().step_by(2).copied().collect();
    let o: Vec<f64> = p.iter().skip(1).step_by(2).copied().collect();
    (e, if o.is_empty() { vec![0.0] } else { o })
}

/// Joins even and odd parts (in s^2) back into a polynomial in s.
fn join(e: &[f64], o: &[f64]) -> Vec<f64> {
    let mut p = vec![0.0; (2 * e.len()).max(2 * o.len() + 1)];
    for (i, c) in e.iter().enumerate() {
        p[2 * i] = *c;
    }
    for (i, c) in o.iter().enumerate() {
        p[2 * i + 1] = *c;
    }
    poly::trim(&mut p);
    p
}

/// A polynomial of degree `deg` (ascending in s) reduced to degree `to`.
fn reduce_poly(p: &[f64], to: usize, option: &'static str) -> Result<Vec<f64>, ReduceError> {
    let (e, o) = even_odd(p);
    let e = reduce_part(&e, to / 2, option)?;
    let o = if to == 0 {
        vec![0.0]
    } else {
        reduce_part(&o, (to - 1) / 2, option)?
    };
    Ok(join(&e, &o))
}

/// The stability-equation reduction of `G0` to order `k` (3.41).
pub fn stability_equation(g: &Part, k: usize) -> Result<(Vec<f64>, Vec<f64>), ReduceError> {
    let mut den = reduce_poly(&g.den, k, "--den")?;
    let mut num = if g.num.len() > k {
        reduce_poly(&g.num, k - 1, "--num")?
    } else {
        g.num.clone()
    };
    if den.len() != k + 1 {
        return Err(ReduceError::new(
            "--den",
            "stability-equation: the reduced denominator lost its degree (the denominator is not Hurwitz)",
        ));
    }
    poly::monic(&mut num, &mut den);
    Ok((num, den))
}
