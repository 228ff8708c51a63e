//! The checks a specimen definition must pass when it loads: sources,
//! geometry, positive values, stiffness, stresses below the modulus,
//! exponents, the order of the stresses, elongation and final dimensions.
//! Each error names the file, the line and the field.

use std::path::Path;

use super::{GeometryKind, SOURCED_FIELDS, Specimen, TrueValues, material};
use crate::error::DefinitionError;

impl Specimen {
    pub(super) fn validate(&self, file: &Path, text: &str) -> Result<(), DefinitionError> {
        self.validate_sources(file, text)?;
        self.validate_geometry(file, text)?;
        self.validate_positive(file, text)?;
        self.validate_stiffness(file, text)?;
        self.validate_stresses_below_modulus(file, text)?;
        self.validate_exponents(file, text)?;
        self.validate_ordering(file, text)?;
        self.validate_elongation(file, text)?;
        self.validate_final(file, text)?;
        Ok(())
    }

    /// Checks the final dimensions: those of the geometry, positive, and
    /// not above the original ones (a bar does not thicken as it breaks).
    fn validate_final(&self, file: &Path, text: &str) -> Result<(), DefinitionError> {
        let given = [
            ("final_diameter_mm", self.final_diameter_mm, "diameter_mm"),
            ("final_width_mm", self.final_width_mm, "width_mm"),
            (
                "final_thickness_mm",
                self.final_thickness_mm,
                "thickness_mm",
            ),
        ];
        let original = self.section().dimensions();
        for (key, v, of) in given {
            let Some(v) = v else { continue };
            let Some(&(_, d0)) = original.iter().find(|(k, _)| *k == of) else {
                return Err(DefinitionError::field(
                    file,
                    text,
                    key,
                    format!(
                        "is not a final dimension of geometry `{}` (round bars take final_diameter_mm, rectangular ones final_width_mm and final_thickness_mm)",
                        self.geometry.name()
                    ),
                ));
            };
            if !(v > 0.0 && v <= d0) {
                return Err(DefinitionError::field(
                    file,
                    text,
                    key,
                    format!("must be positive and at most {of} = {d0} mm, got {v}"),
                ));
            }
        }
        if self.geometry == GeometryKind::Rectangular
            && self.final_width_mm.is_some() != self.final_thickness_mm.is_some()
        {
            return Err(DefinitionError::field(
                file,
                text,
                "final_width_mm",
                "needs final_thickness_mm with it (Su = bu au)",
            ));
        }
        Ok(())
    }

    /// Checks that every `[sources]` key names a value of the specimen.
    fn validate_sources(&self, file: &Path, text: &str) -> Result<(), DefinitionError> {
        // `[sources]` notes where each value comes from: a key that names no
        // value is a typo (`diamter_mm`) that would leave a value unsourced.
        for key in self.sources.keys() {
            let true_value = key
                .strip_prefix("true_values.")
                .is_some_and(|k| TrueValues::KEYS.contains(&k));
            if !true_value && !SOURCED_FIELDS.contains(&key.as_str()) {
                return Err(DefinitionError::field(
                    file,
                    text,
                    &format!("sources.{key}"),
                    format!(
                        "names no value of the specimen; allowed: {}, true_values.{}",
                        SOURCED_FIELDS.join(", "),
                        TrueValues::KEYS.join(", true_values.")
                    ),
                ));
            }
        }
        Ok(())
    }

