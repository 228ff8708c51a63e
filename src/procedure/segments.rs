//! Control modes and everything a procedure says about them: the position
//! loop's settings (`[position]`), the specimen-protect set-up phase
//! (`[setup]`), and programs of segments (`waveform = "segments"` with
//! `[[segment]]` tables), each segment in its own mode. The executive
//! switches modes without a bump at segment boundaries (`exec::modes`).

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::error::DefinitionError;

/// Which measured channel the loop controls.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ControlMode {
    /// Load cell (the thesis's load control; MCS or P+I).
    #[default]
    Load,
    /// Actuator stroke (LVDT), fixed-gain P+I (`[position]`).
    Position,
    /// Extensometer strain, with the test's controller (MCS or P+I).
    Strain,
}

impl ControlMode {
    /// `load`, `position` or `strain`.
    pub fn as_str(self) -> &'static str {
        match self {
            ControlMode::Load => "load",
            ControlMode::Position => "position",
            ControlMode::Strain => "strain",
        }
    }

    /// The measured value of this mode's channel in `reading`, in its
    /// converter volts (load cell, stroke LVDT, extensometer).
    #[inline]
    pub fn channel_v(self, reading: &crate::rig::Reading) -> f64 {
        match self {
            ControlMode::Load => reading.load_v,
            ControlMode::Position => reading.stroke_v,
            ControlMode::Strain => reading.strain_v,
        }
    }
}

/// The position (stroke) loop: a fixed-gain P+I in velocity form on stroke
/// volts, as on every commercial controller (the thesis controls load only).
/// Defaults from the calibrated `esh` valve (K_q/A_p = 5.2 mm/s per V):
/// k_p = 20 crosses over near 21 rad/s (phase margin about 50 deg), the
/// integral's zero at k_i/k_p = 10 rad/s removes the gripped bar's
/// steady-state error, both inside the Nyquist limits (derivation:
/// docs/guide/limits-modes-interruption.md, "Why the procedure defaults").
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PositionLoop {
    /// Proportional gain, command volts per stroke volt. Default 20 (4 V per mm).
    pub kp: f64,
    /// Integral gain, per second. Default 200.
    pub ki: f64,
    /// Command limit, V. Default 10.
    pub command_limit_v: f64,
}

impl Default for PositionLoop {
    fn default() -> Self {
        PositionLoop {
            kp: 20.0,
            ki: 200.0,
            command_limit_v: 10.0,
        }
    }
}

/// Specimen protect while the grips close (`[setup]`): before the program
/// starts, the machine is in position control, and the position demand is
/// moved whenever |load| exceeds `protect_kn` so that the load stays near
/// zero, as MTS's and Instron's "specimen protect" do.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Setup {
    /// Time the grips take to close, s. Default 2.
    pub grip_close_s: f64,
    /// Keep |load| within this band, kN. Default 0.5 (1 % of the ±50 kN cell).
    pub protect_kn: f64,
    /// Specimen protect on. Default true; false holds position only (to show
    /// the load the grips would otherwise put on the specimen).
    pub protect: bool,
    /// Axial displacement the closing grips impose on the specimen, mm
    /// (simulated rigs only; real grips do what they do). Default 0.2:
    /// wedge grips draw the specimen by tenths of a millimetre as the wedges
    /// seat. Measured on `esh`, al-d10, P+I (`tests/it/safety.rs`): about
    /// 7.6 kN when only position is held (the actuator's leakage creep
    /// relieves part of the 9.4 kN), about 0.9 kN with protect on.
    pub grip_misfit_mm: f64,
}

impl Default for Setup {
    fn default() -> Self {
        Setup {
            grip_close_s: 2.0,
            protect_kn: 0.5,
            protect: true,
            grip_misfit_mm: 0.2,
        }
    }
}

