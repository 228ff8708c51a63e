//! Instrument exports through `servotest analyze`: files in the Bluehill
//! layout (metadata block, blank row, header, units row) written from a
//! known curve, in `,` and in `;`/decimal-comma form, round and
//! rectangular, analysed from stress-strain and from force-extension
//! columns with the units and the cross-section taken from the file. E,
//! Rp0.2 and Rm must come within the ISO 6892-1 Annex A limits.

use std::path::Path;
use std::process::Output;

/// Young's modulus of the known curve, MPa.
const E_MPA: f64 = 200_000.0;
/// Initial yield stress, MPa.
const SIGMA_Y_MPA: f64 = 300.0;
/// Voce hardening: saturation increment Q, MPa, and plastic strain scale.
const Q_MPA: f64 = 150.0;
const EPS_Q: f64 = 0.02;
/// Plastic strain at maximum force (necking starts), then the force falls.
const EPS_P_AT_RM: f64 = 0.15;

/// Stress of the known curve at plastic strain `p` (hardening part).
fn voce(p: f64) -> f64 {
    SIGMA_Y_MPA + Q_MPA * (1.0 - (-p / EPS_Q).exp())
}

/// The true Rp0.2 (stress at 0.2 % plastic strain) and Rm of the curve.
fn truth() -> (f64, f64) {
    (voce(0.002), voce(EPS_P_AT_RM))
}

/// The known curve as (strain, stress MPa): elastic to 300 MPa, Voce
/// hardening to the maximum, then a fall of 20 % while the plastic
/// strain grows (necking).
fn curve() -> Vec<(f64, f64)> {
    let mut v = Vec::new();
    for i in 0..=300 {
        let s = SIGMA_Y_MPA * i as f64 / 300.0;
        v.push((s / E_MPA, s));
    }
    for i in 1..=1500 {
        let p = EPS_P_AT_RM * i as f64 / 1500.0;
        let s = voce(p);
        v.push((s / E_MPA + p, s));
    }
    let rm = voce(EPS_P_AT_RM);
    for i in 1..=100 {
        let p = EPS_P_AT_RM + 0.03 * i as f64 / 100.0;
        let s = rm * (1.0 - 0.2 * i as f64 / 100.0);
        v.push((s / E_MPA + p, s));
    }
    v
}

/// How the export is written.
struct Layout {
    /// `,` or `;` (then with decimal commas).
    sep: char,
    /// Metadata rows (`key`, `value`, `unit`).
    metadata: Vec<(&'static str, f64, &'static str)>,
    /// Cross-section, mm^2, for the load column.
    area_mm2: f64,
    /// Gauge length, mm, for the extension column.
    gauge_mm: f64,
    /// Strain in percent rather than mm/mm.
    strain_pct: bool,
    /// Load in kN rather than N.
    load_kn: bool,
}

fn number(x: f64, sep: char) -> String {
    let s = format!("{x:.9e}");
    if sep == ';' { s.replace('.', ",") } else { s }
}

fn write_export(path: &Path, l: &Layout) {
    let sep = l.sep;
    let row = |cells: &[String]| cells.join(&sep.to_string()) + "\n";
    let mut text = row(&["Results Table 1".into(), String::new(), String::new()]);
    for (k, v, u) in &l.metadata {
        text += &row(&[
            format!("Specimen properties : {k}"),
            number(*v, sep),
            u.to_string(),
            String::new(),
        ]);
    }
    text += &row(&vec![String::new(); 5]);
    text += &row(&[
        "Time".into(),
        "Extension".into(),
        "Load".into(),
        "Tensile strain (Strain 1)".into(),
        "Tensile stress".into(),
    ]);
    let (su, lu) = (
        if l.strain_pct { "(%)" } else { "(mm/mm)" },
        if l.load_kn { "(kN)" } else { "(N)" },
    );
    text += &row(&[
        "(s)".into(),
        "(mm)".into(),
        lu.into(),
        su.into(),
        "(MPa)".into(),
    ]);
    for (i, (e, s)) in curve().into_iter().enumerate() {
        let f_n = s * l.area_mm2;
        text += &row(&[
            number(i as f64 * 0.1, sep),
            number(e * l.gauge_mm, sep),
            number(if l.load_kn { f_n / 1e3 } else { f_n }, sep),
            number(if l.strain_pct { e * 100.0 } else { e }, sep),
            number(s, sep),
        ]);
    }
    std::fs::write(path, text).unwrap();
}

