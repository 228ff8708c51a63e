//! The procedure file: [`ProcedureFile`], the serde form of
//! `procedures/NAME.toml` exactly as written (every key of every program,
//! most of them optional), and its parse with `--set` overrides. The typed
//! form a test runs from is [`super::TestSpec`].

use std::collections::BTreeMap;
use std::path::Path;

use serde::{Deserialize, Serialize};

use super::{
    AmplitudeControl, AnalysisSettings, Block, EndCriteria, Limits, PositionLoop, RainflowSettings,
    Segment, Setup, SpectrumSettings, SweepSettings, apply_set,
};
use crate::control::{McsSettings, PdfbSettings, PiSettings};
use crate::error::DefinitionError;
use crate::rig::{ActuatorSettings, EshParams};
use crate::settings::Settings;

/// What the demand does.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Waveform {
    /// Square wave between mean ± amplitude.
    Square,
    /// Sine, starting at the mean going up.
    Sine,
    /// Triangle.
    Triangle,
    /// Monotonic load ramp at a stress rate, then unload (`[ramp]`).
    Ramp,
    /// A program of `[[segment]]`s, each in its own control mode.
    Segments,
    /// A swept sine (`[sweep]`), as in an identification test (6.9).
    Sweep,
    /// A sequence of `[[blocks]]`, repeated `repeat` times.
    Blocks,
    /// A load history from a CSV file (`[spectrum]`), repeated `repeat` times.
    Spectrum,
}

/// The monotonic ramp of a tensile (stress-strain) procedure.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RampSettings {
    /// Stress rate, MPa/s. ISO 6892-1 method B: 2-20 MPa/s when E < 150 GPa,
    /// 6-60 MPa/s otherwise; outside that range the run warns.
    pub stress_rate_mpa_per_s: f64,
    /// Stop loading when the measured strain reaches this (m/m).
    #[serde(default)]
    pub stop_strain: Option<f64>,
    /// Stop loading when the measured load reaches this, kN.
    #[serde(default)]
    pub stop_force_kn: Option<f64>,
    /// Unload to zero at the same rate after the stop criterion. Default true.
    #[serde(default = "yes")]
    pub unload: bool,
}

fn yes() -> bool {
    true
}

/// What gets recorded.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RecordSettings {
    /// Tests longer than this many ticks record one summary row per cycle
    /// (the sample at the cycle's end) instead of every tick. Default 200000.
    pub per_cycle_above_ticks: u64,
    /// A per-cycle record also keeps every tick of the last this many
    /// seconds before a failure, a limit, an abort or an interrupt (a ring
    /// buffer written out then), s. Default 5: 50 cycles at 10 Hz, the
    /// approach to failure a fractographer asks for (at least 2 s).
    pub ring_s: f64,
    /// A per-cycle record also keeps every tick of cycles 1, 2, 5, 10, 20,
    /// 50, ... (1-2-5 logarithmic spacing, as fatigue labs keep hysteresis
    /// loops). Default true.
    pub log_cycles: bool,
}

impl Default for RecordSettings {
    fn default() -> Self {
        RecordSettings {
            per_cycle_above_ticks: 200_000,
            ring_s: 5.0,
            log_cycles: true,
        }
    }
}

