//! MCS that a technician can trust at every load, through the binary with
//! the shipped files: the thesis campaigns as shipped, amplitude-robust
//! adaptation on `nominal`, an anti-windup that cannot latch, tensile and
//! fatigue tests under MCS, and the warm start.

use crate::common;

use std::path::Path;

use common::{bin, json};

const SPECIMENS: [&str; 4] = ["al-d10", "al-d7", "en24t-d10", "en24t-d7"];

/// `run PROC --specimen S --controller C --json` on `db` with `sets`.
fn run(
    db: &Path,
    proc: &str,
    spec: &str,
    ctrl: &str,
    rig: &str,
    sets: &[&str],
) -> serde_json::Value {
    json(
        &common::run_command(db, proc, spec, ctrl, &["--rig", rig, "--json"], sets)
            .output()
            .unwrap(),
    )
}

fn result(t: &serde_json::Value, name: &str) -> f64 {
    t["results"][name]
        .as_f64()
        .unwrap_or_else(|| panic!("no result {name}: {}", t["results"]))
}

fn campaign(name: &str, db: &Path) -> Vec<serde_json::Value> {
    let o = bin()
        .args(["campaign", name, "--json", "--jobs", "2", "--db"])
        .arg(db)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    json(&o).as_array().unwrap().clone()
}

/// The thesis campaigns as shipped (thesis law, paper's anti-windup, 50/V):
/// MCS has the lower ISE in every ch.7 pair, both ch.6 pairs and every
/// 7.3.3 sine pair, and no MCS test ends fractured or at a limit.
#[test]
fn shipped_thesis_campaigns_favour_mcs_in_every_pair() {
    let dir = tempfile::tempdir().unwrap();
    for (name, sine_pairs) in [
        ("campaign-ch7", 8),
        ("campaign-ch6", 2),
        ("campaign-strain", 4),
    ] {
        let rows = campaign(name, &dir.path().join(format!("{name}.sqlite")));
        for t in rows
            .iter()
            .filter(|r| r["row"] == "test" && r["controller"] == "mcs")
        {
            assert_eq!(t["status"], "completed", "{name}: {t}");
        }
        // campaign-strain's monotonic ramps are not sines (7.3.3 ran sines).
        let pairs: Vec<_> = rows
            .iter()
            .filter(|r| {
                r["row"] == "pair" && r["label"].as_str().is_some_and(|s| !s.starts_with("ramp"))
            })
            .collect();
        assert_eq!(pairs.len(), sine_pairs, "{name}");
        for p in pairs {
            let ratio = p["ratio_mcs_over_pi"].as_f64().unwrap();
            assert!(ratio < 1.0, "{name}: MCS/P+I ISE {ratio}: {p}");
        }
    }
}

/// Amplitude-robust adaptation, shipped `elastic` on `nominal`, 16 cycles:
/// MCS completes from 0.2 V to 8 V with an ISE/A^2 below P+I's at each, and
/// that ISE/A^2 hardly moves with amplitude (the normalised law's point).
#[test]
fn elastic_on_nominal_beats_pi_at_every_amplitude() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("a.sqlite");
    let mut per_a2 = Vec::new();
    for a in ["0.2", "0.5", "1", "2", "5", "8"] {
        // Up to 8 V (40 kN), beyond the 4.5 kN the shipped tracking limit
        // (15 kN) is sized for.
        let sets = [
            format!("amplitude_v={a}"),
            "cycles=16".to_string(),
            "limits.tracking_error_kn=100".to_string(),
        ];
        let sets: Vec<&str> = sets.iter().map(String::as_str).collect();
        let m = run(&db, "elastic", "al-d10", "mcs", "nominal", &sets);
        let p = run(&db, "elastic", "al-d10", "pi", "nominal", &sets);
        assert_eq!(m["status"], "completed", "MCS at {a} V: {}", m["reason"]);
        let a2 = a.parse::<f64>().unwrap().powi(2);
        let (im, ip) = (result(&m, "ise_v2s") / a2, result(&p, "ise_v2s") / a2);
        assert!(im < ip, "{a} V: ISE/A^2 MCS {im} against P+I {ip}");
        per_a2.push(im);
    }
    let (lo, hi) = per_a2
        .iter()
        .fold((f64::MAX, 0.0f64), |(l, h), v| (l.min(*v), h.max(*v)));
    assert!(hi / lo < 1.5, "ISE/A^2 from {lo} to {hi} over 0.2-8 V");
}

