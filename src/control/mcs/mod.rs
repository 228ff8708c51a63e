//! Minimal Control Synthesis, orders 1 and 2, exactly as the thesis's discrete
//! laws (digest "Controllers"; thesis 6.11.2 eqs. 6.23-6.31 for order 1,
//! 5.5.2 eqs. 5.22-5.23 and 2.7 for order 2).

use nalgebra::DMatrix;
use serde::{Deserialize, Serialize};

use super::Controller;
use crate::linalg::solve_continuous_lyapunov;

/// The adaptive law's signal scaling the shipped procedures use: 50 per volt.
///
/// The thesis never says in which units alpha and beta act, and the
/// adaptation rate grows with the square of this factor. 50/V is the one
/// round value consistent with all of the thesis's ESH evidence: one alpha,
/// beta (0.01, 0.001) stable on every test from 0.9 V to 5.2 V (table 7.2)
/// and in 7.3.3, with gains that settle in about 14-16 s (6.12). The first
/// default, 204.8 (the 12-bit converter's counts per volt), was a wrong
/// inference: it makes first-order MCS saturate and latch on most tests the
/// thesis ran successfully (digest, "Signal units of the adaptive law,
/// revised"; `docs/reproduction.md`, the scaling sensitivity).
pub const DEFAULT_ADAPTATION_SCALE_PER_V: f64 = 50.0;

/// Which adaptive law runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum AdaptationLaw {
    /// Exactly the thesis law (6.23-6.27): the increments grow with the
    /// square of the signal amplitude.
    #[default]
    Thesis,
    /// The thesis law with its increments divided by a normalising signal
    /// (see [`Mcs`]): the adaptation rate no longer depends on amplitude.
    #[serde(alias = "normalized")]
    Normalised,
}

/// What the adaptive gains do while the command sits at its limit.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum AntiWindup {
    /// Conditional integration: while the command is at its limit, a gain
    /// update that would push it further into the limit is skipped, and one
    /// that brings it back is taken. It cannot latch (see [`Mcs`]).
    #[default]
    Conditional,
    /// The conference paper's literal rule: the gains lock while the command
    /// saturates and are released when |u| is back inside the limit. It
    /// latches when the locked gains keep the command saturated.
    Lock,
}

/// Where the adaptive gains start.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum GainStart {
    /// From `k0` and `kr0`; both default to zero, the thesis's start (6.11.2).
    #[default]
    Given,
    /// From the final gains of the newest completed MCS test of the same
    /// procedure, material and order in the database; from `k0`, `kr0` when
    /// there is none. The session resolves it (`session`).
    Last,
}

/// Which output weighting C_e the order-2 law uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum OutputWeight {
    /// C_e = B_e^T P from the Lyapunov equation with `q` (2.19-2.20): at
    /// t_s = 0.25 s, Q = diag(10, 1) it is [0.0195, 0.0162] (4.129).
    #[default]
    Lyapunov,
    /// The actuator rig's C_e = [16/t_s^2, 4/t_s] (5.20, paper (5)), i.e.
    /// [256, 16] at t_s = 0.25 s. Order 2 only.
    Rig,
}

/// How the order-2 law measures the velocity state x_2.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum VelocityEstimate {
    /// The backward difference (y(k) - y(k-1))/D: the digest's reading of
    /// the rig (only an LVDT is described). On a 12-bit signal one count
    /// per tick is a rate of 1/(204.8 D) V/s (0.98 V/s at D = 5 ms).
    #[default]
    Difference,
    /// The backward difference through a first-order low-pass of corner
    /// `velocity_filter_hz`: v(k) = a v(k-1) + (1 - a)(y(k) - y(k-1))/D,
    /// a = exp(-2 pi f_c D) (the exact discretisation of a first-order lag
    /// driven by the differenced signal). Beyond the thesis, which never
    /// says how x_2 was obtained.
    Filtered,
}

