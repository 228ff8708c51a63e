//! Minimal Control Synthesis, orders 1 and 2, exactly as the thesis's discrete
//! laws (digest "Controllers"; thesis 6.11.2 eqs. 6.23-6.31 for order 1,
//! 5.5.2 eqs. 5.22-5.23 and 2.7 for order 2).

use nalgebra::DMatrix;
use serde::{Deserialize, Serialize};

use super::Controller;
use super::lyapunov::solve_continuous_lyapunov;

/// MCS settings. Defaults are the chapter-7 values (tables 7.3-7.4).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct McsSettings {
    /// 1 (the reduced form used on the ESH machine, 6.11.2) or 2 (chapter 5).
    pub order: u8,
    /// Reference-model settling time t_s in seconds. Default 0.35 (table 7.4).
    pub ts_s: f64,
    /// Integral adaptive weight alpha. Default 0.01 (table 7.4).
    pub alpha: f64,
    /// Proportional adaptive weight beta. Default 0.001 (table 7.4).
    pub beta: f64,
    /// Signal scaling s in converter counts per volt: the adaptive law sees
    /// x, r and x_m multiplied by s. Default 204.8 = 4096 counts / 20 V, the
    /// 12-bit ±10 V converters of the ESH PC (digest, "Signal units").
    pub scale_counts_per_v: f64,
    /// Diagonal of the Lyapunov weight Q. Empty means the default:
    /// `[1]` for order 1 (6.31), `[10, 1]` for order 2 (2.7).
    pub q: Vec<f64>,
    /// Command limit in volts; the gains lock while the command sits at it
    /// (anti-windup, conference paper). Default 10.
    pub command_limit_v: f64,
    /// EMCS switching gain N in volts (3.4): adds `N y_e/(|y_e| + xi)`. Default 0 (off).
    pub emcs_n_v: f64,
    /// EMCS smoothing xi, in the scaled units of y_e. Default 1.
    pub emcs_xi: f64,
}

impl Default for McsSettings {
    fn default() -> Self {
        McsSettings {
            order: 1,
            ts_s: 0.35,
            alpha: 0.01,
            beta: 0.001,
            scale_counts_per_v: 204.8,
            q: Vec::new(),
            command_limit_v: 10.0,
            emcs_n_v: 0.0,
            emcs_xi: 1.0,
        }
    }
}

/// Values derived from [`McsSettings`] and the control interval, reported in
/// the test record so a reader can check them against the thesis.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct McsDerived {
    /// Continuous reference-model matrix A_m, row-major.
    pub am: Vec<f64>,
    /// Continuous reference-model input B_m.
    pub bm: Vec<f64>,
    /// Lyapunov weight Q diagonal actually used.
    pub q: Vec<f64>,
    /// Lyapunov solution P, row-major.
    pub p: Vec<f64>,
    /// Output weighting C_e = B_e^T P with B_e = [0 .. 0 1]^T.
    pub ce: Vec<f64>,
    /// sigma = beta - alpha D.
    pub sigma: f64,
}

/// Error in MCS settings (the CLI adds the file and field context).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum McsError {
    /// Order other than 1 or 2.
    #[error("mcs.order must be 1 or 2, got {0}")]
    Order(u8),
    /// Q of wrong length or not positive.
    #[error("mcs.q must list {0} positive diagonal entries")]
    Q(usize),
    /// Lyapunov equation did not solve.
    #[error("the Lyapunov equation for this reference model has no unique solution")]
    Lyapunov,
}

impl McsSettings {
    /// Derives A_m, B_m, P, C_e and sigma for control interval `interval_s`.
    ///
    /// Order 1: A_m = -4/t_s, B_m = 4/t_s (6.28; the thesis prints x where
    /// x_m is meant). Order 2: `A_m = [[0,1],[-w^2,-2w]]`, `B_m = [0, w^2]`,
    /// w = 4/t_s, critically damped (5.5.2). P solves A_m^T P + P A_m = -Q.
    /// B_e = [0 .. 0 1]^T, which gives C_e = t_s/8 for order 1 (6.31) and
    /// [0.01953, 0.01624] for order 2 at t_s = 0.25 s, Q = diag(10,1) (2.7).
    pub fn derive(&self, interval_s: f64) -> Result<McsDerived, McsError> {
        let n = match self.order {
            1 => 1,
            2 => 2,
            o => return Err(McsError::Order(o)),
        };
        let q: Vec<f64> = if self.q.is_empty() {
            if n == 1 { vec![1.0] } else { vec![10.0, 1.0] }
        } else {
            self.q.clone()
        };
        if q.len() != n || q.iter().any(|v| !(*v > 0.0) || !v.is_finite()) {
            return Err(McsError::Q(n));
        }
        let w = 4.0 / self.ts_s;
        let (am, bm) = if n == 1 {
            (DMatrix::from_row_slice(1, 1, &[-w]), vec![w])
        } else {
            (
                DMatrix::from_row_slice(2, 2, &[0.0, 1.0, -w * w, -2.0 * w]),
                vec![0.0, w * w],
            )
        };
        let qm = DMatrix::from_diagonal(&nalgebra::DVector::from_vec(q.clone()));
        let p = solve_continuous_lyapunov(&am, &qm).ok_or(McsError::Lyapunov)?;
        let ce: Vec<f64> = p.row(n - 1).iter().copied().collect();
        let row_major = |m: &DMatrix<f64>| m.transpose().as_slice().to_vec();
        Ok(McsDerived {
            am: row_major(&am),
            bm,
            q,
            p: row_major(&p),
            ce,
            sigma: self.beta - self.alpha * interval_s,
        })
    }
}

