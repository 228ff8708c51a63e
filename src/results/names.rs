//! The results of the analysis after the run (`analysis`): tensile
//! properties, stiffness, the checks' flags and their measures.
//!
//! Rounding is ISO 6892-1:2019 clause 22 (test report): strengths to
//! 1 MPa, the yield point extension Ae to 0.1 %, the other elongations to
//! 0.5 %, the reduction of area Z to 1 %. The modulus to 0.1 GPa and the
//! n-value to 0.01 are servotest's own.

use super::declared::{Check, Declared, Group, Rounding};

/// The checks of a flag whose presence voids the test.
const VOIDS: &[Check] = &[Check::Finite, Check::Absent];
const ISO_MPA: Rounding = Rounding::ToMultiple(1.0);
const ISO_PCT: Rounding = Rounding::ToMultiple(0.5);
const GPA: Rounding = Rounding::ToMultiple(0.1);
const T: Group = Group::Tensile;
const S: Group = Group::Stiffness;
const O: Group = Group::Other;

/// The Annex G fit's own words for the regression behind the modulus.
const ANNEX_G: &str = "ISO 6892-1:2019 Annex G (least-squares modulus fit)";

// ---- Flags (`flag_*`, value 1, unit `flag`).

/// No upper and lower yield strength: the curve has no discontinuous yield.
pub static FLAG_NO_DISCONTINUOUS_YIELD: Declared = Declared::flag(
    "flag_no_discontinuous_yield",
    "ISO 6892-1:2019 3.10.2 (analysis::yield_point)",
);
/// The offset line never crossed the curve: no Rp.
pub static FLAG_NO_OFFSET_CROSSING: Declared =
    Declared::flag("flag_no_offset_crossing", "ISO 6892-1:2019 3.10.3");
/// The maximum force was not passed (analysis::iso).
pub static FLAG_RM_NOT_REACHED: Declared =
    Declared::flag("flag_rm_not_reached", "ISO 6892-1:2019 3.8, 3.10");
/// Rm was passed but no fracture was found (3.14).
pub static FLAG_NO_FRACTURE: Declared = Declared::flag("flag_no_fracture", "ISO 6892-1:2019 3.14");
/// A flat maximum: Ag taken at the plateau's middle (clause 13).
pub static FLAG_AG_PLATEAU: Declared = Declared::flag("flag_ag_plateau", "ISO 6892-1:2019 13");
/// Agt and Ag were taken from the crosshead strain (analysis::crosshead).
pub static FLAG_AG_ON_CROSSHEAD: Declared = Declared::flag(
    "flag_ag_on_crosshead",
    "servotest's own (analysis::crosshead)",
);
/// At and A were taken from the crosshead strain (analysis::crosshead).
pub static FLAG_A_ON_CROSSHEAD: Declared = Declared::flag(
    "flag_a_on_crosshead",
    "servotest's own (analysis::crosshead)",
);
/// The Annex G fit's R² is at most 0.9995.
pub static FLAG_MODULUS_R_SQUARED: Declared = Declared::flag("flag_modulus_r_squared", ANNEX_G);
/// The Annex G fit's relative standard error is 1 % or more.
pub static FLAG_MODULUS_SM_REL: Declared = Declared::flag("flag_modulus_sm_rel", ANNEX_G);
/// The Annex G fit has fewer points than it asks for.
pub static FLAG_MODULUS_FEW_POINTS: Declared = Declared::flag("flag_modulus_few_points", ANNEX_G);
/// The tensile analysis failed: it voids the test (analysis::verdict).
pub static FLAG_TENSILE_ANALYSIS_FAILED: Declared = Declared::flag(
    "flag_tensile_analysis_failed",
    "servotest's own (analysis::record)",
)
.checks(VOIDS);
/// An achieved strain rate out of its ±20 % tolerance: voids the test.
pub static FLAG_STRAIN_RATE_OUT_OF_TOLERANCE: Declared = Declared::flag(
    "flag_strain_rate_out_of_tolerance",
    "ISO 6892-1:2019 10.3 (method A1, ±20 %)",
)
.checks(VOIDS);
/// A bump at a switch into the loop under test: voids the test.
pub static FLAG_MODE_SWITCH_EXCURSION: Declared = Declared::flag(
    "flag_mode_switch_excursion",
    "servotest's own (analysis::switches)",
)
.checks(VOIDS);
/// The strain fell while a monotonic program was loading: voids the test.
pub static FLAG_UNPLANNED_REVERSAL: Declared = Declared::flag(
    "flag_unplanned_reversal",
    "servotest's own (analysis::switches)",
)
.checks(VOIDS);
/// The load overshot its demand: voids the test.
pub static FLAG_OVERSHOOT: Declared =
    Declared::flag("flag_overshoot", "servotest's own (analysis::overshoot)").checks(VOIDS);

