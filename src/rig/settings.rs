//! The checks of the simulated rigs' settings as a procedure writes them:
//! `[rig]`, the `esh` model's parameters ([`EshParams`]), and `[actuator]`,
//! the actuator rig's condition and switches ([`ActuatorSettings`]). Each
//! is a [`Settings`]: `procedure::validate` calls its one `check`.

use super::{ActuatorSettings, EshParams};
use crate::settings::{SettingError, Settings, at_most, positive};

/// The highest supply pressure the `esh` model accepts, MPa: 70 MPa
/// (700 bar) is the top rating of industrial servohydraulics; the thesis
/// machine ran at 13.8 MPa (6.7).
pub const MAX_SUPPLY_PRESSURE_MPA: f64 = 70.0;

impl Settings for EshParams {
    const TABLE: &'static str = "rig";

    /// The pressures (at most 700 bar), the substep and the physical
    /// parameters positive; damping, frame stiffness and noise >= 0.
    fn check(&self, _interval_s: f64) -> Result<(), SettingError> {
        let r = self;
        positive("supply_pressure_mpa", r.supply_pressure_mpa)?;
        for (f, v) in [
            ("supply_pressure_mpa", r.supply_pressure_mpa),
            ("rated_supply_pressure_mpa", r.rated_supply_pressure_mpa),
        ] {
            at_most(
                f,
                v,
                MAX_SUPPLY_PRESSURE_MPA,
                "700 bar, the top rating of industrial hydraulics",
            )?;
        }
        positive("max_substep_s", r.max_substep_s)?;
        // The model takes ceil(interval_s / max_substep_s) substeps a tick:
        // below 1 us a 1-s interval would need more than a million.
        if r.max_substep_s < 1e-6 {
            return Err(SettingError::new(
                "max_substep_s",
                format!("must be at least 1e-6 s, got {}", r.max_substep_s),
            ));
        }
        // The physical model's parameters (rig::esh): the pressures, the
        // piston area, the oil's bulk modulus and volume, the mass, the valve
        // bandwidth and the stroke are physically positive (the calibration
        // divides by the volume and the area); damping, frame stiffness
        // (0 = rigid) and noise may be zero, never negative.
        for (f, v) in [
            ("rated_supply_pressure_mpa", r.rated_supply_pressure_mpa),
            ("piston_area_mm2", r.piston_area_mm2),
            ("oil_bulk_modulus_mpa", r.oil_bulk_modulus_mpa),
            ("oil_volume_mm3", r.oil_volume_mm3),
            ("moving_mass_kg", r.moving_mass_kg),
            ("valve_bandwidth_rad_s", r.valve_bandwidth_rad_s),
            ("stroke_limit_mm", r.stroke_limit_mm),
        ] {
            positive(f, v)?;
        }
        for (f, v) in [
            ("damping_n_s_per_m", r.damping_n_s_per_m),
            ("frame_stiffness_n_per_mm", r.frame_stiffness_n_per_mm),
            ("load_noise_v", r.load_noise_v),
            ("stroke_noise_v", r.stroke_noise_v),
            ("strain_noise_v", r.strain_noise_v),
            ("position_noise_v", r.position_noise_v),
        ] {
            if !(v >= 0.0 && v.is_finite()) {
                return Err(SettingError::new(
                    f,
                    format!("must be a number >= 0, got {v}"),
                ));
            }
        }
        Ok(())
    }
}

impl Settings for ActuatorSettings {
    const TABLE: &'static str = "actuator";

    /// [`ActuatorSettings::validate`]: its message starts with the dotted
    /// key (`actuator.switch_at_s ...`).
    fn check(&self, _interval_s: f64) -> Result<(), SettingError> {
        self.validate().map_err(|m| {
            let first = m.split_whitespace().next().unwrap_or("actuator");
            let key = first.strip_prefix("actuator.").unwrap_or("");
            SettingError {
                key: key.to_string(),
                message: m,
            }
        })
    }
}
