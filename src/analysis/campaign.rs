//! The comparison a campaign exists for: for each set and specimen, MCS
//! against P+I (ISE, its ratio, RMS and maximum error) beside the measured
//! stiffness, modulus and proof stress and their references, and the
//! geometric mean of the MCS/P+I ISE ratios; and its Markdown form
//! ([`campaign_markdown`], `servotest campaign NAME --markdown`), the tables
//! `docs/reproduction.md` quotes.
//!
//! Stiffness and modulus are compared only where they measure the bar
//! ([`stayed_elastic`]: a ramp, or a peak load within the proportional
//! limit; the verdict's `stiffness_measures_bar` on the measured peak, as a
//! stored record keeps no demanded one); elsewhere the comparison shows
//! `NaN`. Why, with a measured case: docs/reproduction.md.

use std::collections::BTreeMap;

use serde::Serialize;

use crate::control::ControllerKind;
use crate::results::{self as res, Declared};
use crate::specimen::Section;
use crate::store::StoredTest;

/// One finished campaign test, as the comparison sees it.
#[derive(Debug, Clone)]
pub struct CampaignEntry<'a> {
    /// Set label.
    pub label: &'a str,
    /// The stored record.
    pub test: &'a StoredTest,
}

/// One MCS/P+I pair.
#[derive(Debug, Clone, Serialize)]
pub struct PairRow {
    /// Set label.
    pub label: String,
    /// Specimen.
    pub specimen: String,
    /// The fixed-gain side of the pair (`pi`, or `pdfb` on the actuator rig).
    pub fixed_controller: String,
    /// ISE of MCS, V^2 s.
    pub ise_mcs_v2s: f64,
    /// ISE of P+I, V^2 s.
    pub ise_pi_v2s: f64,
    /// ISE ratio MCS / P+I.
    pub ratio_mcs_over_pi: f64,
    /// RMS error of MCS, kN.
    pub rms_error_mcs_kn: f64,
    /// RMS error of P+I, kN.
    pub rms_error_pi_kn: f64,
    /// Max error of MCS, kN.
    pub max_abs_error_mcs_kn: f64,
    /// Max error of P+I, kN.
    pub max_abs_error_pi_kn: f64,
    /// Status of the MCS test.
    pub status_mcs: String,
    /// Status of the P+I test.
    pub status_pi: String,
    /// Stiffness measured in the MCS test, N/mm; NaN where it does not
    /// measure the bar ([`stayed_elastic`]), as every stiffness and modulus
    /// below.
    pub stiffness_mcs_n_per_mm: f64,
    /// Stiffness measured in the P+I test, N/mm.
    pub stiffness_pi_n_per_mm: f64,
    /// Table 7.1 (k = E A / L), N/mm.
    pub stiffness_reference_n_per_mm: f64,
    /// Modulus measured in the MCS test, GPa.
    pub modulus_mcs_gpa: f64,
    /// Modulus measured in the P+I test, GPa.
    pub modulus_pi_gpa: f64,
    /// The specimen's E, GPa (72 or 210).
    pub modulus_reference_gpa: f64,
    /// Rp0.2 measured in the MCS test (ramps), MPa; NaN when none.
    pub rp02_mcs_mpa: f64,
    /// Rp0.2 measured in the P+I test (ramps), MPa; NaN when none.
    pub rp02_pi_mpa: f64,
    /// The specimen's proof stress (thesis: 150 or 320 MPa).
    pub proof_stress_reference_mpa: f64,
}

/// The campaign's summary.
#[derive(Debug, Clone, Serialize)]
pub struct CampaignSummary {
    /// Pairs compared.
    pub pairs: usize,
    /// Geometric mean of the MCS/P+I ISE ratios over the pairs.
    pub geometric_mean_ratio: f64,
    /// Pairs where MCS had the lower ISE.
    pub mcs_lower_ise: usize,
}

fn result(t: &StoredTest, d: &Declared) -> f64 {
    d.in_results(&t.results).unwrap_or(f64::NAN)
}

fn spec_value(t: &StoredTest, key: &str) -> f64 {
    t.specimen_json
        .get(key)
        .and_then(|v| v.as_f64())
        .unwrap_or(f64::NAN)
}

