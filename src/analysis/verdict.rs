//! The verdict's own checks: why a test that ran to its end criterion
//! still cannot be trusted. A completed test with any reason here is
//! stored `suspect`, the reasons in its `reason` (exit code 4 of `run`).
//! The checks: non-finite results; voided main results of a ramp (ISO
//! 6892-1 clause 13 and Annex G: no modulus or Rp0.2, R² below
//! [`MIN_R_SQUARED`], the Annex G and stiffness-fit moduli apart); a strain
//! rate out of tolerance (ISO 6892-1 A1, 10.3: ±20 %, `super::rates`); a
//! stop criterion overrun past [`STOP_OVERRUN_FRACTION`]; a command at its
//! limit in more than [`MAX_COMMAND_AT_LIMIT_PCT`] of the ticks; an
//! amplitude control that gave up (`exec::amplitude`); a bump at a mode
//! switch or an unplanned reversal (`super::switches`); an overshoot past
//! [`super::MAX_OVERSHOOT_PCT`]; an unplanned fracture; a stiffness outside
//! `end.stiffness_check_pct` of the specimen's (as `exec::check`).
//! Why each threshold is where it is, with its measurements: see
//! docs/guide/verdict.md, "Why the thresholds are where they are".

use crate::procedure::{Program, ProgramKind, TestSpec};
use crate::record::{ResultValue, Status};
use crate::results::{self as res, Check, Declared};
use crate::specimen::Specimen;

/// Below this R² the Annex G modulus fit voids the modulus (declared with
/// `r_squared`'s checks).
pub use crate::results::MIN_R_SQUARED;
/// A stop criterion overrun by more than this fraction of the criterion.
pub const STOP_OVERRUN_FRACTION: f64 = 0.2;
/// A test whose valve command is at its limit in more of its program's
/// ticks than this, percent, was not in control, whatever its end. No
/// standard gives a figure; half is far from both a sound loop and a
/// saturated limit cycle (measured: docs/guide/verdict.md, "Why the
/// thresholds are where they are"). Declared with `command_at_limit_pct`'s
/// checks.
pub use crate::results::MAX_COMMAND_AT_LIMIT_PCT;

/// What the verdict needs to know of the test besides its results.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VerdictInput {
    /// A ramp or segment program (a tensile test).
    pub ramp: bool,
    /// The ramp's stop strain (m/m), if any.
    pub stop_strain: Option<f64>,
    /// The ramp's stop force, kN, if any.
    pub stop_force_kn: Option<f64>,
    /// Offset of the proof strength, as strain (0.002 for Rp0.2).
    pub offset: f64,
    /// The stiffness band, percent; 0: no stiffness check.
    pub stiffness_band_pct: f64,
    /// Whether the stored stiffness measures the bar (ramps, and cyclic
    /// tests within the proportional limit).
    pub stiffness_measures_bar: bool,
    /// Whether a fracture is how the program means to end: a ramp without
    /// a stop criterion, a segment program whose last segment is not a
    /// load segment (an unload), or a cyclic test with a failure criterion.
    pub fracture_planned: bool,
}

impl VerdictInput {
    /// The verdict input of `proc` on `spec` with a demand whose peak is
    /// `demand_peak_kn`.
    pub fn new(proc: &TestSpec, spec: &Specimen, demand_peak_kn: f64) -> VerdictInput {
        let ramp = proc.program.kind() == ProgramKind::Tensile;
        let stops = match &proc.program {
            Program::Ramp(r) => Some(r),
            _ => None,
        };
        let prop_limit_kn = spec.proportional_limit_mpa * spec.area_mm2() / 1e3;
        let end = &proc.end;
        let fracture_planned = match &proc.program {
            Program::Ramp(r) => r.stop_strain.is_none() && r.stop_force_kn.is_none(),
            Program::Segments(s) => s
                .last()
                .is_some_and(|s| s.mode != crate::procedure::ControlMode::Load),
            _ => {
                end.stiffness_drop_fraction.is_some()
                    || end.load_amplitude_drop_pct.is_some()
                    || end.stiffness_drop_pct.is_some()
            }
        };
        VerdictInput {
            fracture_planned,
            ramp,
            stop_strain: stops.and_then(|r| r.stop_strain),
            stop_force_kn: stops.and_then(|r| r.stop_force_kn),
            offset: proc.analysis.offset_pct / 100.0,
            stiffness_band_pct: proc.end.stiffness_check_pct,
            stiffness_measures_bar: ramp || demand_peak_kn.abs() <= prop_limit_kn,
        }
    }
}

