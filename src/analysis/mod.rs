//! Results computed from a test or from imported data: tracking error
//! (`tracking`), tensile properties the ISO 6892-1 way (`tensile`, and
//! `iso` for Rm's validity, Agt, Ag, At, A, Rt0.5 and the n-value),
//! stiffness, modulus, tensile and fatigue results of a recorded test
//! (`record`), and foreign CSV curves (`import`).

mod campaign;
mod import;
mod iso;
mod record;
mod tensile;
mod tracking;

pub use campaign::{CampaignEntry, CampaignSummary, PairRow, compare_campaign};
pub use import::{
    ColumnUnit, Curve, CurveColumns, Export, ExportColumns, ForceUnit, ImportError, LengthUnit,
    MPA_PER_KSI, MetaEntry, StrainUnit, StressUnit, UnitSource, ValueSource, read_curve,
    read_export,
};
pub use iso::IsoResults;
pub use record::analyze_record;
pub use tensile::{AnalysisError, ModulusFit, TensileOptions, TensileResults, analyze_tensile};
pub(crate) use tracking::ReversalCounter;
pub use tracking::TrackingStats;
