//! Figures: `plot` and `report` write valid PNG, SVG and
//! HTML for a cyclic and a tensile test, with no window, GPU or network.

fn servotest(args: &[&str], db: &std::path::Path) -> std::process::Output {
    crate::common::bin()
        .args(args)
        .arg("--db")
        .arg(db)
        .output()
        .unwrap()
}

#[test]
fn plot_and_report_write_png_svg_and_html() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("f.sqlite");
    let out = dir.path().join("out");
    let o = servotest(
        &[
            "run",
            "elastic",
            "--specimen",
            "al-d7",
            "--controller",
            "mcs",
            "--set",
            "cycles=2",
        ],
        &db,
    );
    assert!(o.status.success());
    let o = servotest(
        &[
            "run",
            "stress-strain",
            "--specimen",
            "al-d10",
            "--controller",
            "pi",
        ],
        &db,
    );
    assert!(o.status.success());
    let o = servotest(&["plot", "1", "--out", out.to_str().unwrap()], &db);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let png = std::fs::read(out.join("test-1-signals.png")).unwrap();
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
    let svg = std::fs::read_to_string(out.join("test-1-signals.svg")).unwrap();
    assert!(svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"));
    for label in [
        "load (kN)",
        "command u (V)",
        "MCS gains",
        "cumulative ISE (V^2 s)",
        "reference model x_m",
    ] {
        assert!(
            svg.contains(label),
            "{label} missing from the signals figure"
        );
    }
    assert!(
        !out.join("test-1-stress-strain.png").exists(),
        "a cyclic elastic test has no Rp0.2 figure"
    );

    let o = servotest(&["report", "2", "--out", out.to_str().unwrap()], &db);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let html = std::fs::read_to_string(out.join("test-2-report.html")).unwrap();
    assert!(html.starts_with("<!DOCTYPE html>") && html.trim_end().ends_with("</html>"));
    for needle in [
        "rp02_mpa",
        "MPa",
        "<svg",
        "stress (MPa)",
        "0.2 % offset line",
        "Configuration",
        "flag_modulus_r_squared",
    ] {
        assert!(html.contains(needle), "{needle} missing from the report");
    }
    assert_eq!(
        html.matches("<svg").count(),
        2,
        "signals and stress-strain figures inlined"
    );
    assert!(
        std::fs::read(out.join("test-2-stress-strain.png"))
            .unwrap()
            .starts_with(b"\x89PNG")
    );
    // A missing test is a clear error.
    let o = servotest(&["plot", "99", "--out", out.to_str().unwrap()], &db);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("no test with id 99"));
}

/// Every figure's summary is the stored result: the cumulative ISE that
/// `plot` and `campaign-plot` draw ends at the stored `ise_v2s` (grip
/// set-up, a limit action, position and strain segments, and per-cycle
/// records included), and the cycles figure's stiffness reference is the
/// stored one. `plot` states both in the figure.
#[test]
fn every_figure_summary_equals_the_stored_result() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("s.sqlite");
    let runs: [(&str, &str, &[&str]); 5] = [
        ("elastic", "al-d10", &["cycles=3"]),
        ("fatigue", "al-d10", &["cycles=30", "setup.grip_close_s=1"]),
        ("tensile-modes", "al-d10", &[]),
        (
            "elastic",
            "al-d10",
            &["cycles=3", "limits.load_kn={ max = 3, action = \"hold\" }"],
        ),
        (
            "fatigue",
            "en24t-d7",
            &["cycles=400", "record.per_cycle_above_ticks=100"],
        ),
    ];
    for (p, s, sets) in runs {
        let o = crate::common::run_command(&db, p, s, "pi", &[], sets)
            .output()
            .unwrap();
        assert!(
            o.status.code().is_some_and(|c| c == 0 || c == 3),
            "{p}: {o:?}"
        );
    }
    let store = servotest::store::Store::open_readonly(&db).unwrap();
    let out = dir.path().join("out");
    for id in 1..=5 {
        let t = store.get_test(id).unwrap().unwrap();
        let (samples, events, cycles) = (
            store.samples(id).unwrap(),
            store.events(id).unwrap(),
            store.cycles(id).unwrap(),
        );
        let rec = servotest::plot::FigureRecord {
            test: &t,
            samples: &samples,
            events: &events,
            cycles: &cycles,
        };
        let stored = |n: &str| t.results.iter().find(|r| r.name == n).map(|r| r.value);
        let ise = stored("ise_v2s").unwrap();
        let drawn = rec.ise_curve().last().unwrap().1;
        if rec.per_tick() {
            assert!(
                (drawn - ise).abs() <= 1e-9 * ise.max(1e-12),
                "test {id} ({}): drawn ISE {drawn} against stored {ise}",
                t.procedure
            );
        } else {
            // Per cycle: the closed cycles' ISE, short of the stored total
            // by at most the part cycle the test ended in.
            let last = cycles.last().unwrap().ise_v2s;
            assert!(
                drawn <= ise * (1.0 + 1e-9) && drawn >= ise - 2.0 * last,
                "test {id}: {drawn} against {ise}"
            );
        }
        if let Some(k) = stored("cycle_stiffness_reference_n_per_mm") {
            assert_eq!(
                rec.cycle_stiffness_reference_n_per_mm(),
                Some(k),
                "test {id}"
            );
        }
        let o = servotest(
            &["plot", &id.to_string(), "--out", out.to_str().unwrap()],
            &db,
        );
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let svg = std::fs::read_to_string(out.join(format!("test-{id}-signals.svg"))).unwrap();
        let said = if rec.per_tick() {
            format!("ISE = {ise:.4} V^2 s (as recorded)")
        } else {
            format!("recorded total {ise:.4} V^2 s")
        };
        assert!(svg.contains(&said), "test {id}: `{said}` missing");
        if !cycles.is_empty() {
            let svg = std::fs::read_to_string(out.join(format!("test-{id}-cycles.svg"))).unwrap();
            let k = stored("cycle_stiffness_reference_n_per_mm").unwrap();
            for label in [
                "peak and valley per cycle",
                "commanded peak",
                &format!("reference {k:.0} N/mm"),
            ] {
                assert!(
                    svg.contains(label),
                    "test {id}: {label} missing from the cycles figure"
                );
            }
        }
    }
}
