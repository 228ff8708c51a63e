//! Specimens: the TOML definition in `specimens/`, its geometry and
//! stiffness, the constitutive law it implies (`material`, and
//! `yield_point` for a steel with a yield point), and series files of
//! measured specimens (`series`).

mod geometry;
mod material;
mod series;
mod true_values;
mod validate;
mod yield_point;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

pub use geometry::{GeometryKind, Section};
pub use material::{MaterialLaw, MaterialState};
pub use series::{DIMENSION_COLUMNS, Series, SeriesRow, read_series};
pub use true_values::TrueValues;
pub use yield_point::{FlowCurve, YieldPoint};

use crate::error::DefinitionError;
use crate::locate::{Dirs, Origin};

/// A specimen definition, as written in `specimens/NAME.toml`.
///
/// Every key names its unit. `sources` maps a key to the note of where its
/// value comes from.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Specimen {
    /// Short name, usually the file stem (`al-d10`).
    pub name: String,
    /// Material, free text (`aluminium alloy`, `EN24T steel`).
    pub material: String,
    /// Shape of the cross-section: `round` (the default; `diameter_mm`),
    /// `rectangular` (`width_mm`, `thickness_mm`) or `tube`
    /// (`outer_diameter_mm`, `wall_thickness_mm`). The dimensions are the
    /// measured ones: every stress is force / S0 ([`Specimen::area_mm2`]).
    #[serde(default)]
    pub geometry: GeometryKind,
    /// Bar diameter D, mm (round bars; absent, read as 0, otherwise).
    #[serde(default)]
    pub diameter_mm: f64,
    /// Width b of a rectangular specimen, mm.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub width_mm: Option<f64>,
    /// Thickness a of a rectangular specimen, mm.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub thickness_mm: Option<f64>,
    /// Outer diameter D of a tube, mm.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub outer_diameter_mm: Option<f64>,
    /// Wall thickness a of a tube, mm.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub wall_thickness_mm: Option<f64>,
    /// Bar length L between the grips, mm (stiffness uses it, eq. 7.5).
    pub length_mm: f64,
    /// Extensometer gauge length, mm.
    pub gauge_length_mm: f64,
    /// Young's modulus E, GPa.
    pub modulus_gpa: f64,
    /// Proportional limit, MPa.
    pub proportional_limit_mpa: f64,
    /// 0.2 % proof stress Rp0.2, MPa. With a `[yield_point]` it is not
    /// written in the file: it is the lower yield strength ReL (the 0.2 %
    /// offset line meets the Lüders plateau).
    #[serde(default = "missing")]
    pub proof_stress_mpa: f64,
    /// Stress the Armstrong-Frederick hardening saturates at, MPa. With a
    /// `[yield_point]` it is not written: it is Rm, the highest
    /// engineering stress.
    #[serde(default = "missing")]
    pub hardening_saturation_mpa: f64,
    /// Total strain at break, percent. With a `[yield_point]` it is not
    /// written: it is At = A + Rf / E.
    #[serde(default = "missing")]
    pub elongation_at_break_pct: f64,
    /// Basquin fatigue-strength coefficient sigma_f', MPa.
    pub fatigue_strength_coefficient_mpa: f64,
    /// Basquin fatigue-strength exponent b (negative).
    pub fatigue_strength_exponent: f64,
    /// Lemaitre-Chaboche damage exponent m.
    pub damage_exponent: f64,
    /// A steel with a yield point (`specimen::YieldPoint`): its true ISO
    /// 6892-1 values, from which the law's flow curve is built.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub yield_point: Option<YieldPoint>,
    /// A bar without a yield point: the true ISO 6892-1 values its law
    /// gives a tensile test to fracture (`specimen::TrueValues`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub true_values: Option<TrueValues>,
    /// Final diameter du after fracture, mm (round bars; for Z).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub final_diameter_mm: Option<f64>,
    /// Final width bu after fracture, mm (rectangular; for Z).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub final_width_mm: Option<f64>,
    /// Final thickness au after fracture, mm (rectangular; for Z).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub final_thickness_mm: Option<f64>,
    /// Source note for each value.
    #[serde(default)]
    pub sources: BTreeMap<String, String>,
}

/// A value the file left out: NaN until [`Specimen::complete`] derives it
/// from `[yield_point]` or refuses the file.
fn missing() -> f64 {
    f64::NAN
}

/// The values a `[yield_point]` sets, with the value of the table each is.
const DERIVED_BY_YIELD_POINT: [(&str, &str); 3] = [
    ("proof_stress_mpa", "lower_yield_mpa"),
    ("hardening_saturation_mpa", "tensile_strength_mpa"),
    (
        "elongation_at_break_pct",
        "elongation_after_fracture_pct + fracture_stress_mpa / E",
    ),
];