/// The units of the order-2 rate state x_2.
///
/// The thesis writes x_2 = dy/dt (5.17, V/s on the actuator rig) and one
/// pair alpha, beta for both states. Its adaptive law multiplies the
/// regressor by itself (K changes by beta y_e x), so a state's adaptation
/// rate goes with the square of its units. On the ESH loop (D = 20 ms,
/// t_s = 0.35 s) a rate in V/s is about w = 4/t_s = 11.4 times the load in
/// V through an edge of the demand, and the rate gain K_2 adapts some 130
/// times faster than K_1: measured (elastic, seed 7, thesis law), K_2
/// reaches -2.1 s within five ticks, the rate loop then oscillates at the
/// 25 Hz Nyquist frequency with the valve at +-10 V, the paper's lock
/// latches, and the test runs its 10 cycles in that limit cycle (ISE 21-82
/// V^2 s against order 1's 0.24-0.33; en24t-d10 trips the 15 kN tracking
/// guard). `model` measures the rate on the reference model's time scale,
/// x_2 = dy/dt / w, so that both states are volts and the one signal
/// scaling ([`McsSettings::adaptation_scale_per_v`]) means the same for
/// both. It is a change of state coordinates, so A_m, B_m, P and C_e are
/// derived in them (see [`McsSettings::derive`]); the reference model and
/// the closed loop asked for are the same. Beyond the thesis, which ran
/// order 2 only on the actuator rig (where `none` is kept, to stay the
/// thesis's arithmetic).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum RateScale {
    /// x_2 = dy/dt in V/s (5.17).
    #[default]
    None,
    /// x_2 = (t_s/4) dy/dt in V: the rate over the reference model's time
    /// constant 1/w.
    Model,
}

/// How MCS takes over a load or strain loop at a mode switch
/// (`mcs.transfer`). The thesis has no mode switching; see
/// [`Mcs::transfer`] and docs/reproduction.md, "MCS across mode switches".
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum TransferRule {
    /// Scale K and K_r by one factor so that the gains' command at rest
    /// equals the held command (when that factor lies in (0, 1)); the
    /// decaying offset of `carry` covers what remains.
    #[default]
    Rescale,
    /// The gains carry over unchanged (the thesis law, untouched), and the
    /// difference to the held command is an offset that decays with t_s.
    Carry,
}

/// MCS settings. Defaults are the chapter-7 values (tables 7.3-7.4), with
/// the adaptation scale of [`DEFAULT_ADAPTATION_SCALE_PER_V`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct McsSettings {
    /// 1 (the reduced form used on the ESH machine, 6.11.2) or 2 (chapter 5).
    pub order: u8,
    /// Reference-model settling time t_s in seconds (table 7.4).
    pub ts_s: f64,
    /// Integral adaptive weight alpha (table 7.4).
    pub alpha: f64,
    /// Proportional adaptive weight beta (table 7.4).
    pub beta: f64,
    /// Signal scaling s, per volt: the adaptive law sees x, r and x_m
    /// multiplied by s, so its rate grows with s^2. Not the converter's
    /// resolution. The key `scale_counts_per_v` of older files is accepted.
    #[serde(alias = "scale_counts_per_v")]
    pub adaptation_scale_per_v: f64,
    /// The adaptive law: `thesis` or `normalised`.
    pub adaptation: AdaptationLaw,
    /// Normalised law: the floor rho of the normalising signal, V. Below it
    /// the law behaves as the thesis law scaled up; it keeps sensor noise at
    /// rest from being amplified without bound.
    pub norm_rho_v: f64,
    /// Normalised law at order 1: the signal level a, V, at which it adapts
    /// exactly as the thesis law does (envelope of y^2 + r^2 = a^2).
    pub norm_ref_v: f64,
    /// Normalised law at order 2: its level a, V. Default 1
    /// ([`DEFAULT_NORM_REF_ORDER2_V`]).
    pub norm_ref_order2_v: f64,
    /// Normalised law: release time constant of the signal envelope, s. The
    /// envelope follows a rise of y^2 + r^2 at once and decays with this
    /// time constant, so that within a load cycle the normalisation is
    /// nearly constant and does not weight peaks against valleys.
    pub norm_release_s: f64,
    /// Diagonal of the Lyapunov weight Q. Empty means the default:
    /// `[1]` for order 1 (6.31), `[10, 1]` for order 2 (2.7).
    pub q: Vec<f64>,
    /// Order 2: the output weighting C_e, `lyapunov` (default) or `rig`
    /// ([16/t_s^2, 4/t_s], 5.20).
    pub output_weight: OutputWeight,
    /// Order 2: the velocity state x_2, `difference` (default) or `filtered`.
    pub velocity: VelocityEstimate,
    /// Corner of the `filtered` velocity estimate, Hz. Default 10: about
    /// four times the bandwidth of a t_s = 0.25 s reference model (16
    /// rad/s), with half the Nyquist frequency of the 20 ms ESH loop.
    pub velocity_filter_hz: f64,
    /// Order 2: the units of the rate state x_2, `none` (default: V/s, the
    /// thesis's 5.17-5.23) or `model` (volts: x_2 = (t_s/4) dy/dt).
    pub rate_scale: RateScale,
    /// Command limit in volts.
    pub command_limit_v: f64,
    /// What the gains do at the command limit: `conditional` or `lock`.
    pub anti_windup: AntiWindup,
    /// Leakage lambda of the integral gains, 1/s (sigma-modification,
    /// beyond the thesis; 0, the default, is the thesis law): the integral
    /// part decays as K_I(k) = (1 - lambda D) K_I(k-1) + ..., so the gains
    /// stay bounded where the plant cannot follow the reference model
    /// exactly ([`Mcs`], "Leakage"). Left out of a serialised procedure
    /// when 0, so that the records of procedures without it stay as before.
    #[serde(skip_serializing_if = "is_zero")]
    pub leakage_per_s: f64,
    /// How the gains take over at a mode switch (`rescale`, the default,
    /// or `carry`, the gains unchanged). Records made before it existed
    /// carried the gains.
    pub transfer: TransferRule,
    /// EMCS switching gain N in volts (3.4): adds `N y_e/(|y_e| + xi)`; 0 is off.
    pub emcs_n_v: f64,
    /// EMCS smoothing xi, in the scaled units of y_e.
    pub emcs_xi: f64,
    /// Where the gains start: `given` (from `k0`, `kr0`) or `last`.
    pub start: GainStart,
    /// Initial feedback gains K(-1), one per state (order entries); empty
    /// means zero.
    pub k0: Vec<f64>,
    /// Initial feed-forward gain K_r(-1).
    pub kr0: f64,
}