/// The discrete reference model, forward Euler as in the thesis (5.22-5.23
/// for order 2; the same rule for order 1), with x_m(0) = 0.
///
/// Order 1: x_m(k) = (1 - 4D/t_s) x_m(k-1) + (4D/t_s) r(k-1).
/// Order 2: x_m1(k) = x_m1(k-1) + D x_m2(k-1);
/// x_m2(k) = -(16D/t_s^2) x_m1(k-1) + (1 - 8D/t_s) x_m2(k-1) + (16D/t_s^2) r(k-1).
///
/// Also used by the executive to measure P+I against the same model, so
/// that ISE figures of both controllers are comparable.
#[derive(Debug, Clone, Copy)]
pub struct ReferenceModel {
    order: u8,
    a1: f64,
    b1: f64,
    d: f64,
    c21: f64,
    c22: f64,
    xm: [f64; 2],
    r_prev: f64,
    started: bool,
}

impl ReferenceModel {
    /// A model of `order` (1 or 2) with settling time `ts_s` at interval `d_s`.
    pub fn new(order: u8, ts_s: f64, d_s: f64) -> ReferenceModel {
        ReferenceModel {
            order,
            a1: 1.0 - 4.0 * d_s / ts_s,
            b1: 4.0 * d_s / ts_s,
            d: d_s,
            c21: 16.0 * d_s / (ts_s * ts_s),
            c22: 1.0 - 8.0 * d_s / ts_s,
            xm: [0.0; 2],
            r_prev: 0.0,
            started: false,
        }
    }

    /// Advances to tick k given r(k) and returns x_m(k) (first state). The
    /// first call returns x_m(0) = 0.
    #[inline]
    pub fn step(&mut self, r: f64) -> [f64; 2] {
        if self.started {
            let [x1, x2] = self.xm;
            self.xm = if self.order == 1 {
                [self.a1 * x1 + self.b1 * self.r_prev, 0.0]
            } else {
                [
                    x1 + self.d * x2,
                    -self.c21 * x1 + self.c22 * x2 + self.c21 * self.r_prev,
                ]
            };
        }
        self.started = true;
        self.r_prev = r;
        self.xm
    }

    /// Restarts the model at output `x1` with zero rate (bumpless mode switch).
    pub fn reset_to(&mut self, x1: f64) {
        self.xm = [x1, 0.0];
        self.r_prev = x1;
        self.started = true;
    }
}

/// Minimal Control Synthesis controller, discrete form (6.23-6.27):
///
/// u(k) = K(k) x(k) + K_r(k) r(k)
/// K(k) = K(k-1) + beta y_e(k) x(k) - sigma y_e(k-1) x(k-1)
/// K_r(k) = K_r(k-1) + beta y_e(k) r(k) - sigma y_e(k-1) r(k-1)
/// y_e(k) = C_e (x_m(k) - x(k)), sigma = beta - alpha D
///
/// with `x = [y]` for order 1 and `x = [y, (y(k)-y(k-1))/D]` for order 2, all
/// signals scaled by s (counts per volt), command u/s volts. Initial gains
/// and past values are zero (K(-1) = K_r(-1) = 0, y_e(-1) = 0).
///
/// Anti-windup, as the conference paper at the end of the thesis states it:
/// "during periods of saturation ... the adaptive gains are locked at their
/// current values, and then released when |u| < limit". A tick whose
/// command (with the just-updated gains) reaches the limit locks the gains;
/// while locked, the command is computed with the locked gains and clamped,
/// and the lock is released on the first tick where that command is back
/// inside the limit. The past values y_e(k-1), x(k-1), r(k-1) always advance.
///
/// Known consequence, kept because it is the thesis's rule: gains locked at
/// values that saturate for every reachable state (for example a positive
/// feedback gain K with 1.45 K > 1 on G_p) never release. With the default
/// counts scaling this happens on `nominal` for square waves of 2.2 V and
/// more (the adaptation increments grow with the square of the signal); the
/// test record then shows the saturation and a tripped limit.
#[derive(Debug, Clone)]
pub struct Mcs {
    settings: McsSettings,
    derived: McsDerived,
    interval_s: f64,
    ce: [f64; 2],
    model: ReferenceModel,
    k: [f64; 2],
    kr: f64,
    ye_prev: f64,
    x_prev: [f64; 2],
    r_prev: f64,
    y_prev_v: f64,
    xm_v: f64,
    locked: bool,
    /// Bumpless-transfer offset added to the command, V, and its decay per tick.
    offset_v: f64,
    offset_decay: f64,
}

