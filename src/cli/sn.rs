//! The output of an S-N campaign (`[sn]`): one point per test (a failure
//! at its cycles to failure, a runout at its cycles), the Basquin fit on
//! the failures (`analysis::fit_basquin`, ASTM E739) beside the specimen
//! model's own constants, and, with `--figures DIR`, the S-N diagram.

use std::path::Path;

use anyhow::Result;

use servotest::analysis::{SnPoint, fit_basquin, sn_exclusion, sn_point};
use servotest::session::{CampaignTest, SessionError, TestRun};

fn num(v: f64) -> serde_json::Value {
    if v.is_finite() {
        serde_json::json!(v)
    } else {
        serde_json::Value::Null
    }
}

/// Prints the S-N campaign `name` (its per-test JSON rows `json_rows` with
/// `--json`, then the `sn` row) and draws its figure into `figures`.
pub fn print_sn(
    name: &str,
    tests: &[CampaignTest],
    runs: &[Result<TestRun, SessionError>],
    mut json_rows: Vec<serde_json::Value>,
    json: bool,
    figures: Option<&Path>,
) -> Result<()> {
    let mut points: Vec<SnPoint> = Vec::new();
    let mut specimen_b = f64::NAN;
    let mut specimen_sf = f64::NAN;
    let mut row_of = 0;
    for (t, r) in tests.iter().zip(runs) {
        let Some(a) = t.sn_amplitude_mpa else {
            continue;
        };
        let excluded = r.as_ref().ok().and_then(|run| sn_exclusion(&run.stored));
        let p = r.as_ref().ok().and_then(|run| {
            let s = &run.stored.specimen_json;
            specimen_b = s["fatigue_strength_exponent"].as_f64().unwrap_or(f64::NAN);
            specimen_sf = s["fatigue_strength_coefficient_mpa"]
                .as_f64()
                .unwrap_or(f64::NAN);
            sn_point(a, &run.stored)
        });
        // The test rows are in test order; add the point to its row.
        if let Some(o) = json_rows.get_mut(row_of).and_then(|v| v.as_object_mut()) {
            o.insert("amplitude_mpa".into(), num(a));
            o.insert(
                "sn".into(),
                match p {
                    Some(p) if p.runout => "runout".into(),
                    Some(_) => "failure".into(),
                    None => "excluded".into(),
                },
            );
            if let Some(why) = excluded {
                o.insert("sn_excluded_because".into(), why.into());
            }
        }
        row_of += 1;
        points.extend(p);
    }
    let fit = fit_basquin(&points);
    let failures = points.iter().filter(|p| !p.runout).count();
    let runouts = points.len() - failures;
    if let Some(dir) = figures {
        for f in servotest::plot::sn_figure(dir, name, &points, fit.as_ref())? {
            errln!("servotest: campaign {name}: S-N diagram {}", f.display());
        }
    }
    if json {
        let f = fit.as_ref();
        json_rows.push(serde_json::json!({
            "row": "sn",
            "campaign": name,
            "method": "ASTM E739: log10(2N) on log10(S_a) by least squares over the failures; runouts left out",
            "specimen_basquin_b": num(specimen_b),
            "specimen_basquin_sf_mpa": num(specimen_sf),
            "r_squared": f.map_or(serde_json::Value::Null, |f| num(f.r_squared)),
            "ci95_sf_mpa": f.map_or(serde_json::Value::Null, |f| serde_json::json!([num(f.ci95_sf_mpa[0]), num(f.ci95_sf_mpa[1])])),
            "basquin_b": f.map_or(serde_json::Value::Null, |f| num(f.basquin_b)),
            "basquin_sf_mpa": f.map_or(serde_json::Value::Null, |f| num(f.basquin_sf_mpa)),
            "ci95_b": f.map_or(serde_json::Value::Null, |f| serde_json::json!([num(f.ci95_b[0]), num(f.ci95_b[1])])),
            "failures": failures,
            "runouts": runouts,
        }));
        outln!("{}", serde_json::to_string_pretty(&json_rows)?);
        return Ok(());
    }
    outln!("S-N campaign {name}: {} tests", tests.len());
    outln!("{:>10} {:>12}  point", "S_a MPa", "cycles");
    for p in &points {
        outln!(
            "{:>10.1} {:>12.0}  {}",
            p.amplitude_mpa,
            p.cycles,
            if p.runout { "runout" } else { "failure" }
        );
    }
    match fit {
        Some(f) => outln!(
            "Basquin (failures only, ASTM E739): S_a = {:.1} MPa (2N)^{:.4}; b 95 % CI [{:.4}, {:.4}], sigma_f' 95 % CI [{:.1}, {:.1}] MPa; R^2 {:.4}; {} failures, {} runouts; specimen model: sigma_f' {} MPa, b {}",
            f.basquin_sf_mpa,
            f.basquin_b,
            f.ci95_b[0],
            f.ci95_b[1],
            f.ci95_sf_mpa[0],
            f.ci95_sf_mpa[1],
            f.r_squared,
            failures,
            runouts,
            specimen_sf,
            specimen_b
        ),
        None => outln!(
            "no Basquin fit: {failures} failures (at least 3, at 2 or more amplitudes, are needed), {runouts} runouts"
        ),
    }
    Ok(())
}