/// A procedure definition, as written in `procedures/NAME.toml`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ProcedureFile {
    /// Short name (`elastic`).
    pub name: String,
    /// One line saying what the procedure is.
    #[serde(default)]
    pub description: String,
    /// Where the settings come from.
    #[serde(default)]
    pub source: String,
    /// Control interval D, s.
    pub interval_s: f64,
    /// Demand shape.
    pub waveform: Waveform,
    /// Cyclic frequency, Hz (cyclic waveforms).
    #[serde(default)]
    pub frequency_hz: Option<f64>,
    /// Cycles to run (cyclic waveforms).
    #[serde(default)]
    pub cycles: Option<f64>,
    /// Amplitude in load volts of the frame `volts_frame` names: the
    /// legacy form (1 V = 5 kN on `esh-thesis`), refused on another frame.
    #[serde(default)]
    pub amplitude_v: Option<f64>,
    /// The frame whose volts `amplitude_v` is written in. Default
    /// `esh-thesis`: every file written before frames were files was
    /// written for it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub volts_frame: Option<String>,
    /// Amplitude as a force, kN.
    #[serde(default)]
    pub amplitude_kn: Option<f64>,
    /// Amplitude as a stress, MPa (times the specimen's area).
    #[serde(default)]
    pub amplitude_mpa: Option<f64>,
    /// Amplitude per specimen name, kN (table 7.2).
    #[serde(default)]
    pub amplitude_per_specimen_kn: BTreeMap<String, f64>,
    /// Mean load, kN. Default 0.
    #[serde(default)]
    pub mean_kn: Option<f64>,
    /// Load ratio R = min/max, instead of `mean_kn`.
    #[serde(default)]
    pub r_ratio: Option<f64>,
    /// Refuses specimens with a discontinuous yield (a `[yield_point]`):
    /// a program that runs through yield in load control, or on the
    /// extensometer, cannot hold a yield drop or a Lüders band that runs
    /// outside the gauge (ISO 6892-1 10.3.3 asks for the crosshead there;
    /// the `tensile` procedure does so).
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub requires_continuous_yield: bool,
    /// A procedure for the elastic range only: a demand whose peak stress
    /// passes the specimen's proportional limit is refused before the test
    /// starts on a rig that loads a real or modelled bar (every rig but
    /// `nominal`, the linear plant, which has no bar to yield).
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub elastic_only: bool,
    /// Caps the run length, s (accepted by every procedure).
    #[serde(default)]
    pub duration_s: Option<f64>,
    /// Ramp settings (waveform `ramp`).
    #[serde(default)]
    pub ramp: Option<RampSettings>,
    /// The swept sine of waveform `sweep`.
    #[serde(default)]
    pub sweep: Option<SweepSettings>,
    /// The program of waveform `segments`, in order.
    #[serde(default)]
    pub segment: Vec<Segment>,
    /// The blocks of waveform `blocks`, in order.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub blocks: Vec<Block>,
    /// Repetitions of the blocks or of the spectrum. Default 1.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub repeat: Option<u64>,
    /// The load history of waveform `spectrum`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub spectrum: Option<SpectrumSettings>,
    /// Rainflow counting of the measured load (`exec::rainflow`).
    #[serde(default, skip_serializing_if = "RainflowSettings::is_default")]
    pub rainflow: RainflowSettings,
    /// Specimen protect while the grips close, before the program. Default none.
    #[serde(default)]
    pub setup: Option<Setup>,
    /// The position loop (set-up, position segments, holds after limits and fracture).
    #[serde(default)]
    pub position: PositionLoop,
    /// MCS defaults.
    #[serde(default)]
    pub mcs: McsSettings,
    /// P+I defaults.
    #[serde(default)]
    pub pi: PiSettings,
    /// P+DFB defaults (the actuator rig's fixed-gain controller, 5.16).
    #[serde(default, skip_serializing_if = "PdfbSettings::is_default")]
    pub pdfb: PdfbSettings,
    /// Limits with actions.
    #[serde(default)]
    pub limits: Limits,
    /// End criteria.
    #[serde(default)]
    pub end: EndCriteria,
    /// Recording policy.
    #[serde(default)]
    pub record: RecordSettings,
    /// Peak-valley compensation of cyclic load demands (`exec::amplitude`).
    #[serde(default, skip_serializing_if = "AmplitudeControl::is_default")]
    pub amplitude_control: AmplitudeControl,
    /// Overrides of the `esh` model's parameters (supply pressure, noise...);
    /// `quantise` and `position_noise_v` also set the `actuator` rig's sensors.
    #[serde(default)]
    pub rig: EshParams,
    /// The `actuator` rig's condition, switches, pressure drop and
    /// nonlinearity (`rig::ActuatorSettings`); other rigs ignore it.
    #[serde(default, skip_serializing_if = "ActuatorSettings::is_default")]
    pub actuator: ActuatorSettings,
    /// Analysis settings (offset, supplied modulus).
    #[serde(default)]
    pub analysis: AnalysisSettings,
    /// Refuse to start unless the load cell and the extensometer each have
    /// a calibration in force that is not overdue (`servotest calibration`).
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub require_calibration: bool,
    /// The class the load cell (ISO 7500-1) and extensometer (ISO 9513)
    /// must have at least, e.g. 1 for ISO 6892-1; implies `require_calibration`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub calibration_class: Option<f64>,
}