    /// Checks that the geometry's dimensions are given and positive and
    /// that no other geometry's dimension is.
    fn validate_geometry(&self, file: &Path, text: &str) -> Result<(), DefinitionError> {
        let kind = self.geometry;
        let given = [
            (
                "diameter_mm",
                (self.diameter_mm != 0.0).then_some(self.diameter_mm),
            ),
            ("width_mm", self.width_mm),
            ("thickness_mm", self.thickness_mm),
            ("outer_diameter_mm", self.outer_diameter_mm),
            ("wall_thickness_mm", self.wall_thickness_mm),
        ];
        for (key, v) in given {
            let needed = kind.keys().contains(&key);
            if needed && v.is_none() && key != "diameter_mm" {
                return Err(DefinitionError::field(
                    file,
                    text,
                    "geometry",
                    format!(
                        "`{}` needs {}; `{key}` is missing",
                        kind.name(),
                        kind.keys().join(" and ")
                    ),
                ));
            }
            if !needed && v.is_some() {
                return Err(DefinitionError::field(
                    file,
                    text,
                    key,
                    format!(
                        "is not a dimension of geometry `{}` (which takes {}); set `geometry` or remove it",
                        kind.name(),
                        kind.keys().join(" and ")
                    ),
                ));
            }
        }
        if let Err((key, why)) = self.section().check() {
            return Err(DefinitionError::field(file, text, key, why));
        }
        Ok(())
    }

    /// Checks that the dimensions, modulus and strengths are positive numbers.
    fn validate_positive(&self, file: &Path, text: &str) -> Result<(), DefinitionError> {
        let positive = [
            ("length_mm", self.length_mm),
            ("gauge_length_mm", self.gauge_length_mm),
            ("modulus_gpa", self.modulus_gpa),
            ("proportional_limit_mpa", self.proportional_limit_mpa),
            ("proof_stress_mpa", self.proof_stress_mpa),
            ("hardening_saturation_mpa", self.hardening_saturation_mpa),
            ("elongation_at_break_pct", self.elongation_at_break_pct),
            (
                "fatigue_strength_coefficient_mpa",
                self.fatigue_strength_coefficient_mpa,
            ),
        ];
        for (field, v) in positive {
            if !(v > 0.0 && v.is_finite()) {
                return Err(DefinitionError::field(
                    file,
                    text,
                    field,
                    format!("must be a positive number, got {v}"),
                ));
            }
        }
        Ok(())
    }

    /// Checks the modulus cap and that the area, E A and stiffness are finite and positive.
    fn validate_stiffness(&self, file: &Path, text: &str) -> Result<(), DefinitionError> {
        // Diamond, the stiffest solid known, has E of about 1200 GPa: a
        // larger value is a typo (often MPa written for GPa).
        if self.modulus_gpa > 1500.0 {
            return Err(DefinitionError::field(
                file,
                text,
                "modulus_gpa",
                format!(
                    "must be at most 1500 GPa (diamond, the stiffest solid, is about 1200 GPa), got {}; is it in MPa?",
                    self.modulus_gpa
                ),
            ));
        }
        // The stiffness k = E A / L (eq. 7.5) must come out finite and
        // positive: a diameter so small or large that A under- or overflows,
        // or a length that makes k infinite, is not a bar.
        let area = self.area_mm2();
        let ea = self.modulus_mpa() * area;
        if !(area > 0.0 && ea.is_finite()) {
            return Err(DefinitionError::field(
                file,
                text,
                self.geometry.keys()[0],
                format!(
                    "gives a cross-section S0 = {area} mm^2 and E A = {ea} N: both must be finite and positive"
                ),
            ));
        }
        let k = self.stiffness_n_per_mm();
        if !(k > 0.0 && k.is_finite()) {
            return Err(DefinitionError::field(
                file,
                text,
                "length_mm",
                format!("gives a stiffness k = E A / L = {k} N/mm: it must be finite and positive"),
            ));
        }
        Ok(())
    }

    /// Checks that no stress (limit, proof, saturation, fatigue) reaches the modulus.
    fn validate_stresses_below_modulus(
        &self,
        file: &Path,
        text: &str,
    ) -> Result<(), DefinitionError> {
        // No stress of a solid reaches its modulus: that would be an elastic
        // strain of 100 %. (It also keeps the hardening law's C = gamma
        // (sat - sigma_p) finite.)
        for (field, v) in [
            ("proportional_limit_mpa", self.proportional_limit_mpa),
            ("proof_stress_mpa", self.proof_stress_mpa),
            ("hardening_saturation_mpa", self.hardening_saturation_mpa),
            (
                "fatigue_strength_coefficient_mpa",
                self.fatigue_strength_coefficient_mpa,
            ),
        ] {
            if !(v < self.modulus_mpa()) {
                return Err(DefinitionError::field(
                    file,
                    text,
                    field,
                    format!(
                        "must be below E = {} MPa (a stress equal to the modulus is an elastic strain of 100 %), got {v}",
                        self.modulus_mpa()
                    ),
                ));
            }
        }
        Ok(())
    }