// ---- Tensile properties, in the order a report lists them (shown so).

/// Young's modulus E, Annex G fit of stress on strain (ramps), or the
/// stiffness times L / A (cyclic tests, thesis eq. 7.5).
pub static MODULUS: Declared = Declared::new("modulus_gpa", "GPa", T, ANNEX_G)
    .label("E (Annex G)")
    .flags(&[
        &FLAG_MODULUS_R_SQUARED,
        &FLAG_MODULUS_SM_REL,
        &FLAG_MODULUS_FEW_POINTS,
    ])
    .rounding(GPA);
/// Proof strength, plastic extension, at the 0.2 % offset.
pub static RP02: Declared = Declared::new("rp02_mpa", "MPa", T, "ISO 6892-1:2019 3.10.3")
    .label("Rp0.2")
    .flags(&[&FLAG_NO_OFFSET_CROSSING])
    .rounding(ISO_MPA);
/// Tensile strength Rm = Fm / S0, when the maximum force was passed.
pub static RM: Declared = Declared::new("rm_mpa", "MPa", T, "ISO 6892-1:2019 3.10, 3.8")
    .label("Rm")
    .flags(&[&FLAG_RM_NOT_REACHED])
    .rounding(ISO_MPA);
/// The highest stress of a test that did not pass its maximum force.
pub static MAX_STRESS: Declared = Declared::new(
    "max_stress_mpa",
    "MPa",
    T,
    "servotest's own (analysis::iso: no Rm)",
)
.label("highest stress (no Rm)")
.flags(&[&FLAG_RM_NOT_REACHED])
.rounding(ISO_MPA);
/// Proof strength, total extension, at 0.5 %.
pub static RT05: Declared = Declared::new("rt05_mpa", "MPa", T, "ISO 6892-1:2019 3.12")
    .label("Rt0.5")
    .flags(&[&FLAG_NO_OFFSET_CROSSING])
    .rounding(ISO_MPA);
/// End of the linear part of the curve.
pub static PROPORTIONAL_LIMIT: Declared = Declared::new(
    "proportional_limit_mpa",
    "MPa",
    T,
    "servotest's own (analysis::tensile)",
)
.rounding(ISO_MPA);
/// Agt: percentage total extension at maximum force.
pub static AGT: Declared = Declared::new("agt_pct", "%", T, "ISO 6892-1:2019 3.6.4")
    .label("Agt")
    .flags(AG_FLAGS)
    .rounding(ISO_PCT);
/// Ag: percentage plastic extension at maximum force.
pub static AG: Declared = Declared::new("ag_pct", "%", T, "ISO 6892-1:2019 3.6.5")
    .label("Ag")
    .flags(AG_FLAGS)
    .rounding(ISO_PCT);
/// At: percentage total extension at fracture.
pub static AT: Declared = Declared::new("at_pct", "%", T, "ISO 6892-1:2019 3.6.6")
    .label("At")
    .flags(A_FLAGS)
    .rounding(ISO_PCT);
/// A: percentage elongation after fracture, from the extensometer.
pub static A: Declared = Declared::new("a_pct", "%", T, "ISO 6892-1:2019 3.4.2")
    .label("A")
    .flags(A_FLAGS)
    .rounding(ISO_PCT);
/// Strain-hardening exponent n.
pub static N_VALUE: Declared = Declared::new("n_value", "1", T, "ISO 10275:2020 clauses 3, 8")
    .label("n (ISO 10275)")
    .rounding(Rounding::ToMultiple(0.01));
/// Strain at Rm.
pub static STRAIN_AT_RM: Declared =
    Declared::new("strain_at_rm", "1", T, "ISO 6892-1:2019 3.8 (strain at Fm)");
