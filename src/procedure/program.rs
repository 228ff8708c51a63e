//! The typed program of a test: [`Program`], one variant per waveform,
//! each holding only its own data, and [`TestSpec`], the settings common to
//! every program around it. [`TestSpec::from_file`] turns a validated
//! [`ProcedureFile`] into one and refuses a key that belongs to no part of
//! the chosen program. A test spec serialises as its file
//! ([`ProcedureFile`]), so the record's procedure snapshot keeps its form.

use std::collections::BTreeMap;
use std::path::Path;

use serde::{Serialize, Serializer};

use super::file::{ProcedureFile, RampSettings, RecordSettings, Waveform};
use super::on_frame::{self, SpecOrigin};
use super::waveform::CyclicWave;
use super::{
    AmplitudeControl, AnalysisSettings, Block, EndCriteria, History, Limits, PositionLoop,
    RainflowSettings, Segment, Setup, SpectrumSettings, SweepSettings,
};
use crate::control::{McsSettings, PdfbSettings, PiSettings};
use crate::error::DefinitionError;
use crate::frame::{Frame, Scales};
use crate::rig::{ActuatorSettings, EshParams};
use crate::specimen::Specimen;

/// What a program tests, as analysis and the verdict tell them apart.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ProgramKind {
    /// A monotonic test to a stop or to fracture (`ramp`, `segments`):
    /// analysed over its loading branch up to the maximum load.
    Tensile,
    /// Cycles (`square`, `sine`, `triangle`, `blocks`, `spectrum`).
    Cyclic,
    /// A swept sine for identification (`sweep`, 6.9).
    Identification,
}

impl Waveform {
    /// The kind of a program of this waveform.
    pub fn kind(self) -> ProgramKind {
        match self {
            Waveform::Ramp | Waveform::Segments => ProgramKind::Tensile,
            Waveform::Sweep => ProgramKind::Identification,
            Waveform::Square
            | Waveform::Sine
            | Waveform::Triangle
            | Waveform::Blocks
            | Waveform::Spectrum => ProgramKind::Cyclic,
        }
    }

    /// The program keys this waveform takes (besides the keys every
    /// program takes).
    fn takes(self) -> Vec<&'static str> {
        /// The keys of a load demand's amplitude and mean.
        const LOAD: [&str; 7] = [
            "amplitude_v",
            "volts_frame",
            "amplitude_kn",
            "amplitude_mpa",
            "amplitude_per_specimen_kn",
            "mean_kn",
            "r_ratio",
        ];
        let (own, load): (&[&str], bool) = match self {
            Waveform::Square | Waveform::Sine | Waveform::Triangle => {
                (&["frequency_hz", "cycles"], true)
            }
            Waveform::Sweep => (&["sweep"], true),
            Waveform::Ramp => (&["ramp"], false),
            Waveform::Segments => (&["segment"], false),
            Waveform::Blocks => (
                &["blocks", "repeat", "frequency_hz", "mean_kn", "r_ratio"],
                false,
            ),
            Waveform::Spectrum => (&["spectrum", "repeat"], false),
        };
        let load: &[&str] = if load { &LOAD } else { &[] };
        [own, load].concat()
    }

    /// The file's name of the waveform (`sine`).
    fn key(self) -> String {
        format!("{self:?}").to_lowercase()
    }
}

/// The kind of a stored test, from the procedure snapshot its record holds
/// (`procedure_json`, the [`ProcedureFile`] as JSON): `None` when the
/// snapshot names no waveform this build knows.
pub fn stored_kind(procedure_json: &serde_json::Value) -> Option<ProgramKind> {
    let w = procedure_json.get("waveform")?;
    serde_json::from_value::<Waveform>(w.clone())
        .ok()
        .map(Waveform::kind)
}

