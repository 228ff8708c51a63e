//! The output of an S-N campaign (`[sn]`): its points and Basquin fit
//! beside the specimen model's own constants (`servotest::report::assemble_sn`),
//! printed or as JSON rows, and, with `--figures DIR`, the S-N diagram.

use std::path::Path;

use anyhow::Result;

use servotest::report::{SnAssembly, assemble_sn};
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
    let sn = assemble_sn(tests.iter().zip(runs).filter_map(|(t, r)| {
        t.sn_amplitude_mpa
            .map(|a| (a, r.as_ref().ok().map(|run| &run.stored)))
    }));
    // The test rows are in test order; add each point to its row.
    for (row, o) in sn.rows.iter().zip(&mut json_rows) {
        let Some(o) = o.as_object_mut() else {
            continue;
        };
        o.insert("amplitude_mpa".into(), num(row.amplitude_mpa));
        o.insert(
            "sn".into(),
            match row.point {
                Some(p) if p.runout => "runout".into(),
                Some(_) => "failure".into(),
                None => "excluded".into(),
            },
        );
        if let Some(why) = row.excluded_because {
            o.insert("sn_excluded_because".into(), why.into());
        }
    }
    let SnAssembly {
        points,
        fit,
        failures,
        runouts,
        specimen_b,
        specimen_sf_mpa: specimen_sf,
        ..
    } = sn;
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
