//! Minimal Control Synthesis, orders 1 and 2, exactly as the thesis's discrete
//! laws (docs/reference/thesis.md; thesis 6.11.2 eqs. 6.23-6.31 for order 1,
//! 5.5.2 eqs. 5.22-5.23 and 2.7 for order 2).

use super::Controller;

mod settings;

pub use settings::{
    AdaptationLaw, AntiWindup, DEFAULT_ADAPTATION_SCALE_PER_V, GainStart, McsDerived, McsError,
    McsSettings, OutputWeight, RateScale, TransferRule, VelocityEstimate,
};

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
