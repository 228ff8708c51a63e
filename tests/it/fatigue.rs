//! Fatigue as a lab runs it (issue 16): the amplitude control (peak-valley
//! compensation, `exec::amplitude`) of the shipped `fatigue` procedure, on
//! the `nominal` rig so that each run takes a fraction of a second.

use crate::common;

/// `fatigue` on al-d10 (4 kN, R = 0.1: targets 8.889 / 0.889 kN) on the
/// nominal rig at 10 Hz for 60 cycles, with `sets`; returns the JSON.
fn fatigue(db: &std::path::Path, controller: &str, sets: &[&str]) -> serde_json::Value {
    let mut all = vec!["frequency_hz=10", "cycles=60"];
    all.extend_from_slice(sets);
    let o = common::run_command(
        db,
        "fatigue",
        "al-d10",
        controller,
        &["--rig", "nominal", "--json"],
        &all,
    )
    .output()
    .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    common::json(&o)
}

fn result(j: &serde_json::Value, name: &str) -> f64 {
    j["results"][name]
        .as_f64()
        .unwrap_or_else(|| panic!("no result {name} in {}", j["results"]))
}

fn amplitude_events(j: &serde_json::Value) -> Vec<String> {
    j["events"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|e| e["kind"] == "amplitude")
        .map(|e| e["detail"].as_str().unwrap().to_string())
        .collect()
}

#[test]
fn shipped_fatigue_reaches_its_peaks_and_valleys_without_overshoot() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("t.db");
    // On by default in the shipped procedure.
    let j = fatigue(&db, "pi", &[]);
    assert_eq!(result(&j, "amplitude_control_converged"), 1.0);
    assert!(result(&j, "amplitude_control_cycles_to_converge") <= 50.0);
    assert!(result(&j, "amplitude_control_stable_amplitude_error_pct").abs() <= 1.0);
    assert!(result(&j, "amplitude_control_stable_mean_error_pct").abs() <= 1.0);
    assert!(result(&j, "amplitude_control_max_peak_overshoot_pct") <= 2.0);
    assert!((result(&j, "amplitude_control_target_peak_kn") - 8.8889).abs() < 1e-3);
    let ev = amplitude_events(&j);
    assert!(
        ev.len() == 1 && ev[0].contains("converged at cycle"),
        "{ev:?}"
    );
    // The record keeps the commanded and measured peak per cycle: the
    // first cycle commands half the amplitude about the target mean, the
    // last more than the target (P+I attenuates at 10 Hz).
    let id = j["id"].as_i64().unwrap();
    let first = common::sql1(
        &db,
        &format!(
            "SELECT demand_peak_kn, demand_valley_kn FROM cycles WHERE test_id = {id} AND cycle = 1"
        ),
    );
    let v: Vec<f64> = first.split(',').map(|x| x.parse().unwrap()).collect();
    assert!(
        (v[0] - 6.8889).abs() < 0.01 && (v[1] - 2.8889).abs() < 0.01,
        "{v:?}"
    );
    let last = common::sql1(
        &db,
        &format!(
            "SELECT demand_peak_kn, peak_kn FROM cycles WHERE test_id = {id} ORDER BY cycle DESC LIMIT 1"
        ),
    );
    let v: Vec<f64> = last.split(',').map(|x| x.parse().unwrap()).collect();
    assert!(v[0] > 9.0, "commanded peak {v:?}");
    assert!((v[1] - 8.8889).abs() < 0.04 * 2.0, "measured peak {v:?}");
}

#[test]
fn mcs_and_switched_off() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("t.db");
    let j = fatigue(&db, "mcs", &["cycles=120"]);
    assert!(result(&j, "amplitude_control_stable_amplitude_error_pct").abs() <= 1.0);
    assert!(result(&j, "amplitude_control_stable_mean_error_pct").abs() <= 1.0);
    // Off: no amplitude results or events, and the demand is the target.
    let j = fatigue(&db, "pi", &["amplitude_control.enabled=false"]);
    assert!(j["results"].get("amplitude_control_converged").is_none());
    assert!(amplitude_events(&j).is_empty());
    let id = j["id"].as_i64().unwrap();
    let peak: f64 = common::sql1(
        &db,
        &format!("SELECT demand_peak_kn FROM cycles WHERE test_id = {id} AND cycle = 5"),
    )
    .parse()
    .unwrap();
    assert!((peak - 8.8889).abs() < 0.01, "{peak}");
}

#[test]
fn gives_up_with_a_reason_when_the_command_would_pass_its_bound() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("t.db");
    // P+I needs about 1.15x the amplitude at 10 Hz; allow only 1x.
    let j = fatigue(&db, "pi", &["amplitude_control.max_command_ratio=1.0"]);
    assert_eq!(result(&j, "amplitude_control_gave_up"), 1.0);
    assert_eq!(result(&j, "amplitude_control_converged"), 0.0);
    let ev = amplitude_events(&j);
    assert!(
        ev.iter()
            .any(|e| e.contains("cannot reach the target") && e.contains("max_command_ratio")),
        "{ev:?}"
    );
    // The test itself still completes: giving up is not an abort.
    assert_eq!(j["status"], "completed");
}

#[test]
fn bad_settings_name_the_field_and_range() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("t.db");
    for (set, field, range) in [
        (
            "amplitude_control.gain=2",
            "amplitude_control.gain",
            "(0, 1]",
        ),
        (
            "amplitude_control.start_fraction=0",
            "amplitude_control.start_fraction",
            "(0, 1]",
        ),
        (
            "amplitude_control.max_command_ratio=20",
            "amplitude_control.max_command_ratio",
            "[1, 10]",
        ),
    ] {
        let o = common::run_command(
            &db,
            "fatigue",
            "al-d10",
            "pi",
            &["--rig", "nominal"],
            &[set],
        )
        .output()
        .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success());
        assert!(err.contains(field) && err.contains(range), "{set}: {err}");
    }
}
