//! Simulated validation through the command line: elastic tests
//! under MCS on `esh` measure each specimen's stiffness and modulus, and
//! stress-strain tests under P+I recover each specimen's proof stress.

fn run_json(db: &std::path::Path, args: &[&str]) -> serde_json::Value {
    let o = crate::common::bin()
        .args(args)
        .arg("--db")
        .arg(db)
        .arg("--json")
        .output()
        .unwrap();
    serde_json::from_slice(&o.stdout)
        .unwrap_or_else(|e| panic!("{e}: {}", String::from_utf8_lossy(&o.stderr)))
}

const SPECIMENS: [(&str, f64, f64); 4] = [
    ("al-d10", 47124.0, 72.0),
    ("al-d7", 23091.0, 72.0),
    ("en24t-d10", 137440.0, 210.0),
    ("en24t-d7", 67348.0, 210.0),
];

/// Table 7.1 within 5 %, E within 5 %, and a standard error that says the
/// fit is far tighter than that (steel spans only ~±5 extensometer counts
/// at 4.5 kN: the noise dithers the quantiser and the fit averages ~10^3
/// plateau samples).
#[test]
fn elastic_mcs_tests_measure_stiffness_and_modulus() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("a.sqlite");
    for (name, k_ref, e_ref) in SPECIMENS {
        let v = run_json(
            &db,
            &["run", "elastic", "--specimen", name, "--controller", "mcs"],
        );
        assert_eq!(v["status"], "completed");
        let r = &v["results"];
        let k = r["stiffness_n_per_mm"].as_f64().unwrap();
        let se = r["stiffness_se_n_per_mm"].as_f64().unwrap();
        let e = r["modulus_gpa"].as_f64().unwrap();
        assert!((k / k_ref - 1.0).abs() < 0.05, "{name}: k {k} vs {k_ref}");
        assert!((e / e_ref - 1.0).abs() < 0.05, "{name}: E {e} vs {e_ref}");
        assert!(se > 0.0 && se < 0.01 * k, "{name}: se {se}");
        assert!(r["stiffness_points"].as_f64().unwrap() >= 100.0);
        // The machine sees the specimen through a rigid frame: stroke stiffness is close.
        let km = r["machine_stiffness_n_per_mm"].as_f64().unwrap();
        assert!((km / k_ref - 1.0).abs() < 0.05, "{name}: machine {km}");
        // Per-cycle rows: ISE falls as MCS adapts.
        assert!(
            r["ise_last_cycle_v2s"].as_f64().unwrap() < r["ise_first_cycle_v2s"].as_f64().unwrap()
        );
    }
}

#[test]
fn stress_strain_pi_tests_recover_the_proof_stress() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("a.sqlite");
    for (name, k_ref, e_ref) in SPECIMENS {
        let spec = servotest::specimen::load(
            name,
            std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/specimens")),
        )
        .unwrap()
        .0;
        let v = run_json(
            &db,
            &[
                "run",
                "stress-strain",
                "--specimen",
                name,
                "--controller",
                "pi",
            ],
        );
        assert_eq!(v["status"], "completed", "{}", v["reason"]);
        let r = &v["results"];
        let rp = r["rp02_mpa"].as_f64().unwrap();
        assert!(
            (rp / spec.proof_stress_mpa - 1.0).abs() < 0.03,
            "{name}: Rp0.2 {rp} vs {}",
            spec.proof_stress_mpa
        );
        // The ramp stops at 1 % strain and unloads: it never passes the
        // maximum force, so it reports its highest stress and no Rm.
        let top = r["max_stress_mpa"].as_f64().unwrap();
        assert!(top > rp, "{name}: highest stress {top} <= Rp0.2 {rp}");
        assert!(r["rm_mpa"].is_null(), "{name}: Rm reported: {r}");
        assert_eq!(r["flag_rm_not_reached"].as_f64(), Some(1.0), "{name}");
        let e_iso = r["modulus_gpa"].as_f64().unwrap();
        let e_k = r["modulus_from_stiffness_gpa"].as_f64().unwrap();
        assert!(
            (e_k / e_ref - 1.0).abs() < 0.05,
            "{name}: E from stiffness {e_k}"
        );
        // The Annex G fit is biased low by extensometer noise and says so with its flag.
        assert!(
            e_iso < e_ref * 1.02 && e_iso > e_ref * 0.9,
            "{name}: Annex G E {e_iso}"
        );
        assert_eq!(
            r["flag_modulus_r_squared"].as_f64(),
            Some(1.0),
            "{name}: R^2 flag missing"
        );
        let k = r["stiffness_n_per_mm"].as_f64().unwrap();
        assert!((k / k_ref - 1.0).abs() < 0.05, "{name}: k {k}");
    }
}