/// How a load amplitude is given (one of `amplitude_v`, `amplitude_kn`,
/// `amplitude_mpa`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum LoadForm {
    /// Load volts of the frame [`Amplitude::volts_frame`] names (1 V = 5 kN
    /// on `esh-thesis`): the legacy form, refused on any other frame
    /// ([`TestSpec::on_frame`]).
    Volts(f64),
    /// A force, kN.
    Kn(f64),
    /// A stress, MPa (times the specimen's area).
    Mpa(f64),
}

/// The amplitude of a cyclic or swept load demand.
#[derive(Debug, Clone, PartialEq)]
pub struct Amplitude {
    /// Per specimen name, kN (table 7.2); taken before `form`.
    pub per_specimen_kn: BTreeMap<String, f64>,
    /// For every other specimen.
    pub form: Option<LoadForm>,
    /// The frame whose load volts a [`LoadForm::Volts`] is in, as written
    /// (`None`: `esh-thesis`).
    pub volts_frame: Option<String>,
    /// kN per volt of a [`LoadForm::Volts`]: the load channel of the frame
    /// the test is on (the thesis's until [`TestSpec::on_frame`], which
    /// refuses the volts on any frame but their own).
    pub load_kn_per_v: f64,
}

impl Amplitude {
    fn of(f: &ProcedureFile) -> Amplitude {
        let form = match (f.amplitude_v, f.amplitude_kn, f.amplitude_mpa) {
            (Some(v), _, _) => Some(LoadForm::Volts(v)),
            (_, Some(v), _) => Some(LoadForm::Kn(v)),
            (_, _, Some(v)) => Some(LoadForm::Mpa(v)),
            _ => None,
        };
        Amplitude {
            per_specimen_kn: f.amplitude_per_specimen_kn.clone(),
            form,
            volts_frame: f.volts_frame.clone(),
            load_kn_per_v: Scales::thesis().load.per_v,
        }
    }

    /// The amplitude for `specimen`, kN (`procedure` names the procedure in
    /// the error); a legacy volts form converts at `load_kn_per_v`.
    pub fn kn(&self, specimen: &Specimen, procedure: &str) -> Result<f64, String> {
        if let Some(v) = self.per_specimen_kn.get(&specimen.name) {
            return Ok(*v);
        }
        match self.form {
            Some(LoadForm::Volts(v)) => Ok(v * self.load_kn_per_v),
            Some(LoadForm::Kn(v)) => Ok(v),
            Some(LoadForm::Mpa(v)) => Ok(v * specimen.area_mm2() / 1e3),
            None => Err(format!(
                "procedure `{procedure}` has no amplitude for specimen `{}` (amplitude_per_specimen_kn lists {})",
                specimen.name,
                self.per_specimen_kn
                    .keys()
                    .cloned()
                    .collect::<Vec<_>>()
                    .join(", ")
            )),
        }
    }
}

/// The mean load of a load demand (`mean_kn`, `r_ratio` or neither).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Mean {
    /// Neither: zero.
    Zero,
    /// `mean_kn`.
    Kn(f64),
    /// `r_ratio`, R = min/max.
    RRatio(f64),
}

impl Mean {
    fn of(f: &ProcedureFile) -> Mean {
        match (f.mean_kn, f.r_ratio) {
            (Some(m), _) => Mean::Kn(m),
            (None, Some(r)) => Mean::RRatio(r),
            (None, None) => Mean::Zero,
        }
    }

    /// Mean load, kN, for `amplitude_kn`: mean = amp (1 + R) / (1 - R) from R.
    pub fn kn(self, amplitude_kn: f64) -> f64 {
        match self {
            Mean::Zero => 0.0,
            Mean::Kn(m) => m,
            Mean::RRatio(r) => amplitude_kn * (1.0 + r) / (1.0 - r),
        }
    }

    /// The file's `(mean_kn, r_ratio)`.
    fn keys(self) -> (Option<f64>, Option<f64>) {
        match self {
            Mean::Zero => (None, None),
            Mean::Kn(m) => (Some(m), None),
            Mean::RRatio(r) => (None, Some(r)),
        }
    }
}

