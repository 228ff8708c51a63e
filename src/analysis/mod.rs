//! Results computed from a test or from imported data: tracking error
//! (`tracking`), tensile properties the ISO 6892-1 way (`tensile`),
//! stiffness, modulus, tensile and fatigue results of a recorded test
//! (`record`), foreign CSV curves (`import`), and rainflow cycle counting
//! (`rainflow`, ASTM E1049-85).

mod campaign;
mod import;
mod rainflow;
mod record;
mod tensile;
mod tracking;

pub use campaign::{CampaignEntry, CampaignSummary, PairRow, compare_campaign};
pub use import::{
    Curve, CurveColumns, ForceUnit, ImportError, LengthUnit, MPA_PER_KSI, StressUnit, read_curve,
};
pub use rainflow::{HistoryError, RainflowCycle, bin_cycles, rainflow, read_column, reversals};
pub use record::analyze_record;
pub use tensile::{AnalysisError, ModulusFit, TensileOptions, TensileResults, analyze_tensile};
pub(crate) use tracking::ReversalCounter;
pub use tracking::TrackingStats;