/// Whether the stored stiffness and modulus of `t` measure the bar: a ramp
/// or segment program (a tensile test, fitted before its maximum), or a
/// test whose `peak_load_kn` stayed within the specimen's proportional
/// limit times its cross-section. Unknown (no specimen, no peak): false.
pub fn stayed_elastic(t: &StoredTest) -> bool {
    if stand_in(t) {
        return false;
    }
    let tensile = crate::procedure::stored_kind(&t.procedure_json)
        == Some(crate::procedure::ProgramKind::Tensile);
    let limit_kn = spec_value(t, "proportional_limit_mpa") * area_mm2(t) / 1e3;
    tensile || result(t, &res::PEAK_LOAD).abs() <= limit_kn
}

/// The original cross-section S0 of the specimen `t` ran on, from its
/// definition's geometry (round, rectangular or tube); NaN when the
/// snapshot lacks a dimension.
fn area_mm2(t: &StoredTest) -> f64 {
    Section::of_definition_json(&t.specimen_json).map_or(f64::NAN, |s| s.area_mm2())
}

/// Whether `t` ran with the no-specimen stand-in (the actuator rig): its
/// specimen values mean nothing (`Specimen::no_specimen`).
pub fn stand_in(t: &StoredTest) -> bool {
    t.specimen == crate::specimen::Specimen::no_specimen().name
}

/// `result(t, name)` where the stiffness measures the bar, else NaN.
fn elastic_result(t: &StoredTest, d: &Declared) -> f64 {
    if stayed_elastic(t) {
        result(t, d)
    } else {
        f64::NAN
    }
}