/// A square, sine or triangle program.
#[derive(Debug, Clone, PartialEq)]
pub struct Cyclic {
    /// The periodic shape.
    pub shape: CyclicWave,
    /// Frequency, Hz.
    pub frequency_hz: f64,
    /// Cycles to run.
    pub cycles: f64,
    /// Amplitude.
    pub amplitude: Amplitude,
    /// Mean.
    pub mean: Mean,
}

/// A swept-sine program (`[sweep]`).
#[derive(Debug, Clone, PartialEq)]
pub struct Sweep {
    /// Band, length and law.
    pub sweep: SweepSettings,
    /// Amplitude.
    pub amplitude: Amplitude,
    /// Mean.
    pub mean: Mean,
}

/// A block program (`[[blocks]]`, repeated).
#[derive(Debug, Clone, PartialEq)]
pub struct Blocks {
    /// The blocks, in order.
    pub blocks: Vec<Block>,
    /// `repeat` as written (1 when absent, [`Blocks::repeats`]).
    pub repeat: Option<u64>,
    /// The frequency of blocks that give none, Hz.
    pub frequency_hz: Option<f64>,
    /// The mean of blocks that give none.
    pub mean: Mean,
}

impl Blocks {
    /// Repetitions of the sequence.
    pub fn repeats(&self) -> u64 {
        self.repeat.unwrap_or(1)
    }
}

/// A load-history program (`[spectrum]`, repeated).
#[derive(Debug, Clone, PartialEq)]
pub struct Spectrum {
    /// The file, its format and speed.
    pub settings: SpectrumSettings,
    /// The history read from the file when the procedure loaded.
    pub history: History,
    /// `repeat` as written (1 when absent, [`Spectrum::repeats`]).
    pub repeat: Option<u64>,
}

impl Spectrum {
    /// Repetitions of the history.
    pub fn repeats(&self) -> u64 {
        self.repeat.unwrap_or(1)
    }
}

/// What the demand does, with its own data.
#[derive(Debug, Clone, PartialEq)]
pub enum Program {
    /// Square, sine or triangle cycles.
    Cyclic(Cyclic),
    /// A monotonic load ramp at a stress rate, then unload (`[ramp]`).
    Ramp(RampSettings),
    /// `[[segment]]`s, each in its own control mode, in order.
    Segments(Vec<Segment>),
    /// A swept sine (`[sweep]`), as in an identification test (6.9).
    Sweep(Sweep),
    /// A sequence of `[[blocks]]`, repeated.
    Blocks(Blocks),
    /// A load history from a CSV file (`[spectrum]`), repeated.
    Spectrum(Spectrum),
}

impl Program {
    /// What the program tests.
    pub fn kind(&self) -> ProgramKind {
        self.waveform().kind()
    }

    /// The file's `waveform`.
    pub fn waveform(&self) -> Waveform {
        match self {
            Program::Cyclic(c) => match c.shape {
                CyclicWave::Square => Waveform::Square,
                CyclicWave::Sine => Waveform::Sine,
                CyclicWave::Triangle => Waveform::Triangle,
            },
            Program::Ramp(_) => Waveform::Ramp,
            Program::Segments(_) => Waveform::Segments,
            Program::Sweep(_) => Waveform::Sweep,
            Program::Blocks(_) => Waveform::Blocks,
            Program::Spectrum(_) => Waveform::Spectrum,
        }
    }

    /// Why the program ended when it ended itself (`Demand::finished`);
    /// `None` for a block program (its book names the last block) and for
    /// cycles (which end by count).
    pub fn done_reason(&self) -> Option<String> {
        match self {
            Program::Segments(s) => Some(format!("all {} segments done", s.len())),
            Program::Spectrum(s) => Some(format!(
                "spectrum: {} repetition(s) of the history done",
                s.repeats()
            )),
            Program::Sweep(s) => Some(format!(
                "sweep {}-{} Hz over {} s done",
                s.sweep.start_hz, s.sweep.end_hz, s.sweep.sweep_s
            )),
            Program::Ramp(_) => Some("ramp, stop criterion and unload done".into()),
            Program::Blocks(_) | Program::Cyclic(_) => None,
        }
    }

