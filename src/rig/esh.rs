//! `esh`: a nonlinear physical model of the ESH servohydraulic machine under
//! load control, built from Merritt-style servohydraulics (thesis 6.5) and
//! calibrated against the identified plant G_p (eq. 6.22). State, SI units
//! inside: valve spool `xv` (volts-equivalent of opening), load pressure `p`
//! (Pa), piston displacement `x` (m) and velocity `v` (m/s), and the
//! specimen's material state.
//!
//! Servovalve lag at w_v = 87.01 rad/s (G_p's fast root) with the square-root
//! flow law (Merritt 1967, eq. 5-51); actuator continuity (6.5-6.7, 6.13);
//! piston and grip (6.9-6.11); frame compliance (off: 6.9); the specimen bar
//! of `specimen::material`; load cell 1 V = 5 kN; 12-bit ±10 V converters.
//! K_ce and K_q are the only fitted numbers (G_p's w_1 = 22.98 rad/s and DC
//! gain 1.45 V/V). Integrators: `exponential` (Van Loan 1978 and ETD2RK, Cox
//! & Matthews 2002) and `rk4`. The equations, calibration and accuracy:
//! docs/reference/esh-model.md.

use nalgebra::{Complex, DMatrix, SMatrix, SVector};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use serde::{Deserialize, Serialize};

use super::exponential::{self, LinearStep};
use super::{Reading, Rig, RigError};
use crate::frame::{Frame, Model, Scales};
use crate::specimen::{MaterialLaw, MaterialState, Specimen};

/// The exponential integrator rebuilds its linear part when the specimen
/// stiffness it uses is off by more than this fraction of the undamaged
/// elastic stiffness. Chosen, not sourced: 5 % keeps the explicitly treated
/// remainder `(k_lin - k) x` small next to the linear spring (w h of the
/// remainder below 0.3 at 1 ms even for en24t-d10), while a fatigue test
/// rebuilds only ~10 times over its life and a tensile test a few times
/// at yield.
pub const RELINEARISE_FRACTION: f64 = 0.05;

/// How `esh` integrates its equations over a control interval (module doc).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Integrator {
    /// Exact step of the linear part, the remainder by predictor and
    /// corrector (Cox & Matthews ETD2RK; default).
    #[default]
    Exponential,
    /// Classical Runge-Kutta, fourth order.
    Rk4,
}

/// Fast root of G_p's denominator s^2 + 110 s + 2000, rad/s (eq. 6.22).
pub const GP_FAST_ROOT_RAD_S: f64 = 87.016;
/// Slow root of G_p's denominator, rad/s (eq. 6.22).
pub const GP_SLOW_ROOT_RAD_S: f64 = 22.984;
/// The specimen G_p was identified with: aluminium 10 mm, k = 47124 N/mm (6.9, table 7.1).
pub const CALIBRATION_STIFFNESS_N_PER_MM: f64 = 47124.0;

