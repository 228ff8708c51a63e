//! Frames: the machine as a file. A frame definition (`frames/NAME.toml`)
//! names the lab store's frame id, the loop interval, each channel's
//! transducer and converter (capacity, sensitivity in engineering units per
//! volt, sign, bits, span, simulated noise), the valve command range, the
//! frame's capacity limits and what is behind it: a model with its physical
//! parameters (`model`) or a hardware link. This module owns the file, its
//! validation (`validate`) and where frames are found (`locate::Roots`,
//! `frames/`); nothing runs on a frame yet. The keys, with their units:
//! docs/reference/frames.md.

mod model;
mod scales;
mod validate;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

pub use model::{ActuatorModel, EshModel, Model, NominalModel, Plant, Plants};
pub use scales::{ChannelScale, Scales};

use crate::error::DefinitionError;
use crate::locate::{Dirs, Origin};

/// The frame a session runs on when none is named: the thesis's ESH machine.
pub const DEFAULT_FRAME: &str = "esh-thesis";

/// The frame `--rig actuator` names: the seed's positioning rig (ch. 2, 5).
pub const ACTUATOR_FRAME: &str = "actuator-rig";

/// A frame definition, as written in `frames/NAME.toml`.
///
/// Every numeric key names its unit, or has a `unit` beside it (a
/// channel's `capacity` and `sensitivity`). `sources` maps a key (dotted,
/// `channels.load.sensitivity`, or a table, `model`) to where its value
/// comes from.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Frame {
    /// The lab store's frame id (`esh-thesis`), usually the file stem.
    pub id: String,
    /// What the machine is, free text.
    pub description: String,
    /// Where the definition as a whole comes from, free text.
    pub source: String,
    /// The control loop's interval, s.
    pub interval_s: f64,
    /// The measuring channels by name: `load`, `stroke`, `strain` and any
    /// more.
    pub channels: BTreeMap<String, Channel>,
    /// The valve command output.
    pub valve: Valve,
    /// The frame's own limits.
    pub capacity: Capacity,
    /// A simulated machine behind the frame (exclusive with `link`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub model: Option<Model>,
    /// A hardware front end behind the frame (exclusive with `model`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub link: Option<Link>,
    /// The loop units the controllers' settings are stated in.
    pub tuning: Tuning,
    /// Source note for each value.
    #[serde(default)]
    pub sources: BTreeMap<String, String>,
}

/// The loop units of this frame (a gain is valve volts per loop unit; 5 kN,
/// the thesis's 1 V of load, on `esh-thesis`, so its printed gains hold:
/// docs/reference/frames.md, "Loop units") and the settings its
/// procedures start from: `pi`, `mcs`, `position`, `pdfb` take a
/// procedure's keys of those tables, kept as written so that which keys
/// the frame gives is known; a procedure's key wins (docs/reference/mcs.md,
/// "Per-frame tuning").
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Tuning {
    /// Load per unit of the load and strain loops' signal, kN (required
    /// with a load channel).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub load_unit_kn: Option<f64>,
    /// Stroke per unit of the position loop's signal, mm.
    pub stroke_unit_mm: f64,
    /// The P+I load loop's settings on this frame (`[pi]`'s keys: `kp`,
    /// `ki` in valve volts per loop unit, `command_limit_v`).
    #[serde(default, skip_serializing_if = "toml::Table::is_empty")]
    pub pi: toml::Table,
    /// MCS's settings on this frame (`[mcs]`'s keys: `ts_s`, `alpha`,
    /// `beta`, `adaptation_scale_per_unit`, ...).
    #[serde(default, skip_serializing_if = "toml::Table::is_empty")]
    pub mcs: toml::Table,
    /// The position loop's gains on this frame (`[position]`'s keys).
    #[serde(default, skip_serializing_if = "toml::Table::is_empty")]
    pub position: toml::Table,
    /// The P+DFB position controller's settings (`[pdfb]`'s keys).
    #[serde(default, skip_serializing_if = "toml::Table::is_empty")]
    pub pdfb: toml::Table,
}

/// What a channel measures; each quantity has one engineering unit.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Quantity {
    /// Force, kN (a load cell).
    Force,
    /// Actuator displacement, mm (a stroke LVDT).
    Displacement,
    /// Extension over the extensometer's gauge, mm; strain is this over
    /// the specimen's gauge length (`specimen.gauge_length_mm`).
    Extension,
    /// Pressure, MPa (a pressure transducer).
    Pressure,
}

impl Quantity {
    /// The unit a channel of this quantity must state.
    pub fn unit(self) -> &'static str {
        match self {
            Quantity::Force => "kN",
            Quantity::Displacement | Quantity::Extension => "mm",
            Quantity::Pressure => "MPa",
        }
    }

    /// `force`, `displacement`, `extension` or `pressure`.
    pub fn as_str(self) -> &'static str {
        match self {
            Quantity::Force => "force",
            Quantity::Displacement => "displacement",
            Quantity::Extension => "extension",
            Quantity::Pressure => "pressure",
        }
    }
}