impl Mcs {
    /// Builds the controller for control interval `interval_s`.
    pub fn new(settings: McsSettings, interval_s: f64) -> Result<Mcs, McsError> {
        let derived = settings.derive(interval_s)?;
        let mut ce = [0.0; 2];
        ce[..derived.ce.len()].copy_from_slice(&derived.ce);
        let model = ReferenceModel::new(settings.order, settings.ts_s, interval_s);
        let offset_decay = (-interval_s / settings.ts_s).exp();
        Ok(Mcs {
            settings,
            derived,
            interval_s,
            ce,
            model,
            k: [0.0; 2],
            kr: 0.0,
            ye_prev: 0.0,
            x_prev: [0.0; 2],
            r_prev: 0.0,
            y_prev_v: 0.0,
            xm_v: 0.0,
            locked: false,
            offset_v: 0.0,
            offset_decay,
        })
    }

    /// Bumpless transfer into this loop (a mode switch, or the start after
    /// specimen protect): the reference model restarts at the measured
    /// `y_v` with zero rate, the past values are set as if the loop had been
    /// resting at `y_v`, the adaptive gains K and K_r carry over unchanged,
    /// and the difference between the command the rig holds (`u_last_v`) and
    /// what the gains would give at rest is added as an offset that decays
    /// with the reference model's time constant t_s (a careful engineer's
    /// choice: the thesis has no mode switching; the decay hands the command
    /// to the adaptation, as the integral of the gains takes over, at the
    /// speed the closed loop is asked to have).
    pub fn transfer(&mut self, y_v: f64, u_last_v: f64) {
        let s = self.settings.scale_counts_per_v;
        self.model.reset_to(s * y_v);
        self.xm_v = y_v;
        self.ye_prev = 0.0;
        self.x_prev = [s * y_v, 0.0];
        self.r_prev = s * y_v;
        self.y_prev_v = y_v;
        self.locked = false;
        let u_rest = (self.k[0] * s * y_v + self.kr * s * y_v) / s;
        self.offset_v = if (u_last_v - u_rest).is_finite() {
            u_last_v - u_rest
        } else {
            0.0
        };
    }

    /// The bumpless-transfer offset still in the command, V.
    pub fn transfer_offset_v(&self) -> f64 {
        self.offset_v
    }

    /// The settings in use.
    pub fn settings(&self) -> &McsSettings {
        &self.settings
    }

    /// The derived values (A_m, B_m, P, C_e, sigma).
    pub fn derived(&self) -> &McsDerived {
        &self.derived
    }

    /// Reference-model output x_m(k) of the last step, in load volts.
    pub fn model_output_v(&self) -> f64 {
        self.xm_v
    }

    /// True if the last step locked the gains (command at its limit).
    pub fn locked(&self) -> bool {
        self.locked
    }
}