/// Physical parameters of the ESH model. Each default is documented with
/// its source; see [`EshParams::default`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct EshParams {
    /// Supply pressure P_s, MPa. Default 13.8 (6.9); lower it for supply-drop experiments.
    pub supply_pressure_mpa: f64,
    /// Supply pressure at which the valve's flow gain is rated and calibrated, MPa. Default 13.8.
    pub rated_supply_pressure_mpa: f64,
    /// Actuator piston area A_p, mm^2. Not in the thesis: 5000 mm^2 gives
    /// 69 kN at 13.8 MPa, a 50 kN frame with margin (load cell ±50 kN = ±10 V).
    pub piston_area_mm2: f64,
    /// Effective oil bulk modulus N, MPa. Default 689 (100,000 psi, Merritt's
    /// recommended design value allowing for entrained air and hoses).
    pub oil_bulk_modulus_mpa: f64,
    /// Total oil volume V_t under compression, mm^3. Assumed: 100 mm stroke
    /// x 5000 mm^2 plus 2e5 mm^3 of manifold and hose: 7e5.
    pub oil_volume_mm3: f64,
    /// Moving mass M (piston, rod, grip, load cell), kg. Assumed 25.
    pub moving_mass_kg: f64,
    /// Viscous damping B_p of seals and grip, N s/m. Assumed 2000.
    pub damping_n_s_per_m: f64,
    /// Servovalve bandwidth w_v, rad/s. Default 87.016, the fast root of G_p.
    pub valve_bandwidth_rad_s: f64,
    /// DC gain from valve command to load, kN per volt: K_q is calibrated
    /// to it. Default 7.25: G_p's 1.45 load volts per command volt (eq.
    /// 6.22) at the load cell's 1 V = 5 kN (6.7).
    pub dc_gain_kn_per_v: f64,
    /// Load-frame stiffness in series, N/mm; 0 = rigid (default, 6.9).
    pub frame_stiffness_n_per_mm: f64,
    /// Actuator end stops at ±this stroke, mm. Default 50 (stroke LVDT range).
    pub stroke_limit_mm: f64,
    /// Load-cell noise standard deviation, V. Default 0.003 (≈ 0.6 LSB).
    pub load_noise_v: f64,
    /// Stroke noise standard deviation, V. Default 0.002.
    pub stroke_noise_v: f64,
    /// Extensometer noise standard deviation, V. Default 0.002.
    pub strain_noise_v: f64,
    /// The `actuator` rig's LVDT noise standard deviation, V. Default
    /// 0.002, as the stroke LVDT here (the seed gives none). The `esh`
    /// model does not use it.
    pub position_noise_v: f64,
    /// Apply 12-bit ADC/DAC quantisation. Default true.
    pub quantise: bool,
    /// Integrator: `exponential` (default) or `rk4` (see module doc).
    pub integrator: Integrator,
    /// Largest RK4 substep, s. Default 2.5e-4 (see module doc).
    pub max_substep_s: f64,
    /// Largest exponential-integrator substep, s. Default 1e-3 (module doc).
    pub exponential_max_substep_s: f64,
}

impl Default for EshParams {
    fn default() -> Self {
        EshParams {
            supply_pressure_mpa: 13.8,
            rated_supply_pressure_mpa: 13.8,
            piston_area_mm2: 5000.0,
            oil_bulk_modulus_mpa: 689.0,
            oil_volume_mm3: 7.0e5,
            moving_mass_kg: 25.0,
            damping_n_s_per_m: 2000.0,
            valve_bandwidth_rad_s: GP_FAST_ROOT_RAD_S,
            dc_gain_kn_per_v: 7.25,
            frame_stiffness_n_per_mm: 0.0,
            stroke_limit_mm: 50.0,
            load_noise_v: 0.003,
            stroke_noise_v: 0.002,
            strain_noise_v: 0.002,
            position_noise_v: 0.002,
            quantise: true,
            integrator: Integrator::Exponential,
            max_substep_s: 2.5e-4,
            exponential_max_substep_s: 1e-3,
        }
    }
}

/// The two calibrated coefficients (see the module doc).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct EshCalibration {
    /// Oil-column stiffness K_h = 4 N A_p^2 / V_t, N/m.
    pub oil_stiffness_n_per_m: f64,
    /// Lumped flow-pressure (leakage) coefficient K_ce, m^3/(s Pa).
    pub leakage_m3_per_s_pa: f64,
    /// Valve flow gain K_q at zero load and rated supply, m^3/s per volt.
    pub valve_gain_m3_per_s_v: f64,
}