impl Default for McsSettings {
    fn default() -> Self {
        McsSettings {
            order: 1,
            ts_s: 0.35,
            alpha: 0.01,
            beta: 0.001,
            adaptation_scale_per_v: DEFAULT_ADAPTATION_SCALE_PER_V,
            adaptation: AdaptationLaw::Thesis,
            norm_rho_v: DEFAULT_NORM_RHO_V,
            norm_ref_v: DEFAULT_NORM_REF_V,
            norm_ref_order2_v: DEFAULT_NORM_REF_ORDER2_V,
            norm_release_s: DEFAULT_NORM_RELEASE_S,
            q: Vec::new(),
            output_weight: OutputWeight::Lyapunov,
            velocity: VelocityEstimate::Difference,
            velocity_filter_hz: 10.0,
            rate_scale: RateScale::None,
            command_limit_v: 10.0,
            anti_windup: AntiWindup::Conditional,
            leakage_per_s: 0.0,
            transfer: TransferRule::Rescale,
            emcs_n_v: 0.0,
            emcs_xi: 1.0,
            start: GainStart::Given,
            k0: Vec::new(),
            kr0: 0.0,
        }
    }
}

/// Serde's test for a leakage of 0 (the thesis law), left out of records.
fn is_zero(v: &f64) -> bool {
    *v == 0.0
}

