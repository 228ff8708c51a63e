//! The chapter-7 campaign through the binary: 16 tests with finite
//! ISE, 8 MCS/P+I pairs, and the same numbers at any `--jobs`.

fn campaign_json(db: &std::path::Path, jobs: &str) -> Vec<serde_json::Value> {
    let o = crate::common::bin()
        .args(["campaign", "campaign-ch7", "--json", "--jobs", jobs, "--db"])
        .arg(db)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    serde_json::from_slice::<serde_json::Value>(&o.stdout)
        .unwrap()
        .as_array()
        .unwrap()
        .clone()
}

#[test]
fn ch7_campaign_gives_16_tests_8_pairs_and_the_same_numbers_at_any_jobs() {
    let dir = tempfile::tempdir().unwrap();
    let one = campaign_json(&dir.path().join("one.sqlite"), "1");
    let two = campaign_json(&dir.path().join("two.sqlite"), "2");
    let tests = |rows: &[serde_json::Value]| {
        rows.iter()
            .filter(|r| r["row"] == "test")
            .cloned()
            .collect::<Vec<_>>()
    };
    let (t1, t2) = (tests(&one), tests(&two));
    assert_eq!(t1.len(), 16);
    for t in &t1 {
        for k in ["id", "specimen", "procedure", "controller", "status"] {
            assert!(!t[k].is_null(), "{k} missing: {t}");
        }
        assert!(t["ise_v2s"].as_f64().is_some_and(f64::is_finite), "{t}");
        assert!(
            ["completed", "fractured", "limit"].contains(&t["status"].as_str().unwrap()),
            "{t}"
        );
    }
    let pairs: Vec<_> = one.iter().filter(|r| r["row"] == "pair").collect();
    assert_eq!(pairs.len(), 8);
    for p in &pairs {
        let r = p["ratio_mcs_over_pi"].as_f64().unwrap();
        let want = p["ise_mcs_v2s"].as_f64().unwrap() / p["ise_pi_v2s"].as_f64().unwrap();
        assert!((r - want).abs() <= 1e-12 * want.abs());
    }
    let summary = one.iter().find(|r| r["row"] == "summary").unwrap();
    assert_eq!(summary["pairs"], 8);
    let logs: f64 = pairs
        .iter()
        .map(|p| p["ratio_mcs_over_pi"].as_f64().unwrap().ln())
        .sum();
    let gm = (logs / 8.0).exp();
    assert!((summary["geometric_mean_ratio"].as_f64().unwrap() - gm).abs() < 1e-12 * gm);
    // Same campaign, different job count: identical results test by test
    // (database ids may differ with the order the workers finished in).
    for (a, b) in t1.iter().zip(&t2) {
        let (mut a, mut b) = (a.clone(), b.clone());
        for v in [&mut a, &mut b] {
            v.as_object_mut().unwrap().remove("id");
        }
        assert_eq!(a, b);
    }
}

/// `campaign-plot` draws one PNG and one SVG per set from the newest run,
/// and says clearly when there is no run yet.
#[test]
fn campaign_plot_draws_the_ise_figures() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("p.sqlite");
    let out = dir.path().join("figs");
    let o = crate::common::bin()
        .args(["campaign", "campaign-ch6", "--db"])
        .arg(&db)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let o = crate::common::bin()
        .args(["campaign-plot", "campaign-ch6", "--db"])
        .arg(&db)
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for set in ["ch6-step", "ch6-sine"] {
        let png = std::fs::read(out.join(format!("ch6-{set}-ise.png"))).unwrap();
        assert_eq!(&png[1..4], b"PNG");
        assert!(png.len() > 10_000, "{set}: PNG of {} bytes", png.len());
        let svg = std::fs::read_to_string(out.join(format!("ch6-{set}-ise.svg"))).unwrap();
        assert!(
            svg.contains("MCS") && svg.contains("P+I") && svg.contains("ISE (V^2 s)"),
            "{set}"
        );
    }
    let o = crate::common::bin()
        .args(["campaign-plot", "campaign-ch7", "--db"])
        .arg(&db)
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("no run of campaign `ch7`"));
}