/// One segment of a `waveform = "segments"` program. The demand starts at
/// the measured value of the segment's channel (so every segment boundary,
/// and every mode switch, is bumpless), ramps at the segment's rate toward
/// `to_*` (or without end when no target is given) and the segment ends at
/// the first of: the target reached and held for `hold_s`, an `until_*`
/// measurement reached, or `duration_s`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Segment {
    /// Label in the record.
    #[serde(default)]
    pub name: String,
    /// Control mode of this segment.
    pub mode: ControlMode,
    /// Load rate, kN/s (load mode).
    #[serde(default)]
    pub rate_kn_per_s: Option<f64>,
    /// Stress rate, MPa/s, times the specimen's area (load mode).
    #[serde(default)]
    pub rate_mpa_per_s: Option<f64>,
    /// Stroke rate, mm/s (position mode).
    #[serde(default)]
    pub rate_mm_per_s: Option<f64>,
    /// Strain rate, 1/s (strain mode; ISO 6892-1 method A range 2 is 0.00025/s).
    #[serde(default)]
    pub rate_per_s: Option<f64>,
    /// Target load, kN (load mode).
    #[serde(default)]
    pub to_kn: Option<f64>,
    /// Target stroke, mm (position mode).
    #[serde(default)]
    pub to_mm: Option<f64>,
    /// Target strain, m/m (strain mode).
    #[serde(default)]
    pub to_strain: Option<f64>,
    /// Time held at the target before the segment ends, s. Default 0.
    #[serde(default)]
    pub hold_s: f64,
    /// End the segment when the measured |strain| reaches this.
    #[serde(default)]
    pub until_strain: Option<f64>,
    /// End the segment when the measured |load| reaches this, kN.
    #[serde(default)]
    pub until_load_kn: Option<f64>,
    /// End the segment when the measured |stroke| reaches this, mm.
    #[serde(default)]
    pub until_stroke_mm: Option<f64>,
    /// End the segment after this long at the latest, s.
    #[serde(default)]
    pub duration_s: Option<f64>,
}

impl Segment {
    /// The fields of `mode`'s unit: (rates, targets).
    fn own_fields(mode: ControlMode) -> (&'static [&'static str], &'static str) {
        match mode {
            ControlMode::Load => (&["rate_kn_per_s", "rate_mpa_per_s"], "to_kn"),
            ControlMode::Position => (&["rate_mm_per_s"], "to_mm"),
            ControlMode::Strain => (&["rate_per_s"], "to_strain"),
        }
    }
}

/// Checks a segment program: every rate and target in the unit of its
/// segment's mode, rates positive, and every segment able to end.
pub(crate) fn validate_segments(
    segments: &[Segment],
    file: &Path,
    text: &str,
) -> Result<(), DefinitionError> {
    if segments.is_empty() {
        return Err(DefinitionError::field(
            file,
            text,
            "segment",
            "waveform = \"segments\" needs at least one [[segment]] table",
        ));
    }
    for (i, s) in segments.iter().enumerate() {
        let at = |f: &str| format!("segment[{}].{f}", i + 1);
        // Line of the field inside this [[segment]] table, found by key text.
        let err = |f: &str, m: String| {
            let mut e = DefinitionError::field(file, text, &format!("segment.{f}"), m);
            e.line = nth_table_key_line(text, "segment", i, f).or(e.line);
            e.field = Some(at(f));
            e
        };
        let (rate_fields, to_field) = Segment::own_fields(s.mode);
        let rates = [
            ("rate_kn_per_s", s.rate_kn_per_s),
            ("rate_mpa_per_s", s.rate_mpa_per_s),
            ("rate_mm_per_s", s.rate_mm_per_s),
            ("rate_per_s", s.rate_per_s),
        ];
        let mut n_rates = 0;
        for (f, v) in rates {
            let Some(v) = v else { continue };
            if !rate_fields.contains(&f) {
                return Err(err(
                    f,
                    format!(
                        "is not a rate of {} control; use {}",
                        s.mode.as_str(),
                        rate_fields.join(" or ")
                    ),
                ));
            }
            if !(v > 0.0 && v.is_finite()) {
                return Err(err(f, format!("must be a positive number, got {v}")));
            }
            n_rates += 1;
        }
        if n_rates > 1 {
            return Err(err(
                rate_fields[0],
                format!("give only one of {}", rate_fields.join(", ")),
            ));
        }
        for (f, v) in [
            ("to_kn", s.to_kn),
            ("to_mm", s.to_mm),
            ("to_strain", s.to_strain),
        ] {
            let Some(v) = v else { continue };
            if f != to_field {
                return Err(err(
                    f,
                    format!(
                        "is not a target of {} control; use {to_field}",
                        s.mode.as_str()
                    ),
                ));
            }
            if !v.is_finite() {
                return Err(err(f, format!("must be a finite number, got {v}")));
            }
            if n_rates == 0 {
                return Err(err(
                    rate_fields[0],
                    format!(
                        "a segment with {f} needs a rate ({})",
                        rate_fields.join(" or ")
                    ),
                ));
            }
        }
        for (f, v) in [
            ("until_strain", s.until_strain),
            ("until_load_kn", s.until_load_kn),
            ("until_stroke_mm", s.until_stroke_mm),
            ("duration_s", s.duration_s),
        ] {
            if let Some(v) = v
                && !(v > 0.0 && v.is_finite())
            {
                return Err(err(f, format!("must be a positive number, got {v}")));
            }
        }
        if !(s.hold_s >= 0.0 && s.hold_s.is_finite()) {
            return Err(err("hold_s", format!("must be >= 0, got {}", s.hold_s)));
        }
        let has_target = s.to_kn.or(s.to_mm).or(s.to_strain).is_some();
        let can_end = has_target
            || s.until_strain.is_some()
            || s.until_load_kn.is_some()
            || s.until_stroke_mm.is_some()
            || s.duration_s.is_some();
        if !can_end {
            return Err(err(
                "duration_s",
                format!(
                    "segment {} cannot end: give {to_field}, an until_* criterion or duration_s",
                    i + 1
                ),
            ));
        }
    }
    Ok(())
}

