//! Minimal Control Synthesis, orders 1 and 2, exactly as the thesis's discrete
//! laws (docs/reference/thesis.md; thesis 6.11.2 eqs. 6.23-6.31 for order 1,
//! 5.5.2 eqs. 5.22-5.23 and 2.7 for order 2).

use super::Controller;

mod settings;

pub use settings::{
    AdaptationLaw, AntiWindup, DEFAULT_ADAPTATION_SCALE_PER_UNIT, GainStart, McsDerived, McsError,
    McsSettings, OutputWeight, RateScale, TransferRule, VelocityEstimate,
};

/// The discrete reference model, forward Euler as in the thesis (5.22-5.23
/// for order 2; the same rule for order 1), with x_m(0) = 0. The executive
/// measures P+I against it too, so both controllers' ISE figures compare.
///
/// Order 1: x_m(k) = (1 - 4D/t_s) x_m(k-1) + (4D/t_s) r(k-1).
/// Order 2: x_m1(k) = x_m1(k-1) + D x_m2(k-1);
/// x_m2(k) = -(16D/t_s^2) x_m1(k-1) + (1 - 8D/t_s) x_m2(k-1) + (16D/t_s^2) r(k-1).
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

/// Minimal Control Synthesis controller, discrete form (thesis 6.23-6.27):
///
/// u(k) = K(k) x(k) + K_r(k) r(k)
/// K(k) = K(k-1) + beta y_e(k) x(k) - sigma y_e(k-1) x(k-1)
/// K_r(k) = K_r(k-1) + beta y_e(k) r(k) - sigma y_e(k-1) r(k-1)
/// y_e(k) = C_e (x_m(k) - x(k)), sigma = beta - alpha D
///
/// with `x = [y]` for order 1 and `x = [y, (y(k)-y(k-1))/D]` for order 2, all
/// signals scaled by s ([`McsSettings::adaptation_scale_per_unit`]), command
/// u/s volts, y_e(-1) = 0 and K(-1), K_r(-1) = `k0`, `kr0` (zero: the thesis).
/// Beyond the thesis: the normalised law (Ioannou and Sun 1996, ch. 4 and 8),
/// leakage (the sigma-modification, Ioannou and Kokotovic 1984), both the
/// thesis law bit for bit when off, and the anti-windup (`conditional`, or the
/// conference paper's `lock`). Their laws and the measurements behind them:
/// docs/reference/mcs.md, "Why the law goes beyond the thesis".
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
        let rho2 = settings.norm_rho_units * settings.norm_rho_units;
        let a = if settings.order == 2 {
            settings.norm_ref_order2_units
        } else {
            settings.norm_ref_units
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
    /// specimen protect): the reference model restarts at the measured `y_v`
    /// with zero rate and the past values as if the loop had rested there.
    /// [`TransferRule::Rescale`] scales K and K_r by u_last/u_rest, u_rest =
    /// (K_1 + K_r) y, when that lies in (0, 1); [`TransferRule::Carry`] keeps
    /// them. The rest of u_last - u_rest is a command offset that decays with
    /// t_s. Beyond the thesis: docs/reference/mcs.md, "Mode switches".
    pub fn transfer(&mut self, y_v: f64, u_last_v: f64) {
        let s = self.settings.adaptation_scale_per_unit;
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
        let s = self.settings.adaptation_scale_per_unit;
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