/// Strain at the highest stress (no Rm).
pub static STRAIN_AT_MAX_STRESS: Declared = Declared::new(
    "strain_at_max_stress",
    "1",
    T,
    "servotest's own (analysis::iso: no Rm)",
);
/// Below this R² the Annex G fit voids the modulus (analysis::verdict).
pub const MIN_R_SQUARED: f64 = 0.8;
/// R² of the Annex G fit (voids the modulus below [`MIN_R_SQUARED`]).
pub static R_SQUARED: Declared = Declared::new("r_squared", "1", T, ANNEX_G)
    .checks(&[Check::Finite, Check::AtLeast(MIN_R_SQUARED)]);
/// Sm(rel): relative standard error of the Annex G slope.
pub static MODULUS_SM_REL: Declared = Declared::new("modulus_sm_rel_pct", "%", T, ANNEX_G);
/// Points in the Annex G fit.
pub static POINTS_IN_FIT: Declared = Declared::new("points_in_fit", "1", T, ANNEX_G);
/// Intercept of the Annex G line.
pub static MODULUS_INTERCEPT: Declared = Declared::new("modulus_intercept_mpa", "MPa", T, ANNEX_G);
/// Lower bound R1 of the Annex G fit's stress window.
pub static MODULUS_R1: Declared = Declared::new("modulus_r1_mpa", "MPa", T, ANNEX_G);
/// Upper bound R2 of the Annex G fit's stress window.
pub static MODULUS_R2: Declared = Declared::new("modulus_r2_mpa", "MPa", T, ANNEX_G);
/// Lower strain of the n-value fit.
pub static N_VALUE_FROM_STRAIN: Declared =
    Declared::new("n_value_from_strain", "1", T, "ISO 10275:2020 clause 8");
/// Upper strain of the n-value fit.
pub static N_VALUE_TO_STRAIN: Declared =
    Declared::new("n_value_to_strain", "1", T, "ISO 10275:2020 clause 8");

const AG_FLAGS: &[&Declared] = &[
    &FLAG_AG_PLATEAU,
    &FLAG_RM_NOT_REACHED,
    &FLAG_AG_ON_CROSSHEAD,
];
const A_FLAGS: &[&Declared] = &[&FLAG_NO_FRACTURE, &FLAG_A_ON_CROSSHEAD];
const YIELD_FLAGS: &[&Declared] = &[&FLAG_NO_DISCONTINUOUS_YIELD];

// ---- Tensile results shown with the others (`other`).

/// Upper yield strength ReH.
pub static REH: Declared = Declared::new("reh_mpa", "MPa", O, "ISO 6892-1:2019 3.10.2.1")
    .label("ReH")
    .flags(YIELD_FLAGS)
    .rounding(ISO_MPA);
/// Lower yield strength ReL.
pub static REL: Declared = Declared::new("rel_mpa", "MPa", O, "ISO 6892-1:2019 3.10.2.2")
    .label("ReL")
    .flags(YIELD_FLAGS)
    .rounding(ISO_MPA);
/// Ae: percentage yield point extension.
pub static AE: Declared = Declared::new("ae_pct", "%", O, "ISO 6892-1:2019 3.7")
    .label("Ae")
    .flags(YIELD_FLAGS)
    .rounding(Rounding::ToMultiple(0.1));
/// Z: percentage reduction of area, from the final section Su.
pub static Z: Declared = Declared::new("z_pct", "%", O, "ISO 6892-1:2019 3.11")
    .label("Z")
    .rounding(Rounding::ToMultiple(1.0));
/// Su: the final cross-section the specimen definition states.
pub static FINAL_AREA: Declared =
    Declared::new("final_area_mm2", "mm^2", O, "ISO 6892-1:2019 3.11 (Su)").label("Su");
