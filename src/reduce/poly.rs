//! Polynomial arithmetic for the reductions, coefficients ascending
//! (index = power of s): products, evaluation at a complex point, roots
//! (eigenvalues of the companion matrix, nalgebra's Schur form), the
//! polynomial of a conjugate-closed root set, and the time moments (the
//! Taylor coefficients at s = 0) that Padé matching uses (3.33).

use nalgebra::{Complex, DMatrix};

/// Drops trailing (highest-power) zero coefficients, keeping at least one.
pub fn trim(p: &mut Vec<f64>) {
    while p.len() > 1 && p.last() == Some(&0.0) {
        p.pop();
    }
}

/// `a * b`.
pub fn mul(a: &[f64], b: &[f64]) -> Vec<f64> {
    let mut out = vec![0.0; a.len() + b.len() - 1];
    for (i, x) in a.iter().enumerate() {
        for (j, y) in b.iter().enumerate() {
            out[i + j] += x * y;
        }
    }
    out
}

/// `p(s)` at a complex `s` (Horner).
pub fn eval(p: &[f64], s: Complex<f64>) -> Complex<f64> {
    p.iter()
        .rev()
        .fold(Complex::new(0.0, 0.0), |acc, &c| acc * s + c)
}

/// The derivative of `p`.
pub fn derivative(p: &[f64]) -> Vec<f64> {
    if p.len() <= 1 {
        return vec![0.0];
    }
    p.iter()
        .enumerate()
        .skip(1)
        .map(|(i, c)| i as f64 * c)
        .collect()
}

/// The roots of `p` (degree >= 1, non-zero leading coefficient): the
/// eigenvalues of its companion matrix.
pub fn roots(p: &[f64]) -> Vec<Complex<f64>> {
    let n = p.len() - 1;
    let lead = p[n];
    let mut c = DMatrix::<f64>::zeros(n, n);
    for i in 1..n {
        c[(i, i - 1)] = 1.0;
    }
    for i in 0..n {
        c[(i, n - 1)] = -p[i] / lead;
    }
    c.complex_eigenvalues().iter().copied().collect()
}

/// The monic real polynomial with the given roots (conjugate-closed; the
/// imaginary rounding of the product is dropped).
pub fn from_roots(roots: &[Complex<f64>]) -> Vec<f64> {
    let mut p = vec![Complex::new(1.0, 0.0)];
    for r in roots {
        let mut next = vec![Complex::new(0.0, 0.0); p.len() + 1];
        for (i, c) in p.iter().enumerate() {
            next[i + 1] += c;
            next[i] -= c * r;
        }
        p = next;
    }
    p.iter().map(|c| c.re).collect()
}

/// The first `count` Taylor coefficients at s = 0 of `num/den` (`den[0] != 0`):
/// `c_j = (b_j - sum_{i=1..j} d_i c_{j-i}) / d_0`, the time moments up to sign
/// and factorials.
pub fn moments(num: &[f64], den: &[f64], count: usize) -> Vec<f64> {
    let mut c = Vec::with_capacity(count);
    for j in 0..count {
        let b = num.get(j).copied().unwrap_or(0.0);
        let s: f64 = (1..=j.min(den.len() - 1)).map(|i| den[i] * c[j - i]).sum();
        c.push((b - s) / den[0]);
    }
    c
}

/// The partial Padé numerator (3.33) of degree `k - 1` for the given reduced
/// denominator `den_r` (degree k): it matches the first `k` Taylor
/// coefficients of `num/den`, `a_j = sum_i b_i c_{j-i}`.
pub fn pade_numerator(num: &[f64], den: &[f64], den_r: &[f64]) -> Vec<f64> {
    let k = den_r.len() - 1;
    let c = moments(num, den, k);
    (0..k)
        .map(|j| {
            (0..=j)
                .map(|i| den_r.get(i).copied().unwrap_or(0.0) * c[j - i])
                .sum()
        })
        .collect()
}

/// `p` scaled to a leading coefficient of 1, and the same factor applied to `q`.
pub fn monic(q: &mut [f64], p: &mut [f64]) {
    let lead = p[p.len() - 1];
    q.iter_mut().for_each(|c| *c /= lead);
    p.iter_mut().for_each(|c| *c /= lead);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn roots_and_back() {
        // s^2 + 17.6 s + 333.44 = (s + 8.8 - 16j)(s + 8.8 + 16j)
        let r = roots(&[333.44, 17.6, 1.0]);
        assert!(
            r.iter()
                .all(|z| (z.re + 8.8).abs() < 1e-9 && (z.im.abs() - 16.0).abs() < 1e-9)
        );
        let p = from_roots(&r);
        assert!((p[0] - 333.44).abs() < 1e-9 && (p[1] - 17.6).abs() < 1e-9);
    }

    #[test]
    fn moments_of_first_order() {
        // 1/(1 + s) = 1 - s + s^2 - ...
        assert_eq!(moments(&[1.0], &[1.0, 1.0], 3), vec![1.0, -1.0, 1.0]);
    }
}
