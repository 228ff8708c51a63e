//! Results computed from a test or from imported data: tracking error
//! (`tracking`), tensile properties the ISO 6892-1 way (`tensile`),
//! stiffness, modulus, tensile and fatigue results of a recorded test
//! (`record`), the verdict's own checks (`verdict`), and foreign CSV
//! curves (`import`).

mod campaign;
mod import;
mod order;
mod record;
mod tensile;
mod tracking;
mod verdict;

pub use campaign::{CampaignEntry, CampaignSummary, PairRow, compare_campaign};
pub use import::{
    Curve, CurveColumns, ForceUnit, ImportError, LengthUnit, MPA_PER_KSI, StressUnit, read_curve,
};
pub use order::check_loading_order;
pub use record::{ELASTIC_WINDOW_FRACTION, analyze_record};
pub use tensile::{AnalysisError, ModulusFit, TensileOptions, TensileResults, analyze_tensile};
pub(crate) use tracking::ReversalCounter;
pub use tracking::TrackingStats;
pub use verdict::{VerdictInput, suspect_reasons};