/// Pairs the entries by (label, specimen) and summarises.
pub fn compare_campaign(entries: &[CampaignEntry<'_>]) -> (Vec<PairRow>, CampaignSummary) {
    let mut by_key: BTreeMap<(usize, String, String), [Option<&StoredTest>; 2]> = BTreeMap::new();
    let mut order: BTreeMap<(String, String), usize> = BTreeMap::new();
    for e in entries {
        let n = order.len();
        let pos = *order
            .entry((e.label.to_string(), e.test.specimen.clone()))
            .or_insert(n);
        let slot = by_key
            .entry((pos, e.label.to_string(), e.test.specimen.clone()))
            .or_default();
        match ControllerKind::parse(&e.test.controller) {
            Some(ControllerKind::Mcs) => slot[0] = Some(e.test),
            // The fixed-gain side of the pair: P+I on the ESH, P+DFB on the actuator rig.
            Some(ControllerKind::Pi | ControllerKind::Pdfb) => slot[1] = Some(e.test),
            None => {}
        }
    }
    let mut rows = Vec::new();
    for ((_, label, specimen), pair) in by_key {
        let [Some(m), Some(p)] = pair else { continue };
        // The stand-in's values are the aluminium bar's, not a specimen's.
        let spec = |key: &str| {
            if stand_in(m) {
                f64::NAN
            } else {
                spec_value(m, key)
            }
        };
        let area = if stand_in(m) { f64::NAN } else { area_mm2(m) };
        let e_gpa = spec("modulus_gpa");
        let (im, ip) = (result(m, &res::ISE), result(p, &res::ISE));
        rows.push(PairRow {
            label,
            specimen,
            fixed_controller: p.controller.clone(),
            ise_mcs_v2s: im,
            ise_pi_v2s: ip,
            ratio_mcs_over_pi: im / ip,
            rms_error_mcs_kn: result(m, &res::RMS_ERROR),
            rms_error_pi_kn: result(p, &res::RMS_ERROR),
            max_abs_error_mcs_kn: result(m, &res::MAX_ABS_ERROR),
            max_abs_error_pi_kn: result(p, &res::MAX_ABS_ERROR),
            status_mcs: m.status.as_str().into(),
            status_pi: p.status.as_str().into(),
            stiffness_mcs_n_per_mm: elastic_result(m, &res::STIFFNESS),
            stiffness_pi_n_per_mm: elastic_result(p, &res::STIFFNESS),
            stiffness_reference_n_per_mm: e_gpa * 1e3 * area / spec("length_mm"),
            modulus_mcs_gpa: elastic_result(m, &res::MODULUS),
            modulus_pi_gpa: elastic_result(p, &res::MODULUS),
            modulus_reference_gpa: e_gpa,
            rp02_mcs_mpa: result(m, &res::RP02),
            rp02_pi_mpa: result(p, &res::RP02),
            proof_stress_reference_mpa: spec("proof_stress_mpa"),
        });
    }
    let logs: Vec<f64> = rows
        .iter()
        .map(|r| r.ratio_mcs_over_pi)
        .filter(|r| r.is_finite() && *r > 0.0)
        .map(f64::ln)
        .collect();
    let gm = if logs.is_empty() {
        f64::NAN
    } else {
        (logs.iter().sum::<f64>() / logs.len() as f64).exp()
    };
    let summary = CampaignSummary {
        pairs: rows.len(),
        geometric_mean_ratio: gm,
        mcs_lower_ise: rows.iter().filter(|r| r.ise_mcs_v2s < r.ise_pi_v2s).count(),
    };
    (rows, summary)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::record::{ResultValue, Status};
    use crate::specimen::{GeometryKind, Specimen};

    /// A finished test of `controller` on `spec` with `results`.
    fn stored(spec: &Specimen, controller: &str, results: Vec<ResultValue>) -> StoredTest {
        let text = String::new;
        StoredTest {
            id: 1,
            created: text(),
            host: text(),
            software_version: text(),
            git_revision: text(),
            specimen: spec.name.clone(),
            procedure: "elastic".into(),
            controller: controller.into(),
            rig: "esh".into(),
            seed: 1,
            procedure_json: serde_json::json!({ "waveform": "sine" }),
            specimen_json: serde_json::to_value(spec).unwrap(),
            controller_json: serde_json::Value::Null,
            rig_json: serde_json::Value::Null,
            status: Status::Completed,
            reason: text(),
            ticks: 1,
            duration_s: 1.0,
            finished: None,
            results,
            decimation: Vec::new(),
            operator: text(),
            procedure_text: text(),
            procedure_sha256: text(),
            specimen_text: text(),
            specimen_sha256: text(),
            overrides: Vec::new(),
            warnings: Vec::new(),
            samples: Default::default(),
            calibrations: Vec::new(),
            seal: None,
            corrections: Vec::new(),
            frame: text(),
            frame_definition: None,
            uuid: text(),
        }
    }

    /// A flat (40 x 5 mm) and a tube (20 x 2 mm) specimen: the cross-section
    /// comes from the geometry. Read as `pi d^2 / 4` of a `diameter_mm` that
    /// such a definition does not have, it was 0 (no stiffness reference,
    /// and a peak of 10 kN "not elastic": the measured stiffness NaN).
    #[test]
    fn flat_and_tube_specimens_compare_on_their_own_cross_section() {
        let mut flat = Specimen::no_specimen();
        flat.name = "s355-flat".into();
        flat.geometry = GeometryKind::Rectangular;
        flat.diameter_mm = 0.0;
        flat.width_mm = Some(40.0);
        flat.thickness_mm = Some(5.0);
        let mut tube = flat.clone();
        tube.name = "tube".into();
        tube.geometry = GeometryKind::Tube;
        tube.outer_diameter_mm = Some(20.0);
        tube.wall_thickness_mm = Some(2.0);
        for (spec, area_mm2) in [(flat, 200.0), (tube, std::f64::consts::PI * 36.0)] {
            assert_eq!(spec.diameter_mm, 0.0);
            let results = |k: f64| {
                vec![
                    ResultValue::of(&res::ISE, 1.0),
                    ResultValue::of(&res::PEAK_LOAD, 10.0),
                    ResultValue::of(&res::STIFFNESS, k),
                ]
            };
            let m = stored(&spec, "mcs", results(1.0e5));
            let p = stored(&spec, "pi", results(1.1e5));
            let entries = [
                CampaignEntry {
                    label: "set",
                    test: &m,
                },
                CampaignEntry {
                    label: "set",
                    test: &p,
                },
            ];
            let (rows, _) = compare_campaign(&entries);
            let r = &rows[0];
            let want = spec.modulus_gpa * 1e3 * area_mm2 / spec.length_mm;
            assert!(
                (r.stiffness_reference_n_per_mm / want - 1.0).abs() < 1e-12,
                "{}",
                spec.name
            );
            assert!((spec.stiffness_n_per_mm() / want - 1.0).abs() < 1e-12);
            // 10 kN over the section is within the 130 MPa limit.
            assert!(stayed_elastic(&m));
            assert_eq!(r.stiffness_mcs_n_per_mm, 1.0e5);
            assert_eq!(r.stiffness_pi_n_per_mm, 1.1e5);
        }
    }
}
