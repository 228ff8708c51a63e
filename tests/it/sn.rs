//! S-N series (issue 16 item 5): an S-N campaign (`[sn]`) through the
//! binary recovers the specimen model's Basquin exponent, marks runouts as
//! runouts and leaves them out of the fit, and draws its S-N diagram. The
//! shipped `campaign-sn` (1.3e7 cycles, 1.3e9 ticks, 7 min on two cores) is too
//! long for the suite; this runs the same procedure on a reduced series:
//! al-d10 with its Basquin coefficient lowered to 300 MPa (b kept at
//! -0.113) so that lives are 600 to 5 500 cycles, and a runout level.

use std::path::Path;

/// The reduced series: Basquin lives N_f = 0.5 (S_a / 300)^(1 / -0.113) of
/// 586 (135 MPa), 1 662 (120), 5 425 (105), 21 200 (90 MPa), failing at a
/// 20 % stiffness drop (0.89 N_f: 523, 1 483, 4 843; 90 MPa is a runout at
/// 8 000).
const REDUCED: &str = r#"
name = "sn-reduced"
rig = "esh"
[sn]
procedure = "fatigue-sn"
specimen = "al-d10"
controller = "mcs"
amplitudes_mpa = [135.0, 120.0, 105.0, 90.0]
specimens_per_level = 2
runout_cycles = 8000
seed = 3
specimen_sets = ["fatigue_strength_coefficient_mpa=300"]
"#;

fn run(dir: &Path, text: &str, extra: &[&str]) -> std::process::Output {
    let file = dir.join("campaign-sn-reduced.toml");
    std::fs::write(&file, text).unwrap();
    crate::common::bin()
        .arg("campaign")
        .arg(&file)
        .args(["--json", "--jobs", "2", "--db"])
        .arg(dir.join("sn.sqlite"))
        .args(extra)
        .output()
        .unwrap()
}