impl EshParams {
    /// The parameters a test runs with on `frame` (its channels `scales`):
    /// each physical value and each channel's noise is the frame's
    /// (`[model]`, `[channels]`) unless `given(key)` says the procedure's
    /// `[rig]` (`sim`) sets it, for one test (a supply drop, `--set
    /// rig.supply_pressure_mpa=10`); the simulation's numerics
    /// (integrator, substeps, quantisation) are always `sim`'s. The
    /// actuator rig's LVDT noise (`position_noise_v`) is the frame's
    /// stroke channel's unless given.
    pub fn on_frame(
        frame: &Frame,
        scales: &Scales,
        sim: &EshParams,
        given: &dyn Fn(&str) -> bool,
    ) -> EshParams {
        let own = |key: &str, sim_v: f64, frame_v: f64| if given(key) { sim_v } else { frame_v };
        let mut p = EshParams {
            position_noise_v: own(
                "position_noise_v",
                sim.position_noise_v,
                scales.stroke.noise_v,
            ),
            ..sim.clone()
        };
        let Some(Model::Esh(m)) = &frame.model else {
            return p;
        };
        for (key, v, frame_v) in [
            (
                "supply_pressure_mpa",
                &mut p.supply_pressure_mpa,
                m.supply_pressure_mpa,
            ),
            (
                "rated_supply_pressure_mpa",
                &mut p.rated_supply_pressure_mpa,
                m.rated_supply_pressure_mpa,
            ),
            ("piston_area_mm2", &mut p.piston_area_mm2, m.piston_area_mm2),
            (
                "oil_bulk_modulus_mpa",
                &mut p.oil_bulk_modulus_mpa,
                m.oil_bulk_modulus_mpa,
            ),
            ("oil_volume_mm3", &mut p.oil_volume_mm3, m.oil_volume_mm3),
            ("moving_mass_kg", &mut p.moving_mass_kg, m.moving_mass_kg),
            (
                "damping_n_s_per_m",
                &mut p.damping_n_s_per_m,
                m.damping_n_s_per_m,
            ),
            (
                "valve_bandwidth_rad_s",
                &mut p.valve_bandwidth_rad_s,
                m.valve_bandwidth_rad_s,
            ),
            (
                "dc_gain_kn_per_v",
                &mut p.dc_gain_kn_per_v,
                m.dc_gain_kn_per_v,
            ),
            (
                "frame_stiffness_n_per_mm",
                &mut p.frame_stiffness_n_per_mm,
                m.frame_stiffness_n_per_mm,
            ),
            ("stroke_limit_mm", &mut p.stroke_limit_mm, m.stroke_limit_mm),
            ("load_noise_v", &mut p.load_noise_v, scales.load.noise_v),
            (
                "stroke_noise_v",
                &mut p.stroke_noise_v,
                scales.stroke.noise_v,
            ),
            (
                "strain_noise_v",
                &mut p.strain_noise_v,
                scales.strain.noise_v,
            ),
        ] {
            *v = own(key, *v, frame_v);
        }
        p
    }

    /// Computes K_h, K_ce and K_q from G_p and the physical values.
    pub fn calibrate(&self) -> EshCalibration {
        let a = self.piston_area_mm2 * 1e-6;
        let kh = 4.0 * self.oil_bulk_modulus_mpa * 1e6 * a * a / (self.oil_volume_mm3 * 1e-9);
        let k = CALIBRATION_STIFFNESS_N_PER_MM * 1e3;
        let kce = GP_SLOW_ROOT_RAD_S * a * a * (1.0 / k + 1.0 / kh);
        let kq = self.dc_gain_kn_per_v * 1e3 * kce / a;
        EshCalibration {
            oil_stiffness_n_per_m: kh,
            leakage_m3_per_s_pa: kce,
            valve_gain_m3_per_s_v: kq,
        }
    }
}

#[derive(Debug, Clone, Copy, Default)]
struct State {
    xv: f64,
    p: f64,
    x: f64,
    v: f64,
}

/// The ESH rig model.
pub struct EshRig {
    params: EshParams,
    /// The frame's channels: the load cell, LVDT and extensometer scales
    /// and the converters the readings and the command pass through.
    scales: Scales,
    /// 1 / (kN per load volt x 1e3): load volts per newton.
    load_v_per_n: f64,
    cal: EshCalibration,
    law: MaterialLaw,
    mat: MaterialState,
    st: State,
    area_m2: f64,
    spec_area_mm2: f64,
    length_m: f64,
    /// 1 / length_m, 1 / P_s,nom and 1 / M: the loop multiplies by them
    /// (a division's latency is three to four multiplications', and these
    /// are on the tick's critical path).
    inv_length_m: f64,
    inv_ps_nom: f64,
    inv_mass_kg: f64,
    gauge_length_mm: f64,
    interval_s: f64,
    substeps: usize,
    h: f64,
    c_p: f64,
    ps: f64,
    ps_nom: f64,
    kframe: f64,
    xlim: f64,
    ds: f64,
    grip_m: f64,
    rng: ChaCha8Rng,
    t_s: f64,
    /// Exponential integrator: the discretised linear part, and the
    /// specimen stiffness (N/m) it was built with.
    lin: Option<LinearStep>,
    k_lin: f64,
    /// Valve flow gain at zero load, m^3/s per volt: `K_q sqrt(P_s /
    /// P_s,nom)`, constant over a run (computed once: the square root and
    /// the division were 14 % of `apply` when taken twice a substep).
    kq0: f64,
    /// The undamaged elastic stiffness in series with the frame, N/m: the
    /// scale of [`RELINEARISE_FRACTION`].
    k0_n_per_m: f64,
    /// The damaged elastic stiffness, N/m, and the (damage bits, fractured)
    /// it was computed for: it changes only at reversals and at fracture.
    elastic: Option<((u64, bool), f64)>,
    /// Specimen force (N) and extension (m) of the current state from the
    /// committed material state: what [`Rig::read`] reports and where the
    /// next substep starts. Refreshed after every commit and grip change,
    /// so each is computed once instead of three times a tick.
    now_force_n: f64,
    now_ds_m: f64,
}

