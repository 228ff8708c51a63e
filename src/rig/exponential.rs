//! Exact (exponential) discretisation of a 4-state linear system driven by
//! three inputs, for the `esh` model's exponential integrator.
//!
//! For `s' = A s + B w(t)` over one step of length h with the input varying
//! linearly, `w(t) = w0 + (w1 - w0) t/h`, the exact solution is
//! `s(h) = Phi s0 + G0 w0 + G1 (w1 - w0)` with `Phi = e^{Ah}`,
//! `G0 = int_0^h e^{A tau} d tau B` and
//! `G1 = int_0^h e^{A (h - tau)} (tau / h) d tau B`. All three come from one
//! matrix exponential of the block matrix `[[A h, B h, 0], [0, 0, I], [0, 0, 0]]`
//! (Van Loan, "Computing integrals involving the matrix exponential",
//! IEEE Trans. Automatic Control 23(3), 1978, eq. 1.1 and theorem 1): its
//! top row of blocks is `[Phi, G0, G1]`.
//!
//! Everything is on the stack (`SMatrix`), so rebuilding the matrices inside
//! the control loop allocates nothing.

use nalgebra::{SMatrix, SVector};

/// Number of states.
pub(super) const N: usize = 4;
/// Number of inputs.
pub(super) const M: usize = 3;
const AUG: usize = N + 2 * M;

/// The discretised system for one step length.
#[derive(Debug, Clone, Copy)]
pub(super) struct LinearStep {
    phi: SMatrix<f64, N, N>,
    g0: SMatrix<f64, N, M>,
    g1: SMatrix<f64, N, M>,
}

impl LinearStep {
    /// Discretises `(a, b)` for step `h_s`.
    pub(super) fn new(a: &SMatrix<f64, N, N>, b: &SMatrix<f64, N, M>, h_s: f64) -> LinearStep {
        let mut big = SMatrix::<f64, AUG, AUG>::zeros();
        big.fixed_view_mut::<N, N>(0, 0).copy_from(&(a * h_s));
        big.fixed_view_mut::<N, M>(0, N).copy_from(&(b * h_s));
        for i in 0..M {
            big[(N + i, N + M + i)] = 1.0;
        }
        let e = big.exp();
        LinearStep {
            phi: e.fixed_view::<N, N>(0, 0).into_owned(),
            g0: e.fixed_view::<N, M>(0, N).into_owned(),
            g1: e.fixed_view::<N, M>(0, N + M).into_owned(),
        }
    }

    /// The state after one step with the input held at `w0` (zero-order hold).
    #[inline]
    pub(super) fn hold(&self, s0: &SVector<f64, N>, w0: &SVector<f64, M>) -> SVector<f64, N> {
        self.phi * s0 + self.g0 * w0
    }

    /// The correction to [`LinearStep::hold`] when the input ramps from `w0`
    /// to `w0 + dw` over the step (first-order hold).
    #[inline]
    pub(super) fn ramp(&self, dw: &SVector<f64, M>) -> SVector<f64, N> {
        self.g1 * dw
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A damped oscillator with a constant and a ramped force: the
    /// discretised step agrees with a fine RK4 integration to 1e-9.
    #[test]
    fn matches_fine_rk4_on_a_damped_oscillator_with_ramp_input() {
        let mut a = SMatrix::<f64, N, N>::zeros();
        a[(0, 0)] = -50.0;
        a[(1, 1)] = -5.0;
        a[(1, 0)] = 3.0;
        a[(2, 3)] = 1.0;
        a[(3, 2)] = -4.0e6;
        a[(3, 3)] = -80.0;
        a[(3, 1)] = 2.0;
        let mut b = SMatrix::<f64, N, M>::zeros();
        b[(0, 0)] = 50.0;
        b[(1, 1)] = 1.0;
        b[(3, 2)] = 1.0;
        let h = 1e-3;
        let st = LinearStep::new(&a, &b, h);
        let s0 = SVector::<f64, N>::new(0.1, -0.2, 1e-4, 0.3);
        let w0 = SVector::<f64, M>::new(1.0, 2.0, 300.0);
        let dw = SVector::<f64, M>::new(0.0, -1.0, 500.0);
        let exact = st.hold(&s0, &w0) + st.ramp(&dw);
        let f = |t: f64, s: &SVector<f64, N>| a * s + b * (w0 + dw * (t / h));
        let n = 20_000;
        let k = h / n as f64;
        let mut s = s0;
        for i in 0..n {
            let t = i as f64 * k;
            let k1 = f(t, &s);
            let k2 = f(t + k / 2.0, &(s + k1 * (k / 2.0)));
            let k3 = f(t + k / 2.0, &(s + k2 * (k / 2.0)));
            let k4 = f(t + k, &(s + k3 * k));
            s += (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (k / 6.0);
        }
        for i in 0..N {
            let scale = s[i].abs().max(1e-6);
            assert!(
                (exact[i] - s[i]).abs() / scale < 1e-9,
                "state {i}: {} vs {}",
                exact[i],
                s[i]
            );
        }
    }
}
