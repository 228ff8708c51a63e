//! MCS settings as a procedure writes them (`[mcs]`), their defaults, the
//! checks of their values ([`Settings::check`]), and what they derive for a
//! control interval (the reference model, the Lyapunov weight and C_e;
//! thesis 5.5.2 and 6.11.2). Signals are in loop units (`frame::Tuning`; 5
//! kN on `esh-thesis`), scaled by `adaptation_scale_per_unit`; the command
//! is valve volts (docs/reference/mcs.md, "Units").

use nalgebra::DMatrix;
use serde::{Deserialize, Serialize};

use crate::linalg::solve_continuous_lyapunov;
use crate::settings::{SettingError, Settings, non_negative, positive};

/// The adaptive law's signal scaling: 50 per loop unit, 50 per 5 kN = 10
/// per kN (the load in units of 0.1 kN), the one round value consistent
/// with the thesis's ESH evidence (table 7.2, 7.3.3, 6.12); per loop unit
/// so that another load cell gives the law the same signal
/// (docs/reference/mcs.md, "Units"; docs/reproduction.md, the sensitivity).
pub const DEFAULT_ADAPTATION_SCALE_PER_UNIT: f64 = 50.0;

/// Which adaptive law runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum AdaptationLaw {
    /// Exactly the thesis law (6.23-6.27): the increments grow with the
    /// square of the signal amplitude.
    #[default]
    Thesis,
    /// The thesis law with its increments divided by a normalising signal
    /// (docs/reference/mcs.md): the adaptation rate no longer depends on
    /// amplitude.
    #[serde(alias = "normalized")]
    Normalised,
}

/// What the adaptive gains do while the command sits at its limit.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum AntiWindup {
    /// Conditional integration: while the command is at its limit, a gain
    /// update that would push it further into the limit is skipped, and one
    /// that brings it back is taken. It cannot latch (docs/reference/mcs.md,
    /// "Anti-windup").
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
    /// The backward difference (y(k) - y(k-1))/D: the inferred reading (docs/reference/thesis.md) of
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

/// The units of the order-2 rate state x_2. The thesis writes x_2 = dy/dt
/// (5.17, V/s) with one alpha, beta for both states, so a state's adaptation
/// rate goes with the square of its units: on the ESH loop K_2 adapts some
/// 130 times faster than K_1. `model` puts the rate on the reference model's
/// time scale, both states in volts, a change of state coordinates (see
/// [`McsSettings::derive`]). Beyond the thesis; the measurements:
/// docs/reference/mcs.md, "The rate state at order 2".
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
/// `Mcs::transfer` and docs/reproduction.md, "MCS across mode switches".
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
/// the adaptation scale of [`DEFAULT_ADAPTATION_SCALE_PER_UNIT`].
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
    /// Signal scaling s, per loop unit (per 5 kN on `esh-thesis`, where a
    /// loop unit is the thesis's 1 V of load): the adaptive law sees x, r
    /// and x_m multiplied by s, so its rate grows with s^2. Not the
    /// converter's resolution. The keys `adaptation_scale_per_v` and
    /// `scale_counts_per_v` of older files and records are accepted.
    #[serde(alias = "adaptation_scale_per_v", alias = "scale_counts_per_v")]
    pub adaptation_scale_per_unit: f64,
    /// The adaptive law: `thesis` or `normalised`.
    pub adaptation: AdaptationLaw,
    /// Normalised law: the floor rho of the normalising signal, loop units
    /// (V of load on `esh-thesis`; old key `norm_rho_v`). Below it the law
    /// behaves as the thesis law scaled up; it keeps sensor noise at rest
    /// from being amplified without bound.
    #[serde(alias = "norm_rho_v")]
    pub norm_rho_units: f64,
    /// Normalised law at order 1: the signal level a, loop units (old key
    /// `norm_ref_v`), at which it adapts exactly as the thesis law does
    /// (envelope of y^2 + r^2 = a^2).
    #[serde(alias = "norm_ref_v")]
    pub norm_ref_units: f64,
    /// Normalised law at order 2: its level a, loop units (old key
    /// `norm_ref_order2_v`). Default 1 ([`DEFAULT_NORM_REF_ORDER2_UNITS`]).
    #[serde(alias = "norm_ref_order2_v")]
    pub norm_ref_order2_units: f64,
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
    /// Command limit, valve volts.
    pub command_limit_v: f64,
    /// What the gains do at the command limit: `conditional` or `lock`.
    pub anti_windup: AntiWindup,
    /// Leakage lambda of the integral gains, 1/s (sigma-modification,
    /// beyond the thesis; 0, the default, is the thesis law): the integral
    /// part decays as K_I(k) = (1 - lambda D) K_I(k-1) + ..., so the gains
    /// stay bounded where the plant cannot follow the reference model
    /// exactly (docs/reference/mcs.md, "Leakage"). Left out of a serialised procedure
    /// when 0, so that the records of procedures without it stay as before.
    #[serde(skip_serializing_if = "is_zero")]
    pub leakage_per_s: f64,
    /// How the gains take over at a mode switch (`rescale`, the default,
    /// or `carry`, the gains unchanged). Records made before it existed
    /// carried the gains.
    pub transfer: TransferRule,
    /// EMCS switching gain N, valve volts (3.4): adds `N y_e/(|y_e| + xi)`;
    /// 0 is off. A command, so volts on every frame.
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
            adaptation_scale_per_unit: DEFAULT_ADAPTATION_SCALE_PER_UNIT,
            adaptation: AdaptationLaw::Thesis,
            norm_rho_units: DEFAULT_NORM_RHO_UNITS,
            norm_ref_units: DEFAULT_NORM_REF_UNITS,
            norm_ref_order2_units: DEFAULT_NORM_REF_ORDER2_UNITS,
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