/// Why the test with `results` that ended `status` cannot be trusted;
/// empty when it can. `notes` are the analyses' own words for a failure
/// (`analysis::analyze_record_with_notes`), which replace the bare flag.
pub fn suspect_reasons(
    results: &[ResultValue],
    notes: &[String],
    status: Status,
    v: &VerdictInput,
) -> Vec<String> {
    let get = |d: &Declared| d.in_results(results);
    let mut why = Vec::new();
    if status == Status::Fractured && !v.fracture_planned {
        why.push(
            "the specimen broke, but this procedure does not test to fracture: its program did not run to its end"
                .into(),
        );
    }
    for r in results.iter().filter(|r| !Check::Finite.passes(r.value)) {
        why.push(format!("result {} is not finite ({})", r.name, r.value));
    }
    if v.ramp {
        ramp_reasons(&get, notes, v, &mut why);
    }
    switch_reasons(&get, &mut why);
    let band = v.stiffness_band_pct;
    if band > 0.0
        && v.stiffness_measures_bar
        && let (Some(k), Some(k_ref)) = (get(&res::STIFFNESS), get(&res::STIFFNESS_REFERENCE))
        && k_ref > 0.0
        && (k / k_ref - 1.0).abs() * 100.0 > band
    {
        why.push(format!(
            "measured stiffness {k:.0} N/mm is {:+.1} % from the specimen's expected {k_ref:.0} N/mm (band ±{band} %)",
            100.0 * (k / k_ref - 1.0)
        ));
    }
    if let Some(gave_up) = get(&res::AMPLITUDE_CONTROL_GAVE_UP)
        && matches!(
            res::AMPLITUDE_CONTROL_GAVE_UP.failed_check(gave_up),
            Some(Check::AtMost(_))
        )
    {
        let pct = |d: &Declared| get(d).map_or("unknown".into(), |v| format!("{v:+.1} %"));
        why.push(format!(
            "the amplitude control gave up (see its event): the test did not run at its target load (stable amplitude {}, mean {} of the target amplitude)",
            pct(&res::AMPLITUDE_CONTROL_STABLE_AMPLITUDE_ERROR),
            pct(&res::AMPLITUDE_CONTROL_STABLE_MEAN_ERROR)
        ));
    }
    if let Some(pct) = get(&res::COMMAND_AT_LIMIT)
        && matches!(
            res::COMMAND_AT_LIMIT.failed_check(pct),
            Some(Check::AtMost(_))
        )
    {
        why.push(format!(
            "the valve command sat at its limit in {pct:.1} % of the program's ticks (more than {MAX_COMMAND_AT_LIMIT_PCT} %): the loop was not in control"
        ));
    }
    why
}

/// The checks of the mode switches, the reversal and the overshoot.
fn switch_reasons(get: &dyn Fn(&Declared) -> Option<f64>, why: &mut Vec<String>) {
    if get(&res::FLAG_MODE_SWITCH_EXCURSION).is_some() {
        why.push(format!(
            "a mode switch moved the load by {:.2} kN within {} s (bound {:.2} kN: {:.0} % of the load at the switch, at least {} kN)",
            get(&res::MODE_SWITCH_MAX_EXCURSION).unwrap_or(f64::NAN),
            super::SWITCH_WINDOW_S,
            get(&res::MODE_SWITCH_EXCURSION_BOUND).unwrap_or(f64::NAN),
            100.0 * super::SWITCH_BOUND_FRACTION,
            super::SWITCH_BOUND_MIN_KN
        ));
    }
    if get(&res::FLAG_UNPLANNED_REVERSAL).is_some() {
        why.push(format!(
            "an unplanned reversal: the strain fell {:.3} % while the program was loading (bound {:.2} %)",
            100.0 * get(&res::MAX_STRAIN_REVERSAL).unwrap_or(f64::NAN),
            100.0 * super::REVERSAL_STRAIN
        ));
    }
    if get(&res::FLAG_OVERSHOOT).is_some() {
        why.push(format!(
            "the load overshot the demand by {:.1} % of its range (bound {} %)",
            get(&res::OVERSHOOT).unwrap_or(f64::NAN),
            super::MAX_OVERSHOOT_PCT
        ));
    }
}