/// Default floor rho of the normalised law, V.
pub const DEFAULT_NORM_RHO_V: f64 = 0.1;
/// Default reference level a of the normalised law, V.
pub const DEFAULT_NORM_REF_V: f64 = 2.0;
/// Default level a of the normalised law at order 2, V: about the ch. 7
/// elastic set's 0.9 V, lower than order 1's 2 V. The normalised law
/// adapts as the thesis law does at a; the ch. 7 weights (alpha 0.01, beta
/// 0.001) suit order 2 at the 0.9 V the thesis ran, and the thesis law's
/// rate grows with the square of the level. Measured (elastic, esh, seed 7,
/// rate in volts, 4 Hz filter): with a = 2 V the order-2 gains swing from
/// tick to tick from the first step (n = 4.9 there): al-d10 ends by the
/// specimen check, en24t-d7 by the 15 kN tracking guard, en24t-d10
/// completes with ISE 5.1 V^2 s; with a = 1 V all four complete in
/// control, ISE 0.081-0.091 V^2 s. No thesis
/// figure: the thesis has no normalised law and no order 2 on the ESH.
pub const DEFAULT_NORM_REF_ORDER2_V: f64 = 1.0;
/// Default release time constant of the normalised law's envelope, s.
pub const DEFAULT_NORM_RELEASE_S: f64 = 5.0;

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
    /// Time unit T of the order-2 rate state x_2 = T dy/dt, s (1 for V/s).
    pub rate_time_s: f64,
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
    /// Initial gains of the wrong length or not finite.
    #[error(
        "mcs.k0 must list {0} finite gain(s) (one per state) or be empty, and mcs.kr0 must be finite"
    )]
    InitialGains(usize),
    /// `output_weight = "rig"` at order 1.
    #[error("mcs.output_weight = \"rig\" ([16/t_s^2, 4/t_s], 5.20) needs mcs.order = 2")]
    OutputWeight,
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
    ///
    /// With the rate in units T dy/dt ([`RateScale::Model`], T = 1/w) the
    /// same model reads `A_m = [[0, 1/T], [-w^2 T, -2w]]`, `B_m = [0, w^2 T]`,
    /// and P, C_e solve the Lyapunov equation in those coordinates (Q
    /// weights the states as the law sees them); the rig's C_e becomes
    /// [w^2, w/T] so that y_e is unchanged.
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
        // The rate's time unit T (x_2 = T dy/dt): 1 s, or 1/w (RateScale).
        let t = self.rate_time_s();
        let (am, bm) = if n == 1 {
            (DMatrix::from_row_slice(1, 1, &[-w]), vec![w])
        } else {
            (
                DMatrix::from_row_slice(2, 2, &[0.0, 1.0 / t, -w * w * t, -2.0 * w]),
                vec![0.0, w * w * t],
            )
        };
        let qm = DMatrix::from_diagonal(&nalgebra::DVector::from_vec(q.clone()));
        let p = solve_continuous_lyapunov(&am, &qm).ok_or(McsError::Lyapunov)?;
        let ce: Vec<f64> = match (self.output_weight, n) {
            (OutputWeight::Lyapunov, _) => p.row(n - 1).iter().copied().collect(),
            // (5.20): y_e = (16/t_s^2) x_e1 + (4/t_s) x_e2.
            (OutputWeight::Rig, 2) => vec![w * w, w / t],
            (OutputWeight::Rig, _) => return Err(McsError::OutputWeight),
        };
        let row_major = |m: &DMatrix<f64>| m.transpose().as_slice().to_vec();
        Ok(McsDerived {
            am: row_major(&am),
            bm,
            q,
            p: row_major(&p),
            ce,
            sigma: self.beta - self.alpha * interval_s,
            rate_time_s: t,
        })
    }

    /// The rate state's time unit T, s: x_2 = T dy/dt (1 at order 1).
    pub fn rate_time_s(&self) -> f64 {
        match (self.order, self.rate_scale) {
            (2, RateScale::Model) => self.ts_s / 4.0,
            _ => 1.0,
        }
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
/// signals scaled by s ([`McsSettings::adaptation_scale_per_v`]), command
/// u/s volts. Initial past values are zero (y_e(-1) = 0); the initial gains
/// K(-1), K_r(-1) are `k0`, `kr0`, zero by default as in the thesis.
///
/// **Normalised law** (`adaptation = "normalised"`, beyond the thesis). The
/// thesis increments beta y_e x grow with the square of the amplitude,
/// because both y_e and x scale with it: one alpha, beta cannot adapt well
/// at 0.2 V and stay stable at 9 V. The normalised law replaces each
/// product y_e(k) x(k) (and y_e(k) r(k)) by y_e(k) x(k) n(k) with
///
/// n(k) = (rho^2 + a^2) / (rho^2 + p(k)),
/// p(k) = max(y(k)^2 + r(k)^2, lambda p(k-1)),  lambda = exp(-D/T_rel)
///
/// (y, r in volts). This is the normalisation 1/m^2, m^2 = 1 + p/rho^2, of
/// the robust adaptive control literature (Ioannou and Sun, "Robust
/// Adaptive Control", 1996, the normalised gradient laws of ch. 4 and 8),
/// with the adaptive weights multiplied by (rho^2 + a^2)/rho^2 so that the
/// law equals the thesis law where p = a^2. Above rho the increments no
/// longer depend on amplitude (y_e x / p is a ratio); the floor rho keeps
/// noise at rest from driving the gains. The normalising signal p is an
/// envelope (fast attack, release time constant T_rel) rather than the
/// instantaneous y^2 + r^2 or a plain low-pass filter of it (Ioannou and
/// Sun's dynamic normalisation): p >= y^2 + r^2 at every tick keeps the
/// normalised regressor bounded by 1 through a step, as the static form
/// does, and a p that is nearly constant over a load cycle leaves the
/// averaged law's equilibrium where the thesis law has it. The
/// instantaneous form, measured on the 10 Hz fatigue sine with its mean
/// load, weights the valleys 5-10x more than the peaks and drove the load
/// amplitude 40 % past the demand. The same n(k) enters
/// both the beta and the sigma term (the latter through n(k-1)), so the law
/// stays the discrete form of K = integral(alpha n y_e x) + beta n y_e x.
/// With the thesis law n = 1 exactly and the arithmetic is the thesis's.
/// At order 2 with the rate in V/s ([`RateScale::None`]) only y and r enter
/// p: the rate scales with amplitude as well, and its units would dominate
/// the sum. With the rate in volts ([`RateScale::Model`]) the whole
/// regressor does, p = max(y^2 + x_2^2 + r^2, lambda p(k-1)), Ioannou and
/// Sun's m^2 = 1 + phi^T phi / rho^2: through an edge of the demand the
/// rate is as large as the load, and a law normalised by y and r alone
/// adapts 2.5 times faster than the thesis law at 0.9 V (n = 4.01/1.61)
/// and, measured (elastic, seed 7), trips the 15 kN tracking guard on
/// three of the four specimens.
///
/// **Leakage** (`leakage_per_s` = lambda, beyond the thesis; 0 by
/// default). The law above is an integrator of y_e x: where the plant
/// cannot follow the reference model exactly it has no equilibrium, and the
/// gains drift without bound. Measured (esh, al-d10, `fatigue` at 20 Hz
/// with its amplitude control, normalised law at a = 16 V, seed 1,
/// simulated): K_1 went -4.1, -8.3, -15.8, -29.7 and K_r 5.1, 8.6, 14.5,
/// 25.7 at cycles 50, 200, 1000, 5000 while the load stayed on target (the
/// two grow together, u ~ K_r (r - y), a proportional gain rising with
/// time), and at a = 32 V the valve reached its limit at cycle 522-537.
/// The remedy of the robust adaptive control literature is the
/// fixed sigma-modification (Ioannou and Kokotovic, Automatica 20(5),
/// 1984; Ioannou and Sun 1996, ch. 8, the leakage modifications): the
/// integral part of the gains decays at the rate lambda,
///
/// K_I(k) = (1 - lambda D) K_I(k-1) + (alpha D) n(k-1) y_e(k-1) x(k-1),
/// K(k) = K_I(k) + beta n(k) y_e(k) x(k),
///
/// which in the incremental form above subtracts lambda D K_I(k-1), with
/// K_I(k-1) = K(k-1) - beta n(k-1) y_e(k-1) x(k-1). The gains then settle
/// where the adaptation balances the decay, at the price of a residual
/// model-following error that an outer loop (amplitude control) takes out.
/// With lambda = 0 the arithmetic is bit for bit the law without it.
///
/// **Anti-windup.** `lock` is the conference paper's rule: "during periods
/// of saturation ... the adaptive gains are locked at their current values,
/// and then released when |u| < limit". A tick whose command (with the
/// just-updated gains) reaches the limit locks the gains; while locked, the
/// command is computed with the locked gains and clamped, and the lock is
/// released on the first tick where that command is back inside the limit.
/// It latches when the locked gains saturate for every reachable state (for
/// example a positive feedback gain K with 1.45 K > 1 on G_p): nothing can
/// then release them.
///
/// `conditional` (the default) is conditional integration, the anti-windup
/// of industrial PI loops applied to the adaptive gains: the update of tick
/// k is computed as always; if the command with the gains kept, u_kept =
/// K(k-1) x(k) + K_r(k-1) r(k), is already at the limit and the update
/// would move it further out ((u_new - u_kept) u_kept > 0), the update is
/// skipped; otherwise it is taken (and the command clamped). Judging by
/// u_kept, not u_new, matters: a first update that alone jumps past the
/// limit is taken, so the gains cannot stay stuck at zero (measured: judged
/// by u_new, a 9 V square from zero gains never moved them). It cannot
/// latch: whenever the tracking error asks the command back inside the
/// limit, the adaptive law's own update points inward and is taken.
/// It still prevents windup, because an update the saturated plant cannot
/// act on is never accumulated. Chosen over back-calculation (which needs a
/// tracking time constant the thesis gives no basis for) and over a bounded
/// lock time (which would release gains that still saturate and let them
/// wind up further).
///
/// In both schemes the past values y_e(k-1), x(k-1), r(k-1) always advance.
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
    /// Normalising factor n(k-1) of the last tick (1 for the thesis law).
    n_prev: f64,
    /// rho^2 + a^2 and rho^2 of the normalised law, V^2, the envelope's
    /// release factor per tick and the envelope p(k-1), V^2.
    norm_num_v2: f64,
    norm_rho2_v2: f64,
    norm_release: f64,
    env_v2: f64,
    y_prev_v: f64,
    /// Velocity estimate of the last tick, V/s (scaled), and the filter's
    /// pole a (0 for the plain difference).
    v_prev: f64,
    v_pole: f64,
    /// T of the rate state (x_2 = T dy/dt), s, and whether the normalised
    /// law's signal includes the rate (only when it is in volts).
    rate_time_s: f64,
    norm_rate: bool,
    xm_v: f64,
    /// lambda D of the leakage (0: none).
    leak: f64,
    locked: bool,
    /// Bumpless-transfer offset added to the command, V, and its decay per tick.
    offset_v: f64,
    offset_decay: f64,
}