/// E from the inverse stiffness fit times L / A (thesis eq. 7.5).
pub static MODULUS_FROM_STIFFNESS: Declared = Declared::new(
    "modulus_from_stiffness_gpa",
    "GPa",
    O,
    "thesis eq. 7.5 (k = E A / L), inverted",
)
.label("E (stiffness)")
.rounding(GPA);
/// Standard error of [`MODULUS_FROM_STIFFNESS`].
pub static MODULUS_FROM_STIFFNESS_SE: Declared = Declared::new(
    "modulus_from_stiffness_se_gpa",
    "GPa",
    O,
    "thesis eq. 7.5, standard error of the fit",
);
/// Standard error of a cyclic test's [`MODULUS`].
pub static MODULUS_SE: Declared = Declared::new(
    "modulus_se_gpa",
    "GPa",
    O,
    "thesis eq. 7.5, standard error of the fit",
);
/// The modulus the offset line used (given or fitted).
pub static OFFSET_LINE_MODULUS: Declared = Declared::new(
    "offset_line_modulus_gpa",
    "GPa",
    O,
    "ISO 6892-1:2019 3.10.3 (the offset line's slope)",
);
/// Where the strain went on to the crosshead.
pub static EXTENSOMETER_END_STRAIN: Declared = Declared::new(
    "extensometer_end_strain",
    "1",
    O,
    "servotest's own (analysis::crosshead)",
);

// ---- Stiffness (shown so).

/// Specimen stiffness by inverse regression of extension on load.
pub static STIFFNESS: Declared = Declared::new(
    "stiffness_n_per_mm",
    "N/mm",
    S,
    "thesis eq. 7.5 (k = E A / L), fitted (analysis::record)",
);
/// Standard error of [`STIFFNESS`].
pub static STIFFNESS_SE: Declared = Declared::new(
    "stiffness_se_n_per_mm",
    "N/mm",
    S,
    "standard error of the stiffness fit",
);
/// Points in the stiffness fit.
pub static STIFFNESS_POINTS: Declared = Declared::new(
    "stiffness_points",
    "1",
    S,
    "servotest's own (analysis::record)",
);
/// The stiffness the specimen check of the first cycles measured.
pub static SPECIMEN_CHECK_STIFFNESS: Declared = Declared::new(
    "specimen_check_stiffness_n_per_mm",
    "N/mm",
    S,
    "servotest's own (exec::check)",
);
/// The reference stiffness of the per-cycle tracker (cycles 1-10).
pub static CYCLE_STIFFNESS_REFERENCE: Declared = Declared::new(
    "cycle_stiffness_reference_n_per_mm",
    "N/mm",
    S,
    "servotest's own (exec::cycles; thesis 6.3, 6.13: stiffness falls as cracks grow)",
);
/// The last closed cycle's stiffness.
pub static CYCLE_STIFFNESS_LAST: Declared = Declared::new(
    "cycle_stiffness_last_n_per_mm",
    "N/mm",
    S,
    "servotest's own (exec::cycles)",
);
/// The stiffness of the stable cycle found (ASTM E606 / ISO 12106 stable loop).
pub static STABLE_FOUND_STIFFNESS: Declared = Declared::new(
    "stable_found_stiffness_n_per_mm",
    "N/mm",
    S,
    "servotest's own (exec::stable)",
);
/// Machine (load-train) stiffness from load on stroke.
pub static MACHINE_STIFFNESS: Declared = Declared::new(
    "machine_stiffness_n_per_mm",
    "N/mm",
    S,
    "servotest's own (analysis::record)",
);
/// Standard error of [`MACHINE_STIFFNESS`].
pub static MACHINE_STIFFNESS_SE: Declared = Declared::new(
    "machine_stiffness_se_n_per_mm",
    "N/mm",
    S,
    "standard error of the machine stiffness fit",
);
/// The specimen definition's stiffness E A / L.
pub static STIFFNESS_REFERENCE: Declared = Declared::new(
    "stiffness_reference_n_per_mm",
    "N/mm",
    O,
    "thesis eq. 7.5 (k = E A / L), table 7.1",
);

// ---- The checks' measures (analysis::switches, overshoot).

/// Mode switches in the record.
pub static MODE_SWITCHES: Declared = Declared::new(
    "mode_switches",
    "1",
    O,
    "servotest's own (analysis::switches)",
);
/// The largest load excursion at a switch into the loop under test.
pub static MODE_SWITCH_MAX_EXCURSION: Declared = Declared::new(
    "mode_switch_max_excursion_kn",
    "kN",
    O,
    "servotest's own (analysis::switches)",
);
/// That switch's bound.
pub static MODE_SWITCH_EXCURSION_BOUND: Declared = Declared::new(
    "mode_switch_excursion_bound_kn",
    "kN",
    O,
    "servotest's own (analysis::switches)",
);
/// The largest load excursion at a switch into a position hold.
pub static MODE_SWITCH_POSITION_MAX_EXCURSION: Declared = Declared::new(
    "mode_switch_position_max_excursion_kn",
    "kN",
    O,
    "servotest's own (analysis::switches)",
);
/// The largest strain fall while a monotonic program was loading.
pub static MAX_STRAIN_REVERSAL: Declared = Declared::new(
    "max_strain_reversal",
    "1",
    O,
    "servotest's own (analysis::switches)",
);
/// The load's overshoot past the demand, percent of its range.
pub static OVERSHOOT: Declared = Declared::new(
    "overshoot_pct",
    "%",
    O,
    "servotest's own (analysis::overshoot)",
);

