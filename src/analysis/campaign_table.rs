//! The Markdown form of a campaign's comparison (`servotest campaign NAME
//! --markdown`): the MCS/fixed-gain pair table, the tests that have no pair,
//! and the summary line. `docs/reproduction.md` quotes these tables between
//! `<!-- generated: campaign NAME -->` and `<!-- end generated -->`, and
//! `tests/it/reproduction.rs` regenerates them from the campaigns.
//!
//! The table shows only the columns some row has a value for (no stiffness
//! columns on the actuator rig, Rp0.2 only with a ramp, the statuses only
//! when a test did not complete), so one generator serves every campaign.
//! Without a specimen (the actuator rig, `Specimen::no_specimen`) the
//! specimen column and the errors in kN are left out too: there the `_kn`
//! results are 5 kN/V times LVDT volts and mean nothing (docs/guide/actuator-rig.md).
//! Numbers: ISE to 4 significant digits (it spans 10^-3 to 10^2 V² s), ratios
//! and errors in kN to 3 decimals, stiffness to 1 N/mm, modulus to 0.1 GPa,
//! stresses to 0.1 MPa; a value that is not there (NaN) is `–`.

use std::fmt::Write;

use super::campaign::{CampaignEntry, CampaignSummary, PairRow};
use crate::control::ControllerKind;
use crate::results::{self as res, Declared};

/// `v` to `digits` significant digits, `–` when not finite.
pub fn significant(v: f64, digits: i32) -> String {
    if !v.is_finite() {
        return "–".into();
    }
    if v == 0.0 {
        return "0".into();
    }
    let decimals = (digits - 1 - v.abs().log10().floor() as i32).max(0) as usize;
    format!("{v:.decimals$}")
}

/// `v` to `decimals` decimals, `–` when not finite.
fn fixed(v: f64, decimals: usize) -> String {
    if v.is_finite() {
        format!("{v:.decimals$}")
    } else {
        "–".into()
    }
}

/// One column of the pair table.
struct Column {
    header: String,
    cell: fn(&PairRow) -> String,
    /// Shown only if some row has a value (`None`: always).
    value: Option<fn(&PairRow) -> f64>,
}

fn col(header: String, cell: fn(&PairRow) -> String, value: Option<fn(&PairRow) -> f64>) -> Column {
    Column {
        header,
        cell,
        value,
    }
}

/// The label of a record's controller name (`pi` -> `P+I`).
fn label(controller: &str) -> &str {
    ControllerKind::parse(controller).map_or(controller, |k| k.label())
}

/// Writes a Markdown table row.
fn row(out: &mut String, cells: &[String]) {
    let _ = writeln!(out, "| {} |", cells.join(" | "));
}