fn analyze(file: &Path, args: &[&str]) -> Output {
    let mut a = vec!["analyze".to_string(), file.to_string_lossy().into_owned()];
    a.extend(args.iter().map(|s| s.to_string()));
    crate::common::bin().args(&a).output().unwrap()
}

fn json(o: &Output) -> serde_json::Value {
    assert_eq!(
        o.status.code(),
        Some(0),
        "stderr: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    serde_json::from_slice(&o.stdout).unwrap()
}

/// ISO 6892-1 Annex A: within 0.5 % or 2 MPa, whichever is larger.
fn within_iso(got: f64, want: f64) -> bool {
    (got - want).abs() <= (0.005 * want.abs()).max(2.0)
}

fn check(what: &str, v: &serde_json::Value) {
    let r = &v["results"];
    let (rp, rm) = truth();
    let e_gpa = r["modulus_gpa"].as_f64().unwrap();
    assert!((e_gpa / 200.0 - 1.0).abs() < 0.01, "{what}: E {e_gpa} GPa");
    let got_rp = r["rp02_mpa"].as_f64().unwrap();
    assert!(within_iso(got_rp, rp), "{what}: Rp0.2 {got_rp}, true {rp}");
    let got_rm = r["rm_mpa"].as_f64().unwrap();
    assert!(within_iso(got_rm, rm), "{what}: Rm {got_rm}, true {rm}");
}

const SS: [&str; 5] = [
    "--strain",
    "Tensile strain (Strain 1)",
    "--stress",
    "Tensile stress",
    "--json",
];
const FE: [&str; 5] = ["--force", "Load", "--extension", "Extension", "--json"];

#[test]
fn bluehill_round_bar_with_units_from_the_units_row() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("round.csv");
    let area = std::f64::consts::PI * 10.0 * 10.0 / 4.0;
    write_export(
        &p,
        &Layout {
            sep: ',',
            metadata: vec![("Diameter", 10.0, "mm"), ("Gauge length", 50.0, "mm")],
            area_mm2: area,
            gauge_mm: 50.0,
            strain_pct: false,
            load_kn: false,
        },
    );
    let v = json(&analyze(&p, &SS));
    check("round, stress-strain", &v);
    assert_eq!(v["header_line"], 5);
    assert_eq!(v["read"]["units_line"], 6);
    assert_eq!(v["read"]["columns"][0]["unit"], "mm/mm");
    assert_eq!(v["read"]["columns"][1]["source"], "units row, line 6");
    assert_eq!(v["read"]["metadata_section"]["geometry"], "round");
    // Force and extension: S0 and the gauge length from the metadata, N from the units row.
    let v = json(&analyze(&p, &FE));
    check("round, force-extension", &v);
    assert_eq!(v["read"]["columns"][1]["unit"], "N");
    assert_eq!(v["read"]["section"]["source"], "metadata, line 2");
    assert_eq!(v["read"]["gauge_length_source"], "metadata, line 3");
    // The table says which units it used.
    let o = analyze(&p, &FE[..4]);
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(
        out.contains("force `Load` in N (units row, line 6)")
            && out.contains("cross-section: round, diameter_mm = 10"),
        "{out}"
    );
}

#[test]
fn european_rectangular_export_with_semicolons_and_decimal_commas() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("flat.csv");
    write_export(
        &p,
        &Layout {
            sep: ';',
            metadata: vec![
                ("Width", 12.5, "mm"),
                ("Thickness", 2.0, "mm"),
                ("Gauge length", 50.0, "mm"),
            ],
            area_mm2: 25.0,
            gauge_mm: 50.0,
            strain_pct: true,
            load_kn: true,
        },
    );
    let v = json(&analyze(&p, &SS));
    check("flat, stress-strain in %", &v);
    assert_eq!(v["read"]["delimiter"], ";");
    assert_eq!(v["read"]["decimal_comma"], true);
    assert_eq!(v["read"]["columns"][0]["unit"], "%");
    let v = json(&analyze(&p, &FE));
    check("flat, force-extension, area from the metadata", &v);
    assert_eq!(v["read"]["section"]["geometry"], "rectangular");
    assert_eq!(v["read"]["section"]["area_mm2"], 25.0);
    assert_eq!(v["read"]["columns"][1]["unit"], "kN");
    // The wrong area given by option: the stresses scale, Rm is off.
    let mut a = FE.to_vec();
    a.extend(["--area-mm2", "50"]);
    let v = json(&analyze(&p, &a));
    let rm = v["results"]["rm_mpa"].as_f64().unwrap();
    assert!((rm / (truth().1 / 2.0) - 1.0).abs() < 0.005, "{rm}");
    assert_eq!(v["read"]["section"]["source"], "option");
}

