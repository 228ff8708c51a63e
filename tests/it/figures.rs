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