/// The keys `[sources]` may hold: the specimen's values.
const SOURCED_FIELDS: [&str; 22] = [
    "name",
    "material",
    "diameter_mm",
    "geometry",
    "width_mm",
    "thickness_mm",
    "outer_diameter_mm",
    "wall_thickness_mm",
    "length_mm",
    "gauge_length_mm",
    "modulus_gpa",
    "proportional_limit_mpa",
    "proof_stress_mpa",
    "hardening_saturation_mpa",
    "elongation_at_break_pct",
    "fatigue_strength_coefficient_mpa",
    "fatigue_strength_exponent",
    "damage_exponent",
    "yield_point",
    "final_diameter_mm",
    "final_width_mm",
    "final_thickness_mm",
];

impl Specimen {
    /// The stand-in of a run without a specimen (the `actuator` rig, whose
    /// load is an inertial arm, or a front end that owns its machine),
    /// named `none`. The executive needs a specimen for its bookkeeping
    /// (strain scale, analysis); this one is the aluminium 10 mm bar's
    /// geometry and law (table 7.1), and its specimen results (stiffness,
    /// modulus) mean nothing: read the tracking results only.
    pub fn no_specimen() -> Specimen {
        Specimen {
            name: "none".into(),
            material: "none (no specimen in the machine)".into(),
            geometry: GeometryKind::Round,
            diameter_mm: 10.0,
            width_mm: None,
            thickness_mm: None,
            outer_diameter_mm: None,
            wall_thickness_mm: None,
            length_mm: 120.0,
            gauge_length_mm: 22.0,
            modulus_gpa: 72.0,
            proportional_limit_mpa: 130.0,
            proof_stress_mpa: 150.0,
            hardening_saturation_mpa: 210.0,
            elongation_at_break_pct: 12.0,
            fatigue_strength_coefficient_mpa: 927.0,
            fatigue_strength_exponent: -0.113,
            damage_exponent: 9.0,
            yield_point: None,
            true_values: None,
            final_diameter_mm: None,
            final_width_mm: None,
            final_thickness_mm: None,
            sources: BTreeMap::new(),
        }
    }

    /// The cross-section with its dimensions (a dimension the geometry
    /// needs but the file lacks is NaN; validation refuses such a file).
    pub fn section(&self) -> Section {
        let nan = f64::NAN;
        match self.geometry {
            GeometryKind::Round => Section::Round {
                diameter_mm: self.diameter_mm,
            },
            GeometryKind::Rectangular => Section::Rectangular {
                width_mm: self.width_mm.unwrap_or(nan),
                thickness_mm: self.thickness_mm.unwrap_or(nan),
            },
            GeometryKind::Tube => Section::Tube {
                outer_diameter_mm: self.outer_diameter_mm.unwrap_or(nan),
                wall_thickness_mm: self.wall_thickness_mm.unwrap_or(nan),
            },
        }
    }

    /// Original cross-section S0, mm^2: A = pi D^2 / 4 for a round bar
    /// (eq. 6.2), b a for a rectangle, pi a (D - a) for a tube.
    pub fn area_mm2(&self) -> f64 {
        self.section().area_mm2()
    }

    /// Axial stiffness k = E A / L in N/mm (eq. 7.5, table 7.1).
    pub fn stiffness_n_per_mm(&self) -> f64 {
        self.modulus_gpa * 1e3 * self.area_mm2() / self.length_mm
    }

    /// Young's modulus in MPa.
    pub fn modulus_mpa(&self) -> f64 {
        self.modulus_gpa * 1e3
    }

    /// The cross-section after fracture Su from the final dimensions, if
    /// they were entered (a round bar's `final_diameter_mm`, a flat one's
    /// `final_width_mm` and `final_thickness_mm`).
    pub fn final_section(&self) -> Option<Section> {
        match self.geometry {
            GeometryKind::Round => self
                .final_diameter_mm
                .map(|d| Section::Round { diameter_mm: d }),
            GeometryKind::Rectangular => Some(Section::Rectangular {
                width_mm: self.final_width_mm?,
                thickness_mm: self.final_thickness_mm?,
            }),
            GeometryKind::Tube => None,
        }
    }

    /// The constitutive law calibrated from this definition.
    pub fn law(&self) -> Result<MaterialLaw, material::MaterialError> {
        if let Some(y) = &self.yield_point {
            return Ok(MaterialLaw::with_flow_curve(
                self.modulus_mpa(),
                FlowCurve::new(y, self.modulus_mpa()),
                self.elongation_at_break_pct / 100.0,
                self.fatigue_strength_coefficient_mpa,
                self.fatigue_strength_exponent,
                self.damage_exponent,
            ));
        }
        MaterialLaw::calibrate(
            self.modulus_mpa(),
            self.proportional_limit_mpa,
            self.proof_stress_mpa,
            self.hardening_saturation_mpa,
            self.elongation_at_break_pct / 100.0,
            self.fatigue_strength_coefficient_mpa,
            self.fatigue_strength_exponent,
            self.damage_exponent,
        )
    }

