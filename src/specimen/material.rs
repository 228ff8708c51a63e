//! Constitutive law of a specimen bar: 1D rate-independent plasticity with
//! Armstrong-Frederick nonlinear kinematic hardening, and fatigue damage that
//! lowers the elastic stiffness as cycles accumulate.
//!
//! * Elastic: sigma = E (1 - D) (eps - eps_p) up to the proportional limit
//!   sigma_p (yield surface |sigma - X| = sigma_p).
//! * Hardening (Armstrong & Frederick 1966): dX = C deps_p - gamma X |deps_p|,
//!   saturating at sigma_p + C/gamma; Rp0.2 at eps_p = 0.002 fixes gamma.
//! * Fatigue: a half-cycle adds 1/(2 N_f) to the Miner fraction phi, N_f from
//!   Basquin's sigma_ar = sigma_f' (2 N_f)^b with the Smith-Watson-Topper
//!   sigma_ar = sqrt(sigma_max sigma_a); stiffness damage (Lemaitre-Chaboche)
//!   D = 1 - (1 - phi)^(1/(1+m)). phi >= 1 or the elongation at break is
//!   fracture. A `[yield_point]` steel flows on `super::yield_point` instead.
//!
//! The calibration, the return mapping and the rest:
//! docs/reference/esh-model.md, "The specimen's material law".

use serde::Serialize;

use super::yield_point::FlowCurve;

/// Plastic strain at which the proof stress is defined (0.2 %, ISO 6892-1).
pub const PROOF_OFFSET_STRAIN: f64 = 0.002;

/// Parameters of the law, in MPa and strain (dimensionless).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct MaterialLaw {
    /// Young's modulus E, MPa.
    pub e_mpa: f64,
    /// Proportional limit = initial yield stress sigma_p, MPa.
    pub sigma_p_mpa: f64,
    /// Armstrong-Frederick hardening modulus C, MPa.
    pub c_mpa: f64,
    /// Armstrong-Frederick recall gamma (dimensionless).
    pub gamma: f64,
    /// Total strain at break (tension).
    pub elongation_at_break: f64,
    /// Basquin fatigue-strength coefficient sigma_f', MPa.
    pub basquin_sf_mpa: f64,
    /// Basquin exponent b (negative).
    pub basquin_b: f64,
    /// Lemaitre-Chaboche damage exponent m (D = 1 - (1-phi)^(1/(1+m))).
    pub damage_exponent: f64,
    /// Stress hysteresis for reversal detection, MPa.
    pub reversal_threshold_mpa: f64,
    /// The flow curve of a steel with a yield point, replacing the
    /// Armstrong-Frederick hardening (module doc).
    pub flow: Option<FlowCurve>,
}

/// Error in material constants.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MaterialError {
    /// The ordering proportional limit < proof stress < saturation is violated.
    #[error(
        "need 0 < proportional_limit_mpa ({sp}) < proof_stress_mpa ({rp}) < hardening_saturation_mpa ({ss})"
    )]
    Ordering {
        /// Proportional limit.
        sp: f64,
        /// Proof stress.
        rp: f64,
        /// Saturation stress.
        ss: f64,
    },
}

impl MaterialLaw {
    /// Calibrates C and gamma so the monotonic curve passes through the proof
    /// stress `rp02_mpa` at 0.2 % plastic strain and saturates at `sat_mpa`.
    #[allow(clippy::too_many_arguments)]
    pub fn calibrate(
        e_mpa: f64,
        sigma_p_mpa: f64,
        rp02_mpa: f64,
        sat_mpa: f64,
        elongation_at_break: f64,
        basquin_sf_mpa: f64,
        basquin_b: f64,
        damage_exponent: f64,
    ) -> Result<MaterialLaw, MaterialError> {
        if !(0.0 < sigma_p_mpa && sigma_p_mpa < rp02_mpa && rp02_mpa < sat_mpa) {
            return Err(MaterialError::Ordering {
                sp: sigma_p_mpa,
                rp: rp02_mpa,
                ss: sat_mpa,
            });
        }
        let span = sat_mpa - sigma_p_mpa;
        let gamma = -(1.0 - (rp02_mpa - sigma_p_mpa) / span).ln() / PROOF_OFFSET_STRAIN;
        Ok(MaterialLaw {
            e_mpa,
            sigma_p_mpa,
            c_mpa: gamma * span,
            gamma,
            elongation_at_break,
            basquin_sf_mpa,
            basquin_b,
            damage_exponent,
            reversal_threshold_mpa: 0.01 * sigma_p_mpa,
            flow: None,
        })
    }