impl EshRig {
    /// The model with `specimen` at control interval `interval_s`, noise
    /// seeded by `seed`, on the thesis's frame (`frames/esh-thesis.toml`).
    pub fn new(
        params: EshParams,
        specimen: &Specimen,
        interval_s: f64,
        seed: u64,
    ) -> Result<EshRig, String> {
        EshRig::on_frame(params, Scales::thesis(), specimen, interval_s, seed)
    }

    /// [`EshRig::new`] on a frame whose channels are `scales`.
    pub fn on_frame(
        params: EshParams,
        scales: Scales,
        specimen: &Specimen,
        interval_s: f64,
        seed: u64,
    ) -> Result<EshRig, String> {
        let law = specimen.law().map_err(|e| e.to_string())?;
        let cal = params.calibrate();
        let max_h = match params.integrator {
            Integrator::Exponential => params.exponential_max_substep_s,
            Integrator::Rk4 => params.max_substep_s,
        };
        if !(max_h > 0.0 && max_h.is_finite()) {
            return Err(format!(
                "esh: the {:?} substep must be a positive number of seconds, got {max_h}",
                params.integrator
            ));
        }
        let substeps = (interval_s / max_h).ceil().max(1.0) as usize;
        let a = params.piston_area_mm2 * 1e-6;
        let mut rig = EshRig {
            scales,
            load_v_per_n: 1.0 / (scales.load.per_v * 1e3),
            cal,
            law,
            mat: MaterialState::default(),
            st: State::default(),
            area_m2: a,
            spec_area_mm2: specimen.area_mm2(),
            length_m: specimen.length_mm * 1e-3,
            inv_length_m: 1.0 / (specimen.length_mm * 1e-3),
            inv_ps_nom: 1.0 / (params.rated_supply_pressure_mpa * 1e6),
            inv_mass_kg: 1.0 / params.moving_mass_kg,
            gauge_length_mm: specimen.gauge_length_mm,
            interval_s,
            substeps,
            h: interval_s / substeps as f64,
            c_p: 4.0 * params.oil_bulk_modulus_mpa * 1e6 / (params.oil_volume_mm3 * 1e-9),
            ps: params.supply_pressure_mpa * 1e6,
            ps_nom: params.rated_supply_pressure_mpa * 1e6,
            kframe: params.frame_stiffness_n_per_mm * 1e3,
            xlim: params.stroke_limit_mm * 1e-3,
            ds: 0.0,
            grip_m: 0.0,
            rng: ChaCha8Rng::seed_from_u64(seed),
            t_s: 0.0,
            lin: None,
            k_lin: 0.0,
            kq0: cal.valve_gain_m3_per_s_v
                * (params.supply_pressure_mpa * 1e6 / (params.rated_supply_pressure_mpa * 1e6))
                    .sqrt(),
            k0_n_per_m: 0.0,
            elastic: None,
            now_force_n: 0.0,
            now_ds_m: 0.0,
            params,
        };
        rig.k0_n_per_m = rig.in_series(rig.law.e_mpa * rig.spec_area_mm2 / rig.length_m);
        rig.refresh_force();
        if rig.params.integrator != Integrator::Rk4 {
            rig.relinearise(rig.elastic_stiffness_n_per_m());
        }
        Ok(rig)
    }

    /// Specimen force (N) and extension (m) for piston displacement `x`,
    /// from the committed material state. The grip misfit (specimen
    /// protect's simulated grip closing, zero otherwise) adds to the
    /// piston's displacement as seen by the specimen.
    #[inline]
    fn specimen_force(&self, x: f64) -> (f64, f64) {
        let x = x + self.grip_m;
        let force_at =
            |ds: f64| self.law.trial(&self.mat, ds * self.inv_length_m).0 * self.spec_area_mm2;
        if self.kframe <= 0.0 {
            return (force_at(x), x);
        }
        // Series spring: A sigma(ds/L) = k_f (x - ds); Newton from the last extension.
        let mut ds = self.ds;
        for _ in 0..20 {
            let g = force_at(ds) - self.kframe * (x - ds);
            let kt = self.law.tangent(&self.mat, ds / self.length_m) * self.spec_area_mm2
                / self.length_m;
            let step = g / (kt + self.kframe);
            ds -= step;
            if step.abs() < 1e-12 {
                break;
            }
        }
        (force_at(ds), ds)
    }

