//! Campaigns: a TOML list of runs (procedure x specimens x controllers,
//! with fixed seeds and overrides), or an S-N series (`[sn]`: one fatigue
//! procedure at several stress amplitudes, several specimens each),
//! expanded into test requests in a fixed order so that the same file
//! gives the same tests at any `--jobs`.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::control::ControllerKind;
use crate::error::DefinitionError;
use crate::rig::RigChoice;

/// One `[[run]]` entry: every specimen with every controller.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CampaignRun {
    /// Name of the set in the comparison table (default: the procedure name).
    #[serde(default)]
    pub label: Option<String>,
    /// Procedure name or path.
    pub procedure: String,
    /// Specimen names or paths; may be empty on the actuator rig (one test
    /// per controller, without a specimen).
    #[serde(default)]
    pub specimens: Vec<String>,
    /// Controllers; default both, `["mcs", "pi"]`.
    #[serde(default = "both")]
    pub controllers: Vec<ControllerKind>,
    /// Noise seed, the same for every test of the entry so that controllers
    /// see the same noise. Default 1.
    #[serde(default = "one")]
    pub seed: u64,
    /// Procedure overrides, `KEY=VALUE`.
    #[serde(default)]
    pub sets: Vec<String>,
    /// Specimen overrides, `KEY=VALUE` (e.g. a scaled modulus).
    #[serde(default)]
    pub specimen_sets: Vec<String>,
    /// Rig for this entry (default: the campaign's).
    #[serde(default)]
    pub rig: Option<RigChoice>,
    /// Where the P+I tests take their gains: the procedure's `[pi]`
    /// (default), `"identify"` (identify the specimen first and tune from
    /// it, `servotest::tune`) or `"latest"` (the specimen's newest tuning).
    #[serde(default)]
    pub tuning: Option<CampaignTuning>,
}

/// A campaign run's source of tuned P+I gains.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum CampaignTuning {
    /// Identify each specimen on the run's rig with the run's seed, tune, use it.
    Identify,
    /// The specimen's newest tuning in the database.
    Latest,
}

fn both() -> Vec<ControllerKind> {
    vec![ControllerKind::Mcs, ControllerKind::Pi]
}
fn one() -> u64 {
    1
}

/// A campaign definition (`procedures/campaign-*.toml`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Campaign {
    /// Short name.
    pub name: String,
    /// What the campaign tests.
    #[serde(default)]
    pub description: String,
    /// Where its settings come from.
    #[serde(default)]
    pub source: String,
    /// Default rig. Default `esh`.
    #[serde(default = "esh")]
    pub rig: RigChoice,
    /// The runs (none in an S-N campaign).
    #[serde(default)]
    pub run: Vec<CampaignRun>,
    /// An S-N series instead of runs (`exec::expand_campaign` expands it,
    /// `analysis::fit_basquin` fits it).
    #[serde(default)]
    pub sn: Option<SnSeries>,
}

/// An S-N series (`[sn]`): the fatigue procedure at each stress amplitude,
/// `specimens_per_level` specimens each, every test ending at a failure or
/// at `runout_cycles` (a runout).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SnSeries {
    /// A cyclic procedure whose amplitude is given as `amplitude_mpa`
    /// (the series sets it for each level).
    pub procedure: String,
    /// The specimen (one definition; each test is a fresh bar of it).
    pub specimen: String,
    /// Controller of every test. Default `mcs`.
    #[serde(default = "mcs")]
    pub controller: ControllerKind,
    /// Stress amplitudes, MPa.
    pub amplitudes_mpa: Vec<f64>,
    /// Specimens per amplitude. Default 3.
    #[serde(default = "three")]
    pub specimens_per_level: u32,
    /// A test that reaches this many cycles without failing is a runout
    /// (sets `cycles` and `end.runout_cycles`).
    pub runout_cycles: f64,
    /// Noise seed of the first specimen of each level; the i-th specimen
    /// has seed + i. Default 1.
    #[serde(default = "one")]
    pub seed: u64,
    /// Procedure overrides, `KEY=VALUE`, for every test.
    #[serde(default)]
    pub sets: Vec<String>,
    /// Specimen overrides, `KEY=VALUE`, for every test.
    #[serde(default)]
    pub specimen_sets: Vec<String>,
}

