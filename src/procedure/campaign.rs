//! Campaigns: a TOML list of runs (procedure x specimens x controllers,
//! with fixed seeds and overrides), expanded into test requests in a fixed
//! order so that the same file gives the same tests at any `--jobs`.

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
    /// The runs.
    pub run: Vec<CampaignRun>,
}

fn esh() -> RigChoice {
    RigChoice::Esh
}

impl Campaign {
    /// Parses and validates a campaign from `text` (read from `file`).
    pub fn from_toml(text: &str, file: &Path) -> Result<Campaign, DefinitionError> {
        let c: Campaign =
            toml::from_str(text).map_err(|e| DefinitionError::from_toml(file, text, &e))?;
        if c.run.is_empty() {
            return Err(DefinitionError::field(
                file,
                text,
                "run",
                "a campaign needs at least one [[run]]",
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

/// Finds and loads a campaign by name (in `dir`) or path.
pub fn load(
    name_or_path: &str,
    dirs: impl Into<crate::locate::Dirs>,
) -> Result<(Campaign, PathBuf), DefinitionError> {
    let path = dirs.into().resolve(name_or_path, "campaign")?;
    let text = std::fs::read_to_string(&path).map_err(|e| DefinitionError::io(&path, e))?;
    Ok((Campaign::from_toml(&text, &path)?, path))
}