/// 1-based line of `key` inside the `n`-th (0-based) `[[table]]` of `text`.
fn nth_table_key_line(text: &str, table: &str, n: usize, key: &str) -> Option<usize> {
    let header = format!("[[{table}]]");
    let mut seen: Option<usize> = None;
    for (i, raw) in text.lines().enumerate() {
        let l = raw.trim();
        if l.starts_with('[') {
            seen = if l.replace(' ', "") == header {
                Some(seen.map_or(0, |k| k + 1))
            } else {
                seen.map(|k| k + 1000)
            };
            continue;
        }
        if seen == Some(n)
            && let Some((k, _)) = l.split_once('=')
            && k.trim() == key
        {
            return Some(i + 1);
        }
    }
    None
}

/// Checks `[setup]` and `[position]`.
pub(crate) fn validate_modes(
    setup: Option<&Setup>,
    position: &PositionLoop,
    file: &Path,
    text: &str,
) -> Result<(), DefinitionError> {
    let pos = |f: &str, v: f64| {
        if v > 0.0 && v.is_finite() {
            Ok(())
        } else {
            Err(DefinitionError::field(
                file,
                text,
                f,
                format!("must be a positive number, got {v}"),
            ))
        }
    };
    pos("position.kp", position.kp)?;
    pos("position.command_limit_v", position.command_limit_v)?;
    if !(position.ki >= 0.0 && position.ki.is_finite()) {
        return Err(DefinitionError::field(
            file,
            text,
            "position.ki",
            format!("must be >= 0, got {}", position.ki),
        ));
    }
    if let Some(s) = setup {
        pos("setup.grip_close_s", s.grip_close_s)?;
        pos("setup.protect_kn", s.protect_kn)?;
        if !(s.grip_misfit_mm.is_finite() && s.grip_misfit_mm.abs() <= 5.0) {
            return Err(DefinitionError::field(
                file,
                text,
                "setup.grip_misfit_mm",
                format!("must be between -5 and 5 mm, got {}", s.grip_misfit_mm),
            ));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nth_table_line() {
        let t = "a = 1\n[[segment]]\nmode = \"load\"\nto_kn = 1\n[[segment]]\nmode = \"strain\"\nto_kn = 2\n";
        assert_eq!(nth_table_key_line(t, "segment", 0, "to_kn"), Some(4));
        assert_eq!(nth_table_key_line(t, "segment", 1, "to_kn"), Some(7));
        assert_eq!(nth_table_key_line(t, "segment", 1, "mode"), Some(6));
    }
}
