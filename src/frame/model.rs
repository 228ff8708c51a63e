//! What a frame's `[model]` table holds: the simulated machine behind it
//! and its physical parameters, each checked to be physical. `esh` is the
//! nonlinear servohydraulic model (thesis 6.5; `rig::EshParams`), `nominal`
//! the identified plant G_p (eq. 6.22), `actuator` the ch. 5 positioning
//! rig's identified plants [A]/[B]/[C] (Table 5.1).

use serde::{Deserialize, Serialize};

/// The simulated machine behind a frame, by `kind`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "lowercase")]
pub enum Model {
    /// The nonlinear servohydraulic model.
    Esh(EshModel),
    /// The identified linear plant.
    Nominal(NominalModel),
    /// The positioning rig's identified third-order plants.
    Actuator(ActuatorModel),
}

/// The `esh` model's physical parameters (thesis 6.5-6.9, Merritt).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EshModel {
    /// Supply pressure P_s, MPa.
    pub supply_pressure_mpa: f64,
    /// Supply pressure the valve's flow gain is rated at, MPa.
    pub rated_supply_pressure_mpa: f64,
    /// Piston area A_p, mm^2.
    pub piston_area_mm2: f64,
    /// Effective oil bulk modulus N, MPa.
    pub oil_bulk_modulus_mpa: f64,
    /// Oil volume under compression V_t, mm^3.
    pub oil_volume_mm3: f64,
    /// Moving mass M, kg.
    pub moving_mass_kg: f64,
    /// Viscous damping B_p, N s/m.
    pub damping_n_s_per_m: f64,
    /// Servovalve bandwidth w_v, rad/s.
    pub valve_bandwidth_rad_s: f64,
    /// DC gain from valve command to load, kN/V (the valve's flow gain is
    /// calibrated to it).
    pub dc_gain_kn_per_v: f64,
    /// Load-frame stiffness in series, N/mm; 0 = rigid.
    pub frame_stiffness_n_per_mm: f64,
    /// Actuator end stops at ± this stroke, mm.
    pub stroke_limit_mm: f64,
}

/// The `nominal` model: G_p(s) = numerator / (s^2 + a1 s + a0), command
/// volts to load volts (eq. 6.22).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NominalModel {
    /// Numerator, V/V s^-2 (2900).
    pub numerator_per_s2: f64,
    /// Denominator s^1 coefficient, 1/s (110).
    pub a1_per_s: f64,
    /// Denominator s^0 coefficient, 1/s^2 (2000).
    pub a0_per_s2: f64,
}

/// The `actuator` model: its supply pressures and identified plants.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ActuatorModel {
    /// Supply pressure of conditions [A] and [B], MPa.
    pub supply_a_mpa: f64,
    /// Supply pressure of condition [C], MPa.
    pub supply_c_mpa: f64,
    /// The identified plant of each condition.
    pub plants: Plants,
}

/// The three conditions' plants (thesis Table 5.1, paper Table 1).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Plants {
    /// [A]: supply A, accumulators on.
    pub a: Plant,
    /// [B]: supply A, accumulators off.
    pub b: Plant,
    /// [C]: supply C, accumulators on.
    pub c: Plant,
}

/// A third-order plant b / (s^3 + a2 s^2 + a1 s), volts to LVDT volts.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Plant {
    /// Numerator b, V/V s^-3.
    pub b_per_s3: f64,
    /// s^2 coefficient a2, 1/s.
    pub a2_per_s: f64,
    /// s^1 coefficient a1, 1/s^2.
    pub a1_per_s2: f64,
}

/// Err((field below `model`, what is wrong and allowed)).
type Check = Result<(), (String, String)>;

/// Refuses a value that is not positive and finite (or, with `zero_ok`,
/// negative), naming `key` and its unit.
fn positive(key: &str, v: f64, unit: &str, zero_ok: bool) -> Check {
    let ok = v.is_finite() && (v > 0.0 || (zero_ok && v == 0.0));
    if ok {
        return Ok(());
    }
    let allowed = if zero_ok { ">= 0" } else { "positive" };
    Err((key.into(), format!("must be {allowed} {unit}, got {v}")))
}