    /// Parses and validates a definition from `text` (read from `file`).
    pub fn from_toml(text: &str, file: &Path) -> Result<Specimen, DefinitionError> {
        let mut spec: Specimen =
            toml::from_str(text).map_err(|e| DefinitionError::from_toml(file, text, &e))?;
        let table: toml::Table = toml::from_str(text).unwrap_or_default();
        spec.complete(&table, file, text)?;
        spec.validate(file, text)?;
        Ok(spec)
    }

    /// Derives the values a `[yield_point]` sets, refusing them when the
    /// file writes them too, and refuses a file without one that leaves a
    /// value out.
    fn complete(
        &mut self,
        table: &toml::Table,
        file: &Path,
        text: &str,
    ) -> Result<(), DefinitionError> {
        let Some(y) = self.yield_point else {
            if let Some(Err((key, why))) = self.true_values.map(|v| v.check()) {
                return Err(DefinitionError::field(file, text, key, why));
            }
            for (key, _) in DERIVED_BY_YIELD_POINT {
                if !table.contains_key(key) {
                    return Err(DefinitionError::field(
                        file,
                        text,
                        key,
                        format!(
                            "missing field `{key}` (a specimen without [yield_point] needs it)"
                        ),
                    ));
                }
            }
            return Ok(());
        };
        if self.true_values.is_some() {
            return Err(DefinitionError::field(
                file,
                text,
                "true_values",
                "a specimen with [yield_point] states its true values there: remove [true_values]",
            ));
        }
        for (key, from) in DERIVED_BY_YIELD_POINT {
            if table.contains_key(key) {
                return Err(DefinitionError::field(
                    file,
                    text,
                    key,
                    format!("is set by [yield_point] ({from}): remove it"),
                ));
            }
        }
        if let Err((key, why)) = y.check(self.modulus_mpa()) {
            return Err(DefinitionError::field(file, text, key, why));
        }
        self.proof_stress_mpa = y.lower_yield_mpa;
        self.hardening_saturation_mpa = y.tensile_strength_mpa;
        self.elongation_at_break_pct = y.total_at_break_pct(self.modulus_mpa());
        Ok(())
    }
}

/// Finds and loads a specimen: a path to a `.toml` file, or a name looked
/// up as `NAME.toml` in the specimens folders `dirs` (a folder or a
/// `locate::Dirs` search path).
pub fn load(
    name_or_path: &str,
    dirs: impl Into<Dirs>,
) -> Result<(Specimen, PathBuf), DefinitionError> {
    load_with_sets(name_or_path, dirs, &[])
}

/// [`load`] with `KEY=VALUE` overrides applied before validation (as
/// `error::apply_set` does for procedures).
pub fn load_with_sets(
    name_or_path: &str,
    dirs: impl Into<Dirs>,
    sets: &[String],
) -> Result<(Specimen, PathBuf), DefinitionError> {
    let path = dirs.into().resolve(name_or_path, "specimen")?;
    let text = std::fs::read_to_string(&path).map_err(|e| DefinitionError::io(&path, e))?;
    if sets.is_empty() {
        return Ok((Specimen::from_toml(&text, &path)?, path));
    }
    let mut table: toml::Table =
        toml::from_str(&text).map_err(|e| DefinitionError::from_toml(&path, &text, &e))?;
    let file = table.clone();
    for s in sets {
        crate::error::apply_set(&mut table, s)?;
    }
    let mut spec: Specimen = table.clone().try_into().map_err(|e: toml::de::Error| {
        let mut d = DefinitionError::from_toml(&path, "", &e);
        d.line = None;
        d
    })?;
    spec.complete(&table, &path, &text)
        .map_err(|e| e.after_sets(sets))?;
    spec.validate(&path, &text)
        .map_err(|e| e.after_sets(sets))?;
    check_measured(&spec, &file, &text, &path).map_err(|e| e.after_sets(sets))?;
    Ok((spec, path))
}

impl Specimen {
    /// The tensile strength the definition states (`[yield_point]` or
    /// `[true_values]`), MPa; `None` where it states none.
    pub fn stated_tensile_strength_mpa(&self) -> Option<f64> {
        self.yield_point
            .as_ref()
            .map(|y| y.tensile_strength_mpa)
            .or(self.true_values.map(|t| t.tensile_strength_mpa))
    }
}

/// How far a measured cross-section dimension may lie from its value in
/// the specimen file, percent. ISO 6892-1 Annex D allows machining
/// tolerances of a few tenths of a millimetre on an 8-10 mm bar (under
/// 2 %); a value 10 % away is a typing error or another specimen (80.2 mm
/// for an 8 mm bar ran with the valve saturated until a limit).
pub const MEASURED_DIMENSION_BAND_PCT: f64 = 10.0;

