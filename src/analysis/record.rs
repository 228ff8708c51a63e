//! Results of a recorded test, computed after the run from its samples and
//! cycle rows: stiffness, machine stiffness, modulus, tensile properties
//! (ramps) and fatigue life (cyclic tests).
//!
//! Stiffness regresses extension on load over the loading samples within
//! 80 % of the proportional limit (extensometer off its rail) and inverts
//! the slope; a ramp's `modulus_gpa` is the ISO 6892-1 Annex G fit of
//! [`super::tensile`], a cyclic test's the stiffness times L / A. Cycles
//! to failure: the first cycle `end.stiffness_drop_fraction` below the
//! reference (the largest of cycles 1-10). Why: see
//! docs/reference/results.md, "How a record's results are computed".

use super::crosshead::{rail_strain, tensile_strain};
use super::line_fit::fit_line;
use super::tensile::{TensileOptions, TensileResults, analyze_tensile};
use crate::procedure::{ProgramKind, TestSpec};
use crate::record::{CycleRow, ResultValue, Sample};
use crate::results as res;
use crate::specimen::Specimen;

/// Fraction of the proportional limit that bounds the elastic window.
pub const ELASTIC_WINDOW_FRACTION: f64 = 0.8;
/// Fewest points for a stiffness fit.
pub const MIN_STIFFNESS_POINTS: usize = 20;

/// Fit of y on x over every point ([`fit_line`]): (slope, standard error
/// of the slope, points); `None` below [`MIN_STIFFNESS_POINTS`] points.
fn regress(x: &[f64], y: &[f64]) -> Option<(f64, f64, usize)> {
    if x.len() < MIN_STIFFNESS_POINTS {
        return None;
    }
    let f = fit_line(x, y, f64::NEG_INFINITY, f64::INFINITY).ok()?;
    Some((f.slope_mpa, f.slope_se, f.points))
}

/// Stiffness by inverse regression: `ext_mm` on `load_n`, inverted. Returns
/// (stiffness N/mm, its standard error, points).
pub fn stiffness_fit(load_n: &[f64], ext_mm: &[f64]) -> Option<(f64, f64, usize)> {
    let (c, se_c, n) = regress(load_n, ext_mm)?;
    (c > 0.0).then(|| (1.0 / c, se_c / (c * c), n))
}

/// Results from per-tick `samples` (empty when the test recorded per cycle)
/// and `cycles` of a test of `proc` on `spec`.
pub fn analyze_record(
    samples: &[Sample],
    cycles: &[CycleRow],
    spec: &Specimen,
    proc: &TestSpec,
) -> Vec<ResultValue> {
    analyze_record_with_notes(samples, cycles, spec, proc).0
}

