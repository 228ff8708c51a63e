//! Fatigue as a lab runs it (issue 16): the amplitude control (peak-valley
//! compensation, `exec::amplitude`) of the shipped `fatigue` procedure, on
//! the `nominal` rig so that each run takes a fraction of a second.

use crate::common;
use crate::common::result;

/// `fatigue` on al-d10 (4 kN, R = 0.1: targets 8.889 / 0.889 kN) on the
/// nominal rig at 10 Hz for 60 cycles, with `sets`; returns the JSON.
fn fatigue(db: &std::path::Path, controller: &str, sets: &[&str]) -> serde_json::Value {
    fatigue_on(db, "nominal", controller, sets, 0)
}

/// `fatigue` on `rig`, as [`fatigue`], expecting exit code `code`.
fn fatigue_on(
    db: &std::path::Path,
    rig: &str,
    controller: &str,
    sets: &[&str],
    code: i32,
) -> serde_json::Value {
    let mut all = vec!["frequency_hz=10", "cycles=60"];
    all.extend_from_slice(sets);
    let o = common::run_command(
        db,
        "fatigue",
        "al-d10",
        controller,
        &["--rig", rig, "--json"],
        &all,
    )
    .output()
    .unwrap();
    assert_eq!(
        o.status.code(),
        Some(code),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    common::json(&o)
}

/// Issue 16's must-show on the physical model with the shipped settings:
/// within 1 % of the target amplitude by cycle 50, at 10 and 20 Hz, under
/// P+I and MCS, and no peak more than 2 % over its target on the way (esh,
/// seed 1, simulated; docs/performance.md, "MCS under amplitude control").
#[test]
fn on_esh_both_loops_converge_by_cycle_50_at_10_and_20_hz() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("t.db");
    for controller in ["pi", "mcs"] {
        for f in ["frequency_hz=10", "frequency_hz=20"] {
            let j = fatigue_on(&db, "esh", controller, &[f, "cycles=80"], 0);
            let r = |n: &str| result(&j, n);
            let what = format!("{controller} {f}: {}", j["results"]);
            assert_eq!(r("amplitude_control_converged"), 1.0, "{what}");
            assert_eq!(r("amplitude_control_gave_up"), 0.0, "{what}");
            assert!(r("amplitude_control_cycles_to_converge") <= 50.0, "{what}");
            assert!(
                r("amplitude_control_stable_amplitude_error_pct").abs() <= 1.0,
                "{what}"
            );
            assert!(
                r("amplitude_control_max_peak_overshoot_pct") <= 2.0,
                "{what}"
            );
            // The record says how MCS adapted: the leakage is in its line.
            if controller == "mcs" {
                let o = common::bin()
                    .args(["show", &j["id"].to_string(), "--db"])
                    .arg(&db)
                    .output()
                    .unwrap();
                let text = String::from_utf8_lossy(&o.stdout);
                assert!(
                    text.contains("normalised (rho 0.1, a 32 loop units), leakage 0.5 /s law"),
                    "{text}"
                );
            }
        }
    }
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
    let j = fatigue_on(
        &db,
        "nominal",
        "pi",
        &["amplitude_control.max_command_ratio=1.0"],
        4,
    );
    assert_eq!(result(&j, "amplitude_control_gave_up"), 1.0);
    assert_eq!(result(&j, "amplitude_control_converged"), 0.0);
    let ev = amplitude_events(&j);
    assert!(
        ev.iter()
            .any(|e| e.contains("cannot reach the target") && e.contains("max_command_ratio")),
        "{ev:?}"
    );
    // The test runs to its end (giving up is not an abort), but it did not
    // run at its target load: it is stored `suspect`, exit code 4.
    assert_eq!(j["status"], "suspect");
    let reason = j["reason"].as_str().unwrap();
    assert!(
        reason.contains("the amplitude control gave up") && reason.contains("60 cycles done"),
        "{reason}"
    );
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

/// The shipped `fatigue` procedure (10^5 cycles planned, so one row per
/// cycle) on the `esh` model with an al-d10 bar made weak (Basquin
/// coefficient 160 MPa instead of 927: about 500 cycles at 4 kN, R = 0.1),
/// through the library into a sample vector. Returns the report and the
/// recorded samples.
fn weak_bar_fatigue(sets: &[&str]) -> (servotest::exec::RunReport, Vec<servotest::record::Sample>) {
    use servotest::control::{AnyController, Mcs};
    use servotest::exec::{RunOptions, run_test};
    use servotest::procedure::{self, Demand};
    use servotest::rig::{EshParams, EshRig};
    use std::path::Path;
    let spec = servotest::specimen::load_with_sets(
        "al-d10",
        Path::new("specimens"),
        &["fatigue_strength_coefficient_mpa=160".into()],
    )
    .unwrap()
    .0;
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    let p = procedure::load("fatigue", Path::new("procedures"), &sets)
        .unwrap()
        .procedure;
    let mut rig = EshRig::new(EshParams::default(), &spec, p.interval_s, 1).unwrap();
    let mut c = AnyController::Mcs(Mcs::new(p.mcs.clone(), p.interval_s).unwrap());
    let d = Demand::new(&p, &spec).unwrap();
    let mut out = Vec::new();
    let r = run_test(
        &mut rig,
        &mut c,
        &p,
        d,
        &spec,
        &mut out,
        &std::sync::atomic::AtomicBool::new(false),
        &RunOptions::default(),
    );
    (r, out)
}

fn outcome_result(r: &servotest::exec::RunReport, name: &str) -> Option<f64> {
    r.outcome
        .results
        .iter()
        .find(|v| v.name == name)
        .map(|v| v.value)
}

/// Issue 21 item 4: a bar that fails at cycle ~500 of a planned 10^5 keeps
/// every tick of at least the last 2 s before the failure (the ring
/// buffer, `record.ring_s` = 5 s), every tick of cycles 1, 2, 5, 10, 20,
/// 50, 100 and 200 (1-2-5 spacing), and records `cycles_to_failure`.
#[test]
fn a_failure_keeps_the_last_seconds_at_full_rate_and_its_cycles_to_failure() {
    let (r, samples) = weak_bar_fatigue(&[]);
    assert_eq!(
        r.outcome.status,
        servotest::record::Status::Fractured,
        "{}",
        r.outcome.reason
    );
    let n_f = outcome_result(&r, "cycles_to_failure").expect("cycles_to_failure");
    assert!((200.0..2000.0).contains(&n_f), "cycles to failure {n_f}");
    assert_eq!(n_f, outcome_result(&r, "cycles_completed").unwrap());
    assert!(outcome_result(&r, "runout").is_none());
    // The failure's tick: the first event of the end.
    let ticks: std::collections::BTreeSet<u64> = samples.iter().map(|s| s.tick).collect();
    assert_eq!(ticks.len(), samples.len(), "no tick recorded twice");
    let end_tick = r
        .events
        .iter()
        .find(|e| e.kind.as_str() == "fracture")
        .map(|e| e.tick)
        .unwrap_or(r.outcome.ticks - 1);
    let d = 0.001;
    let from = end_tick - (2.0 / d) as u64;
    let missing = (from..=end_tick).filter(|k| !ticks.contains(k)).count();
    assert_eq!(
        missing, 0,
        "ticks missing in the 2 s before tick {end_tick}"
    );
    // Far fewer than every tick: one row per cycle plus the kept cycles.
    assert!(
        samples.len() < (r.outcome.ticks / 4) as usize,
        "{} samples",
        samples.len()
    );
    // Cycle 100 (ticks 9 900 to 9 999: `fatigue` has no grip closing)
    // is kept whole; cycle 150 only by its summary row.
    let in_cycle = |c: u64| {
        let first = (c - 1) * 100;
        ticks.range(first..first + 100).count()
    };
    assert!(in_cycle(100) >= 99, "cycle 100: {} samples", in_cycle(100));
    assert!(in_cycle(150) <= 2, "cycle 150: {} samples", in_cycle(150));
}

/// A runout ends `completed` with `runout` = 1 and says so; a cycle end
/// and a duration cap say theirs, without `runout`.
#[test]
fn runout_cycle_end_and_duration_cap_are_told_apart() {
    let (r, _) = weak_bar_fatigue(&["end.runout_cycles=20"]);
    assert_eq!(r.outcome.status, servotest::record::Status::Completed);
    assert!(
        r.outcome.reason.starts_with("runout: 20 cycles"),
        "{}",
        r.outcome.reason
    );
    assert_eq!(outcome_result(&r, "runout"), Some(1.0));
    assert!(outcome_result(&r, "cycles_to_failure").is_none());
    let (r, _) = weak_bar_fatigue(&["cycles=20"]);
    assert_eq!(r.outcome.reason, "20 cycles done");
    assert!(outcome_result(&r, "runout").is_none());
    let (r, _) = weak_bar_fatigue(&["duration_s=2"]);
    assert!(
        r.outcome.reason.starts_with("duration cap:"),
        "{}",
        r.outcome.reason
    );
    assert!(outcome_result(&r, "runout").is_none());
}

/// Issue 16 item 3: the stable cycle is found once the amplitude control
/// has converged (load amplitude and stiffness within 2 % over 20 cycles),
/// and a stiffness drop measured from it ends the test earlier than the
/// 50 % drop from the reference, by a controlled unload (the load ramped
/// to zero, its action event, the last samples near zero load).
#[test]
fn stable_cycle_and_a_drop_from_it_end_by_a_controlled_unload() {
    use servotest::record::Status;
    let (base, _) = weak_bar_fatigue(&[]);
    assert_eq!(base.outcome.status, Status::Fractured);
    let n_stable = outcome_result(&base, "stable_found_cycle").expect("stable_found_cycle");
    let n_conv = outcome_result(&base, "amplitude_control_cycles_to_converge").unwrap();
    // The window (20 cycles) starts when the amplitude control converges.
    assert!(
        n_stable >= n_conv + 19.0 && n_stable <= n_conv + 40.0,
        "stable at {n_stable}, converged at {n_conv}"
    );
    let a = outcome_result(&base, "stable_found_amplitude_kn").unwrap();
    assert!((a - 4.0).abs() < 0.04, "stable amplitude {a} kN");
    let k = outcome_result(&base, "stable_found_stiffness_n_per_mm").unwrap();
    let k_ref = outcome_result(&base, "cycle_stiffness_reference_n_per_mm").unwrap();
    // The reference is the largest of cycles 1-10 (their scatter is about
    // +-5 % at 4 kN), the stable value a 20-cycle mean.
    assert!(
        (k / k_ref - 1.0).abs() < 0.08,
        "stable {k}, reference {k_ref}"
    );
    assert!(
        base.events
            .iter()
            .any(|e| e.kind.as_str() == "stable" && e.detail.contains("stable cycle")),
        "{:?}",
        base.events
    );
    // The shipped end (50 % below the reference) now unloads under control.
    assert!(
        base.outcome.reason.contains("load ramped to zero"),
        "{}",
        base.outcome.reason
    );
    let n_base = outcome_result(&base, "cycles_to_failure").unwrap();

    let (r, samples) = weak_bar_fatigue(&["end.stiffness_drop_pct=10"]);
    assert_eq!(r.outcome.status, Status::Fractured);
    assert!(
        r.outcome.reason.contains("below the stable cycle's")
            && r.outcome.reason.contains("load ramped to zero"),
        "{}",
        r.outcome.reason
    );
    let n10 = outcome_result(&r, "cycles_to_failure").unwrap();
    // Lemaitre-Chaboche with m = 9: 10 % stiffness loss at phi = 1 - 0.9^10
    // = 0.65 of the life, 50 % at 0.999.
    let ratio = n10 / n_base;
    assert!((0.55..0.75).contains(&ratio), "{n10} / {n_base} = {ratio}");
    assert!(
        r.events.iter().any(|e| e.kind.as_str() == "action"
            && e.detail.contains("unload after the failure criterion"))
    );
    let last = samples.last().unwrap();
    assert!(last.load_kn.abs() < 0.3, "last load {} kN", last.load_kn);

    // hydraulics-off ends at once, no unload.
    let (r, _) = weak_bar_fatigue(&["end.stiffness_drop_pct=10", "end.on_failure=hydraulics-off"]);
    assert!(
        r.outcome.reason.ends_with("valve to zero, hydraulics off"),
        "{}",
        r.outcome.reason
    );
    assert!(!r.events.iter().any(|e| e.kind.as_str() == "action"));
    assert_eq!(outcome_result(&r, "cycles_to_failure"), Some(n10));
}

#[test]
fn bad_stable_and_drop_settings_name_the_field() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("t.db");
    for (set, field) in [
        ("end.stable_band_pct=0", "end.stable_band_pct"),
        ("end.stable_window_cycles=1", "end.stable_window_cycles"),
        ("end.stiffness_drop_pct=100", "end.stiffness_drop_pct"),
        (
            "end.load_amplitude_drop_pct=-5",
            "end.load_amplitude_drop_pct",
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
        assert!(!o.status.success() && err.contains(field), "{set}: {err}");
    }
}
