//! The original cross-section S0 of a tensile specimen (ISO 6892-1, clause
//! 3.1 and Annexes B-E): round bars, rectangular (flat) specimens and tubes,
//! from their measured dimensions, or an area given as such. Stress is
//! force / S0 everywhere, with S0 from the measured dimensions.

use serde::{Deserialize, Serialize};

/// The shape of a specimen's cross-section, as named in specimen files
/// (`geometry = "round"`) and series files.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum GeometryKind {
    /// A round bar (ISO 6892-1 Annex D): diameter d.
    #[default]
    Round,
    /// A rectangular (flat) specimen (Annexes B, C): width b, thickness a.
    Rectangular,
    /// A tube (Annex E): outer diameter D, wall thickness a.
    Tube,
}

impl GeometryKind {
    /// The name used in files: `round`, `rectangular`, `tube`.
    pub fn name(self) -> &'static str {
        match self {
            GeometryKind::Round => "round",
            GeometryKind::Rectangular => "rectangular",
            GeometryKind::Tube => "tube",
        }
    }

    /// The dimension keys this geometry needs, in the order of [`Section::dimensions`].
    pub fn keys(self) -> &'static [&'static str] {
        match self {
            GeometryKind::Round => &["diameter_mm"],
            GeometryKind::Rectangular => &["width_mm", "thickness_mm"],
            GeometryKind::Tube => &["outer_diameter_mm", "wall_thickness_mm"],
        }
    }
}

/// A cross-section with its measured dimensions, mm.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Section {
    /// Round bar of diameter d: S0 = pi d^2 / 4.
    Round {
        /// Diameter d, mm.
        diameter_mm: f64,
    },
    /// Rectangular section b x a: S0 = b a.
    Rectangular {
        /// Width b, mm.
        width_mm: f64,
        /// Thickness a, mm.
        thickness_mm: f64,
    },
    /// Tube of outer diameter D and wall a: S0 = pi a (D - a)
    /// (ISO 6892-1 Annex E, the full section of the tube).
    Tube {
        /// Outer diameter D, mm.
        outer_diameter_mm: f64,
        /// Wall thickness a, mm.
        wall_thickness_mm: f64,
    },
    /// An original cross-section given only by its area (an export's
    /// metadata, or `analyze --area-mm2`).
    Area {
        /// S0, mm^2.
        area_mm2: f64,
    },
}

impl Section {
    /// The section a stored specimen definition states (its snapshot in a
    /// test record, `specimen_json`): its `geometry` (round when absent)
    /// and that geometry's dimension keys. `None` when a dimension is missing.
    pub fn of_definition_json(spec: &serde_json::Value) -> Option<Section> {
        let kind = match spec.get("geometry") {
            None => GeometryKind::Round,
            Some(g) => GeometryKind::deserialize(g).ok()?,
        };
        let dims: Option<Vec<f64>> = kind
            .keys()
            .iter()
            .map(|k| spec.get(*k).and_then(|v| v.as_f64()))
            .collect();
        Section::of_kind(kind, &dims?)
    }

    /// Builds the section of `kind` from its dimensions in the order of
    /// [`GeometryKind::keys`].
    pub fn of_kind(kind: GeometryKind, dims: &[f64]) -> Option<Section> {
        let d = |i: usize| dims.get(i).copied();
        Some(match kind {
            GeometryKind::Round => Section::Round { diameter_mm: d(0)? },
            GeometryKind::Rectangular => Section::Rectangular {
                width_mm: d(0)?,
                thickness_mm: d(1)?,
            },
            GeometryKind::Tube => Section::Tube {
                outer_diameter_mm: d(0)?,
                wall_thickness_mm: d(1)?,
            },
        })
    }

    /// The original cross-sectional area S0, mm^2.
    pub fn area_mm2(&self) -> f64 {
        use std::f64::consts::PI;
        match *self {
            Section::Round { diameter_mm } => PI * diameter_mm * diameter_mm / 4.0,
            Section::Rectangular {
                width_mm,
                thickness_mm,
            } => width_mm * thickness_mm,
            Section::Tube {
                outer_diameter_mm,
                wall_thickness_mm,
            } => PI * wall_thickness_mm * (outer_diameter_mm - wall_thickness_mm),
            Section::Area { area_mm2 } => area_mm2,
        }
    }