    /// The program of a validated file (`history`: its spectrum's rows);
    /// `None` when the table its waveform needs is missing (validation
    /// refuses that first).
    fn of(f: &ProcedureFile, history: History) -> Option<Program> {
        Some(match f.waveform {
            Waveform::Square | Waveform::Sine | Waveform::Triangle => Program::Cyclic(Cyclic {
                shape: CyclicWave::of(f.waveform)?,
                frequency_hz: f.frequency_hz?,
                cycles: f.cycles?,
                amplitude: Amplitude::of(f),
                mean: Mean::of(f),
            }),
            Waveform::Ramp => Program::Ramp(f.ramp.clone()?),
            Waveform::Segments => Program::Segments(f.segment.clone()),
            Waveform::Sweep => Program::Sweep(Sweep {
                sweep: f.sweep?,
                amplitude: Amplitude::of(f),
                mean: Mean::of(f),
            }),
            Waveform::Blocks => Program::Blocks(Blocks {
                blocks: f.blocks.clone(),
                repeat: f.repeat,
                frequency_hz: f.frequency_hz,
                mean: Mean::of(f),
            }),
            Waveform::Spectrum => Program::Spectrum(Spectrum {
                settings: f.spectrum.clone()?,
                history,
                repeat: f.repeat,
            }),
        })
    }

    /// Writes the program's keys into `f` (whose program keys are unset).
    fn write_keys(&self, f: &mut ProcedureFile) {
        f.waveform = self.waveform();
        let load = |f: &mut ProcedureFile, a: &Amplitude, m: Mean| {
            f.amplitude_per_specimen_kn = a.per_specimen_kn.clone();
            match a.form {
                Some(LoadForm::Volts(v)) => {
                    f.amplitude_v = Some(v);
                    f.volts_frame = a.volts_frame.clone();
                }
                Some(LoadForm::Kn(v)) => f.amplitude_kn = Some(v),
                Some(LoadForm::Mpa(v)) => f.amplitude_mpa = Some(v),
                None => {}
            }
            (f.mean_kn, f.r_ratio) = m.keys();
        };
        match self {
            Program::Cyclic(c) => {
                f.frequency_hz = Some(c.frequency_hz);
                f.cycles = Some(c.cycles);
                load(f, &c.amplitude, c.mean);
            }
            Program::Ramp(r) => f.ramp = Some(r.clone()),
            Program::Segments(s) => f.segment = s.clone(),
            Program::Sweep(s) => {
                f.sweep = Some(s.sweep);
                load(f, &s.amplitude, s.mean);
            }
            Program::Blocks(b) => {
                f.blocks = b.blocks.clone();
                f.repeat = b.repeat;
                f.frequency_hz = b.frequency_hz;
                (f.mean_kn, f.r_ratio) = b.mean.keys();
            }
            Program::Spectrum(s) => {
                f.spectrum = Some(s.settings.clone());
                f.repeat = s.repeat;
            }
        }
    }
}

/// The program keys `f` gives (set, or a non-empty table).
fn given_program_keys(f: &ProcedureFile) -> Vec<&'static str> {
    [
        ("frequency_hz", f.frequency_hz.is_some()),
        ("cycles", f.cycles.is_some()),
        ("amplitude_v", f.amplitude_v.is_some()),
        ("volts_frame", f.volts_frame.is_some()),
        ("amplitude_kn", f.amplitude_kn.is_some()),
        ("amplitude_mpa", f.amplitude_mpa.is_some()),
        (
            "amplitude_per_specimen_kn",
            !f.amplitude_per_specimen_kn.is_empty(),
        ),
        ("mean_kn", f.mean_kn.is_some()),
        ("r_ratio", f.r_ratio.is_some()),
        ("ramp", f.ramp.is_some()),
        ("sweep", f.sweep.is_some()),
        ("segment", !f.segment.is_empty()),
        ("blocks", !f.blocks.is_empty()),
        ("repeat", f.repeat.is_some()),
        ("spectrum", f.spectrum.is_some()),
    ]
    .into_iter()
    .filter_map(|(k, given)| given.then_some(k))
    .collect()
}