/// The pair table, the unpaired tests and the summary of a campaign, as
/// Markdown (ends with a newline).
pub fn campaign_markdown(
    entries: &[CampaignEntry<'_>],
    pairs: &[PairRow],
    summary: &CampaignSummary,
) -> String {
    let mut out = String::new();
    let fixed_side = pairs
        .first()
        .map_or("P+I", |p| label(&p.fixed_controller))
        .to_string();
    if !pairs.is_empty() {
        pair_table(&mut out, pairs, &fixed_side);
    }
    let alone: Vec<&CampaignEntry> = entries
        .iter()
        .filter(|e| {
            !pairs
                .iter()
                .any(|p| p.label == e.label && p.specimen == e.test.specimen)
        })
        .collect();
    if !alone.is_empty() {
        if !out.is_empty() {
            out.push('\n');
        }
        unpaired_table(&mut out, &alone);
    }
    if !pairs.is_empty() {
        let _ = writeln!(
            out,
            "\nMCS has the lower ISE in {} of the {} pairs; geometric-mean ISE ratio MCS/{fixed_side} = {}.",
            summary.mcs_lower_ise,
            summary.pairs,
            fixed(summary.geometric_mean_ratio, 3)
        );
    }
    out
}

fn pair_table(out: &mut String, pairs: &[PairRow], f: &str) {
    let mut cols = vec![col("set".into(), |p| p.label.clone(), None)];
    let none = crate::specimen::Specimen::no_specimen().name;
    let specimens = pairs
        .iter()
        .any(|p| !p.specimen.is_empty() && p.specimen != none);
    if specimens {
        cols.push(col("specimen".into(), |p| p.specimen.clone(), None));
    }
    if pairs
        .iter()
        .any(|p| p.status_mcs != "completed" || p.status_pi != "completed")
    {
        cols.push(col("status MCS".into(), |p| p.status_mcs.clone(), None));
        cols.push(col(format!("status {f}"), |p| p.status_pi.clone(), None));
    }
    cols.extend([
        col(
            "ISE MCS V² s".into(),
            |p| significant(p.ise_mcs_v2s, 4),
            None,
        ),
        col(
            format!("ISE {f} V² s"),
            |p| significant(p.ise_pi_v2s, 4),
            None,
        ),
        col(format!("MCS/{f}"), |p| fixed(p.ratio_mcs_over_pi, 3), None),
        col("RMS MCS kN".into(), |p| fixed(p.rms_error_mcs_kn, 3), None),
        col(format!("RMS {f} kN"), |p| fixed(p.rms_error_pi_kn, 3), None),
        col(
            "max MCS kN".into(),
            |p| fixed(p.max_abs_error_mcs_kn, 3),
            None,
        ),
        col(
            format!("max {f} kN"),
            |p| fixed(p.max_abs_error_pi_kn, 3),
            None,
        ),
        col(
            "k MCS N/mm".into(),
            |p| fixed(p.stiffness_mcs_n_per_mm, 0),
            Some(|p| p.stiffness_mcs_n_per_mm),
        ),
        col(
            "k table 7.1 N/mm".into(),
            |p| fixed(p.stiffness_reference_n_per_mm, 0),
            Some(|p| p.stiffness_reference_n_per_mm),
        ),
        col(
            "E MCS GPa".into(),
            |p| fixed(p.modulus_mcs_gpa, 1),
            Some(|p| p.modulus_mcs_gpa),
        ),
        col(
            "Rp0.2 MCS MPa".into(),
            |p| fixed(p.rp02_mcs_mpa, 1),
            Some(|p| p.rp02_mcs_mpa),
        ),
        col(
            format!("Rp0.2 {f} MPa"),
            |p| fixed(p.rp02_pi_mpa, 1),
            Some(|p| p.rp02_pi_mpa),
        ),
    ]);
    cols.retain(|c| {
        c.value
            .is_none_or(|v| pairs.iter().any(|p| v(p).is_finite()))
    });
    if !specimens {
        cols.retain(|c| !c.header.ends_with(" kN"));
    }
    let headers: Vec<String> = cols.iter().map(|c| c.header.clone()).collect();
    row(out, &headers);
    row(out, &vec!["---".to_string(); cols.len()]);
    for p in pairs {
        let cells: Vec<String> = cols.iter().map(|c| (c.cell)(p)).collect();
        row(out, &cells);
    }
}

fn unpaired_table(out: &mut String, alone: &[&CampaignEntry<'_>]) {
    fn get(e: &CampaignEntry<'_>, d: &Declared) -> f64 {
        d.in_results(&e.test.results).unwrap_or(f64::NAN)
    }
    let headers = [
        "set",
        "specimen",
        "controller",
        "status",
        "ISE V² s",
        "RMS kN",
        "max kN",
    ];
    row(out, &headers.map(String::from));
    row(out, &vec!["---".to_string(); headers.len()]);
    for e in alone {
        row(
            out,
            &[
                e.label.to_string(),
                e.test.specimen.clone(),
                label(&e.test.controller).to_string(),
                e.test.status.as_str().to_string(),
                significant(get(e, &res::ISE), 4),
                fixed(get(e, &res::RMS_ERROR), 3),
                fixed(get(e, &res::MAX_ABS_ERROR), 3),
            ],
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn significant_digits() {
        assert_eq!(significant(0.24334, 4), "0.2433");
        assert_eq!(significant(1.5012, 4), "1.501");
        assert_eq!(significant(17.264, 4), "17.26");
        assert_eq!(significant(865.04, 4), "865.0");
        assert_eq!(significant(12345.6, 4), "12346");
        assert_eq!(significant(0.0, 4), "0");
        assert_eq!(significant(f64::NAN, 4), "–");
    }
}
