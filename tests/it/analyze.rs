//! `servotest analyze` and `analysis::import`: validation of the tensile
//! analysis against 26 real MatCal 6061-T6 curves and against synthetic
//! Ramberg-Osgood curves, the force-extension path, and the command's errors.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use servotest::analysis::{
    CurveColumns, ForceUnit, LengthUnit, MPA_PER_KSI, StressUnit, read_curve,
};
use servotest::analysis::{TensileOptions, TensileResults, analyze_tensile};

const MATCAL: &str = "tests/data/matcal-6061";

fn manifest() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn bin() -> Command {
    crate::common::bin()
}

fn analyze_cmd(args: &[&str]) -> Output {
    let mut a = vec!["analyze"];
    a.extend_from_slice(args);
    bin().args(&a).output().unwrap()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn json(o: &Output) -> serde_json::Value {
    assert_eq!(o.status.code(), Some(0), "stderr: {}", stderr(o));
    serde_json::from_slice(&o.stdout).unwrap_or_else(|e| {
        panic!(
            "not JSON ({e}): {}\n{}",
            String::from_utf8_lossy(&o.stdout),
            stderr(o)
        )
    })
}

fn num(v: &serde_json::Value, key: &str) -> f64 {
    v["results"][key]
        .as_f64()
        .unwrap_or_else(|| panic!("no number results.{key} in {v}"))
}

/// The ISO 6892-1 Annex A acceptance: within 0.5 % or 2 MPa, whichever is larger.
fn within_iso(got: f64, want: f64) -> bool {
    (got - want).abs() <= (0.005 * want.abs()).max(2.0)
}

// ---------------------------------------------------------------- MatCal

struct Reference {
    curve: String,
    rp02_mpa: f64,
    rm_mpa: f64,
    strain_at_rm: f64,
}

fn matcal_reference() -> Vec<Reference> {
    let mut r = csv::Reader::from_path(manifest().join(MATCAL).join("reference.csv")).unwrap();
    let h = r.headers().unwrap().clone();
    let col = |name: &str| {
        h.iter()
            .position(|c| c == name)
            .unwrap_or_else(|| panic!("no {name} in {h:?}"))
    };
    let (c, rp, rm, erm) = (
        col("curve"),
        col("rp02_ksi_at_E_10000ksi"),
        col("rm_ksi"),
        col("strain_at_rm"),
    );
    r.records()
        .map(|rec| {
            let rec = rec.unwrap();
            let f = |i: usize| rec[i].parse::<f64>().unwrap();
            Reference {
                curve: rec[c].to_string(),
                rp02_mpa: f(rp) * MPA_PER_KSI,
                rm_mpa: f(rm) * MPA_PER_KSI,
                strain_at_rm: f(erm),
            }
        })
        .collect()
}

fn matcal_columns() -> CurveColumns {
    CurveColumns::StressStrain {
        strain: "engineering_strain".into(),
        stress: "engineering_stress".into(),
        stress_unit: StressUnit::Ksi,
    }
}

#[test]
fn matcal_6061_rp02_and_rm_match_the_reference_on_every_curve() {
    let refs = matcal_reference();
    assert_eq!(refs.len(), 26, "reference.csv should list 26 curves");
    let opts = TensileOptions {
        modulus_mpa: Some(10_000.0 * MPA_PER_KSI),
        ..TensileOptions::default()
    };
    let mut failures = Vec::new();
    for r in &refs {
        let path = manifest().join(MATCAL).join(&r.curve);
        let curve = read_curve(&path, &matcal_columns(), None)
            .unwrap_or_else(|e| panic!("{}: {e}", r.curve));
        assert_eq!(
            (curve.header_line, curve.first_data_line),
            (2, 3),
            "{}",
            r.curve
        );
        // Every real curve is in loading order (the check `analyze` makes).
        servotest::analysis::check_loading_order(&curve.strain)
            .unwrap_or_else(|e| panic!("{}: {e}", r.curve));
        let t = analyze_tensile(&curve.strain, &curve.stress_mpa, &opts)
            .unwrap_or_else(|e| panic!("{}: {e}", r.curve));
        let rp = t.rp_mpa.unwrap_or(f64::NAN);
        if !within_iso(rp, r.rp02_mpa) {
            failures.push(format!(
                "{}: Rp0.2 {rp:.3} MPa, reference {:.3} MPa",
                r.curve, r.rp02_mpa
            ));
        }
        if !within_iso(t.rm_mpa, r.rm_mpa) {
            failures.push(format!(
                "{}: Rm {:.3} MPa, reference {:.3} MPa",
                r.curve, t.rm_mpa, r.rm_mpa
            ));
        }
        if (t.strain_at_rm - r.strain_at_rm).abs() > 1e-5 {
            failures.push(format!(
                "{}: strain at Rm {:.6}, reference {:.6}",
                r.curve, t.strain_at_rm, r.strain_at_rm
            ));
        }
    }
    assert!(
        failures.is_empty(),
        "{} disagreements with the MatCal reference:\n{}",
        failures.len(),
        failures.join("\n")
    );
}

#[test]
fn matcal_curves_through_the_binary() {
    let refs = matcal_reference();
    for name in [
        "curves/cleaned_CA-LT-01.csv",
        "curves/cleaned_NM-RD-02.csv",
        "curves/cleaned_NM-ST-07.csv",
    ] {
        let r = refs.iter().find(|r| r.curve == name).unwrap();
        let file = format!("{MATCAL}/{name}");
        let o = analyze_cmd(&[
            &file,
            "--strain",
            "engineering_strain",
            "--stress",
            "engineering_stress",
            "--stress-unit",
            "ksi",
            "--modulus-gpa",
            "68.94757",
            "--json",
        ]);
        let v = json(&o);
        assert_eq!(v["file"], file.as_str());
        let lines = std::fs::read_to_string(manifest().join(&file))
            .unwrap()
            .lines()
            .count();
        assert_eq!(v["points"].as_u64(), Some(lines as u64 - 2), "{name}");
        let (rp, rm) = (num(&v, "rp02_mpa"), num(&v, "rm_mpa"));
        assert!(
            within_iso(rp, r.rp02_mpa),
            "{name}: Rp0.2 {rp} MPa, reference {} MPa",
            r.rp02_mpa
        );
        assert!(
            within_iso(rm, r.rm_mpa),
            "{name}: Rm {rm} MPa, reference {} MPa",
            r.rm_mpa
        );
        assert!(
            (num(&v, "strain_at_rm") - r.strain_at_rm).abs() < 1e-5,
            "{name}: {v}"
        );
        assert!(
            (num(&v, "offset_line_modulus_gpa") - 68.94757).abs() < 1e-9,
            "{name}: {v}"
        );
        // The fitted modulus is reported alongside the supplied one.
        let e = num(&v, "modulus_gpa");
        assert!((55.0..90.0).contains(&e), "{name}: modulus_gpa {e}");
        assert!(
            num(&v, "points_in_fit") >= 3.0 && num(&v, "r_squared") > 0.9,
            "{name}: {v}"
        );
        assert_eq!(v["units"]["rp02_mpa"], "MPa");
        assert_eq!(v["units"]["modulus_gpa"], "GPa");
        assert!(v["flags"].is_array(), "{v}");
    }
}

// ------------------------------------------------------ Ramberg-Osgood

/// Strain of the Ramberg-Osgood curve eps = sigma/E + 0.002 (sigma/sigma02)^n.
fn ro_strain(sigma: f64, e_mpa: f64, s02: f64, n: f64) -> f64 {
    sigma / e_mpa + 0.002 * (sigma / s02).powf(n)
}

/// What the ISO construction gives on the continuous, noise-free curve
/// sampled uniformly in stress, computed independently of the library in
/// closed form: the least-squares line of stress on strain over
/// [0.1 Rp, 0.4 Rp] (moments of a uniform distribution), its offset line
/// with the intercept, the crossing by bisection, iterated on Rp.
/// Returns (E MPa, Rp MPa).
fn ro_iso_reference(e_mpa: f64, s02: f64, n: f64) -> (f64, f64) {
    // Normalised stress x = sigma / s02: eps = p x + c x^n.
    let (p, c) = (s02 / e_mpa, 0.002);
    let eps = |x: f64| p * x + c * x.powf(n);
    let mut rp: f64 = 1.0;
    let mut slope = 0.0;
    for _ in 0..30 {
        let (a, b) = (0.1 * rp, 0.4 * rp);
        let m = |k: f64| (b.powf(k + 1.0) - a.powf(k + 1.0)) / ((k + 1.0) * (b - a));
        let var_x = m(2.0) - m(1.0) * m(1.0);
        let cov_x_xn = m(n + 1.0) - m(1.0) * m(n);
        let var_xn = m(2.0 * n) - m(n) * m(n);
        let cov = p * var_x + c * cov_x_xn;
        let var = p * p * var_x + 2.0 * p * c * cov_x_xn + c * c * var_xn;
        slope = cov / var;
        let intercept = m(1.0) - slope * (p * m(1.0) + c * m(n));
        let h = |x: f64| x - (slope * (eps(x) - 0.002) + intercept);
        let mut lo = 0.0;
        let mut hi = (1..=1300)
            .map(|i| i as f64 * 1e-3)
            .find(|&x| h(x) <= 0.0)
            .expect("the offset line crosses the curve");
        while hi - lo > 1e-13 {
            let mid = 0.5 * (lo + hi);
            if h(mid) > 0.0 { lo = mid } else { hi = mid }
        }
        rp = 0.5 * (lo + hi);
    }
    (slope * s02, rp * s02)
}

#[test]
fn ramberg_osgood_grid_fitted_modulus_and_rp02() {
    let mut checked = 0;
    let mut failures = Vec::new();
    for (ie, &e_gpa) in [45.0, 72.0, 110.0, 210.0].iter().enumerate() {
        for (is, &s02) in [100.0, 150.0, 320.0, 700.0].iter().enumerate() {
            for (i_n, &n) in [5.0, 10.0, 25.0].iter().enumerate() {
                let e_mpa = e_gpa * 1e3;
                let (e_iso, rp_iso) = ro_iso_reference(e_mpa, s02, n);
                for &points in &[300usize, 2000] {
                    for noisy in [false, true] {
                        // Uniform in stress from 0 to 1.3 sigma02; the noise is
                        // on the measured stress only.
                        let seed = (((ie * 4 + is) * 3 + i_n) * 2 + points / 2000) as u64;
                        let mut rng = ChaCha8Rng::seed_from_u64(seed);
                        let noise = Normal::new(0.0, 5e-4 * s02).unwrap();
                        let (mut strain, mut stress) =
                            (Vec::with_capacity(points), Vec::with_capacity(points));
                        for i in 0..points {
                            let s = 1.3 * s02 * i as f64 / (points - 1) as f64;
                            strain.push(ro_strain(s, e_mpa, s02, n));
                            stress.push(if noisy { s + noise.sample(&mut rng) } else { s });
                        }
                        let case = format!(
                            "E = {e_gpa} GPa, sigma02 = {s02} MPa, n = {n}, {points} points, noise {noisy}"
                        );
                        let t = match analyze_tensile(&strain, &stress, &TensileOptions::default())
                        {
                            Ok(t) => t,
                            Err(e) => {
                                failures.push(format!("{case}: {e}"));
                                continue;
                            }
                        };
                        let (Some(fit), Some(rp)) = (t.fit, t.rp_mpa) else {
                            failures.push(format!("{case}: no fit or no Rp: {t:?}"));
                            continue;
                        };
                        let e_fit = fit.slope_mpa;
                        // Against the exact ISO construction on the continuous curve.
                        if (e_fit / e_iso - 1.0).abs() > 0.005 {
                            failures.push(format!(
                                "{case}: E {e_fit:.1} MPa vs ISO-window reference {e_iso:.1} MPa"
                            ));
                        }
                        if (rp / rp_iso - 1.0).abs() > 0.005 {
                            failures.push(format!("{case}: Rp0.2 {rp:.3} MPa vs ISO-construction reference {rp_iso:.3} MPa"));
                        }
                        // Against the model's own E and sigma02 (= Rp0.2 exactly)
                        // where the curve is linear over the modulus window. With
                        // n = 5 it is not: the tangent modulus at 0.4 sigma02 is
                        // down by 5 (0.002 E / sigma02) 0.4^4, 1.7 % to 54 % on
                        // this grid, and the fitted (toe-compensated) line puts
                        // Rp0.2 0.48 % above sigma02 even without noise; the
                        // reference above covers those cases.
                        if n >= 10.0 {
                            if (e_fit / e_mpa - 1.0).abs() > 0.015 {
                                failures
                                    .push(format!("{case}: E {e_fit:.1} MPa, model {e_mpa} MPa"));
                            }
                            if !within_iso(rp, s02) {
                                failures.push(format!(
                                    "{case}: Rp0.2 {rp:.3} MPa, model sigma02 {s02} MPa"
                                ));
                            }
                        }
                        checked += 1;
                    }
                }
            }
        }
    }
    assert!(
        failures.is_empty(),
        "{} failures:\n{}",
        failures.len(),
        failures.join("\n")
    );
    assert_eq!(checked, 4 * 4 * 3 * 2 * 2);
}

#[test]
fn ramberg_osgood_reference_is_sigma02_when_the_window_is_linear() {
    // The independent reference itself: E and sigma02 back for n = 25.
    let (e, rp) = ro_iso_reference(72_000.0, 320.0, 25.0);
    assert!(
        (e / 72_000.0 - 1.0).abs() < 1e-6 && (rp / 320.0 - 1.0).abs() < 1e-6,
        "{e} {rp}"
    );
    // And the known bias of the construction for n = 5.
    let (e, rp) = ro_iso_reference(210_000.0, 100.0, 5.0);
    assert!(e < 0.9 * 210_000.0 && rp > 100.4 && rp < 100.6, "{e} {rp}");
}

// ------------------------------------------------------ force-extension

/// A Ramberg-Osgood bar (E = 70 GPa, sigma02 = 300 MPa, n = 15, D = 10 mm,
/// L = 25 mm) written as time, extension, force with a two-line preamble.
fn write_force_extension(path: &Path, force_unit: ForceUnit, extension_unit: LengthUnit) {
    let area = std::f64::consts::PI * 10.0 * 10.0 / 4.0;
    let f_scale = match force_unit {
        ForceUnit::N => 1.0,
        ForceUnit::Kn => 1e-3,
    };
    let x_scale = match extension_unit {
        LengthUnit::Mm => 1.0,
        LengthUnit::M => 1e-3,
    };
    let mut text = String::from(
        "Test report: synthetic bar, D = 10 mm, L0 = 25 mm\nOperator,nobody,2024-05-01\n",
    );
    text.push_str("Time (s),Extension,Force\n");
    for i in 0..1000 {
        let s = 1.25 * 300.0 * i as f64 / 999.0;
        let eps = ro_strain(s, 70_000.0, 300.0, 15.0);
        text.push_str(&format!(
            "{},{:e},{:e}\n",
            i as f64 * 0.1,
            eps * 25.0 * x_scale,
            s * area * f_scale
        ));
    }
    std::fs::write(path, text).unwrap();
}

fn check_e_and_rp(what: &str, e_gpa: f64, rp: f64) {
    assert!(
        (e_gpa / 70.0 - 1.0).abs() < 0.01,
        "{what}: E {e_gpa} GPa, want 70"
    );
    assert!(
        (rp / 300.0 - 1.0).abs() < 0.005,
        "{what}: Rp0.2 {rp} MPa, want 300"
    );
}

#[test]
fn force_extension_curve_gives_e_and_rp02_back() {
    let dir = tempfile::tempdir().unwrap();
    let kn = dir.path().join("kn.csv");
    write_force_extension(&kn, ForceUnit::Kn, LengthUnit::Mm);
    let cols = CurveColumns::ForceExtension {
        force: "force".into(),
        extension: "Extension".into(),
        force_unit: ForceUnit::Kn,
        extension_unit: LengthUnit::Mm,
        diameter_mm: 10.0,
        gauge_length_mm: 25.0,
    };
    let c = read_curve(&kn, &cols, None).unwrap();
    assert_eq!(
        (c.header_line, c.first_data_line, c.strain.len()),
        (3, 4, 1000)
    );
    let t: TensileResults =
        analyze_tensile(&c.strain, &c.stress_mpa, &TensileOptions::default()).unwrap();
    check_e_and_rp("library", t.fit.unwrap().slope_mpa / 1e3, t.rp_mpa.unwrap());
    assert!((t.rm_mpa - 375.0).abs() < 1e-6, "{}", t.rm_mpa);

    let kn = kn.to_string_lossy().into_owned();
    let args = [
        "--force",
        "Force",
        "--extension",
        "Extension",
        "--diameter-mm",
        "10",
        "--gauge-length-mm",
        "25",
        "--json",
    ];
    let mut a = vec![kn.as_str()];
    a.extend_from_slice(&args);
    let v = json(&analyze_cmd(&a));
    assert_eq!(
        (v["points"].as_u64(), v["header_line"].as_u64()),
        (Some(1000), Some(3))
    );
    check_e_and_rp("cli kN/mm", num(&v, "modulus_gpa"), num(&v, "rp02_mpa"));

    // The same curve in N and m, with the header given by --skip-rows.
    let nm = dir.path().join("n-m.csv");
    write_force_extension(&nm, ForceUnit::N, LengthUnit::M);
    let nm = nm.to_string_lossy().into_owned();
    let mut a = vec![nm.as_str()];
    a.extend_from_slice(&args);
    a.extend_from_slice(&[
        "--force-unit",
        "n",
        "--extension-unit",
        "m",
        "--skip-rows",
        "2",
    ]);
    let v = json(&analyze_cmd(&a));
    check_e_and_rp("cli N/m", num(&v, "modulus_gpa"), num(&v, "rp02_mpa"));
    // The curve ends while the stress still rises: its highest stress is
    // no Rm (ISO 6892-1 3.10: Fm is the maximum force of the test).
    assert!((num(&v, "max_stress_mpa") - 375.0).abs() < 1e-6, "{v}");
    assert!(v["results"]["rm_mpa"].is_null(), "{v}");
    assert_eq!(num(&v, "flag_rm_not_reached"), 1.0);

    // The human table.
    let o = analyze_cmd(&[
        &nm,
        "--force",
        "Force",
        "--extension",
        "Extension",
        "--diameter-mm",
        "10",
        "--gauge-length-mm",
        "25",
        "--force-unit",
        "n",
        "--extension-unit",
        "m",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(
        out.contains("1000 points")
            && out.contains("rp02_mpa")
            && out.contains("modulus_gpa")
            && out.contains("flags"),
        "{out}"
    );
}

// ------------------------------------------------------------ errors

fn fixture(dir: &tempfile::TempDir, name: &str, text: &str) -> String {
    let p: PathBuf = dir.path().join(name);
    std::fs::write(&p, text).unwrap();
    p.to_string_lossy().into_owned()
}

/// `analyze FILE --strain strain --stress stress EXTRA...`, expecting exit `code`.
fn fails(file: &str, extra: &[&str], code: i32) -> String {
    let mut a = vec![file, "--strain", "strain", "--stress", "stress"];
    a.extend_from_slice(extra);
    let o = analyze_cmd(&a);
    assert_eq!(
        o.status.code(),
        Some(code),
        "analyze {a:?}: stdout {} stderr {}",
        String::from_utf8_lossy(&o.stdout),
        stderr(&o)
    );
    assert!(
        o.stdout.is_empty(),
        "{}",
        String::from_utf8_lossy(&o.stdout)
    );
    stderr(&o)
}

fn linear_rows(n: usize, e_mpa: f64) -> String {
    (0..n)
        .map(|i| format!("{},{}\n", i as f64 * 1e-5, e_mpa * i as f64 * 1e-5))
        .collect()
}

#[test]
fn missing_column_lists_the_columns_there_are() {
    let dir = tempfile::tempdir().unwrap();
    let f = fixture(
        &dir,
        "m.csv",
        &format!("# exported\nStrain,Load (kN),time\n{}", "0,0,0\n0.1,1,1\n"),
    );
    let e = fails(&f, &[], 1);
    assert!(e.contains("m.csv:2") && e.contains("`stress`"), "{e}");
    assert!(e.contains("`Strain`, `Load (kN)`, `time`"), "{e}");
    // No line holds any of the columns.
    let f = fixture(&dir, "n.csv", "a,b\n0,1\n");
    let e = fails(&f, &[], 1);
    assert!(
        e.contains("no header") && e.contains("`strain`, `stress`") && e.contains("`a`, `b`"),
        "{e}"
    );
}

#[test]
fn header_without_data_is_an_error() {
    let dir = tempfile::tempdir().unwrap();
    let f = fixture(
        &dir,
        "e.csv",
        "{'temperature':533.07, 'direction':'R11' }\nstrain,stress\n",
    );
    let e = fails(&f, &[], 1);
    assert!(
        e.contains("e.csv") && e.contains("no data rows") && e.contains("line 2"),
        "{e}"
    );
}

#[test]
fn nan_and_non_numeric_cells_give_the_line() {
    let dir = tempfile::tempdir().unwrap();
    let f = fixture(
        &dir,
        "nan.csv",
        "strain,stress\n0,0\n1e-5,0.7\nNaN,1.4\n3e-5,2.1\n",
    );
    let e = fails(&f, &[], 1);
    assert!(
        e.contains("nan.csv:4:") && e.contains("`strain`") && e.contains("`NaN`"),
        "{e}"
    );
    let f = fixture(
        &dir,
        "txt.csv",
        "strain,stress\n0,0\n1e-5,0.7\n2e-5,1.4\n3e-5,2.1 MPa\n",
    );
    let e = fails(&f, &[], 1);
    assert!(
        e.contains("txt.csv:5:")
            && e.contains("`stress`")
            && e.contains("`2.1 MPa` is not a number"),
        "{e}"
    );
    let f = fixture(&dir, "empty.csv", "strain,stress\n0,0\n1e-5,\n");
    let e = fails(&f, &[], 1);
    assert!(
        e.contains("empty.csv:3:") && e.contains("empty cell"),
        "{e}"
    );
}

#[test]
fn too_few_points_in_the_elastic_window() {
    let dir = tempfile::tempdir().unwrap();
    // Rm = 650 MPa; no point between 65 and 260 MPa.
    let f = fixture(
        &dir,
        "few.csv",
        "strain,stress\n0,0\n0.01,500\n0.02,600\n0.03,650\n",
    );
    let e = fails(&f, &[], 1);
    assert!(
        e.contains("few.csv")
            && e.contains("too few to fit the modulus")
            && e.contains("only 0 points"),
        "{e}"
    );
}

#[test]
fn a_curve_that_never_crosses_the_offset_line() {
    let dir = tempfile::tempdir().unwrap();
    let f = fixture(
        &dir,
        "lin.csv",
        &format!("strain,stress\n{}", linear_rows(200, 70_000.0)),
    );
    let e = fails(&f, &[], 1);
    assert!(
        e.contains("lin.csv")
            && e.contains("never crosses the 0.2 % offset line")
            && e.contains("70.000 GPa, fitted"),
        "{e}"
    );
    let e = fails(&f, &["--offset-pct", "0.05", "--modulus-gpa", "70"], 1);
    assert!(
        e.contains("never crosses the 0.05 % offset line") && e.contains("supplied"),
        "{e}"
    );
}

#[test]
fn bad_argument_combinations_are_usage_errors() {
    let dir = tempfile::tempdir().unwrap();
    let f = fixture(&dir, "ok.csv", "strain,stress\n0,0\n");
    for args in [
        vec![f.as_str()],
        vec![f.as_str(), "--strain", "strain"],
        vec![f.as_str(), "--stress", "stress"],
        vec![
            f.as_str(),
            "--strain",
            "strain",
            "--stress",
            "stress",
            "--force",
            "F",
        ],
        vec![
            f.as_str(),
            "--strain",
            "strain",
            "--stress",
            "stress",
            "--diameter-mm",
            "10",
        ],
        // (--force without --gauge-length-mm is no longer a usage error:
        // the export's metadata may give it; tests/it/exports.rs.)
        vec![
            f.as_str(),
            "--force",
            "F",
            "--extension",
            "x",
            "--diameter-mm",
            "10",
            "--width-mm",
            "12",
            "--thickness-mm",
            "2",
        ],
        vec![
            f.as_str(),
            "--force",
            "F",
            "--extension",
            "x",
            "--diameter-mm",
            "10",
            "--gauge-length-mm",
            "25",
            "--stress-unit",
            "ksi",
        ],
        vec![
            f.as_str(),
            "--force",
            "F",
            "--extension",
            "x",
            "--diameter-mm",
            "0",
            "--gauge-length-mm",
            "25",
        ],
        vec![
            f.as_str(),
            "--strain",
            "strain",
            "--stress",
            "stress",
            "--stress-unit",
            "psi",
        ],
        vec![
            f.as_str(),
            "--strain",
            "strain",
            "--stress",
            "stress",
            "--modulus-gpa",
            "-70",
        ],
        vec![
            f.as_str(),
            "--strain",
            "strain",
            "--stress",
            "stress",
            "--offset-pct",
            "0",
        ],
    ] {
        let o = analyze_cmd(&args);
        let e = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "analyze {args:?}: {e}");
        assert!(
            e.contains("error:") && (e.contains("Usage:") || e.contains("invalid value")),
            "analyze {args:?}: {e}"
        );
    }
}

/// Rows out of loading order (issue 22 item 10): shuffled rows gave a wrong
/// Rp0.2 with exit 0, descending rows "only 0 points". Both are refused
/// with exit 2 and the reason; the same rows in order still analyse.
#[test]
fn rows_out_of_loading_order_are_refused_with_the_reason() {
    let refs = matcal_reference();
    let src = manifest().join(MATCAL).join(&refs[0].curve);
    let text = std::fs::read_to_string(&src).unwrap();
    let mut lines: Vec<&str> = text.lines().collect();
    let head: Vec<&str> = lines.drain(..2).collect();
    let n = lines.len();
    let step = (1..n)
        .find(|s| !n.is_multiple_of(*s) && s * 10 > n && gcd(*s, n) == 1)
        .unwrap();
    let shuffled: Vec<&str> = (0..n).map(|i| lines[i * step % n]).collect();
    let mut reversed = lines.clone();
    reversed.reverse();
    let dir = tempfile::tempdir().unwrap();
    for (name, rows, says) in [
        ("shuffled", &shuffled, "shuffled"),
        ("reversed", &reversed, "reversed"),
    ] {
        let p = dir.path().join(format!("{name}.csv"));
        std::fs::write(&p, format!("{}\n{}\n", head.join("\n"), rows.join("\n"))).unwrap();
        let o = analyze_cmd(&[
            p.to_str().unwrap(),
            "--strain",
            "engineering_strain",
            "--stress",
            "engineering_stress",
            "--stress-unit",
            "ksi",
        ]);
        assert_eq!(o.status.code(), Some(2), "{name}: {}", stderr(&o));
        let e = stderr(&o);
        assert!(
            e.contains("not in loading order") && e.contains(says),
            "{name}: {e}"
        );
        assert!(e.contains(&format!("{name}.csv")), "names the file: {e}");
    }
}

fn gcd(a: usize, b: usize) -> usize {
    if b == 0 { a } else { gcd(b, a % b) }
}