/// The rows of the ISO 6892-1 test report (clause 22), in the order a lab
/// reports them; each shows its [`Declared::label`] and its flags.
pub static ISO_6892_REPORT: &[&Declared] = &[
    &REH,
    &REL,
    &RP02,
    &RT05,
    &RM,
    &MAX_STRESS,
    &AE,
    &AG,
    &AGT,
    &A,
    &AT,
    &Z,
    &N_VALUE,
    &MODULUS,
    &MODULUS_FROM_STIFFNESS,
    &FINAL_AREA,
];

/// The main results of a series of tensile tests, whose statistics
/// `series` prints, in its column order.
pub static SERIES_MAIN: &[&Declared] = &[&REH, &REL, &RP02, &RM, &AE, &AG, &AGT, &A, &Z];

/// The results that say a test's purpose was its tensile properties.
pub static TENSILE_MARKS: &[&Declared] = &[&RP02, &RM, &MAX_STRESS];

/// Every declaration of this file, in the order results are shown (the
/// tensile properties and the stiffness in their report order).
pub(super) static DECLARED: &[&Declared] = &[
    &MODULUS,
    &RP02,
    &RM,
    &MAX_STRESS,
    &RT05,
    &PROPORTIONAL_LIMIT,
    &AGT,
    &AG,
    &AT,
    &A,
    &N_VALUE,
    &STRAIN_AT_RM,
    &STRAIN_AT_MAX_STRESS,
    &R_SQUARED,
    &MODULUS_SM_REL,
    &POINTS_IN_FIT,
    &MODULUS_INTERCEPT,
    &MODULUS_R1,
    &MODULUS_R2,
    &N_VALUE_FROM_STRAIN,
    &N_VALUE_TO_STRAIN,
    &STIFFNESS,
    &STIFFNESS_SE,
    &STIFFNESS_POINTS,
    &SPECIMEN_CHECK_STIFFNESS,
    &CYCLE_STIFFNESS_REFERENCE,
    &CYCLE_STIFFNESS_LAST,
    &STABLE_FOUND_STIFFNESS,
    &MACHINE_STIFFNESS,
    &MACHINE_STIFFNESS_SE,
    &FLAG_NO_DISCONTINUOUS_YIELD,
    &FLAG_NO_OFFSET_CROSSING,
    &FLAG_RM_NOT_REACHED,
    &FLAG_NO_FRACTURE,
    &FLAG_AG_PLATEAU,
    &FLAG_AG_ON_CROSSHEAD,
    &FLAG_A_ON_CROSSHEAD,
    &FLAG_MODULUS_R_SQUARED,
    &FLAG_MODULUS_SM_REL,
    &FLAG_MODULUS_FEW_POINTS,
    &FLAG_TENSILE_ANALYSIS_FAILED,
    &FLAG_STRAIN_RATE_OUT_OF_TOLERANCE,
    &FLAG_MODE_SWITCH_EXCURSION,
    &FLAG_UNPLANNED_REVERSAL,
    &FLAG_OVERSHOOT,
    &REH,
    &REL,
    &AE,
    &Z,
    &FINAL_AREA,
    &MODULUS_FROM_STIFFNESS,
    &MODULUS_FROM_STIFFNESS_SE,
    &MODULUS_SE,
    &OFFSET_LINE_MODULUS,
    &EXTENSOMETER_END_STRAIN,
    &STIFFNESS_REFERENCE,
    &MODE_SWITCHES,
    &MODE_SWITCH_MAX_EXCURSION,
    &MODE_SWITCH_EXCURSION_BOUND,
    &MODE_SWITCH_POSITION_MAX_EXCURSION,
    &MAX_STRAIN_REVERSAL,
    &OVERSHOOT,
];