    /// Checks the fatigue strength exponent and the damage exponent.
    fn validate_exponents(&self, file: &Path, text: &str) -> Result<(), DefinitionError> {
        if !(self.fatigue_strength_exponent < 0.0 && self.fatigue_strength_exponent > -1.0) {
            return Err(DefinitionError::field(
                file,
                text,
                "fatigue_strength_exponent",
                format!("must be in (-1, 0), got {}", self.fatigue_strength_exponent),
            ));
        }
        if !(self.damage_exponent >= 0.0 && self.damage_exponent.is_finite()) {
            return Err(DefinitionError::field(
                file,
                text,
                "damage_exponent",
                "must be >= 0",
            ));
        }
        Ok(())
    }

    /// Checks gauge <= length and proportional limit < proof stress < saturation.
    fn validate_ordering(&self, file: &Path, text: &str) -> Result<(), DefinitionError> {
        if self.gauge_length_mm > self.length_mm {
            return Err(DefinitionError::field(
                file,
                text,
                "gauge_length_mm",
                "must not exceed length_mm",
            ));
        }
        if let Some(y) = &self.yield_point {
            // Linear to ReH: the stated proportional limit (the bound of the
            // stiffness window) must not lie above it. The table's own
            // ordering was checked by `complete`.
            if self.proportional_limit_mpa > y.upper_yield_mpa {
                return Err(DefinitionError::field(
                    file,
                    text,
                    "proportional_limit_mpa",
                    format!(
                        "must not exceed yield_point.upper_yield_mpa ({} MPa): the curve is linear only up to it",
                        y.upper_yield_mpa
                    ),
                ));
            }
            return Ok(());
        }
        if !(self.proportional_limit_mpa < self.proof_stress_mpa) {
            return Err(DefinitionError::field(
                file,
                text,
                "proof_stress_mpa",
                "must be above proportional_limit_mpa",
            ));
        }
        if !(self.proof_stress_mpa < self.hardening_saturation_mpa) {
            return Err(DefinitionError::field(
                file,
                text,
                "hardening_saturation_mpa",
                "must be above proof_stress_mpa",
            ));
        }
        // The Armstrong-Frederick calibration (material.rs) takes
        // ln(1 - (Rp0.2 - sigma_p) / (sat - sigma_p)): the ratio must be
        // below 1 in floating point too, or the hardening rate is infinite.
        let ratio = (self.proof_stress_mpa - self.proportional_limit_mpa)
            / (self.hardening_saturation_mpa - self.proportional_limit_mpa);
        if !(ratio < 1.0 && ratio.is_finite()) {
            return Err(DefinitionError::field(
                file,
                text,
                "hardening_saturation_mpa",
                "is too close to proof_stress_mpa for the hardening law: give a saturation clearly above the proof stress",
            ));
        }
        Ok(())
    }

    /// Checks that the elongation at break lies beyond the strain at the proof stress.
    fn validate_elongation(&self, file: &Path, text: &str) -> Result<(), DefinitionError> {
        let e_mpa = self.modulus_mpa();
        let eps_p = self.proof_stress_mpa / e_mpa + material::PROOF_OFFSET_STRAIN;
        if eps_p * 100.0 >= self.elongation_at_break_pct {
            return Err(DefinitionError::field(
                file,
                text,
                "elongation_at_break_pct",
                "must be beyond the strain at the proof stress",
            ));
        }
        Ok(())
    }
}