/// The checks of a ramp's main results and stop criteria.
fn ramp_reasons(
    get: &dyn Fn(&Declared) -> Option<f64>,
    notes: &[String],
    v: &VerdictInput,
    why: &mut Vec<String>,
) {
    let max_strain = get(&res::MAX_ABS_STRAIN);
    if get(&res::FLAG_STRAIN_RATE_OUT_OF_TOLERANCE).is_some() {
        why.push(format!(
            "the achieved strain rate left ISO 6892-1's ±{:.0} % tolerance (method A1, 10.3; see strain_rate_seg* results)",
            100.0 * super::rates::RATE_TOLERANCE
        ));
    }
    if get(&res::FLAG_TENSILE_ANALYSIS_FAILED).is_some() {
        match notes.first() {
            Some(n) => why.push(n.clone()),
            None => why.push("the tensile analysis failed (no modulus, no proof strength)".into()),
        }
    } else if get(&res::MODULUS).is_none() {
        why.push("no modulus could be fitted".into());
    }
    if get(&res::RP02).is_none()
        && let Some(e) = max_strain
        && e > 2.0 * v.offset
    {
        why.push(format!(
            "no proof strength although the strain reached {:.2} %",
            100.0 * e
        ));
    }
    if let Some(r2) = get(&res::R_SQUARED)
        && matches!(res::R_SQUARED.failed_check(r2), Some(Check::AtLeast(_)))
    {
        why.push(format!(
            "the modulus fit has R² = {r2:.3} < {MIN_R_SQUARED}: the elastic range is not a line (an unstable loop?)"
        ));
    }
    let band = v.stiffness_band_pct;
    if band > 0.0
        && let (Some(e), Some(e_k)) = (get(&res::MODULUS), get(&res::MODULUS_FROM_STIFFNESS))
        && e_k > 0.0
        && (e / e_k - 1.0).abs() * 100.0 > band
    {
        why.push(format!(
            "the modulus {e:.1} GPa (Annex G) and the modulus from the stiffness fit {e_k:.1} GPa differ by more than {band} %"
        ));
    }
    let over = 1.0 + STOP_OVERRUN_FRACTION;
    if let (Some(stop), Some(e)) = (v.stop_strain, max_strain)
        && e > over * stop
    {
        why.push(format!(
            "the strain reached {:.2} %, past the {:.2} % stop by more than {:.0} %",
            100.0 * e,
            100.0 * stop,
            100.0 * STOP_OVERRUN_FRACTION
        ));
    }
    if let (Some(stop), Some(f)) = (v.stop_force_kn, get(&res::PEAK_LOAD))
        && f > over * stop
    {
        why.push(format!(
            "the load reached {f:.2} kN, past the {stop} kN stop by more than {:.0} %",
            100.0 * STOP_OVERRUN_FRACTION
        ));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn input() -> VerdictInput {
        VerdictInput {
            ramp: true,
            stop_strain: Some(0.01),
            stop_force_kn: Some(45.0),
            offset: 0.002,
            stiffness_band_pct: 15.0,
            stiffness_measures_bar: true,
            fracture_planned: true,
        }
    }

    fn suspect_reasons(r: &[ResultValue], v: &VerdictInput) -> Vec<String> {
        super::suspect_reasons(r, &[], Status::Completed, v)
    }

    fn sound() -> Vec<ResultValue> {
        [
            ("max_abs_strain", 0.0105),
            ("peak_load_kn", 14.5),
            ("modulus_gpa", 71.6),
            ("modulus_from_stiffness_gpa", 72.0),
            ("r_squared", 0.975),
            ("rp02_mpa", 149.7),
            ("stiffness_n_per_mm", 47_108.0),
            ("stiffness_reference_n_per_mm", 47_124.0),
            ("flag_modulus_r_squared", 1.0),
        ]
        .iter()
        .map(|(n, v)| ResultValue::new(n, *v, ""))
        .collect()
    }

    fn with(mut r: Vec<ResultValue>, name: &str, value: Option<f64>) -> Vec<ResultValue> {
        r.retain(|x| x.name != name);
        if let Some(v) = value {
            r.push(ResultValue::new(name, v, ""));
        }
        r
    }

    #[test]
    fn a_sound_ramp_is_not_suspect() {
        assert!(suspect_reasons(&sound(), &input()).is_empty());
    }

    #[test]
    fn each_check_gives_its_reason() {
        let cases: [(&str, Option<f64>, &str); 12] = [
            ("flag_overshoot", Some(1.0), "overshot the demand"),
            (
                "flag_unplanned_reversal",
                Some(1.0),
                "an unplanned reversal",
            ),
            (
                "flag_mode_switch_excursion",
                Some(1.0),
                "a mode switch moved the load",
            ),
            (
                "flag_tensile_analysis_failed",
                Some(1.0),
                "the tensile analysis failed",
            ),
            ("max_abs_strain", Some(0.037), "past the 1.00 % stop"),
            (
                "amplitude_control_gave_up",
                Some(1.0),
                "the amplitude control gave up",
            ),
            ("peak_load_kn", Some(60.0), "past the 45 kN stop"),
            ("rp02_mpa", None, "no proof strength"),
            ("r_squared", Some(0.066), "R² = 0.066"),
            ("modulus_gpa", Some(0.99), "differ by more than 15 %"),
            ("stiffness_n_per_mm", Some(66_000.0), "+40.1 %"),
            ("ise_v2s", Some(f64::NAN), "ise_v2s is not finite"),
        ];
        for (name, value, text) in cases {
            let why = suspect_reasons(&with(sound(), name, value), &input());
            assert!(
                why.iter().any(|w| w.contains(text)),
                "{name}: {why:?} lacks {text}"
            );
        }
    }

    #[test]
    fn a_fracture_is_judged_too_and_an_unplanned_one_is_suspect() {
        let v = input();
        let r = with(sound(), "flag_strain_rate_out_of_tolerance", Some(1.0));
        let why = super::suspect_reasons(&r, &[], Status::Fractured, &v);
        assert_eq!(why.len(), 1, "{why:?}");
        assert!(super::suspect_reasons(&sound(), &[], Status::Fractured, &v).is_empty());
        let v = VerdictInput {
            fracture_planned: false,
            ..v
        };
        let why = super::suspect_reasons(&sound(), &[], Status::Fractured, &v);
        assert!(why[0].contains("does not test to fracture"), "{why:?}");
        // The analysis's own words replace the bare flag.
        let r = with(sound(), "flag_tensile_analysis_failed", Some(1.0));
        let note = vec!["the tensile analysis failed: no elastic range".to_string()];
        let why = super::suspect_reasons(&r, &note, Status::Completed, &v);
        assert!(why.contains(&note[0]), "{why:?}");
    }

    #[test]
    fn a_plastic_cyclic_test_is_not_judged_by_its_stiffness() {
        let v = VerdictInput {
            ramp: false,
            stiffness_measures_bar: false,
            ..input()
        };
        let r = with(sound(), "stiffness_n_per_mm", Some(9_230.0));
        assert!(suspect_reasons(&r, &v).is_empty());
        let v = VerdictInput {
            stiffness_measures_bar: true,
            ..v
        };
        assert_eq!(suspect_reasons(&r, &v).len(), 1);
    }
}