/// The 1-based line of `key` in `text`: the key (`ramp = {...}`), else its
/// table's header (`[ramp]`, `[[segment]]`).
fn line_of(text: &str, key: &str) -> Option<usize> {
    crate::error::line_of_key(text, key).or_else(|| {
        text.lines()
            .position(|l| {
                let l = l.trim();
                l.starts_with('[') && l.trim_matches(|c| c == '[' || c == ']').trim() == key
            })
            .map(|i| i + 1)
    })
}

/// Refuses a program key of `f` that its waveform does not take, naming
/// the key, the program and what the program takes (`sets` tell an
/// override from the file).
fn refuse_foreign_keys(
    f: &ProcedureFile,
    file: &Path,
    text: &str,
    sets: &[String],
) -> Result<(), DefinitionError> {
    let takes = f.waveform.takes();
    let Some(key) = given_program_keys(f)
        .into_iter()
        .find(|k| !takes.contains(k))
    else {
        return Ok(());
    };
    let w = f.waveform.key();
    let mut message = format!(
        "`{key}` does not belong to a `{w}` program; a {w} program takes {} (and the keys every program takes)",
        takes.join(", ")
    );
    let set = sets.iter().rev().find(|s| {
        s.split_once('=').is_some_and(|(k, _)| {
            let k = k.trim();
            k == key || k.starts_with(&format!("{key}."))
        })
    });
    let line = match set {
        Some(s) => {
            message.push_str(&format!(" (set by --set {s})"));
            None
        }
        None => line_of(text, key),
    };
    Err(DefinitionError {
        file: file.to_path_buf(),
        line,
        field: Some(key.to_string()),
        message,
    })
}

/// A test's definition, typed: the program and the settings every program
/// takes (each documented at its key on [`ProcedureFile`]).
#[derive(Debug, Clone, PartialEq)]
pub struct TestSpec {
    /// Short name (`elastic`).
    pub name: String,
    /// One line saying what the procedure is.
    pub description: String,
    /// Where the settings come from.
    pub source: String,
    /// Control interval D, s.
    pub interval_s: f64,
    /// What the demand does.
    pub program: Program,
    /// Refuses specimens with a discontinuous yield.
    pub requires_continuous_yield: bool,
    /// Refuses a demand past the specimen's proportional limit.
    pub elastic_only: bool,
    /// Caps the run length, s.
    pub duration_s: Option<f64>,
    /// Rainflow counting of the measured load.
    pub rainflow: RainflowSettings,
    /// Specimen protect while the grips close, before the program.
    pub setup: Option<Setup>,
    /// The position loop.
    pub position: PositionLoop,
    /// MCS defaults.
    pub mcs: McsSettings,
    /// P+I defaults.
    pub pi: PiSettings,
    /// P+DFB defaults (5.16).
    pub pdfb: PdfbSettings,
    /// Limits with actions.
    pub limits: Limits,
    /// End criteria.
    pub end: EndCriteria,
    /// Recording policy.
    pub record: RecordSettings,
    /// Peak-valley compensation of cyclic load demands.
    pub amplitude_control: AmplitudeControl,
    /// Overrides of the `esh` model's parameters.
    pub rig: EshParams,
    /// The `actuator` rig's condition.
    pub actuator: ActuatorSettings,
    /// Analysis settings (offset, supplied modulus).
    pub analysis: AnalysisSettings,
    /// Refuse to start without calibrations in force.
    pub require_calibration: bool,
    /// The least class of the load cell and the extensometer.
    pub calibration_class: Option<f64>,
    /// The frame's channels this test's volts are in ([`TestSpec::on_frame`];
    /// the thesis's frame until then). Not part of the file.
    pub scales: Scales,
    /// What the file gave (its settings keys, where its volts demand is),
    /// for [`TestSpec::on_frame`]. Not part of the file.
    pub origin: SpecOrigin,
}