    /// The law of a steel with a yield point: `flow` instead of the
    /// hardening, breaking at total strain `elongation_at_break` (At).
    pub fn with_flow_curve(
        e_mpa: f64,
        flow: FlowCurve,
        elongation_at_break: f64,
        basquin_sf_mpa: f64,
        basquin_b: f64,
        damage_exponent: f64,
    ) -> MaterialLaw {
        MaterialLaw {
            e_mpa,
            sigma_p_mpa: flow.reh_mpa,
            c_mpa: 0.0,
            gamma: 1.0,
            elongation_at_break,
            basquin_sf_mpa,
            basquin_b,
            damage_exponent,
            reversal_threshold_mpa: 0.01 * flow.rel_mpa,
            flow: Some(flow),
        }
    }

    /// Stress at total strain `eps` from the committed `state`, without
    /// changing it (used inside integrator stages). Returns (stress MPa,
    /// plastic multiplier increment).
    #[inline]
    pub fn trial(&self, state: &MaterialState, eps: f64) -> (f64, f64) {
        if state.fractured {
            return (0.0, 0.0);
        }
        let e = self.e_mpa * (1.0 - state.damage);
        let sig_tr = e * (eps - state.eps_p);
        if let Some(c) = &self.flow {
            let dp = c.plastic_increment(sig_tr.abs(), state.accumulated_plastic, e);
            return (sig_tr - e * sig_tr.signum() * dp, dp);
        }
        let xi = sig_tr - state.x_mpa;
        let f = xi.abs() - self.sigma_p_mpa;
        if f <= 0.0 {
            return (sig_tr, 0.0);
        }
        self.return_map(state, e, sig_tr, xi, f)
    }

    /// The plastic part of [`MaterialLaw::trial`] (kinematic hardening):
    /// out of line, so the elastic path, taken on almost every call of a
    /// fatigue test, inlines into the rig's substep without the Newton loop.
    #[inline(never)]
    fn return_map(
        &self,
        state: &MaterialState,
        e: f64,
        sig_tr: f64,
        xi: f64,
        f: f64,
    ) -> (f64, f64) {
        let n = xi.signum();
        let csat = self.c_mpa / self.gamma;
        let a = n * state.x_mpa - csat;
        // g(dp) = n sig_tr - E dp - csat - a exp(-gamma dp) - sigma_p = 0
        let mut dp = f / (e + self.c_mpa);
        for _ in 0..30 {
            let ex = (-self.gamma * dp).exp();
            let g = n * sig_tr - e * dp - csat - a * ex - self.sigma_p_mpa;
            let dg = -e + self.gamma * a * ex;
            let step = g / dg;
            dp -= step;
            if step.abs() < 1e-14 {
                break;
            }
        }
        (sig_tr - e * n * dp, dp)
    }

    /// True when [`MaterialLaw::trial`] gives the same answer from `a` as
    /// from `b` at any strain: every field it reads is equal (bit for bit).
    #[inline]
    pub fn trial_inputs_equal(&self, a: &MaterialState, b: &MaterialState) -> bool {
        a.fractured == b.fractured
            && a.damage.to_bits() == b.damage.to_bits()
            && a.eps_p.to_bits() == b.eps_p.to_bits()
            && a.x_mpa.to_bits() == b.x_mpa.to_bits()
            && a.accumulated_plastic.to_bits() == b.accumulated_plastic.to_bits()
    }

    /// Tangent modulus at `eps` from `state` (for series-spring Newton), MPa.
    pub fn tangent(&self, state: &MaterialState, eps: f64) -> f64 {
        let h = 1e-9;
        let (s1, _) = self.trial(state, eps + h);
        let (s0, _) = self.trial(state, eps - h);
        ((s1 - s0) / (2.0 * h)).max(1e-3 * self.e_mpa)
    }

    /// Commits the step to total strain `eps`: updates plastic strain, back
    /// stress, fatigue counters and fracture. Returns the stress, MPa.
    #[inline]
    pub fn commit(&self, state: &mut MaterialState, eps: f64) -> f64 {
        if state.fractured {
            return 0.0;
        }
        if eps >= self.elongation_at_break {
            state.fractured = true;
            return 0.0;
        }
        let (sig, dp) = self.trial(state, eps);
        if let Some(c) = &self.flow {
            if dp > 0.0 {
                let e = self.e_mpa * (1.0 - state.damage);
                state.eps_p = eps - sig / e;
                state.accumulated_plastic += dp;
                if state.accumulated_plastic >= c.p_f {
                    state.fractured = true;
                    state.stress_mpa = 0.0;
                    return 0.0;
                }
            }
            self.track_reversals(state, sig);
            state.stress_mpa = sig;
            return sig;
        }
        if dp > 0.0 {
            let e = self.e_mpa * (1.0 - state.damage);
            let n = (sig - state.x_mpa).signum();
            let csat = self.c_mpa / self.gamma;
            state.eps_p = eps - sig / e;
            state.x_mpa = n * csat + (state.x_mpa - n * csat) * (-self.gamma * dp).exp();
            state.accumulated_plastic += dp;
        }
        self.track_reversals(state, sig);
        state.stress_mpa = sig;
        sig
    }