fn mcs() -> ControllerKind {
    ControllerKind::Mcs
}
fn three() -> u32 {
    3
}

fn esh() -> RigChoice {
    RigChoice::Esh
}

impl Campaign {
    /// Parses and validates a campaign from `text` (read from `file`).
    pub fn from_toml(text: &str, file: &Path) -> Result<Campaign, DefinitionError> {
        let c: Campaign =
            toml::from_str(text).map_err(|e| DefinitionError::from_toml(file, text, &e))?;
        if let Some(sn) = &c.sn {
            sn.validate(file, text, !c.run.is_empty())?;
        } else if c.run.is_empty() {
            return Err(DefinitionError::field(
                file,
                text,
                "run",
                "a campaign needs at least one [[run]] (or an [sn] series)",
            ));
        }
        for r in &c.run {
            let rig = r.rig.as_ref().unwrap_or(&c.rig);
            if (r.specimens.is_empty() && *rig != RigChoice::Actuator) || r.controllers.is_empty() {
                return Err(DefinitionError::field(
                    file,
                    text,
                    "specimens",
                    "every [[run]] needs specimens (except on rig actuator) and controllers",
                ));
            }
        }
        Ok(c)
    }
}

impl SnSeries {
    fn validate(&self, file: &Path, text: &str, has_runs: bool) -> Result<(), DefinitionError> {
        let err = |f: &str, m: String| Err(DefinitionError::field(file, text, f, m));
        if has_runs {
            return err(
                "sn",
                "an S-N campaign ([sn]) has no [[run]] entries: its tests come from the series"
                    .into(),
            );
        }
        if self.amplitudes_mpa.len() < 2 {
            return err(
                "sn.amplitudes_mpa",
                format!(
                    "an S-N series needs at least 2 stress amplitudes, got {}",
                    self.amplitudes_mpa.len()
                ),
            );
        }
        if let Some(a) = self
            .amplitudes_mpa
            .iter()
            .find(|a| !(**a > 0.0 && a.is_finite()))
        {
            return err(
                "sn.amplitudes_mpa",
                format!("every amplitude must be a positive number of MPa, got {a}"),
            );
        }
        if !(1..=100).contains(&self.specimens_per_level) {
            return err(
                "sn.specimens_per_level",
                format!("must be 1 to 100, got {}", self.specimens_per_level),
            );
        }
        if !(self.runout_cycles >= 1.0 && self.runout_cycles <= 1e10) {
            return err(
                "sn.runout_cycles",
                format!("must be 1 to 1e10 cycles, got {}", self.runout_cycles),
            );
        }
        Ok(())
    }

    /// The overrides of the test at `amplitude_mpa`: the series' own, then
    /// the amplitude, the planned cycles and the runout count.
    pub fn test_sets(&self, amplitude_mpa: f64) -> Vec<String> {
        let mut sets = self.sets.clone();
        sets.push(format!("amplitude_mpa={amplitude_mpa}"));
        sets.push(format!("cycles={}", self.runout_cycles));
        sets.push(format!("end.runout_cycles={}", self.runout_cycles));
        sets
    }
}

/// Finds and loads a campaign by name (in `dir`) or path.
pub fn load(
    name_or_path: &str,
    dirs: impl Into<crate::locate::Dirs>,
) -> Result<(Campaign, PathBuf), DefinitionError> {
    let path = dirs.into().resolve(name_or_path, "campaign")?;
    let text = std::fs::read_to_string(&path).map_err(|e| DefinitionError::io(&path, e))?;
    Ok((Campaign::from_toml(&text, &path)?, path))
}