/// The stored samples of the test `t` (a `run --json` answer) in `db`.
fn stored_samples(db: &Path, t: &serde_json::Value) -> Vec<servotest::record::Sample> {
    let id = t["id"].as_i64().unwrap();
    servotest::store::Store::open_readonly(db)
        .unwrap()
        .samples(id)
        .unwrap()
}

/// Longest run of ticks with the command at +/-10 V that ends after `t0_s`,
/// in seconds.
fn longest_saturation_s(samples: &[servotest::record::Sample], t0_s: f64) -> f64 {
    let (mut start, mut longest) = (None, 0.0f64);
    for s in samples {
        if s.command_v.abs() >= 10.0 - 1e-9 {
            let t = *start.get_or_insert(s.t_s);
            if s.t_s >= t0_s {
                longest = longest.max(s.t_s - t + 0.02);
            }
        } else {
            start = None;
        }
    }
    longest
}

/// 9 V square on `nominal` from zero gains: with the shipped anti-windup
/// the command never sits at the limit for more than 0.5 s after the first
/// cycle (2.5 s), also with the thesis law, whose first update alone jumps
/// past the limit. The paper's literal lock (selected, load limit only
/// indicating, so that the latch is what is seen) keeps the command at the limit to the end.
#[test]
fn anti_windup_cannot_latch_and_the_literal_rule_still_does() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("w.sqlite");
    // A 9 V square on `nominal` with `extra` overrides: its record and samples.
    let square_9v = |extra: &[&str]| {
        // 45 kN, beyond the 4.5 kN the shipped tracking limit is sized for.
        let mut sets = vec!["amplitude_v=9", "cycles=16", "limits.tracking_error_kn=100"];
        sets.extend_from_slice(extra);
        let t = run(&db, "elastic", "al-d10", "mcs", "nominal", &sets);
        let samples = stored_samples(&db, &t);
        (t, samples)
    };
    let (shipped, samples) = square_9v(&[]);
    assert_eq!(shipped["status"], "completed", "{}", shipped["reason"]);
    assert!(longest_saturation_s(&samples, 2.5) <= 0.5);
    let (_, first) = square_9v(&[
        "mcs.adaptation=thesis",
        "limits.load_kn={ max = 47.5, action = \"indicate\" }",
    ]);
    assert!(
        first.iter().any(|s| s.command_v.abs() >= 10.0 - 1e-9),
        "never saturated"
    );
    assert!(
        first
            .iter()
            .rev()
            .take(100)
            .any(|s| s.gain_kr != first[1].gain_kr),
        "gains stuck"
    );
    let (_, samples) = square_9v(&[
        "mcs.adaptation=thesis",
        "mcs.anti_windup=lock",
        "limits.load_kn={ max = 47.5, action = \"indicate\" }",
    ]);
    // Saturated from the first adaptation step (tick 1) to the end, gains frozen.
    assert!(
        samples[1..]
            .iter()
            .all(|s| s.command_v.abs() >= 10.0 - 1e-9)
    );
    assert!(samples[1..].iter().all(|s| s.gain_kr == samples[1].gain_kr));
}

/// `tensile-modes` under MCS completes on all four specimens and gives back
/// the proof stress within 2 %.
#[test]
fn tensile_modes_under_mcs_completes_with_the_proof_stress() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("t.sqlite");
    for s in SPECIMENS {
        let t = run(&db, "tensile-modes", s, "mcs", "esh", &[]);
        assert_eq!(t["status"], "completed", "{s}: {}", t["reason"]);
        let want = t["specimen_definition"]["proof_stress_mpa"]
            .as_f64()
            .unwrap();
        let rp = result(&t, "rp02_mpa");
        assert!(
            (rp / want - 1.0).abs() < 0.02,
            "{s}: Rp0.2 {rp} against {want}"
        );
    }
}