/// [`analyze_record`], and why an analysis it tried failed (for the
/// verdict's reason).
pub fn analyze_record_with_notes(
    samples: &[Sample],
    cycles: &[CycleRow],
    spec: &Specimen,
    proc: &TestSpec,
) -> (Vec<ResultValue>, Vec<String>) {
    let mut notes = Vec::new();
    let mut out = Vec::new();
    let area = spec.area_mm2();
    let limit_mpa = ELASTIC_WINDOW_FRACTION * spec.proportional_limit_mpa;
    let ext_rail = rail_strain(&proc.scales.strain, spec.gauge_length_mm);
    // Segment programs are monotonic tensile tests in several modes
    // (`tensile-modes`): analysed like a ramp, over the loading branch up to
    // the maximum load.
    let ramp = proc.program.kind() == ProgramKind::Tensile;

    // Loading parts inside the elastic window.
    let (mut f_n, mut ext, mut stroke) = (Vec::new(), Vec::new(), Vec::new());
    let mut peak_index = 0;
    for (i, s) in samples.iter().enumerate() {
        if s.load_kn > samples[peak_index].load_kn {
            peak_index = i;
        }
        let loading = i == 0 || s.demand_v.abs() >= samples[i - 1].demand_v.abs();
        let sigma = s.load_kn * 1e3 / area;
        // Ramps: only the loading branch before the maximum load.
        if loading
            && sigma.abs() <= limit_mpa
            && s.strain.abs() < ext_rail
            && (!ramp || peak_index == i)
        {
            f_n.push(s.load_kn * 1e3);
            ext.push(s.strain * spec.length_mm);
            stroke.push(s.stroke_mm);
        }
    }
    if let Some((k, se, n)) = stiffness_fit(&f_n, &ext) {
        out.push(ResultValue::of(&res::STIFFNESS, k));
        out.push(ResultValue::of(&res::STIFFNESS_SE, se));
        out.push(ResultValue::of(&res::STIFFNESS_POINTS, n as f64));
        out.push(ResultValue::of(
            &res::STIFFNESS_REFERENCE,
            spec.stiffness_n_per_mm(),
        ));
        let to_gpa = spec.length_mm / area / 1e3;
        let (e, e_se) = if ramp {
            (
                &res::MODULUS_FROM_STIFFNESS,
                &res::MODULUS_FROM_STIFFNESS_SE,
            )
        } else {
            (&res::MODULUS, &res::MODULUS_SE)
        };
        out.push(ResultValue::of(e, k * to_gpa));
        out.push(ResultValue::of(e_se, se * to_gpa));
    }
    if let Some((k, se, _)) = stiffness_fit(&f_n, &stroke) {
        out.push(ResultValue::of(&res::MACHINE_STIFFNESS, k));
        out.push(ResultValue::of(&res::MACHINE_STIFFNESS_SE, se));
    }

    if ramp && !samples.is_empty() {
        // The whole record: the analysis fits up to the maximum and looks
        // past it to tell whether the maximum force was passed (necking or
        // fracture) or the test stopped and unloaded before it.
        let joined = tensile_strain(samples, ext_rail, spec.length_mm);
        let strain = &joined.strain;
        let stress: Vec<f64> = samples.iter().map(|s| s.load_kn * 1e3 / area).collect();
        let opts = TensileOptions {
            modulus_mpa: proc.analysis.modulus_gpa.map(|e| e * 1e3),
            offset: proc.analysis.offset_pct / 100.0,
            ..TensileOptions::default()
        };
        match analyze_tensile(strain, &stress, &opts) {
            Ok(t) => {
                out.extend(t.results());
                out.extend(crosshead_results(&t, joined.crosshead_from));
                if let Some(su) = spec.final_section() {
                    let z = super::iso::reduction_of_area_pct(area, su.area_mm2());
                    out.push(ResultValue::of(&res::Z, z));
                    out.push(ResultValue::of(&res::FINAL_AREA, su.area_mm2()));
                }
            }
            Err(e) => {
                out.push(ResultValue::of(&res::FLAG_TENSILE_ANALYSIS_FAILED, 1.0));
                notes.push(format!("the tensile analysis failed: {e}"));
            }
        }
    }

    if !cycles.is_empty() {
        let first = &cycles[0];
        let last = &cycles[cycles.len() - 1];
        out.push(ResultValue::of(&res::ISE_FIRST_CYCLE, first.ise_v2s));
        out.push(ResultValue::of(&res::ISE_LAST_CYCLE, last.ise_v2s));
        out.push(ResultValue::of(
            &res::PEAK_ERROR_LAST_CYCLE,
            last.peak_error_kn(),
        ));
        out.push(ResultValue::of(
            &res::VALLEY_ERROR_LAST_CYCLE,
            last.valley_error_kn(),
        ));
        let worst = cycles
            .iter()
            .map(|c| c.peak_error_kn().abs().max(c.valley_error_kn().abs()))
            .fold(0.0, f64::max);
        out.push(ResultValue::of(&res::MAX_ABS_AMPLITUDE_ERROR, worst));
        let stable = &cycles[(cycles.len() - 1) / 2];
        out.push(ResultValue::of(
            &res::STABLE_CYCLE_AMPLITUDE,
            stable.amplitude_kn(),
        ));
        out.push(ResultValue::of(&res::STABLE_CYCLE, stable.cycle as f64));
        let drop = proc.end.stiffness_drop_fraction.unwrap_or(0.5);
        let head = &cycles[..cycles.len().min(10)];
        let k_ref = head
            .iter()
            .map(|c| c.stiffness_n_per_mm)
            .filter(|k| k.is_finite())
            .fold(f64::NAN, f64::max);
        let a_ref = head
            .iter()
            .map(|c| c.amplitude_kn())
            .fold(f64::NAN, f64::max);
        let after_ref = cycles.iter().skip(head.len());
        if let Some(c) = after_ref
            .clone()
            .find(|c| c.stiffness_n_per_mm < (1.0 - drop) * k_ref)
        {
            out.push(ResultValue::of(
                &res::CYCLES_TO_FAILURE_STIFFNESS,
                c.cycle as f64,
            ));
        }
        if let Some(c) = after_ref
            .clone()
            .find(|c| c.amplitude_kn() < (1.0 - drop) * a_ref)
        {
            out.push(ResultValue::of(
                &res::CYCLES_TO_FAILURE_PEAK_LOAD,
                c.cycle as f64,
            ));
        }
        out.push(ResultValue::of(&res::FAILURE_DROP_FRACTION, drop));
    }
    (out, notes)
}

/// Where the strain went on the crosshead (`extensometer_end_strain`),
/// and which elongations were taken there: `flag_ag_on_crosshead` for
/// Agt and Ag, `flag_a_on_crosshead` for At and A. Nothing when the
/// extensometer reached its rail only after the fracture (on the broken bar).
fn crosshead_results(t: &TensileResults, from: Option<(usize, f64)>) -> Vec<ResultValue> {
    let Some((at, strain)) = from.filter(|&(at, _)| t.iso.fracture.is_none_or(|f| at <= f)) else {
        return Vec::new();
    };
    let mut v = vec![ResultValue::of(&res::EXTENSOMETER_END_STRAIN, strain)];
    if t.iso.ag_pct.is_some() && t.iso.agt_last_index.is_some_and(|i| i >= at) {
        v.push(ResultValue::of(&res::FLAG_AG_ON_CROSSHEAD, 1.0));
    }
    if t.iso.a_pct.is_some() && t.iso.fracture.is_some_and(|i| i >= at) {
        v.push(ResultValue::of(&res::FLAG_A_ON_CROSSHEAD, 1.0));
    }
    v
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn inverse_regression_recovers_stiffness() {
        let f: Vec<f64> = (0..100).map(|i| (i as f64 - 50.0) * 90.0).collect();
        let x: Vec<f64> = f.iter().map(|f| f / 47_124.0).collect();
        let (k, se, n) = stiffness_fit(&f, &x).unwrap();
        assert!((k / 47_124.0 - 1.0).abs() < 1e-12);
        assert!(se < 1e-6);
        assert_eq!(n, 100);
        assert!(stiffness_fit(&f[..10], &x[..10]).is_none());
    }
}
