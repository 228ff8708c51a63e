//! Linear-systems arithmetic shared by the controllers and the rig models:
//! the continuous Lyapunov equation and exact zero-order-hold
//! discretisation, both with nalgebra (Kronecker product + LU solve,
//! matrix exponential).

use nalgebra::DMatrix;

/// Solves `A^T P + P A = -Q` for `P` (thesis eqs. 6.30-6.31 and 2.7), any order.
///
/// Uses the vectorised form `(I ⊗ A^T + A^T ⊗ I) vec(P) = -vec(Q)`, solved
/// with nalgebra's LU decomposition. Returns `None` if `A` and `-A` share an
/// eigenvalue (the equation is then singular), which cannot happen for the
/// Hurwitz reference models used here.
pub fn solve_continuous_lyapunov(a: &DMatrix<f64>, q: &DMatrix<f64>) -> Option<DMatrix<f64>> {
    let n = a.nrows();
    let eye = DMatrix::<f64>::identity(n, n);
    let at = a.transpose();
    let lhs = eye.kronecker(&at) + at.kronecker(&eye);
    // Column-major vec(Q), as nalgebra stores it.
    let rhs = DMatrix::from_column_slice(n * n, 1, (-q).as_slice());
    let vec_p = lhs.lu().solve(&rhs)?;
    let p = DMatrix::from_column_slice(n, n, vec_p.as_slice());
    // Symmetrise to remove rounding asymmetry.
    Some((&p + p.transpose()) * 0.5)
}

/// Exact ZOH discretisation of `x' = A x + B u` at interval `dt_s`:
/// `Φ = e^{A dt}`, `Γ = ∫_0^dt e^{A s} ds B`, both read from the exponential of
/// the augmented matrix `[[A, B], [0, 0]] dt` (Van Loan's method).
pub fn zoh(a: &DMatrix<f64>, b: &DMatrix<f64>, dt_s: f64) -> (DMatrix<f64>, DMatrix<f64>) {
    let n = a.nrows();
    let m = b.ncols();
    let mut aug = DMatrix::<f64>::zeros(n + m, n + m);
    aug.view_mut((0, 0), (n, n)).copy_from(a);
    aug.view_mut((0, n), (n, m)).copy_from(b);
    let e = (aug * dt_s).exp();
    (
        e.view((0, 0), (n, n)).into_owned(),
        e.view((0, n), (n, m)).into_owned(),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn first_order_lyapunov_is_ts_over_8() {
        let ts = 0.35;
        let a = DMatrix::from_element(1, 1, -4.0 / ts);
        let p = solve_continuous_lyapunov(&a, &DMatrix::identity(1, 1)).unwrap();
        assert!((p[(0, 0)] - ts / 8.0).abs() < 1e-12);
    }

    #[test]
    fn zoh_of_integrator_is_dt() {
        let a = DMatrix::from_element(1, 1, 0.0);
        let b = DMatrix::from_element(1, 1, 1.0);
        let (phi, gam) = zoh(&a, &b, 0.02);
        assert!((phi[(0, 0)] - 1.0).abs() < 1e-15);
        assert!((gam[(0, 0)] - 0.02).abs() < 1e-15);
    }
}