impl Controller for Mcs {
    #[inline]
    fn step(&mut self, r_v: f64, y_v: f64) -> f64 {
        let s = self.settings.scale_counts_per_v;
        let x = if self.settings.order == 1 {
            [s * y_v, 0.0]
        } else {
            [s * y_v, s * (y_v - self.y_prev_v) / self.interval_s]
        };
        let r = s * r_v;
        let xm = self.model.step(r);
        self.xm_v = xm[0] / s;
        let ye = self.ce[0] * (xm[0] - x[0]) + self.ce[1] * (xm[1] - x[1]);
        let beta = self.settings.beta;
        let sigma = self.derived.sigma;
        let k_new = [
            self.k[0] + beta * ye * x[0] - sigma * self.ye_prev * self.x_prev[0],
            self.k[1] + beta * ye * x[1] - sigma * self.ye_prev * self.x_prev[1],
        ];
        let kr_new = self.kr + beta * ye * r - sigma * self.ye_prev * self.r_prev;
        let emcs_v = if self.settings.emcs_n_v != 0.0 {
            self.settings.emcs_n_v * ye / (ye.abs() + self.settings.emcs_xi)
        } else {
            0.0
        };
        let lim = self.settings.command_limit_v;
        let emcs_v = emcs_v + self.offset_v;
        self.offset_v *= self.offset_decay;
        let u_locked = (self.k[0] * x[0] + self.k[1] * x[1] + self.kr * r) / s + emcs_v;
        let u_v = if self.locked && !(u_locked.abs() < lim) {
            // Still saturated: gains stay locked.
            u_locked
        } else {
            // Unlocked (or released now that |u| < limit): the adaptive law runs.
            self.k = k_new;
            self.kr = kr_new;
            let u = (k_new[0] * x[0] + k_new[1] * x[1] + kr_new * r) / s + emcs_v;
            self.locked = !(u.abs() < lim);
            u
        };
        self.ye_prev = ye;
        self.x_prev = x;
        self.r_prev = r;
        self.y_prev_v = y_v;
        if u_v.is_nan() {
            0.0
        } else {
            u_v.clamp(-lim, lim)
        }
    }

    fn gains(&self) -> [f64; 3] {
        [self.k[0], self.k[1], self.kr]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ce_order1_is_ts_over_8() {
        let d = McsSettings::default().derive(0.02).unwrap();
        assert!((d.ce[0] - 0.04375).abs() < 1e-12, "{:?}", d.ce);
        assert!((d.sigma - (0.001 - 0.01 * 0.02)).abs() < 1e-15);
        assert!((d.am[0] + 4.0 / 0.35).abs() < 1e-12);
    }

    #[test]
    fn ce_order2_matches_thesis_2_7() {
        let s = McsSettings {
            order: 2,
            ts_s: 0.25,
            ..Default::default()
        };
        let d = s.derive(0.01).unwrap();
        assert!((d.ce[0] - 0.01953).abs() < 5e-6, "{:?}", d.ce);
        assert!((d.ce[1] - 0.01624).abs() < 5e-6, "{:?}", d.ce);
    }

    #[test]
    fn bad_order_and_q_are_errors() {
        assert_eq!(
            McsSettings {
                order: 3,
                ..Default::default()
            }
            .derive(0.02),
            Err(McsError::Order(3))
        );
        let s = McsSettings {
            q: vec![1.0, 2.0],
            ..Default::default()
        };
        assert_eq!(s.derive(0.02), Err(McsError::Q(1)));
    }

    #[test]
    fn reference_model_first_step_is_zero_then_euler() {
        let mut m = ReferenceModel::new(1, 0.35, 0.02);
        assert_eq!(m.step(1.0)[0], 0.0);
        let x1 = m.step(1.0)[0];
        assert!((x1 - 4.0 * 0.02 / 0.35).abs() < 1e-15);
    }

    #[test]
    fn gains_lock_at_the_command_limit() {
        let s = McsSettings {
            alpha: 1e3,
            beta: 1e2,
            command_limit_v: 1.0,
            ..Default::default()
        };
        let mut c = Mcs::new(s, 0.02).unwrap();
        let mut saw_lock = false;
        for _ in 0..50 {
            let u = c.step(5.0, 0.0);
            assert!(u.abs() <= 1.0);
            saw_lock |= c.locked();
        }
        assert!(saw_lock);
    }
}

#[cfg(test)]
mod emcs_tests {
    use super::*;

    /// The EMCS term N y_e/(|y_e| + xi) adds to the command, with the sign of
    /// y_e, and is absent by default.
    #[test]
    fn emcs_term_adds_a_switching_component() {
        let base = McsSettings {
            alpha: 0.0,
            beta: 0.0,
            ..Default::default()
        };
        let mut plain = Mcs::new(base.clone(), 0.02).unwrap();
        let mut emcs = Mcs::new(
            McsSettings {
                emcs_n_v: 0.5,
                emcs_xi: 1e-3,
                ..base
            },
            0.02,
        )
        .unwrap();
        for _ in 0..3 {
            plain.step(1.0, 0.0);
            emcs.step(1.0, 0.0);
        }
        // Zero adaptive weights: plain MCS gives 0; EMCS gives ~N (y_e > 0 >> xi).
        assert_eq!(plain.step(1.0, 0.0), 0.0);
        let u = emcs.step(1.0, 0.0);
        assert!((u - 0.5).abs() < 1e-3, "{u}");
    }
}
