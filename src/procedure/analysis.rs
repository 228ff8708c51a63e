//! The `[analysis]` keys of a procedure: how the recorded test is analysed
//! afterwards (`analysis::record`), and the bounds of the proof-strength
//! offset that `analyze --offset-pct` shares.

use serde::{Deserialize, Serialize};

/// How the recorded test is analysed afterwards (`analysis::record`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct AnalysisSettings {
    /// E for the offset line, GPa; none (default) fits it (ISO 6892-1 Annex G).
    pub modulus_gpa: Option<f64>,
    /// Offset of the proof stress, percent strain. Default 0.2.
    pub offset_pct: f64,
}

/// The smallest proof-strength offset accepted, percent strain (10 µε).
/// ISO 6892-1 ("proof strength, plastic extension", Rp) leaves the
/// offset to the product standard (Rp0.01 to Rp1 are in use); below about
/// two resolution steps of a class 0.5 extensometer (ISO 9513: 0.25 µm on
/// 50 mm, 5 µε) the crossing is noise, and the result's name would round
/// to `rp0_mpa`.
pub const MIN_OFFSET_PCT: f64 = 0.001;
/// The largest proof-strength offset accepted, percent strain: beyond it a
/// metal is past its uniform elongation, and the offset line meets necking,
/// not yielding.
pub const MAX_OFFSET_PCT: f64 = 10.0;

/// Checks a proof-strength offset in percent strain against
/// [`MIN_OFFSET_PCT`]..=[`MAX_OFFSET_PCT`]; the message says what is allowed.
pub fn check_offset_pct(pct: f64) -> Result<(), String> {
    if (MIN_OFFSET_PCT..=MAX_OFFSET_PCT).contains(&pct) {
        Ok(())
    } else {
        Err(format!(
            "must be a proof-strength offset from {MIN_OFFSET_PCT} to {MAX_OFFSET_PCT} % strain (e.g. 0.2 for Rp0.2), got {pct:e}"
        ))
    }
}

impl Default for AnalysisSettings {
    fn default() -> Self {
        AnalysisSettings {
            modulus_gpa: None,
            offset_pct: 0.2,
        }
    }
}