    #[inline]
    fn deriv(&self, s: &State, u: f64) -> State {
        let xv = self.scales.valve.clamp(s.xv);
        let dp = (self.ps - xv.signum() * s.p).max(0.0);
        let q = self.cal.valve_gain_m3_per_s_v * xv * (dp / self.ps_nom).sqrt();
        let (f, _) = self.specimen_force(s.x);
        State {
            xv: self.params.valve_bandwidth_rad_s * (u - s.xv),
            p: self.c_p * (q - self.cal.leakage_m3_per_s_pa * s.p - self.area_m2 * s.v),
            x: s.v,
            v: (self.area_m2 * s.p - self.params.damping_n_s_per_m * s.v - f)
                / self.params.moving_mass_kg,
        }
    }

    fn rk4(&self, s: &State, u: f64, h: f64) -> State {
        let add = |a: &State, k: &State, c: f64| State {
            xv: a.xv + c * k.xv,
            p: a.p + c * k.p,
            x: a.x + c * k.x,
            v: a.v + c * k.v,
        };
        let k1 = self.deriv(s, u);
        let k2 = self.deriv(&add(s, &k1, h / 2.0), u);
        let k3 = self.deriv(&add(s, &k2, h / 2.0), u);
        let k4 = self.deriv(&add(s, &k3, h), u);
        State {
            xv: s.xv + h / 6.0 * (k1.xv + 2.0 * k2.xv + 2.0 * k3.xv + k4.xv),
            p: s.p + h / 6.0 * (k1.p + 2.0 * k2.p + 2.0 * k3.p + k4.p),
            x: s.x + h / 6.0 * (k1.x + 2.0 * k2.x + 2.0 * k3.x + k4.x),
            v: s.v + h / 6.0 * (k1.v + 2.0 * k2.v + 2.0 * k3.v + k4.v),
        }
    }

    /// The specimen's stiffness as the piston sees it, N/m: its damaged
    /// elastic modulus, in series with the frame when one is set; zero once
    /// broken.
    fn elastic_stiffness_n_per_m(&self) -> f64 {
        if self.mat.fractured {
            return 0.0;
        }
        let k = self.law.e_mpa * (1.0 - self.mat.damage) * self.spec_area_mm2 / self.length_m;
        self.in_series(k)
    }

    fn in_series(&self, k_n_per_m: f64) -> f64 {
        if self.kframe > 0.0 && k_n_per_m > 0.0 {
            k_n_per_m * self.kframe / (k_n_per_m + self.kframe)
        } else {
            k_n_per_m
        }
    }

    /// The stiffness of a bar flowing plastically, in its loading direction
    /// (one-sided difference from the committed state), N/m.
    fn plastic_stiffness_n_per_m(&self, eps: f64) -> f64 {
        let n = (self.mat.stress_mpa - self.mat.x_mpa).signum();
        let de = 1e-7 * n;
        let (s1, _) = self.law.trial(&self.mat, eps + de);
        let et = ((s1 - self.mat.stress_mpa) / de).max(0.0);
        self.in_series(et * self.spec_area_mm2 / self.length_m)
    }

    /// The damaged elastic stiffness ([`EshRig::elastic_stiffness_n_per_m`]),
    /// recomputed only when the damage or the fracture flag changed.
    fn elastic_stiffness_cached(&mut self) -> f64 {
        let key = (self.mat.damage.to_bits(), self.mat.fractured);
        match self.elastic {
            Some((k, v)) if k == key => v,
            _ => {
                let v = self.elastic_stiffness_n_per_m();
                self.elastic = Some((key, v));
                v
            }
        }
    }

    /// Recomputes the current state's specimen force and extension.
    fn refresh_force(&mut self) {
        let (f, ds) = self.specimen_force(self.st.x);
        self.now_force_n = f;
        self.now_ds_m = ds;
    }