/// Default floor rho of the normalised law, loop units (0.5 kN on
/// `esh-thesis`).
pub const DEFAULT_NORM_RHO_UNITS: f64 = 0.1;
/// Default reference level a of the normalised law, loop units (10 kN on
/// `esh-thesis`).
pub const DEFAULT_NORM_REF_UNITS: f64 = 2.0;
/// Default level a of the normalised law at order 2, loop units: about the 0.9 units (4.5 kN) of
/// the ch. 7 elastic set (7.4.3), at which the ch. 7 weights (alpha 0.01,
/// beta 0.001) suit order 2; order 1's 2 V makes the order-2 gains swing.
/// Beyond the thesis, which has no normalised law and no order 2 on the ESH;
/// the measurements: docs/reference/mcs.md, "The normalised law".
pub const DEFAULT_NORM_REF_ORDER2_UNITS: f64 = 1.0;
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
    /// Order 1: A_m = -4/t_s, B_m = 4/t_s (6.28; the thesis prints x for x_m);
    /// order 2: `A_m = [[0,1],[-w^2,-2w]]`, `B_m = [0, w^2]`, w = 4/t_s,
    /// critically damped (5.5.2). P solves A_m^T P + P A_m = -Q and, with
    /// B_e = [0 .. 0 1]^T, C_e = t_s/8 at order 1 (6.31), [0.01953, 0.01624] at
    /// order 2 for t_s = 0.25 s, Q = diag(10,1) (2.7). [`RateScale::Model`]
    /// derives them in its coordinates: docs/reference/mcs.md, "The law as implemented".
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

impl Settings for McsSettings {
    const TABLE: &'static str = "mcs";
    const KEY_ALIASES: &'static [(&'static str, &'static [&'static str])] = &[
        (
            "adaptation_scale_per_unit",
            &["adaptation_scale_per_v", "scale_counts_per_v"],
        ),
        ("norm_rho_units", &["norm_rho_v"]),
        ("norm_ref_units", &["norm_ref_v"]),
        ("norm_ref_order2_units", &["norm_ref_order2_v"]),
    ];

    /// Checks every key, ending with the derivation of the law at
    /// `interval_s`.
    fn check(&self, interval_s: f64) -> Result<(), SettingError> {
        let m = self;
        if !(m.order == 1 || m.order == 2) {
            return Err(SettingError::new(
                "order",
                format!("must be 1 or 2, got {}", m.order),
            ));
        }
        positive("ts_s", m.ts_s)?;
        // The reference model (5.3) settles in ts_s: faster than two loop
        // ticks, its discrete pole leaves the unit circle's useful range and
        // the error model is meaningless (ts_s = 1e-300 gave ISE = inf).
        if m.ts_s < 2.0 * interval_s {
            return Err(SettingError::new(
                "ts_s",
                format!(
                    "must be at least two loop intervals, 2 x interval_s = {} s, got {}",
                    2.0 * interval_s,
                    m.ts_s
                ),
            ));
        }
        positive("alpha", m.alpha)?;
        non_negative("beta", m.beta, "")?;
        positive("adaptation_scale_per_unit", m.adaptation_scale_per_unit)?;
        positive("norm_rho_units", m.norm_rho_units)?;
        positive("norm_ref_units", m.norm_ref_units)?;
        positive("norm_ref_order2_units", m.norm_ref_order2_units)?;
        positive("norm_release_s", m.norm_release_s)?;
        m.check_initial_gains()?;
        // EMCS (3.4): N is a gain that may be 0 (off), xi divides |y_e|.
        non_negative("emcs_n_v", m.emcs_n_v, " V")?;
        // Leakage lambda (sigma-modification): 0 is off; lambda D must stay
        // below 1 for the decay factor 1 - lambda D to be a decay.
        if !(m.leakage_per_s >= 0.0 && m.leakage_per_s * interval_s < 1.0) {
            return Err(SettingError::new(
                "leakage_per_s",
                format!(
                    "must be >= 0 per second and below 1/interval_s = {} per second, got {}",
                    1.0 / interval_s,
                    m.leakage_per_s
                ),
            ));
        }
        positive("emcs_xi", m.emcs_xi)?;
        positive("command_limit_v", m.command_limit_v)?;
        positive("velocity_filter_hz", m.velocity_filter_hz)?;
        if m.output_weight == OutputWeight::Rig && m.order != 2 {
            return Err(SettingError::new(
                "output_weight",
                "\"rig\" ([16/t_s^2, 4/t_s], thesis 5.20) needs mcs.order = 2; use \"lyapunov\" at order 1",
            ));
        }
        if m.derive(interval_s).is_err() {
            return Err(SettingError::new(
                "q",
                format!("must list {} positive diagonal entries", m.order),
            ));
        }
        Ok(())
    }
}

impl McsSettings {
    /// `k0` lists one finite gain per state or none; `kr0` is finite.
    fn check_initial_gains(&self) -> Result<(), SettingError> {
        if !(self.k0.is_empty() || self.k0.len() == usize::from(self.order)) {
            return Err(SettingError::new(
                "k0",
                format!(
                    "must list {} gain(s), one per state of the order-{} law, or be empty (zero), got {}",
                    self.order,
                    self.order,
                    self.k0.len()
                ),
            ));
        }
        if let Some(v) = self.k0.iter().find(|v| !v.is_finite()) {
            return Err(SettingError::new(
                "k0",
                format!("must be finite numbers, got {v}"),
            ));
        }
        if !self.kr0.is_finite() {
            return Err(SettingError::new(
                "kr0",
                format!("must be a finite number, got {}", self.kr0),
            ));
        }
        Ok(())
    }
}