/// The amplitude forms: one given by `--set` replaces the others.
const AMPLITUDE_KEYS: [&str; 4] = [
    "amplitude_v",
    "amplitude_kn",
    "amplitude_mpa",
    "amplitude_per_specimen_kn",
];

/// Before `set` is applied: removes from `value` the keys it replaces. An
/// amplitude form (`amplitude_kn=4`) replaces the file's other amplitude
/// keys (and its `volts_frame`, unless it is `amplitude_v` itself); a key
/// of a settings table replaces its old aliases and they it
/// ([`Settings::KEY_ALIASES`]).
fn remove_replaced(value: &mut toml::Table, set: &str) {
    let Some((key, _)) = set.split_once('=') else {
        return;
    };
    let key = key.trim();
    if AMPLITUDE_KEYS[..3].contains(&key) {
        for k in AMPLITUDE_KEYS.iter().filter(|k| **k != key) {
            value.remove(*k);
        }
        if key != "amplitude_v" {
            value.remove("volts_frame");
        }
        return;
    }
    remove_aliases::<McsSettings>(value, key);
}

/// `key` (`mcs.norm_rho_v`) of a `T` table: removes the keys of the table
/// that name the same setting.
fn remove_aliases<T: Settings>(value: &mut toml::Table, key: &str) {
    let Some(leaf) = key.strip_prefix(T::TABLE).and_then(|k| k.strip_prefix('.')) else {
        return;
    };
    let Some((new, old)) = T::KEY_ALIASES
        .iter()
        .find(|(new, old)| *new == leaf || old.contains(&leaf))
    else {
        return;
    };
    if let Some(toml::Value::Table(t)) = value.get_mut(T::TABLE) {
        for k in std::iter::once(new).chain(old.iter()) {
            if *k != leaf {
                t.remove(*k);
            }
        }
    }
}

/// The table of `text` after `sets` (each replacing the keys it replaces);
/// empty when the text does not parse, and a set that fails is skipped
/// (for what a parsed file gives, after [`ProcedureFile::parse`]).
pub(super) fn table_after_sets(text: &str, sets: &[String]) -> toml::Table {
    let mut value: toml::Table = toml::from_str(text).unwrap_or_default();
    for s in sets {
        remove_replaced(&mut value, s);
        let _ = apply_set(&mut value, s);
    }
    value
}

/// The key of the first of `sets` after which `text` no longer
/// deserialises as a `T` (the error path only: it parses once per set).
fn first_bad_set<T: serde::de::DeserializeOwned>(text: &str, sets: &[String]) -> Option<String> {
    let mut value: toml::Table = toml::from_str(text).ok()?;
    for s in sets {
        remove_replaced(&mut value, s);
        apply_set(&mut value, s).ok()?;
        if toml::Value::Table(value.clone()).try_into::<T>().is_err() {
            return s.split_once('=').map(|(k, _)| k.trim().to_string());
        }
    }
    None
}

impl ProcedureFile {
    /// Parses `text` (from `file`) and applies `--set KEY=VALUE` overrides;
    /// [`ProcedureFile::validate`] checks the values.
    pub fn parse(
        text: &str,
        file: &Path,
        sets: &[String],
    ) -> Result<ProcedureFile, DefinitionError> {
        let mut value: toml::Table =
            toml::from_str(text).map_err(|e| DefinitionError::from_toml(file, text, &e))?;
        for s in sets {
            remove_replaced(&mut value, s);
            apply_set(&mut value, s)?;
        }
        if sets.is_empty() {
            return toml::from_str(text).map_err(|e| DefinitionError::from_toml(file, text, &e));
        }
        value.try_into().map_err(|e: toml::de::Error| {
            let mut d = DefinitionError::from_toml(file, "", &e);
            d.line = None;
            // Without a field in the message ("invalid type: integer
            // `1`"), the first override that breaks the file is it.
            if d.field.is_none() {
                d.field = first_bad_set::<ProcedureFile>(text, sets);
            }
            d.message = format!("{} (after --set {})", d.message, sets.join(" --set "));
            d
        })
    }
}