    #[inline]
    fn track_reversals(&self, st: &mut MaterialState, sig: f64) {
        let thr = self.reversal_threshold_mpa;
        match st.direction {
            0 => {
                if (sig - st.last_reversal_mpa).abs() > thr {
                    st.direction = if sig > st.last_reversal_mpa { 1 } else { -1 };
                    st.extreme_mpa = sig;
                }
            }
            1 => {
                if sig > st.extreme_mpa {
                    st.extreme_mpa = sig;
                } else if sig < st.extreme_mpa - thr {
                    self.half_cycle(st);
                    st.direction = -1;
                    st.extreme_mpa = sig;
                }
            }
            _ => {
                if sig < st.extreme_mpa {
                    st.extreme_mpa = sig;
                } else if sig > st.extreme_mpa + thr {
                    self.half_cycle(st);
                    st.direction = 1;
                    st.extreme_mpa = sig;
                }
            }
        }
    }

    #[cold]
    #[inline(never)]
    fn half_cycle(&self, st: &mut MaterialState) {
        let (a, b) = (st.last_reversal_mpa, st.extreme_mpa);
        st.last_reversal_mpa = b;
        st.reversals += 1;
        let amp = 0.5 * (a - b).abs();
        let smax = a.max(b);
        if smax <= 0.0 || amp <= 0.0 {
            return;
        }
        let sar = (smax * amp).sqrt();
        // 2 N_f = (sar / sf)^(1/b)
        let two_nf = (sar / self.basquin_sf_mpa).powf(1.0 / self.basquin_b);
        st.miner += 1.0 / two_nf;
        if st.miner >= 1.0 {
            st.miner = 1.0;
            st.damage = 1.0;
            st.fractured = true;
        } else {
            st.damage = 1.0 - (1.0 - st.miner).powf(1.0 / (1.0 + self.damage_exponent));
        }
    }
}

/// Internal state of the bar's material.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct MaterialState {
    /// Plastic strain.
    pub eps_p: f64,
    /// Back stress X, MPa.
    pub x_mpa: f64,
    /// Accumulated plastic strain (sum of |deps_p|).
    pub accumulated_plastic: f64,
    /// Last committed stress, MPa.
    pub stress_mpa: f64,
    /// Miner fraction phi.
    pub miner: f64,
    /// Stiffness damage D in [0, 1].
    pub damage: f64,
    /// Broken.
    pub fractured: bool,
    /// Reversal tracker: +1 rising, -1 falling, 0 not yet moving.
    pub direction: i8,
    /// Stress extreme since the last reversal, MPa.
    pub extreme_mpa: f64,
    /// Stress at the last reversal, MPa.
    pub last_reversal_mpa: f64,
    /// Reversals counted.
    pub reversals: u64,
}

#[cfg(test)]
mod tests {
    use super::*;

    fn al() -> MaterialLaw {
        MaterialLaw::calibrate(72_000.0, 130.0, 150.0, 175.0, 0.12, 927.0, -0.113, 9.0).unwrap()
    }

    /// Monotonic curve, then the 0.2 % offset intersection by linear
    /// interpolation between bracketing samples; and the unloading slope.
    #[test]
    fn proof_stress_and_unloading_slope() {
        for law in [
            al(),
            MaterialLaw::calibrate(210_000.0, 300.0, 320.0, 853.0, 0.13, 1655.0, -0.0948, 9.0)
                .unwrap(),
        ] {
            let mut st = MaterialState::default();
            let mut prev: Option<(f64, f64)> = None;
            let mut rp = None;
            let deps = 2e-6;
            let mut eps = 0.0;
            while eps < 0.01 {
                eps += deps;
                let s = law.commit(&mut st, eps);
                let g = s - law.e_mpa * (eps - PROOF_OFFSET_STRAIN);
                if let Some((pe, pg)) = prev
                    && rp.is_none()
                    && pg > 0.0
                    && g <= 0.0
                {
                    let f = pg / (pg - g);
                    let ps = law.e_mpa * (pe - PROOF_OFFSET_STRAIN) + pg;
                    rp = Some(ps + f * (s - ps));
                }
                prev = Some((eps, g));
            }
            let rp = rp.expect("offset line crossed");
            let target =
                law.sigma_p_mpa + law.c_mpa / law.gamma * (1.0 - (-law.gamma * 0.002).exp());
            assert!((rp / target - 1.0).abs() < 0.01, "rp {rp} target {target}");
            // Unload by 50 MPa worth of strain.
            let s0 = st.stress_mpa;
            let de = 50.0 / law.e_mpa;
            let s1 = law.commit(&mut st, eps - de);
            let slope = (s0 - s1) / de;
            assert!((slope / law.e_mpa - 1.0).abs() < 0.005, "slope {slope}");
        }
    }