impl TestSpec {
    /// The limits given as a share of the capacity, on the frame of its
    /// scales (the thesis's until [`TestSpec::on_frame`]).
    fn with_capacity_limits(mut self) -> TestSpec {
        let scales = self.scales;
        self.limits.on_capacity(&scales);
        self
    }

    /// This test on `frame`: its demands and limits convert with the
    /// frame's channels; a volts demand written for another frame is
    /// refused (file, line, `amplitude_v`); the frame's `[tuning]` fills
    /// the `[pi]`, `[mcs]`, `[position]` and `[pdfb]` keys the procedure
    /// does not give, and the result passes the settings' own checks.
    pub fn on_frame(&mut self, frame: &Frame) -> Result<(), DefinitionError> {
        let scales = frame.scales();
        if let Program::Cyclic(Cyclic { amplitude, .. }) | Program::Sweep(Sweep { amplitude, .. }) =
            &mut self.program
        {
            let written_for = amplitude.volts_frame.as_deref();
            on_frame::refuse_foreign_volts(&self.origin, written_for, frame)?;
            amplitude.load_kn_per_v = scales.load.per_v;
        }
        let t = &frame.tuning;
        let o = &self.origin;
        self.pi = on_frame::tuned("pi", &self.pi, &t.pi, o)?;
        self.mcs = on_frame::tuned("mcs", &self.mcs, &t.mcs, o)?;
        self.position = on_frame::tuned("position", &self.position, &t.position, o)?;
        self.pdfb = on_frame::tuned("pdfb", &self.pdfb, &t.pdfb, o)?;
        self.to_file()
            .validate_settings_at(&o.file)
            .map_err(|e| DefinitionError {
                message: format!(
                    "{} (with the [tuning] of frame `{}`; the procedure may set it)",
                    e.message, frame.id
                ),
                ..e
            })?;
        self.scales = scales;
        // The rig's physical values and noise are the frame's, but for the
        // `[rig]` keys the procedure gives.
        let given = |k: &str| self.origin.given.contains(&format!("rig.{k}"));
        let rig = crate::rig::EshParams::on_frame(frame, &scales, &self.rig, &given);
        self.rig = rig;
        // The limits on this frame; the file is read again only to place
        // an error on its line.
        self.limits.check_frame(&scales, &frame.id).map_err(|why| {
            let file = &self.origin.file;
            let text = std::fs::read_to_string(file).unwrap_or_default();
            DefinitionError::field(file, &text, "limits.load_kn", why)
        })
    }

    /// Validates `f` (parsed from `text` of `file`, after `sets`), refuses
    /// the keys its program does not take and reads its spectrum file.
    pub fn from_file(
        f: ProcedureFile,
        file: &Path,
        text: &str,
        sets: &[String],
    ) -> Result<TestSpec, DefinitionError> {
        f.validate(file, text).map_err(|e| e.after_sets(sets))?;
        refuse_foreign_keys(&f, file, text, sets)?;
        let history = match &f.spectrum {
            Some(s) => s.read(&s.path(file), file)?,
            None => History::new(),
        };
        let w = f.waveform.key();
        let program = Program::of(&f, history).ok_or_else(|| {
            DefinitionError::field(
                file,
                text,
                "waveform",
                format!("`{w}` lacks the keys of its program"),
            )
        })?;
        Ok(TestSpec {
            name: f.name,
            description: f.description,
            source: f.source,
            interval_s: f.interval_s,
            program,
            requires_continuous_yield: f.requires_continuous_yield,
            elastic_only: f.elastic_only,
            duration_s: f.duration_s,
            rainflow: f.rainflow,
            setup: f.setup,
            position: f.position,
            mcs: f.mcs,
            pi: f.pi,
            pdfb: f.pdfb,
            limits: f.limits,
            end: f.end,
            record: f.record,
            amplitude_control: f.amplitude_control,
            rig: f.rig,
            actuator: f.actuator,
            analysis: f.analysis,
            require_calibration: f.require_calibration,
            calibration_class: f.calibration_class,
            scales: Scales::thesis(),
            origin: SpecOrigin::of(file, text, sets),
        }
        .with_capacity_limits())
    }