#[test]
fn contradicting_and_unknown_units_and_missing_geometry_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("plain.csv");
    write_export(
        &p,
        &Layout {
            sep: ',',
            metadata: vec![],
            area_mm2: 25.0,
            gauge_mm: 50.0,
            strain_pct: false,
            load_kn: false,
        },
    );
    // --stress-unit ksi against the units row's MPa.
    let mut a = SS.to_vec();
    a.extend(["--stress-unit", "ksi"]);
    let o = analyze(&p, &a);
    let e = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{e}");
    assert!(
        e.contains("plain.csv:4:")
            && e.contains("`Tensile stress`")
            && e.contains("units row says MPa but --stress-unit ksi;"),
        "{e}"
    );
    // No cross-section or gauge length in the file or the options: a usage error.
    let o = analyze(&p, &FE);
    let e = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{e}");
    assert!(
        e.contains("no cross-section") && e.contains("--width-mm"),
        "{e}"
    );
    let mut a = FE.to_vec();
    a.extend(["--width-mm", "12.5", "--thickness-mm", "2"]);
    let o = analyze(&p, &a);
    let e = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{e}");
    assert!(e.contains("no gauge length"), "{e}");
    a.extend(["--gauge-length-mm", "50"]);
    check("plain, options", &json(&analyze(&p, &a)));
    // A units row with a unit that is no stress.
    let text = std::fs::read_to_string(&p)
        .unwrap()
        .replace("(MPa)", "(furlong)");
    std::fs::write(&p, text).unwrap();
    let o = analyze(&p, &SS);
    let e = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{e}");
    assert!(
        e.contains("plain.csv:4:") && e.contains("`(furlong)` is not a unit of stress"),
        "{e}"
    );
}

#[test]
fn specimens_json_lists_every_field_with_the_geometry() {
    let o = crate::common::bin()
        .args(["specimens", "--json"])
        .output()
        .unwrap();
    let v = json(&o);
    let al = v
        .as_array()
        .unwrap()
        .iter()
        .find(|s| s["name"] == "al-d10")
        .unwrap();
    assert_eq!(al["geometry"], "round");
    for key in [
        "diameter_mm",
        "gauge_length_mm",
        "elongation_at_break_pct",
        "damage_exponent",
        "sources",
        "area_mm2",
    ] {
        assert!(!al[key].is_null(), "no {key} in {al}");
    }
}

#[test]
fn iso_elongations_of_the_known_curve() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("round.csv");
    write_export(
        &p,
        &Layout {
            sep: ',',
            metadata: vec![("Diameter", 10.0, "mm")],
            area_mm2: 78.5,
            gauge_mm: 50.0,
            strain_pct: false,
            load_kn: false,
        },
    );
    let v = json(&analyze(&p, &SS));
    let r = &v["results"];
    let (_, rm) = truth();
    // The Voce curve saturates: within 0.1 % of Rm from plastic strain
    // p_lo to the maximum, a plateau of several percent; Agt is its middle.
    let band = 0.999 * rm;
    let p_lo = -EPS_Q * ((SIGMA_Y_MPA + Q_MPA - band) / Q_MPA).ln();
    let mid = 0.5 * ((band / E_MPA + p_lo) + (rm / E_MPA + EPS_P_AT_RM));
    assert_eq!(r["flag_ag_plateau"], 1.0, "{r}");
    let agt = r["agt_pct"].as_f64().unwrap();
    assert!(
        (agt - 100.0 * mid).abs() < 0.05,
        "Agt {agt}, want {}",
        100.0 * mid
    );
    let ag = r["ag_pct"].as_f64().unwrap();
    assert!((ag - (agt - 100.0 * rm / E_MPA)).abs() < 0.01, "Ag {ag}");
    // The curve stops at 80 % of Rm without breaking: no A, flagged.
    assert_eq!(r["flag_no_fracture"], 1.0, "{r}");
    assert!(r["a_pct"].is_null());
    // Rt0.5 on the Voce curve: eps = s/E + p = 0.005.
    let rt = r["rt05_mpa"].as_f64().unwrap();
    let p05 = 0.005 - rt / E_MPA;
    assert!((rt - voce(p05)).abs() < 0.5, "Rt0.5 {rt} vs {}", voce(p05));
    assert!(r["n_value"].as_f64().unwrap() > 0.0);
}