    /// Rebuilds the exponential integrator's linear part with spring `k_n_per_m`.
    fn relinearise(&mut self, k_n_per_m: f64) {
        let p = &self.params;
        let m = p.moving_mass_kg;
        let wv = p.valve_bandwidth_rad_s;
        #[rustfmt::skip]
        let a = SMatrix::<f64, { exponential::N }, { exponential::N }>::from_row_slice(&[
            -wv, 0.0, 0.0, 0.0,
            self.c_p * self.kq0, -self.c_p * self.cal.leakage_m3_per_s_pa, 0.0, -self.c_p * self.area_m2,
            0.0, 0.0, 0.0, 1.0,
            0.0, self.area_m2 / m, -k_n_per_m / m, -p.damping_n_s_per_m / m,
        ]);
        // Inputs: command u (V), pressure remainder (Pa/s), acceleration remainder (m/s^2).
        #[rustfmt::skip]
        let b = SMatrix::<f64, { exponential::N }, { exponential::M }>::from_row_slice(&[
            wv, 0.0, 0.0,
            0.0, 1.0, 0.0,
            0.0, 0.0, 0.0,
            0.0, 0.0, 1.0,
        ]);
        self.lin = Some(LinearStep::new(&a, &b, self.h));
        self.k_lin = k_n_per_m;
    }

    /// The exponential integrator's inputs at state `s`, whose specimen
    /// force is `f` (N): the command, the square-root flow's departure from
    /// `K_q0 xv` and the specimen's departure from the linear spring.
    #[inline]
    fn inputs(&self, s: &State, f: f64, u: f64) -> SVector<f64, { exponential::M }> {
        let xv = self.scales.valve.clamp(s.xv);
        let dp = (self.ps - xv.signum() * s.p).max(0.0);
        let q = self.cal.valve_gain_m3_per_s_v * xv * (dp * self.inv_ps_nom).sqrt();
        SVector::<f64, { exponential::M }>::new(
            u,
            self.c_p * (q - self.kq0 * s.xv),
            (self.k_lin * s.x - f) * self.inv_mass_kg,
        )
    }

    /// One exponential substep from `s`, whose specimen force is `f0` (N)
    /// (ETD2RK: predictor with the inputs held, corrector with them ramped
    /// to their value at the prediction).
    #[inline]
    fn exponential_step(&self, lin: &LinearStep, s: &State, f0: f64, u: f64) -> State {
        let as_state = |v: SVector<f64, { exponential::N }>| State {
            xv: v[0],
            p: v[1],
            x: v[2],
            v: v[3],
        };
        let w0 = self.inputs(s, f0, u);
        let pred = lin.hold(
            &SVector::<f64, { exponential::N }>::new(s.xv, s.p, s.x, s.v),
            &w0,
        );
        let ps = as_state(pred);
        let w1 = self.inputs(&ps, self.specimen_force(ps.x).0, u);
        as_state(pred + lin.ramp(&(w1 - w0)))
    }

    /// Small-signal frequency response from command volts to load volts of
    /// the model linearised about rest (zero load), with the specimen's
    /// elastic stiffness: C (jw I - A)^-1 B.
    pub fn linearised_response(&self, omega_rad_s: f64) -> Complex<f64> {
        let k_spec = self.law.e_mpa * self.spec_area_mm2 / self.length_m; // N/m
        let k = if self.kframe > 0.0 {
            k_spec * self.kframe / (k_spec + self.kframe)
        } else {
            k_spec
        };
        let p = &self.params;
        let kq = self.cal.valve_gain_m3_per_s_v * (self.ps / self.ps_nom).sqrt();
        let m = p.moving_mass_kg;
        #[rustfmt::skip]
        let a = DMatrix::from_row_slice(4, 4, &[
            -p.valve_bandwidth_rad_s, 0.0, 0.0, 0.0,
            self.c_p * kq, -self.c_p * self.cal.leakage_m3_per_s_pa, 0.0, -self.c_p * self.area_m2,
            0.0, 0.0, 0.0, 1.0,
            0.0, self.area_m2 / m, -k / m, -p.damping_n_s_per_m / m,
        ]);
        let b = DMatrix::from_row_slice(4, 1, &[p.valve_bandwidth_rad_s, 0.0, 0.0, 0.0]);
        let jw = Complex::new(0.0, omega_rad_s);
        let lhs = DMatrix::<Complex<f64>>::identity(4, 4) * jw - a.map(|v| Complex::new(v, 0.0));
        let x = lhs
            .lu()
            .solve(&b.map(|v| Complex::new(v, 0.0)))
            .unwrap_or_else(|| DMatrix::zeros(4, 1));
        // Load volts = k x / (N per load volt).
        x[(2, 0)] * (k / (self.scales.load.per_v * 1e3))
    }
}