/// Shipped fatigue under MCS, 200 cycles: the stable (half-life) cycle's
/// amplitude is within 3 % of the 4 kN target.
#[test]
fn fatigue_under_mcs_reaches_its_amplitude() {
    let dir = tempfile::tempdir().unwrap();
    let t = run(
        &dir.path().join("f.sqlite"),
        "fatigue",
        "al-d10",
        "mcs",
        "esh",
        &["cycles=200"],
    );
    assert_eq!(t["status"], "completed", "{}", t["reason"]);
    let a = result(&t, "stable_cycle_amplitude_kn");
    assert!((a / 4.0 - 1.0).abs() < 0.03, "stable amplitude {a} kN");
}

/// Warm start: repeating `elastic` on en24t-d7 with `mcs.start = "last"`
/// cuts the first-cycle ISE at least 5x against the zero start, and the
/// record names the test the gains came from and the gains themselves.
#[test]
fn warm_start_from_the_last_test_cuts_the_first_cycle_error() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("s.sqlite");
    // No earlier test: `last` falls back to k0, kr0 (zero) and says so.
    let cold = run(
        &db,
        "elastic",
        "en24t-d7",
        "mcs",
        "esh",
        &["mcs.start=last"],
    );
    assert_eq!(cold["status"], "completed");
    assert!(cold["results"].get("initial_gains_from_test").is_none());
    assert_eq!(result(&cold, "initial_gain_kr"), 0.0);
    // Another material's test is not a source.
    run(&db, "elastic", "al-d10", "mcs", "esh", &[]);
    let warm = run(
        &db,
        "elastic",
        "en24t-d7",
        "mcs",
        "esh",
        &["mcs.start=last"],
    );
    assert_eq!(warm["status"], "completed");
    let from = cold["id"].as_i64().unwrap();
    assert_eq!(result(&warm, "initial_gains_from_test"), from as f64);
    assert_eq!(warm["controller"]["start_from_test"], from);
    assert_eq!(
        result(&warm, "initial_gain_k1"),
        result(&cold, "final_gain_k1")
    );
    assert_eq!(
        result(&warm, "initial_gain_kr"),
        result(&cold, "final_gain_kr")
    );
    let (c, w) = (
        result(&cold, "ise_first_cycle_v2s"),
        result(&warm, "ise_first_cycle_v2s"),
    );
    assert!(w * 5.0 <= c, "first-cycle ISE {w} warm against {c} cold");
}

/// Stated initial gains reach the controller and the record; a wrong
/// number of them is a definition error naming the field.
#[test]
fn stated_initial_gains_are_used_and_checked() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("g.sqlite");
    let t = run(
        &db,
        "elastic",
        "al-d10",
        "mcs",
        "nominal",
        &["mcs.k0=[0.1]", "mcs.kr0=0.5", "cycles=1"],
    );
    assert_eq!(result(&t, "initial_gain_k1"), 0.1);
    assert_eq!(result(&t, "initial_gain_kr"), 0.5);
    let o = bin()
        .args([
            "run",
            "elastic",
            "--specimen",
            "al-d10",
            "--controller",
            "mcs",
            "--set",
            "mcs.k0=[0.1, 0.2]",
            "--db",
        ])
        .arg(&db)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("mcs.k0") && err.contains("1 gain"), "{err}");
}

/// Files written with the old key `scale_counts_per_v` still load, and
/// `show` reports the scaling of a record under either name.
#[test]
fn the_old_scaling_key_is_accepted_and_shown() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("k.sqlite");
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/procedures/elastic.toml"
    ))
    .unwrap()
    .replace(
        "adaptation_scale_per_unit = 50.0",
        "scale_counts_per_v = 204.8",
    );
    let file = dir.path().join("old.toml");
    std::fs::write(&file, text).unwrap();
    let t = run(
        &db,
        file.to_str().unwrap(),
        "al-d10",
        "mcs",
        "nominal",
        &["cycles=1"],
    );
    assert_eq!(t["controller"]["adaptation_scale_per_unit"], 204.8);
    let o = bin().args(["show", "1", "--db"]).arg(&db).output().unwrap();
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(out.contains("adaptation scale 204.8 /loop unit"), "{out}");
}