    /// The geometry's name: `round`, `rectangular`, `tube` or `area`.
    pub fn name(&self) -> &'static str {
        match self {
            Section::Round { .. } => GeometryKind::Round.name(),
            Section::Rectangular { .. } => GeometryKind::Rectangular.name(),
            Section::Tube { .. } => GeometryKind::Tube.name(),
            Section::Area { .. } => "area",
        }
    }

    /// The dimensions by their file keys (`diameter_mm`, ...; `area_mm2`).
    pub fn dimensions(&self) -> Vec<(&'static str, f64)> {
        match *self {
            Section::Round { diameter_mm } => vec![("diameter_mm", diameter_mm)],
            Section::Rectangular {
                width_mm,
                thickness_mm,
            } => vec![("width_mm", width_mm), ("thickness_mm", thickness_mm)],
            Section::Tube {
                outer_diameter_mm,
                wall_thickness_mm,
            } => vec![
                ("outer_diameter_mm", outer_diameter_mm),
                ("wall_thickness_mm", wall_thickness_mm),
            ],
            Section::Area { area_mm2 } => vec![("area_mm2", area_mm2)],
        }
    }

    /// One line for a person: `round, d = 10 mm, S0 = 78.54 mm^2`.
    pub fn describe(&self) -> String {
        let dims: Vec<String> = self
            .dimensions()
            .iter()
            .filter(|(k, _)| *k != "area_mm2")
            .map(|(k, v)| format!("{k} = {v}"))
            .collect();
        let mut s = self.name().to_string();
        if !dims.is_empty() {
            s.push_str(&format!(", {}", dims.join(", ")));
        }
        format!("{s}, S0 = {:.4} mm^2", self.area_mm2())
    }

    /// Why the section is not one: the first dimension that is not a
    /// positive finite number (its key and value), a tube wall at or past
    /// half the outer diameter, or an area that is not finite and positive.
    pub fn check(&self) -> Result<(), (&'static str, String)> {
        for (k, v) in self.dimensions() {
            if !(v > 0.0 && v.is_finite()) {
                return Err((k, format!("must be a positive number of mm, got {v}")));
            }
        }
        if let Section::Tube {
            outer_diameter_mm,
            wall_thickness_mm,
        } = *self
            && wall_thickness_mm * 2.0 >= outer_diameter_mm
        {
            return Err((
                "wall_thickness_mm",
                format!(
                    "must be below half the outer diameter ({outer_diameter_mm} mm), got {wall_thickness_mm}"
                ),
            ));
        }
        let a = self.area_mm2();
        if !(a > 0.0 && a.is_finite()) {
            let key = self.dimensions()[0].0;
            return Err((
                key,
                format!("gives a cross-section S0 = {a} mm^2: it must be finite and positive"),
            ));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn areas_of_each_shape() {
        let r = Section::Round { diameter_mm: 10.0 };
        assert!((r.area_mm2() - 78.539_816_339_744_83).abs() < 1e-12);
        let f = Section::Rectangular {
            width_mm: 12.5,
            thickness_mm: 2.0,
        };
        assert_eq!(f.area_mm2(), 25.0);
        // pi a (D - a) equals pi (D^2 - (D - 2a)^2) / 4.
        let t = Section::Tube {
            outer_diameter_mm: 20.0,
            wall_thickness_mm: 2.0,
        };
        let ring = std::f64::consts::PI * (400.0 - 256.0) / 4.0;
        assert!((t.area_mm2() - ring).abs() < 1e-12);
        assert!(t.check().is_ok());
        let bad = Section::Tube {
            outer_diameter_mm: 20.0,
            wall_thickness_mm: 10.0,
        };
        assert_eq!(bad.check().unwrap_err().0, "wall_thickness_mm");
        assert_eq!(
            Section::Rectangular {
                width_mm: -1.0,
                thickness_mm: 2.0
            }
            .check()
            .unwrap_err()
            .0,
            "width_mm"
        );
        assert_eq!(
            Section::of_kind(GeometryKind::Rectangular, &[12.5, 2.0]),
            Some(f)
        );
        assert!(r.describe().contains("S0 = 78.5398 mm^2"));
    }
}