impl Model {
    /// `esh`, `nominal` or `actuator`.
    pub fn kind(&self) -> &'static str {
        match self {
            Model::Esh(_) => "esh",
            Model::Nominal(_) => "nominal",
            Model::Actuator(_) => "actuator",
        }
    }

    /// The channels the model reports, which the frame must have.
    pub fn channels(&self) -> &'static [&'static str] {
        match self {
            Model::Esh(_) | Model::Nominal(_) => &["load", "stroke", "strain"],
            Model::Actuator(_) => &["stroke"],
        }
    }

    /// Checks that the parameters are physical.
    pub(super) fn check(&self) -> Check {
        match self {
            Model::Esh(m) => m.check(),
            Model::Nominal(m) => m.check(),
            Model::Actuator(m) => m.check(),
        }
    }
}

impl EshModel {
    fn check(&self) -> Check {
        for (key, v, unit) in [
            ("supply_pressure_mpa", self.supply_pressure_mpa, "MPa"),
            (
                "rated_supply_pressure_mpa",
                self.rated_supply_pressure_mpa,
                "MPa",
            ),
            ("piston_area_mm2", self.piston_area_mm2, "mm^2"),
            ("oil_bulk_modulus_mpa", self.oil_bulk_modulus_mpa, "MPa"),
            ("oil_volume_mm3", self.oil_volume_mm3, "mm^3"),
            ("moving_mass_kg", self.moving_mass_kg, "kg"),
            ("valve_bandwidth_rad_s", self.valve_bandwidth_rad_s, "rad/s"),
            ("dc_gain_kn_per_v", self.dc_gain_kn_per_v, "kN/V"),
            ("stroke_limit_mm", self.stroke_limit_mm, "mm"),
        ] {
            positive(key, v, unit, false)?;
        }
        positive("damping_n_s_per_m", self.damping_n_s_per_m, "N s/m", true)?;
        positive(
            "frame_stiffness_n_per_mm",
            self.frame_stiffness_n_per_mm,
            "N/mm (0: rigid)",
            true,
        )?;
        if self.supply_pressure_mpa > 100.0 {
            return Err((
                "supply_pressure_mpa".into(),
                format!(
                    "must be at most 100 MPa (servohydraulic supplies run at 7-35 MPa), got {}",
                    self.supply_pressure_mpa
                ),
            ));
        }
        // The oil column must at least fill the piston's own stroke.
        let swept_mm3 = self.piston_area_mm2 * self.stroke_limit_mm;
        if self.oil_volume_mm3 < swept_mm3 {
            return Err((
                "oil_volume_mm3".into(),
                format!(
                    "must be at least piston_area_mm2 x stroke_limit_mm = {swept_mm3} mm^3 (the oil the piston sweeps), got {}",
                    self.oil_volume_mm3
                ),
            ));
        }
        Ok(())
    }
}

impl NominalModel {
    fn check(&self) -> Check {
        positive("numerator_per_s2", self.numerator_per_s2, "1/s^2", false)?;
        positive("a1_per_s", self.a1_per_s, "1/s (a stable plant)", false)?;
        positive("a0_per_s2", self.a0_per_s2, "1/s^2 (a stable plant)", false)
    }
}

impl ActuatorModel {
    fn check(&self) -> Check {
        positive("supply_a_mpa", self.supply_a_mpa, "MPa", false)?;
        positive("supply_c_mpa", self.supply_c_mpa, "MPa", false)?;
        if self.supply_c_mpa > self.supply_a_mpa {
            return Err((
                "supply_c_mpa".into(),
                format!(
                    "must be at most supply_a_mpa = {} MPa (condition [C] is the low supply), got {}",
                    self.supply_a_mpa, self.supply_c_mpa
                ),
            ));
        }
        for (name, p) in [
            ("a", self.plants.a),
            ("b", self.plants.b),
            ("c", self.plants.c),
        ] {
            for (key, v, unit) in [
                ("b_per_s3", p.b_per_s3, "1/s^3"),
                ("a2_per_s", p.a2_per_s, "1/s (damped poles)"),
                ("a1_per_s2", p.a1_per_s2, "1/s^2 (damped poles)"),
            ] {
                positive(&format!("plants.{name}.{key}"), v, unit, false)?;
            }
        }
        Ok(())
    }
}