#[test]
fn a_reduced_series_recovers_basquin_b_and_marks_runouts() {
    let dir = tempfile::tempdir().unwrap();
    let figs = dir.path().join("figs");
    let o = run(dir.path(), REDUCED, &["--figures", figs.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let rows: Vec<serde_json::Value> = serde_json::from_slice(&o.stdout).unwrap();
    let sn = rows.last().unwrap();
    assert_eq!(sn["row"], "sn", "{sn}");
    let tests: Vec<&serde_json::Value> = rows.iter().filter(|r| r["row"] == "test").collect();
    assert_eq!(tests.len(), 8);
    for t in &tests {
        let a = t["amplitude_mpa"].as_f64().unwrap();
        let expect = if a == 90.0 { "runout" } else { "failure" };
        assert_eq!(t["sn"], expect, "{t}");
        if a == 90.0 {
            assert_eq!(t["status"], "completed");
            assert_eq!(t["runout"], 1.0);
        } else {
            assert_eq!(t["status"], "fractured", "{t}");
            let n = t["cycles_to_failure"].as_f64().unwrap();
            // fatigue-sn fails at a 20 % stiffness drop: phi = 1 - 0.8^10
            // of the Basquin life (Lemaitre-Chaboche, m = 9).
            let model = (1.0 - 0.8f64.powi(10)) * 0.5 * (a / 300.0f64).powf(1.0 / -0.113);
            assert!(
                (n / model - 1.0).abs() < 0.1,
                "{a} MPa: {n} cycles, model {model}"
            );
        }
    }
    assert_eq!(sn["failures"], 6);
    assert_eq!(sn["runouts"], 2);
    let b = sn["basquin_b"].as_f64().unwrap();
    assert!((b / -0.113 - 1.0).abs() < 0.10, "b = {b}");
    let ci = sn["ci95_b"].as_array().unwrap();
    let (lo, hi) = (ci[0].as_f64().unwrap(), ci[1].as_f64().unwrap());
    assert!(lo <= b && b <= hi && lo < hi, "{lo} {b} {hi}");
    // sigma_f' of lives to a 20 % drop: 300 * 0.893^0.113 = 296 MPa.
    let sf = sn["basquin_sf_mpa"].as_f64().unwrap();
    assert!((sf / 296.0 - 1.0).abs() < 0.1, "sigma_f' = {sf}");
    assert_eq!(sn["specimen_basquin_b"], -0.113);
    assert!(figs.join("sn-reduced-sn.png").is_file());
    let svg = std::fs::read_to_string(figs.join("sn-reduced-sn.svg")).unwrap();
    assert!(svg.contains("runout"));
}

/// A test whose amplitude control gave up ran at another load than its
/// level's: it keeps its record, but it is no S-N point and the row says
/// why. P+I allowed only 1x the amplitude (it needs about 1.15x at 10 Hz)
/// gives up at every level.
#[test]
fn a_test_whose_amplitude_control_gave_up_is_no_sn_point() {
    let dir = tempfile::tempdir().unwrap();
    let text = REDUCED
        .replace(
            "amplitudes_mpa = [135.0, 120.0, 105.0, 90.0]",
            "amplitudes_mpa = [135.0, 120.0]",
        )
        .replace("specimens_per_level = 2", "specimens_per_level = 1")
        .replace(
            "controller = \"mcs\"",
            "controller = \"pi\"\nsets = [\"amplitude_control.max_command_ratio=1.0\"]",
        );
    let o = run(dir.path(), &text, &[]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let rows: Vec<serde_json::Value> = serde_json::from_slice(&o.stdout).unwrap();
    let tests: Vec<&serde_json::Value> = rows.iter().filter(|r| r["row"] == "test").collect();
    assert_eq!(tests.len(), 2);
    for t in &tests {
        assert_eq!(t["sn"], "excluded", "{t}");
        assert!(
            t["sn_excluded_because"]
                .as_str()
                .is_some_and(|w| w.contains("gave up")),
            "{t}"
        );
    }
    let sn = rows.last().unwrap();
    assert_eq!(
        (sn["failures"].as_u64(), sn["runouts"].as_u64()),
        (Some(0), Some(0)),
        "{sn}"
    );
    assert!(sn["basquin_b"].is_null(), "{sn}");
}

#[test]
fn specimens_json_shows_the_model_basquin_constants() {
    let o = crate::common::bin()
        .args(["specimens", "--json"])
        .output()
        .unwrap();
    assert!(o.status.success());
    let v: Vec<serde_json::Value> = serde_json::from_slice(&o.stdout).unwrap();
    let al = v.iter().find(|s| s["name"] == "al-d10").unwrap();
    assert_eq!(al["basquin_b"], -0.113);
    assert_eq!(al["basquin_sf_mpa"], 927.0);
}

#[test]
fn a_bad_series_names_its_field_and_the_shipped_one_loads() {
    let dir = tempfile::tempdir().unwrap();
    for (from, to, field) in [
        (
            "amplitudes_mpa = [135.0, 120.0, 105.0, 90.0]",
            "amplitudes_mpa = [135.0]",
            "sn.amplitudes_mpa",
        ),
        (
            "specimens_per_level = 2",
            "specimens_per_level = 0",
            "sn.specimens_per_level",
        ),
        (
            "runout_cycles = 8000",
            "runout_cycles = 0",
            "sn.runout_cycles",
        ),
    ] {
        let o = run(dir.path(), &REDUCED.replace(from, to), &[]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{err}");
        assert!(
            err.contains(field) && err.contains("campaign-sn-reduced.toml"),
            "{err}"
        );
    }
    let (c, _) =
        servotest::procedure::load_campaign("campaign-sn", Path::new("procedures")).unwrap();
    let sn = c.sn.unwrap();
    assert_eq!(
        (sn.specimen.as_str(), sn.amplitudes_mpa.len()),
        ("al-d10", 4)
    );
}