/// One measuring channel: a transducer on a converter.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Channel {
    /// What it measures.
    pub quantity: Quantity,
    /// The engineering unit of `capacity` and `sensitivity` (the quantity's
    /// unit: kN, mm or MPa).
    pub unit: String,
    /// The transducer's id (what a calibration will name).
    pub transducer_id: String,
    /// The transducer's serial number.
    pub serial: String,
    /// The transducer's rated capacity, ± `unit`.
    pub capacity: f64,
    /// Sensitivity, `unit` per volt of conditioned signal.
    pub sensitivity: f64,
    /// +1, or -1 when the signal falls as the quantity rises.
    pub sign: i64,
    /// The A/D converter's resolution, bits (8 to 24).
    pub bits: i64,
    /// The converter's input span, ± V.
    pub span_v: f64,
    /// Noise standard deviation a simulation adds, V (0: none).
    #[serde(default)]
    pub noise_v: f64,
}

impl Channel {
    /// Converter counts per volt: 2^bits / (2 span_v) (204.8 for 12 bits
    /// on ±10 V).
    pub fn counts_per_v(&self) -> f64 {
        2f64.powi(self.bits as i32) / (2.0 * self.span_v)
    }

    /// The engineering range the converter carries, ± `unit`:
    /// sensitivity x span.
    pub fn converter_range(&self) -> f64 {
        self.sensitivity * self.span_v
    }
}

/// The valve command output (the D/A converter).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Valve {
    /// The D/A converter's output span, ± V.
    pub span_v: f64,
    /// The D/A converter's resolution, bits (8 to 24).
    pub bits: i64,
    /// The servo amplifier's command limit, ± V, when below the span.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub limit_v: Option<f64>,
}

/// The frame's limits (what the machine may be driven to).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Capacity {
    /// Force capacity, ± kN (absent on a machine without a load cell).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub force_kn: Option<f64>,
    /// Stroke capacity, ± mm.
    pub stroke_mm: f64,
}

/// A hardware front end behind the frame.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Link {
    /// Where it listens: `udp://HOST:PORT`.
    pub url: String,
}

impl Frame {
    /// Parses and validates a definition from `text` (read from `file`).
    pub fn from_toml(text: &str, file: &Path) -> Result<Frame, DefinitionError> {
        let frame: Frame = toml::from_str(text)
            .map_err(|e| inside_table(DefinitionError::from_toml(file, text, &e), text))?;
        let table: toml::Table = toml::from_str(text).unwrap_or_default();
        frame.validate(&table, file, text)?;
        Ok(frame)
    }

    /// The channel named `name` (`load`, `stroke`, `strain`).
    pub fn channel(&self, name: &str) -> Option<&Channel> {
        self.channels.get(name)
    }

    /// What is behind the frame, in a few words: `model esh`, `link
    /// udp://HOST:PORT`.
    pub fn behind(&self) -> String {
        match (&self.model, &self.link) {
            (Some(m), _) => format!("model {}", m.kind()),
            (None, Some(l)) => format!("link {}", l.url),
            (None, None) => "nothing".into(),
        }
    }
}

/// An error toml places on a table's header (`[model]`, whose `kind`
/// tag makes serde read the table whole) moved to the line of its field
/// in that table, the field named with the table's path.
fn inside_table(mut e: DefinitionError, text: &str) -> DefinitionError {
    let header = e
        .line
        .and_then(|l| text.lines().nth(l - 1))
        .map(str::trim)
        .filter(|l| l.starts_with('[') && !l.starts_with("[["))
        .map(|l| l.trim_matches(|c| c == '[' || c == ']').trim().to_string());
    if let (Some(table), Some(field)) = (header, e.field.clone()) {
        let full = format!("{table}.{field}");
        if let Some(line) = crate::error::line_of_key(text, &full) {
            e.line = Some(line);
            e.field = Some(full);
        }
    }
    e
}

/// The thesis's frame, `frames/esh-thesis.toml` as compiled in and parsed
/// once: the frame of a stored record made before tests recorded theirs.
pub fn thesis() -> Frame {
    thesis_ref().clone()
}

/// [`thesis`], borrowed.
pub(crate) fn thesis_ref() -> &'static Frame {
    static THESIS: std::sync::LazyLock<Frame> = std::sync::LazyLock::new(|| {
        const TEXT: &str = include_str!("../../frames/esh-thesis.toml");
        Frame::from_toml(TEXT, Path::new("frames/esh-thesis.toml"))
            .expect("the shipped esh-thesis frame is valid (frame::tests)")
    });
    &THESIS
}

/// Finds and loads a frame: a path to a `.toml` file, or a name looked up
/// as `NAME.toml` in the frames folders `dirs` (a folder or a
/// `locate::Dirs` search path).
pub fn load(
    name_or_path: &str,
    dirs: impl Into<Dirs>,
) -> Result<(Frame, PathBuf), DefinitionError> {
    load_with_text(name_or_path, dirs).map(|(f, p, _)| (f, p))
}

/// [`load`], with the file's text as read (what a test records).
pub fn load_with_text(
    name_or_path: &str,
    dirs: impl Into<Dirs>,
) -> Result<(Frame, PathBuf, String), DefinitionError> {
    let path = dirs.into().resolve(name_or_path, "frame")?;
    let text = std::fs::read_to_string(&path).map_err(|e| DefinitionError::io(&path, e))?;
    Ok((Frame::from_toml(&text, &path)?, path, text))
}

/// All frames in `dirs`, sorted by name, with the folder each was found in.
pub fn list(dirs: impl Into<Dirs>) -> Result<Vec<(Frame, Origin)>, DefinitionError> {
    dirs.into()
        .list("frame")?
        .into_iter()
        .map(|f| {
            let p = f.path;
            let text = std::fs::read_to_string(&p).map_err(|e| DefinitionError::io(&p, e))?;
            Ok((Frame::from_toml(&text, &p)?, f.origin))
        })
        .collect()
}
