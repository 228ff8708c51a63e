//! Limits with actions, and end criteria (fracture, stiffness drop).

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::error::DefinitionError;
use crate::record::Sample;

/// What a tripped limit does.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum LimitAction {
    /// Note it in the record and carry on.
    Indicate,
    /// Valve to zero and end the test with status `limit`.
    Stop,
}

/// Per-procedure limits on the measured channels (absolute values).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Limits {
    /// Load limit, kN. Default 47.5: 95 % of the ±10 V = ±50 kN load-cell
    /// range (6.7), so the limit can trip before the channel saturates.
    pub load_kn: Option<f64>,
    /// Stroke limit, mm. Default 48 (inside the ±50 mm end stops).
    pub stroke_mm: Option<f64>,
    /// Strain limit (m/m). Default none.
    pub strain: Option<f64>,
    /// Tracking-error limit |x_m - y|, kN. Default none.
    pub tracking_error_kn: Option<f64>,
    /// Action when any limit trips. Default `stop`.
    pub action: LimitAction,
}

impl Default for Limits {
    fn default() -> Self {
        Limits {
            load_kn: Some(47.5),
            stroke_mm: Some(48.0),
            strain: None,
            tracking_error_kn: None,
            action: LimitAction::Stop,
        }
    }
}

/// The limits in the order [`Trip::index`] counts them.
pub const LIMIT_NAMES: [&str; 4] = ["load_kn", "stroke_mm", "strain", "tracking_error_kn"];

/// A tripped limit.
#[derive(Debug, Clone, PartialEq)]
pub struct Trip {
    /// Which limit (`load_kn`, `stroke_mm`, `strain`, `tracking_error_kn`).
    pub limit: &'static str,
    /// Position of `limit` in [`LIMIT_NAMES`].
    pub index: usize,
    /// Measured value.
    pub value: f64,
    /// Limit value.
    pub threshold: f64,
}

impl Limits {
    /// The first limit that `s` exceeds, if any.
    pub fn check(&self, s: &Sample) -> Option<Trip> {
        let checks = [
            (s.load_kn.abs(), self.load_kn),
            (s.stroke_mm.abs(), self.stroke_mm),
            (s.strain.abs(), self.strain),
            (
                ((s.model_v - s.load_v) * crate::rig::LOAD_KN_PER_V).abs(),
                self.tracking_error_kn,
            ),
        ];
        checks
            .into_iter()
            .enumerate()
            .find_map(|(index, (value, th))| match th {
                Some(threshold) if value > threshold => Some(Trip {
                    limit: LIMIT_NAMES[index],
                    index,
                    value,
                    threshold,
                }),
                _ => None,
            })
    }

    pub(crate) fn validate(&self, file: &Path, text: &str) -> Result<(), DefinitionError> {
        for (f, v) in [
            ("limits.load_kn", self.load_kn),
            ("limits.stroke_mm", self.stroke_mm),
            ("limits.strain", self.strain),
            ("limits.tracking_error_kn", self.tracking_error_kn),
        ] {
            if let Some(v) = v {
                if !(v > 0.0 && v.is_finite()) {
                    return Err(DefinitionError::field(
                        file,
                        text,
                        f,
                        format!("must be a positive number, got {v}"),
                    ));
                }
            }
        }
        Ok(())
    }
}

/// End criteria besides the demand's own end.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct EndCriteria {
    /// Fracture: |load| below this fraction of the peak |load| seen, while
    /// the demand is above half its peak. Default 0.02 (ISO 6892-1 Annex A's 2 %).
    pub fracture_load_fraction: f64,
    /// ... for at least this long, s. Default 0.05.
    pub fracture_confirm_s: f64,
    /// ... once the peak |load| has passed this, kN. Default 1.
    pub fracture_min_peak_kn: f64,
    /// Cyclic tests: end when the per-cycle stiffness has fallen by this
    /// fraction of its reference (the largest of the first 10 cycles).
    /// Default none; the fatigue procedure sets 0.5.
    pub stiffness_drop_fraction: Option<f64>,
}

impl Default for EndCriteria {
    fn default() -> Self {
        EndCriteria {
            fracture_load_fraction: 0.02,
            fracture_confirm_s: 0.05,
            fracture_min_peak_kn: 1.0,
            stiffness_drop_fraction: None,
        }
    }
}

impl EndCriteria {
    pub(crate) fn validate(&self, file: &Path, text: &str) -> Result<(), DefinitionError> {
        let in01 = |f: &str, v: f64| {
            if v > 0.0 && v < 1.0 {
                Ok(())
            } else {
                Err(DefinitionError::field(
                    file,
                    text,
                    f,
                    format!("must be between 0 and 1, got {v}"),
                ))
            }
        };
        in01("end.fracture_load_fraction", self.fracture_load_fraction)?;
        if let Some(v) = self.stiffness_drop_fraction {
            in01("end.stiffness_drop_fraction", v)?;
        }
        if !(self.fracture_confirm_s >= 0.0) {
            return Err(DefinitionError::field(
                file,
                text,
                "end.fracture_confirm_s",
                "must be >= 0",
            ));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn limits_trip_on_magnitude() {
        let l = Limits {
            strain: Some(0.05),
            tracking_error_kn: Some(2.0),
            ..Default::default()
        };
        let mut s = Sample {
            load_kn: 47.0,
            load_v: 9.8,
            model_v: 9.8,
            stroke_mm: -10.0,
            ..Default::default()
        };
        assert_eq!(l.check(&s), None);
        s.load_kn = -50.5;
        assert_eq!(l.check(&s).unwrap().limit, "load_kn");
        s.load_kn = 0.0;
        s.stroke_mm = -48.1;
        assert_eq!(l.check(&s).unwrap().limit, "stroke_mm");
        s.stroke_mm = 0.0;
        s.strain = -0.06;
        assert_eq!(l.check(&s).unwrap().limit, "strain");
        s.strain = 0.0;
        s.model_v = 9.8 + 0.5; // 2.5 kN error
        let t = l.check(&s).unwrap();
        assert_eq!(t.limit, "tracking_error_kn");
        assert!((t.value - 2.5).abs() < 1e-9);
    }
}
