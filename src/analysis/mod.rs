//! Results computed from a test or from imported data: tracking error
//! (`tracking`), tensile properties the ISO 6892-1 way (`tensile`, and
//! `iso` for Rm's validity, Agt, Ag, At, A, Rt0.5 and the n-value,
//! `yield_point` for ReH, ReL and Ae),
//! stiffness, modulus, tensile and fatigue results of a recorded test
//! (`record`, with the strain past the extensometer's range from the
//! crosshead, `crosshead`), the verdict's own checks (`verdict`), foreign CSV curves
//! (`import`) and whether they are in loading order (`order`), and
//! rainflow cycle counting (`rainflow`, ASTM E1049-85; `rainflow_stream`,
//! the same count one sample at a time) and Miner's sum (`miner`), the achieved
//! strain rates against ISO 6892-1 method A1 (`rates`), the Basquin fit of
//! an S-N series (`sn`, ASTM E739); how results are shown to a technician
//! (`present`); a campaign's MCS/P+I comparison (`campaign`) and its
//! Markdown table (`campaign_table`).

mod campaign;
mod campaign_table;
mod crosshead;
mod import;
mod iso;
mod line_fit;
mod miner;
mod order;
mod overshoot;
mod present;
mod rainflow;
mod rainflow_stream;
mod rates;
mod record;
mod series;
mod sn;
mod switches;
mod tensile;
mod tracking;
mod verdict;
mod yield_point;

pub use campaign::{CampaignEntry, CampaignSummary, PairRow, compare_campaign};
pub use campaign_table::campaign_markdown;
pub use crosshead::{TensileStrain, rail_strain, tensile_strain};
pub use import::{
    ColumnUnit, Curve, CurveColumns, Export, ExportColumns, ForceUnit, ImportError, LengthUnit,
    MPA_PER_KSI, MetaEntry, StrainUnit, StressUnit, UnitSource, ValueSource, read_curve,
    read_export,
};
pub use iso::{IsoResults, PLATEAU_FRACTION, PLATEAU_STRAIN};
pub use line_fit::{AnalysisError, ModulusFit};
pub use miner::miner_damage;
pub use order::check_loading_order;
pub use overshoot::{MAX_OVERSHOOT_PCT, overshoot_pct, overshoot_results};
pub use present::{ResultGroup, ShownResult, present_results};
pub use rainflow::{HistoryError, RainflowCycle, bin_cycles, rainflow, read_column, reversals};
pub use rainflow_stream::{STACK_POINTS, StreamingRainflow};
pub use rates::{RATE_TOLERANCE, SegmentRate, rate_results, segment_rates};
pub use record::{ELASTIC_WINDOW_FRACTION, analyze_record, analyze_record_with_notes};
pub use series::{SeriesStats, series_statistics};
pub use sn::{BasquinFit, SnPoint, fit_basquin, sn_exclusion, sn_point, t975};
pub use switches::{
    REVERSAL_STRAIN, SWITCH_BOUND_FRACTION, SWITCH_BOUND_MIN_KN, SWITCH_WINDOW_S, SwitchExcursion,
    switch_bound_kn, switch_excursions, switch_results,
};
pub use tensile::{TensileOptions, TensileResults, analyze_tensile};
pub(crate) use tracking::ReversalCounter;
pub use tracking::TrackingStats;
pub use verdict::{VerdictInput, suspect_reasons};
pub use yield_point::YieldPointResults;