impl Rig for EshRig {
    fn read(&mut self) -> Result<Reading, RigError> {
        let (f, ds) = (self.now_force_n, self.now_ds_m);
        if !(f.is_finite() && self.st.p.is_finite() && self.st.x.is_finite()) {
            return Err(RigError::NonFinite { t_s: self.t_s });
        }
        let mut n = || -> f64 { StandardNormal.sample(&mut self.rng) };
        let sc = &self.scales;
        let load_v = f * self.load_v_per_n + self.params.load_noise_v * n();
        let stroke_v = self.st.x * 1e3 / sc.stroke.per_v + self.params.stroke_noise_v * n();
        let ext_mm = ds * self.inv_length_m * self.gauge_length_mm;
        let strain_v = ext_mm / sc.strain.per_v + self.params.strain_noise_v * n();
        let r = if self.params.quantise {
            Reading {
                load_v: sc.load.quantise(load_v),
                stroke_v: sc.stroke.quantise(stroke_v),
                strain_v: sc.strain.quantise(strain_v),
            }
        } else {
            Reading {
                load_v: sc.load.clamp(load_v),
                stroke_v: sc.stroke.clamp(stroke_v),
                strain_v: sc.strain.clamp(strain_v),
            }
        };
        Ok(r)
    }

    fn apply(&mut self, u_v: f64) -> Result<(), RigError> {
        let u = if self.params.quantise {
            self.scales.valve.quantise(u_v)
        } else {
            self.scales.valve.clamp(u_v)
        };
        for _ in 0..self.substeps {
            let mut s = match self.lin {
                Some(ref lin) => self.exponential_step(lin, &self.st, self.now_force_n, u),
                None => self.rk4(&self.st, u, self.h),
            };
            if s.x.abs() > self.xlim {
                s.x = s.x.clamp(-self.xlim, self.xlim);
                s.v = 0.0;
            }
            self.st = s;
            // With a rigid frame the extension is the displacement itself
            // (what `specimen_force` returns then, without its force).
            let ds = if self.kframe <= 0.0 {
                s.x + self.grip_m
            } else {
                self.specimen_force(s.x).1
            };
            self.ds = ds;
            let eps = ds * self.inv_length_m;
            let before = self.mat;
            let sig = self.law.commit(&mut self.mat, eps);
            if self.lin.is_some() {
                let k = if self.mat.eps_p != before.eps_p && !self.mat.fractured {
                    self.plastic_stiffness_n_per_m(eps)
                } else {
                    self.elastic_stiffness_cached()
                };
                if (k - self.k_lin).abs() > RELINEARISE_FRACTION * self.k0_n_per_m {
                    self.relinearise(k);
                }
            }
            // The force of the committed state: with a rigid frame and a
            // material state the commit left as it was (an elastic step
            // without a reversal's damage), it is the committed stress
            // itself, the same trial at the same strain from the same state
            // that `refresh_force` would compute again; otherwise computed
            // afresh.
            if self.kframe <= 0.0 && self.law.trial_inputs_equal(&before, &self.mat) {
                self.now_force_n = sig * self.spec_area_mm2;
                self.now_ds_m = ds;
            } else {
                self.refresh_force();
            }
        }
        self.t_s += self.interval_s;
        if !(self.st.p.is_finite() && self.st.x.is_finite() && self.st.v.is_finite()) {
            return Err(RigError::NonFinite { t_s: self.t_s });
        }
        Ok(())
    }

    fn make_safe(&mut self) {
        self.st.xv = 0.0;
    }

    fn set_grip_misfit_mm(&mut self, mm: f64) {
        self.grip_m = mm * 1e-3;
        self.refresh_force();
    }

    fn describe(&self) -> serde_json::Value {
        serde_json::json!({
            "kind": "esh",
            "params": self.params,
            "calibration": self.cal,
            "integrator": self.params.integrator,
            "substeps_per_interval": self.substeps,
            "substep_s": self.h,
            "interval_s": self.interval_s,
        })
    }
}