    #[test]
    fn calibration_hits_the_proof_stress() {
        let l = al();
        let s = l.sigma_p_mpa + l.c_mpa / l.gamma * (1.0 - (-l.gamma * 0.002).exp());
        assert!((s - 150.0).abs() < 1e-9);
    }

    #[test]
    fn closed_hysteresis_loop_under_reversed_plastic_cycling() {
        let l = al();
        let mut st = MaterialState::default();
        let amp = 0.004;
        let n = 4000;
        let mut peaks = Vec::new();
        for c in 0..5 {
            let mut top: f64 = f64::MIN;
            for i in 0..n {
                let ph = i as f64 / n as f64 * std::f64::consts::TAU;
                let s = l.commit(&mut st, amp * ph.sin());
                top = top.max(s);
            }
            if c > 0 {
                peaks.push(top);
            }
        }
        // Kinematic hardening stabilises: later peaks agree closely.
        assert!((peaks[3] - peaks[2]).abs() < 0.5, "{peaks:?}");
        assert!(peaks[3] > l.sigma_p_mpa);
        assert!(st.reversals >= 9);
    }

    #[test]
    fn damage_lowers_stiffness_and_ends_in_fracture() {
        // A weak Basquin coefficient so the test needs ~10^3 cycles, not 10^7.
        let l = MaterialLaw {
            basquin_sf_mpa: 300.0,
            ..al()
        };
        let mut st = MaterialState::default();
        // Load control: ±120 MPa (elastic, below sigma_p), strain follows the damaged modulus.
        let mut cycles = 0u64;
        let mut d_half = None;
        while !st.fractured && cycles < 100_000 {
            for sig in [120.0, -120.0] {
                let eps = sig / (l.e_mpa * (1.0 - st.damage));
                l.commit(&mut st, eps);
            }
            cycles += 1;
            if d_half.is_none() && st.miner >= 0.5 {
                d_half = Some(st.damage);
            }
        }
        assert!(st.fractured, "no fracture after {cycles} cycles");
        let d_half = d_half.unwrap();
        assert!(d_half > 0.0 && d_half < 0.2, "damage at half life {d_half}");
        assert_eq!(l.commit(&mut st, 0.001), 0.0);
    }

    /// A monotonic strain ramp through the yield-point law (S355-like) finds
    /// ReH, the plateau at ReL, Rm at Ag, and breaks at A.
    #[test]
    fn yield_point_law_on_a_monotonic_ramp() {
        let y = crate::specimen::YieldPoint {
            upper_yield_mpa: 400.0,
            lower_yield_mpa: 380.0,
            yield_point_extension_pct: 1.5,
            tensile_strength_mpa: 540.0,
            uniform_elongation_pct: 16.0,
            elongation_after_fracture_pct: 22.0,
            fracture_stress_mpa: 430.0,
        };
        let e = 210_000.0;
        let at = y.total_at_break_pct(e) / 100.0;
        let l = MaterialLaw::with_flow_curve(e, FlowCurve::new(&y, e), at, 885.0, -0.1, 9.0);
        let mut st = MaterialState::default();
        let (mut top, mut eps_top, mut at_001) = (0.0_f64, 0.0, 0.0);
        let mut first_max = 0.0_f64;
        let mut eps = 0.0;
        let mut broke_at = None;
        while eps < 0.25 {
            eps += 1e-5;
            let s = l.commit(&mut st, eps);
            if st.fractured {
                broke_at = Some(eps);
                break;
            }
            if eps < 0.003 {
                first_max = first_max.max(s);
            }
            if (eps - 0.01).abs() < 5e-6 {
                at_001 = s;
            }
            if s > top {
                top = s;
                eps_top = eps;
            }
        }
        // Within one strain step (1e-5 x E = 2.1 MPa) of ReH.
        assert!((first_max - 400.0).abs() < 2.2, "ReH {first_max}");
        assert!((at_001 - 380.0).abs() < 1e-6, "plateau {at_001}");
        assert!((top - 540.0).abs() < 1e-3, "Rm {top}");
        assert!((eps_top - 540.0 / e - 0.16).abs() < 1e-3, "Ag at {eps_top}");
        let broke = broke_at.expect("fracture");
        assert!(
            (broke - (0.22 + 430.0 / e)).abs() < 2e-5,
            "broke at {broke}"
        );
    }

    #[test]
    fn break_at_elongation() {
        let l = al();
        let mut st = MaterialState::default();
        l.commit(&mut st, 0.05);
        assert!(!st.fractured);
        assert_eq!(l.commit(&mut st, 0.121), 0.0);
        assert!(st.fractured);
    }
}