impl Mcs {
    /// Builds the controller for control interval `interval_s`, with the
    /// gains K(-1) = `k0` and K_r(-1) = `kr0` of the settings.
    pub fn new(settings: McsSettings, interval_s: f64) -> Result<Mcs, McsError> {
        let derived = settings.derive(interval_s)?;
        let n = derived.ce.len();
        if !(settings.k0.is_empty() || settings.k0.len() == n)
            || settings
                .k0
                .iter()
                .chain([&settings.kr0])
                .any(|v| !v.is_finite())
        {
            return Err(McsError::InitialGains(n));
        }
        let mut ce = [0.0; 2];
        ce[..n].copy_from_slice(&derived.ce);
        let mut k = [0.0; 2];
        k[..settings.k0.len()].copy_from_slice(&settings.k0);
        let model = ReferenceModel::new(settings.order, settings.ts_s, interval_s);
        let offset_decay = (-interval_s / settings.ts_s).exp();
        let rho2 = settings.norm_rho_v * settings.norm_rho_v;
        let a = if settings.order == 2 {
            settings.norm_ref_order2_v
        } else {
            settings.norm_ref_v
        };
        let a2 = a * a;
        let norm_release = (-interval_s / settings.norm_release_s).exp();
        let v_pole = match settings.velocity {
            VelocityEstimate::Difference => 0.0,
            VelocityEstimate::Filtered => {
                (-2.0 * std::f64::consts::PI * settings.velocity_filter_hz * interval_s).exp()
            }
        };
        let rate_time_s = derived.rate_time_s;
        let leak = settings.leakage_per_s * interval_s;
        let norm_rate = settings.order == 2 && settings.rate_scale == RateScale::Model;
        Ok(Mcs {
            v_prev: 0.0,
            v_pole,
            rate_time_s,
            norm_rate,
            kr: settings.kr0,
            settings,
            derived,
            interval_s,
            ce,
            model,
            k,
            ye_prev: 0.0,
            x_prev: [0.0; 2],
            r_prev: 0.0,
            n_prev: 1.0,
            norm_num_v2: rho2 + a2,
            norm_rho2_v2: rho2,
            norm_release,
            env_v2: 0.0,
            y_prev_v: 0.0,
            xm_v: 0.0,
            leak,
            locked: false,
            offset_v: 0.0,
            offset_decay,
        })
    }