    /// Parses `text` (from `file`), applies `--set KEY=VALUE` overrides and
    /// validates ([`ProcedureFile::parse`], [`TestSpec::from_file`]).
    pub fn from_toml(
        text: &str,
        file: &Path,
        sets: &[String],
    ) -> Result<TestSpec, DefinitionError> {
        TestSpec::from_file(ProcedureFile::parse(text, file, sets)?, file, text, sets)
    }

    /// The file's `waveform`.
    pub fn waveform(&self) -> Waveform {
        self.program.waveform()
    }

    /// The procedure as its file would hold it.
    pub fn to_file(&self) -> ProcedureFile {
        let mut f = ProcedureFile {
            name: self.name.clone(),
            description: self.description.clone(),
            source: self.source.clone(),
            interval_s: self.interval_s,
            waveform: self.waveform(),
            frequency_hz: None,
            cycles: None,
            amplitude_v: None,
            volts_frame: None,
            amplitude_kn: None,
            amplitude_mpa: None,
            amplitude_per_specimen_kn: BTreeMap::new(),
            mean_kn: None,
            r_ratio: None,
            requires_continuous_yield: self.requires_continuous_yield,
            elastic_only: self.elastic_only,
            duration_s: self.duration_s,
            ramp: None,
            sweep: None,
            segment: Vec::new(),
            blocks: Vec::new(),
            repeat: None,
            spectrum: None,
            rainflow: self.rainflow,
            setup: self.setup,
            position: self.position,
            mcs: self.mcs.clone(),
            pi: self.pi,
            pdfb: self.pdfb,
            limits: self.limits.clone(),
            end: self.end.clone(),
            record: self.record.clone(),
            amplitude_control: self.amplitude_control,
            rig: self.rig.clone(),
            actuator: self.actuator.clone(),
            analysis: self.analysis.clone(),
            require_calibration: self.require_calibration,
            calibration_class: self.calibration_class,
        };
        self.program.write_keys(&mut f);
        f
    }

    /// Warnings that do not stop a run (the thesis's rule D <= t_s/10,
    /// 6.11.1; ISO 6892-1 method B's stress rates).
    pub fn warnings(&self, specimen: &Specimen) -> Vec<String> {
        let mut w = Vec::new();
        if self.interval_s > self.mcs.ts_s / 10.0 {
            w.push(format!(
                "interval_s = {} is above mcs.ts_s/10 = {}: the thesis's rule D <= t_s/10 (6.11.1) is broken",
                self.interval_s,
                self.mcs.ts_s / 10.0
            ));
        }
        if let Program::Ramp(r) = &self.program {
            let (lo, hi) = if specimen.modulus_gpa < 150.0 {
                (2.0, 20.0)
            } else {
                (6.0, 60.0)
            };
            if r.stress_rate_mpa_per_s < lo || r.stress_rate_mpa_per_s > hi {
                w.push(format!(
                    "ramp.stress_rate_mpa_per_s = {} is outside ISO 6892-1 method B's {lo}-{hi} MPa/s for E = {} GPa",
                    r.stress_rate_mpa_per_s, specimen.modulus_gpa
                ));
            }
        }
        w
    }

    /// Demand amplitude for `specimen`, kN (cyclic and swept programs).
    pub fn amplitude_kn(&self, specimen: &Specimen) -> Result<f64, String> {
        match &self.program {
            Program::Cyclic(Cyclic { amplitude, .. }) | Program::Sweep(Sweep { amplitude, .. }) => {
                amplitude.kn(specimen, &self.name)
            }
            _ => Err(format!(
                "procedure `{}` is a {} program: it has no one amplitude",
                self.name,
                self.waveform().key()
            )),
        }
    }
}

impl Serialize for TestSpec {
    /// As its file: the record's procedure snapshot keeps its form.
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        self.to_file().serialize(s)
    }
}
