//! The `[amplitude_control]` table: peak-valley compensation of cyclic
//! load demands (the outer loop itself is `exec::amplitude`).

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::error::DefinitionError;

/// Settings of the amplitude (peak-valley) control of a cyclic test. The
/// defaults: `start_fraction = 0.5` (start at half, as MTS's PVC and
/// Instron's amplitude control start reduced), `gain = 0.5` (half of a
/// Newton step: the peak approaches from below), `tolerance_fraction = 0.01`
/// for `settled_cycles = 3` (a lab's band is 1-2 %), `max_command_ratio = 3`
/// and `freeze_stiffness_drop_fraction = 0.2` (above the ±5 % scatter of an
/// intact bar). Why: docs/guide/fatigue.md, "How the amplitude control works".
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct AmplitudeControl {
    /// Switch the outer loop on. Default off (the shipped `fatigue` sets it).
    pub enabled: bool,
    /// First commanded amplitude as a fraction of the target, (0, 1].
    pub start_fraction: f64,
    /// Fraction of the needed correction applied per update, (0, 1].
    pub gain: f64,
    /// Convergence band on peak and valley, fraction of the amplitude, (0, 0.1].
    pub tolerance_fraction: f64,
    /// Settled cycles in the band in a row that count as converged, 1-100.
    pub settled_cycles: u32,
    /// Largest commanded amplitude over the target amplitude, [1, 10].
    pub max_command_ratio: f64,
    /// Stiffness drop from the reference that freezes the correction, (0, 1).
    pub freeze_stiffness_drop_fraction: f64,
}

impl Default for AmplitudeControl {
    fn default() -> Self {
        AmplitudeControl {
            enabled: false,
            start_fraction: 0.5,
            gain: 0.5,
            tolerance_fraction: 0.01,
            settled_cycles: 3,
            max_command_ratio: 3.0,
            freeze_stiffness_drop_fraction: 0.2,
        }
    }
}

impl AmplitudeControl {
    /// True for the defaults (kept out of a serialised procedure, so that
    /// procedures without the table serialise as before).
    pub fn is_default(&self) -> bool {
        *self == AmplitudeControl::default()
    }

    /// Checks every key against its range, naming the field.
    pub(crate) fn validate(&self, file: &Path, text: &str) -> Result<(), DefinitionError> {
        let within = |f: &str, v: f64, lo: f64, lo_open: bool, hi: f64, what: &str| {
            let ok = v.is_finite() && (if lo_open { v > lo } else { v >= lo }) && v <= hi;
            if ok {
                Ok(())
            } else {
                Err(DefinitionError::field(
                    file,
                    text,
                    &format!("amplitude_control.{f}"),
                    format!("must be in {what}, got {v}"),
                ))
            }
        };
        within(
            "start_fraction",
            self.start_fraction,
            0.0,
            true,
            1.0,
            "(0, 1]",
        )?;
        within("gain", self.gain, 0.0, true, 1.0, "(0, 1]")?;
        within(
            "tolerance_fraction",
            self.tolerance_fraction,
            0.0,
            true,
            0.1,
            "(0, 0.1]",
        )?;
        within(
            "settled_cycles",
            f64::from(self.settled_cycles),
            1.0,
            false,
            100.0,
            "1-100",
        )?;
        within(
            "max_command_ratio",
            self.max_command_ratio,
            1.0,
            false,
            10.0,
            "[1, 10]",
        )?;
        within(
            "freeze_stiffness_drop_fraction",
            self.freeze_stiffness_drop_fraction,
            0.0,
            true,
            0.999,
            "(0, 1)",
        )
    }
}