    /// Bumpless transfer into this loop (a mode switch, or the start after
    /// specimen protect): the reference model restarts at the measured
    /// `y_v` with zero rate, and the past values are set as if the loop had
    /// been resting at `y_v`. What the gains command at rest there, u_rest =
    /// (K_1 + K_r) y, need not be the command the rig holds (`u_last_v`):
    /// past yield the strain channel's gain is E/E_t times its elastic gain,
    /// and the load loop's gains command tens of volts at rest (s355-d8 at
    /// 2.5 % strain: 42 V against the 3.5 V held).
    ///
    /// * [`TransferRule::Rescale`]: when u_last/u_rest lies in (0, 1), K and
    ///   K_r are scaled by it, so that the gains command u_last at rest and
    ///   the loop gain falls with the plant gain's rise (the ideal MCS gains
    ///   go as the inverse of the plant gain); a careful engineer's choice,
    ///   the thesis has no mode switching.
    /// * [`TransferRule::Carry`]: the gains carry over unchanged.
    ///
    /// Whatever remains of u_last - u_rest is an offset added to the
    /// command that decays with the reference model's time constant t_s,
    /// the speed the closed loop is asked to have.
    pub fn transfer(&mut self, y_v: f64, u_last_v: f64) {
        let s = self.settings.adaptation_scale_per_v;
        self.model.reset_to(s * y_v);
        self.xm_v = y_v;
        self.ye_prev = 0.0;
        self.x_prev = [s * y_v, 0.0];
        self.r_prev = s * y_v;
        self.env_v2 = 0.0;
        self.n_prev = self.normaliser(y_v, y_v, 0.0);
        self.y_prev_v = y_v;
        self.v_prev = 0.0;
        self.locked = false;
        let u_rest = (self.k[0] + self.kr) * y_v;
        let ratio = u_last_v / u_rest;
        if self.settings.transfer == TransferRule::Rescale && ratio > 0.0 && ratio < 1.0 {
            self.k = [ratio * self.k[0], ratio * self.k[1]];
            self.kr *= ratio;
        }
        let u_rest = (self.k[0] + self.kr) * y_v;
        self.offset_v = if (u_last_v - u_rest).is_finite() {
            u_last_v - u_rest
        } else {
            0.0
        };
    }