/// Refuses a measured dimension of `spec` outside
/// [`MEASURED_DIMENSION_BAND_PCT`] of the file's own value (`file`, the
/// definition before the overrides; `text` for the line).
fn check_measured(
    spec: &Specimen,
    file: &toml::Table,
    text: &str,
    path: &Path,
) -> Result<(), DefinitionError> {
    for (key, measured) in spec.section().dimensions() {
        let Some(nominal) = file
            .get(key)
            .and_then(|v| v.as_float().or(v.as_integer().map(|i| i as f64)))
        else {
            continue;
        };
        if nominal > 0.0 && (measured / nominal - 1.0).abs() * 100.0 > MEASURED_DIMENSION_BAND_PCT {
            return Err(DefinitionError::field(
                path,
                text,
                key,
                format!(
                    "measured {measured} mm is {:+.1} % from the definition's {nominal} mm; a measured dimension must lie within ±{MEASURED_DIMENSION_BAND_PCT} % of it (a typing error, or another specimen?)",
                    100.0 * (measured / nominal - 1.0)
                ),
            ));
        }
    }
    Ok(())
}

/// All specimens in `dirs`, sorted by name, with the folder each was found in.
pub fn list(dirs: impl Into<Dirs>) -> Result<Vec<(Specimen, Origin)>, DefinitionError> {
    dirs.into()
        .list("specimen")?
        .into_iter()
        .map(|f| {
            let p = f.path;
            let text = std::fs::read_to_string(&p).map_err(|e| DefinitionError::io(&p, e))?;
            Ok((Specimen::from_toml(&text, &p)?, f.origin))
        })
        .collect()
}

#[cfg(test)]
mod geometry_tests {
    use super::*;

    fn al_with(geometry: &str) -> String {
        let text = std::fs::read_to_string(
            Path::new(env!("CARGO_MANIFEST_DIR")).join("specimens/al-d10.toml"),
        )
        .unwrap();
        text.replacen("diameter_mm = 10.0\n", geometry, 1)
    }

    #[test]
    fn rectangular_and_tube_specimens_use_their_s0() {
        let f = Path::new("flat.toml");
        let flat = al_with("geometry = \"rectangular\"\nwidth_mm = 12.5\nthickness_mm = 2.0\n");
        let s = Specimen::from_toml(&flat, f).unwrap();
        assert_eq!(s.area_mm2(), 25.0);
        assert!((s.stiffness_n_per_mm() - 72_000.0 * 25.0 / 120.0).abs() < 1e-9);
        let tube =
            al_with("geometry = \"tube\"\nouter_diameter_mm = 20.0\nwall_thickness_mm = 2.0\n");
        let s = Specimen::from_toml(&tube, f).unwrap();
        assert!((s.area_mm2() - std::f64::consts::PI * 2.0 * 18.0).abs() < 1e-9);
        // Round stays the default.
        let s = Specimen::from_toml(&al_with("diameter_mm = 10.0\n"), f).unwrap();
        assert_eq!(s.geometry, GeometryKind::Round);
    }

    #[test]
    fn geometry_errors_name_the_field() {
        let f = Path::new("bad.toml");
        for (text, field, says) in [
            (
                al_with("geometry = \"rectangular\"\nwidth_mm = 12.5\n"),
                "geometry",
                "`thickness_mm` is missing",
            ),
            (
                al_with(
                    "geometry = \"rectangular\"\nwidth_mm = 12.5\nthickness_mm = 2.0\ndiameter_mm = 10.0\n",
                ),
                "diameter_mm",
                "not a dimension of geometry `rectangular`",
            ),
            (
                al_with(
                    "geometry = \"tube\"\nouter_diameter_mm = 20.0\nwall_thickness_mm = 10.0\n",
                ),
                "wall_thickness_mm",
                "below half the outer diameter",
            ),
            (
                al_with("width_mm = 3.0\ndiameter_mm = 10.0\n"),
                "width_mm",
                "geometry `round`",
            ),
            (
                al_with("geometry = \"rectangular\"\nwidth_mm = -1.0\nthickness_mm = 2.0\n"),
                "width_mm",
                "positive",
            ),
        ] {
            let e = Specimen::from_toml(&text, f).unwrap_err();
            assert_eq!(e.field.as_deref(), Some(field), "{e}");
            assert!(e.to_string().contains(says), "{e}");
        }
        let e = Specimen::from_toml(&al_with("geometry = \"hexagon\"\ndiameter_mm = 10.0\n"), f)
            .unwrap_err();
        assert!(e.to_string().contains("rectangular"), "{e}");
    }
}
