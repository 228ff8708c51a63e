//! Procedures: the TOML definitions in `procedures/` as written (`file`,
//! checked by `validate`), `--set` overrides, the typed program a test runs
//! (`program`: [`TestSpec`] and its [`Program`]), the run's plan in ticks
//! (`plan`), waveforms (`waveform`), block and spectrum loading (`blocks`,
//! `spectrum`) with the rainflow count's settings (`rainflow`), limits and
//! end criteria (`limits`), and campaigns of many tests (`campaign`).

mod amplitude;
mod analysis;
mod blocks;
mod campaign;
mod file;
mod limits;
mod on_frame;
mod plan;
mod program;
mod rainflow;
mod segments;
mod spectrum;
mod sweep;
mod validate;
mod waveform;

use std::path::PathBuf;

pub use amplitude::AmplitudeControl;
pub use analysis::{AnalysisSettings, MAX_OFFSET_PCT, MIN_OFFSET_PCT, check_offset_pct};
pub use blocks::{Block, BlockPlan, BlockProgram, BlockWave, ClosedCycle, MAX_BLOCKS};
pub use campaign::{Campaign, CampaignRun, CampaignTuning, SnSeries, load as load_campaign};
pub use file::{ProcedureFile, RampSettings, RecordSettings, Waveform};
pub use limits::{
    EndCriteria, FailureAction, FractureAction, LimitAction, LimitSpec, Limits, StableOn,
};
pub(crate) use limits::{LIMIT_NAMES, Trip};
pub use on_frame::SpecOrigin;
pub use plan::RunPlan;
pub use program::{
    Amplitude, Blocks, Cyclic, LoadForm, Mean, Program, ProgramKind, Spectrum, Sweep, TestSpec,
    stored_kind,
};
pub use rainflow::RainflowSettings;
pub use segments::{ControlMode, PositionLoop, Segment, Setup};
pub use spectrum::{History, MAX_SPECTRUM_ROWS, SpectrumFormat, SpectrumProgram, SpectrumSettings};
pub use sweep::{SweepLaw, SweepSettings};
pub use waveform::{CyclicWave, Demand, WaveShape};

use crate::error::DefinitionError;
use crate::locate::{Dirs, Origin};

/// The largest `cycles` a cyclic procedure may plan: 10^9 (a gigacycle
/// test, the longest fatigue tests run).
pub const MAX_CYCLES: f64 = 1e9;

/// The highest supply pressure the `esh` model accepts, MPa (the rig's
/// settings check it: `rig::settings`).
pub use crate::rig::MAX_SUPPLY_PRESSURE_MPA;

/// A procedure with its origin, after overrides.
#[derive(Debug, Clone)]
pub struct LoadedProcedure {
    /// The validated procedure.
    pub procedure: TestSpec,
    /// The file it came from.
    pub path: PathBuf,
}

pub use crate::error::apply_set;

/// Finds and loads a procedure by name (in `dirs`, a folder or a
/// `locate::Dirs` search path) or path, with overrides.
pub fn load(
    name_or_path: &str,
    dirs: impl Into<Dirs>,
    sets: &[String],
) -> Result<LoadedProcedure, DefinitionError> {
    let path = dirs.into().resolve(name_or_path, "procedure")?;
    let text = std::fs::read_to_string(&path).map_err(|e| DefinitionError::io(&path, e))?;
    let procedure = TestSpec::from_toml(&text, &path, sets)?;
    Ok(LoadedProcedure { procedure, path })
}

/// All procedures in `dirs` (files named `campaign-*` are campaigns, not
/// procedures), with the folder each was found in.
pub fn list(dirs: impl Into<Dirs>) -> Result<Vec<(LoadedProcedure, Origin)>, DefinitionError> {
    dirs.into()
        .list("procedure")?
        .into_iter()
        .filter(|f| !f.name.starts_with("campaign"))
        .map(|f| {
            let p = f.path;
            let text = std::fs::read_to_string(&p).map_err(|e| DefinitionError::io(&p, e))?;
            let loaded = LoadedProcedure {
                procedure: TestSpec::from_toml(&text, &p, &[])?,
                path: p,
            };
            Ok((loaded, f.origin))
        })
        .collect()
}
