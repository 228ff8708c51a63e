//! The `[rainflow]` table: rainflow counting of the measured load during a
//! test (`exec::rainflow`), its histogram's bins and its reversal gate.

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::error::DefinitionError;

/// Settings of the rainflow count of the measured load. Defaults:
/// `bin_width_kn = 0.1` (4 load-channel quanta of 0.024 kN; ranges go to
/// their bin's upper edge, so the Miner sum errs on the safe side) and
/// `gate_kn = 0.2` (13 times the `esh` noise of 0.015 kN rms, below the
/// shipped 3 kN amplitudes; ASTM E1049-85 has no gate). Why: see
/// docs/guide/blocks-spectrum-rainflow.md, "How the demand is generated".
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RainflowSettings {
    /// Count the measured load. Default: on for `blocks` and `spectrum`
    /// procedures, off for the others.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub enabled: Option<bool>,
    /// Bin width of range and mean, kN, in [0.05, 10].
    pub bin_width_kn: f64,
    /// Reversal gate (hysteresis), kN, in [0, 10].
    pub gate_kn: f64,
}

impl Default for RainflowSettings {
    fn default() -> Self {
        RainflowSettings {
            enabled: None,
            bin_width_kn: 0.1,
            gate_kn: 0.2,
        }
    }
}

impl RainflowSettings {
    /// True for the defaults (kept out of a serialised procedure).
    pub fn is_default(&self) -> bool {
        *self == RainflowSettings::default()
    }

    /// Checks the keys, naming the field.
    pub(super) fn validate(&self, file: &Path, text: &str) -> Result<(), DefinitionError> {
        let e =
            |f: &str, m: String| DefinitionError::field(file, text, &format!("rainflow.{f}"), m);
        let w = self.bin_width_kn;
        // At 0.05 kN the ±50 kN channel's grid has 2000 x 2000 bins (32 MB).
        if !(w.is_finite() && (0.05..=10.0).contains(&w)) {
            return Err(e(
                "bin_width_kn",
                format!("must be in [0.05, 10] kN, got {w}"),
            ));
        }
        let g = self.gate_kn;
        if !(g.is_finite() && (0.0..=10.0).contains(&g)) {
            return Err(e("gate_kn", format!("must be in [0, 10] kN, got {g}")));
        }
        Ok(())
    }
}