    /// Advances the envelope with measurement `y_v`, demand `r_v` and the
    /// order-2 rate state `rate_v` (volts, [`RateScale::Model`]; ignored
    /// otherwise) and returns the normalising factor n (1 for the thesis
    /// law).
    #[inline]
    fn normaliser(&mut self, y_v: f64, r_v: f64, rate_v: f64) -> f64 {
        match self.settings.adaptation {
            AdaptationLaw::Thesis => 1.0,
            AdaptationLaw::Normalised => {
                let rate = if self.norm_rate { rate_v } else { 0.0 };
                let p = y_v * y_v + r_v * r_v + rate * rate;
                self.env_v2 = p.max(self.norm_release * self.env_v2);
                self.norm_num_v2 / (self.norm_rho2_v2 + self.env_v2)
            }
        }
    }

    /// The settings in use.
    pub fn settings(&self) -> &McsSettings {
        &self.settings
    }

    /// Reference-model output x_m(k) of the last step, in load volts.
    pub fn model_output_v(&self) -> f64 {
        self.xm_v
    }

    /// True if the last step kept the gains because of the command limit
    /// (locked under `lock`, an update skipped under `conditional`).
    pub fn locked(&self) -> bool {
        self.locked
    }
}

impl Controller for Mcs {
    #[inline]
    fn step(&mut self, r_v: f64, y_v: f64) -> f64 {
        let s = self.settings.adaptation_scale_per_v;
        let x = if self.settings.order == 1 {
            [s * y_v, 0.0]
        } else {
            let diff = s * (y_v - self.y_prev_v) / self.interval_s;
            // With a = 0 (the plain difference) this is exactly diff.
            let v = self.v_pole * self.v_prev + (1.0 - self.v_pole) * diff;
            self.v_prev = v;
            [s * y_v, self.rate_time_s * v]
        };
        // 1/s does not depend on the signals, so it is ready long before
        // the products are: the outputs wait for a multiplication, not a
        // division (the tick's critical path, docs/performance.md).
        let inv_s = 1.0 / s;
        let r = s * r_v;
        let xm = self.model.step(r);
        self.xm_v = xm[0] * inv_s;
        let ye = self.ce[0] * (xm[0] - x[0]) + self.ce[1] * (self.rate_time_s * xm[1] - x[1]);
        let n = self.normaliser(y_v, r_v, x[1] * inv_s);
        let beta = self.settings.beta;
        let sigma = self.derived.sigma;
        // (beta y_e n) x: with n = 1 this is bit for bit the thesis's beta y_e x.
        let bn = beta * ye * n;
        let sn = sigma * self.ye_prev * self.n_prev;
        let mut k_new = [
            self.k[0] + bn * x[0] - sn * self.x_prev[0],
            self.k[1] + bn * x[1] - sn * self.x_prev[1],
        ];
        let mut kr_new = self.kr + bn * r - sn * self.r_prev;
        if self.leak > 0.0 {
            // Leakage: minus lambda D K_I(k-1), K_I = K - beta n y_e x of
            // the last tick (the doc above, "Leakage").
            let bp = beta * self.ye_prev * self.n_prev;
            k_new[0] -= self.leak * (self.k[0] - bp * self.x_prev[0]);
            k_new[1] -= self.leak * (self.k[1] - bp * self.x_prev[1]);
            kr_new -= self.leak * (self.kr - bp * self.r_prev);
        }
        let emcs_v = if self.settings.emcs_n_v != 0.0 {
            self.settings.emcs_n_v * ye / (ye.abs() + self.settings.emcs_xi)
        } else {
            0.0
        };
        let lim = self.settings.command_limit_v;
        let emcs_v = emcs_v + self.offset_v;
        self.offset_v *= self.offset_decay;
        let u_kept = (self.k[0] * x[0] + self.k[1] * x[1] + self.kr * r) * inv_s + emcs_v;
        let u_new = (k_new[0] * x[0] + k_new[1] * x[1] + kr_new * r) * inv_s + emcs_v;
        let keep = match self.settings.anti_windup {
            // Locked and still saturated: the gains stay locked.
            AntiWindup::Lock => self.locked && !(u_kept.abs() < lim),
            // Already at the limit and pushed further out: skip this update.
            AntiWindup::Conditional => !(u_kept.abs() < lim) && (u_new - u_kept) * u_kept > 0.0,
        };
        let u_v = if keep {
            self.locked = true;
            u_kept
        } else {
            self.k = k_new;
            self.kr = kr_new;
            self.locked = match self.settings.anti_windup {
                AntiWindup::Lock => !(u_new.abs() < lim),
                AntiWindup::Conditional => false,
            };
            u_new
        };
        self.ye_prev = ye;
        self.x_prev = x;
        self.r_prev = r;
        self.n_prev = n;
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

    fn transfer(&mut self, y_v: f64, u_last_v: f64) {
        Mcs::transfer(self, y_v, u_last_v)
    }

    fn model_output_v(&self) -> Option<f64> {
        Some(Mcs::model_output_v(self))
    }

    fn kind(&self) -> super::ControllerKind {
        super::ControllerKind::Mcs
    }

    /// K1 and K_r adapt; K2 too at order 2 (thesis eqs. 4.14-4.15).
    fn adaptive_gains(&self) -> &'static [super::GainSlot] {
        use super::GainSlot;
        const K1: GainSlot = GainSlot {
            index: 0,
            name: "k1",
            unit: "1",
        };
        const K2: GainSlot = GainSlot {
            index: 1,
            name: "k2",
            unit: "s",
        };
        const KR: GainSlot = GainSlot {
            index: 2,
            name: "kr",
            unit: "1",
        };
        if self.settings.order == 2 {
            &[K1, K2, KR]
        } else {
            &[K1, KR]
        }
    }

    /// The settings with the derived values (C_e, sigma, ...) merged in.
    fn settings_json(&self) -> serde_json::Value {
        let mut v = serde_json::to_value(&self.settings).unwrap_or_default();
        let dv = serde_json::to_value(&self.derived).unwrap_or_default();
        if let (Some(o), Some(dm)) = (v.as_object_mut(), dv.as_object()) {
            for (k, x) in dm {
                o.insert(k.clone(), x.clone());
            }
        }
        v
    }
}

#[cfg(test)]
mod tests;
