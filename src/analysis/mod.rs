//! Results computed from a test or from imported data: tracking error
//! (`tracking`), tensile properties the ISO 6892-1 way (`tensile`),
//! stiffness, modulus, tensile and fatigue results of a recorded test
//! (`record`), and foreign CSV curves (`import`).

pub mod campaign;
pub mod import;
pub mod record;
pub mod tensile;
pub mod tracking;

pub use tensile::{AnalysisError, ModulusFit, TensileOptions, TensileResults, analyze_tensile};
pub use tracking::TrackingStats;
