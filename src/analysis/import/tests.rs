//! Unit tests of the CSV import.

use super::*;
use std::path::PathBuf;

fn write(dir: &tempfile::TempDir, name: &str, text: &str) -> PathBuf {
    let p = dir.path().join(name);
    std::fs::write(&p, text).unwrap();
    p
}

fn ss(strain: &str, stress: &str) -> CurveColumns {
    CurveColumns::StressStrain {
        strain: strain.into(),
        stress: stress.into(),
        stress_unit: StressUnit::Mpa,
    }
}

#[test]
fn finds_header_after_preamble_and_counts_lines() {
    let dir = tempfile::tempdir().unwrap();
    let p = write(
        &dir,
        "a.csv",
        "{'temperature':533.07, 'direction':'R11' }\r\nnote,\"unbalanced\r\ntime,Strain,stress\r\n0,0,0\r\n\r\n1,0.001,70\r\n,,\r\n2,0.002,140\r\n",
    );
    let c = read_curve(&p, &ss("strain", "Stress"), None).unwrap();
    assert_eq!((c.header_line, c.first_data_line), (3, 4));
    assert_eq!(c.strain, vec![0.0, 0.001, 0.002]);
    assert_eq!(c.stress_mpa, vec![0.0, 70.0, 140.0]);
    let c = read_curve(&p, &ss("strain", "stress"), Some(2)).unwrap();
    assert_eq!(c.header_line, 3);
    // A bad cell after a blank line: the physical line number.
    let p = write(&dir, "b.csv", "x\nstrain,stress\n0,0\n\n0.1,abc\n");
    let e = read_curve(&p, &ss("strain", "stress"), None).unwrap_err();
    assert!(
        matches!(&e, ImportError::NotANumber { line: 5, column, text, .. } if column == "stress" && text == "abc"),
        "{e}"
    );
}

#[test]
fn converts_units_and_force_extension() {
    let dir = tempfile::tempdir().unwrap();
    let p = write(&dir, "a.csv", "F,dL\n7.853981633974483,0.025\n");
    let cols = CurveColumns::ForceExtension {
        force: "F".into(),
        extension: "dL".into(),
        force_unit: ForceUnit::Kn,
        extension_unit: LengthUnit::Mm,
        diameter_mm: 10.0,
        gauge_length_mm: 25.0,
    };
    let c = read_curve(&p, &cols, None).unwrap();
    assert!(
        (c.stress_mpa[0] - 100.0).abs() < 1e-9 && (c.strain[0] - 0.001).abs() < 1e-15,
        "{c:?}"
    );
    let bad = CurveColumns::ForceExtension {
        force: "F".into(),
        extension: "dL".into(),
        force_unit: ForceUnit::N,
        extension_unit: LengthUnit::M,
        diameter_mm: 10.0,
        gauge_length_mm: f64::NAN,
    };
    assert!(matches!(
        read_curve(&p, &bad, None),
        Err(ImportError::BadGeometry {
            what: "gauge length",
            ..
        })
    ));
    // Positive but so small that the area underflows or the strain
    // scale overflows (found by tests/it/fuzz.rs: stress came back NaN).
    for (d, l, what) in [(1e-300, 25.0, "diameter"), (10.0, 1e-310, "gauge length")] {
        let tiny = CurveColumns::ForceExtension {
            force: "F".into(),
            extension: "dL".into(),
            force_unit: ForceUnit::N,
            extension_unit: LengthUnit::M,
            diameter_mm: d,
            gauge_length_mm: l,
        };
        let e = read_curve(&p, &tiny, None).unwrap_err();
        assert!(
            matches!(e, ImportError::BadGeometry { what: w, .. } if w == what),
            "{e}"
        );
    }
    // A finite cell that overflows once converted: named with its line.
    let p = write(&dir, "big.csv", "e,s\n0,0\n0.01,1e308\n");
    let ksi = CurveColumns::StressStrain {
        strain: "e".into(),
        stress: "s".into(),
        stress_unit: StressUnit::Ksi,
    };
    let e = read_curve(&p, &ksi, None).unwrap_err();
    assert!(
        matches!(
            &e,
            ImportError::OutOfRange {
                line: 3,
                what: "stress",
                ..
            }
        ),
        "{e}"
    );
    assert!(e.to_string().contains("big.csv:3:"), "{e}");
    let p = write(&dir, "b.csv", "e,s\n0.01,2\n");
    let cols = CurveColumns::StressStrain {
        strain: "e".into(),
        stress: "s".into(),
        stress_unit: StressUnit::Ksi,
    };
    assert!((read_curve(&p, &cols, None).unwrap().stress_mpa[0] - 2.0 * MPA_PER_KSI).abs() < 1e-12);
}

#[test]
fn errors_name_what_is_wrong() {
    let dir = tempfile::tempdir().unwrap();
    let cols = ss("strain", "stress");
    let p = write(&dir, "m.csv", "strain,load\n0,1\n");
    let e = read_curve(&p, &cols, None).unwrap_err().to_string();
    assert!(
        e.contains("m.csv:1:") && e.contains("`stress`") && e.contains("`strain`, `load`"),
        "{e}"
    );
    let p = write(&dir, "n.csv", "a,b\n0,1\n");
    let e = read_curve(&p, &cols, None).unwrap_err().to_string();
    assert!(
        e.contains("no header") && e.contains("`strain`, `stress`") && e.contains("line 1"),
        "{e}"
    );
    let e = read_curve(&p, &cols, Some(5)).unwrap_err();
    assert!(
        matches!(
            e,
            ImportError::SkipPastEnd {
                skip: 5,
                lines: 2,
                ..
            }
        ),
        "{e}"
    );
    let p = write(&dir, "e.csv", "strain,stress\n\n");
    assert!(matches!(
        read_curve(&p, &cols, None),
        Err(ImportError::EmptyData { header_line: 1, .. })
    ));
    let p = write(&dir, "s.csv", "strain,stress\n0,0\n0.1\n");
    assert!(matches!(
        read_curve(&p, &cols, None),
        Err(ImportError::ShortRow {
            line: 3,
            field: 2,
            fields: 1,
            ..
        })
    ));
    let p = write(&dir, "c.csv", "strain,stress\n0,0\n,1\n");
    assert!(matches!(
        read_curve(&p, &cols, None),
        Err(ImportError::EmptyCell { line: 3, .. })
    ));
    let p = write(&dir, "f.csv", "strain,stress\n0,0\n0.1,NaN\n");
    assert!(matches!(
        read_curve(&p, &cols, None),
        Err(ImportError::NonFinite { line: 3, .. })
    ));
    let e = read_curve(&dir.path().join("nope.csv"), &cols, None)
        .unwrap_err()
        .to_string();
    assert!(e.contains("nope.csv: cannot read"), "{e}");
    // Garbage does not panic.
    let p = dir.path().join("g.bin");
    std::fs::write(&p, [0xff, 0xfe, b'"', b'\n', 0, 1, 2, b',', b'\r']).unwrap();
    assert!(read_curve(&p, &cols, None).is_err());
    assert!(read_curve(&p, &cols, Some(0)).is_err());
}

#[test]
fn bluehill_layout_units_row_and_metadata() {
    let dir = tempfile::tempdir().unwrap();
    let text = "Results Table 1,,,,\nSpecimen properties : Diameter,10,mm,,\nSpecimen properties : Gauge length,50,mm,,\n,,,,\nTime,Extension,Load,Tensile strain (Strain 1),Tensile stress\n(s),(mm),(kN),(%),(MPa)\n0,0,0,0,0\n1,0.05,7.853981633974483,0.1,100\n";
    let p = write(&dir, "bh.csv", text);
    let cols = ExportColumns::StressStrain {
        strain: "Tensile strain (Strain 1)".into(),
        stress: "Tensile stress".into(),
        strain_unit: None,
        stress_unit: None,
    };
    let e = read_export(&p, &cols, None).unwrap();
    assert_eq!(
        (e.curve.header_line, e.units_line, e.curve.first_data_line),
        (5, Some(6), 7)
    );
    assert_eq!(e.curve.strain, vec![0.0, 0.001]);
    assert_eq!(e.units[0].unit, "%");
    assert_eq!(e.units[1].source, UnitSource::UnitsRow(6));
    assert_eq!(
        e.metadata_section,
        Some(Section::Round { diameter_mm: 10.0 })
    );
    // Force-extension: S0 and gauge length from the metadata, kN from the units row.
    let fe = ExportColumns::ForceExtension {
        force: "Load".into(),
        extension: "Extension".into(),
        force_unit: None,
        extension_unit: None,
        section: None,
        gauge_length_mm: None,
    };
    let e = read_export(&p, &fe, None).unwrap();
    assert!(
        (e.curve.stress_mpa[1] - 100.0).abs() < 1e-9,
        "{:?}",
        e.curve
    );
    assert!((e.curve.strain[1] - 0.001).abs() < 1e-15);
    assert_eq!(
        e.section.as_ref().unwrap().1,
        ValueSource::Metadata(vec![2])
    );
    // An option that contradicts the units row is refused, naming the line.
    let ksi = ExportColumns::StressStrain {
        strain: "Tensile strain (Strain 1)".into(),
        stress: "Tensile stress".into(),
        strain_unit: None,
        stress_unit: Some(StressUnit::Ksi),
    };
    let err = read_export(&p, &ksi, None).unwrap_err();
    assert!(
        matches!(
            &err,
            ImportError::UnitConflict {
                line: 6,
                file_unit: "MPa",
                ..
            }
        ),
        "{err}"
    );
    // An option that agrees is fine.
    let mpa = ExportColumns::StressStrain {
        strain: "Tensile strain (Strain 1)".into(),
        stress: "Tensile stress".into(),
        strain_unit: Some(StrainUnit::Pct),
        stress_unit: Some(StressUnit::Mpa),
    };
    assert_eq!(
        read_export(&p, &mpa, None).unwrap().units[0].source,
        UnitSource::Option
    );
}

#[test]
fn semicolons_decimal_commas_and_bad_metadata() {
    let dir = tempfile::tempdir().unwrap();
    let text = "Breite;12,5;mm\nWidth;12,5;mm\nThickness;2;mm\n;;\nStrain;Force\n[mm/mm];[N]\n0;0\n0,001;5000,5\n";
    let p = write(&dir, "eu.csv", text);
    let fe = ExportColumns::ForceExtension {
        force: "Force".into(),
        extension: "Strain".into(),
        force_unit: None,
        extension_unit: Some(LengthUnit::Mm),
        section: None,
        gauge_length_mm: Some(1.0),
    };
    let e = read_export(&p, &fe, None).unwrap();
    assert_eq!(e.delimiter, ';');
    assert!(e.decimal_comma);
    assert!((e.curve.stress_mpa[1] - 5000.5 / 25.0).abs() < 1e-9);
    assert_eq!(e.metadata.len(), 3);
    // Width without thickness: an error on the width's line.
    let p = write(&dir, "w.csv", "Width;12,5;mm\nStrain;Force\n0;0\n");
    let err = read_export(&p, &fe, None).unwrap_err();
    assert!(
        matches!(&err, ImportError::BadMetadata { line: 1, .. }),
        "{err}"
    );
    // A value that is not a number, and a length in an unknown unit.
    let p = write(&dir, "v.csv", "Diameter,ten,mm\nStrain,Force\n0,0\n");
    let err = read_export(&p, &fe, None).unwrap_err();
    assert!(
        err.to_string()
            .contains("v.csv:1: metadata `Diameter`: `ten` is not a number"),
        "{err}"
    );
    let p = write(&dir, "u.csv", "Diameter,10,furlong\nStrain,Force\n0,0\n");
    let err = read_export(&p, &fe, None).unwrap_err();
    assert!(
        err.to_string().contains("furlong") && err.to_string().contains("u.csv:1"),
        "{err}"
    );
    // An unknown unit in the units row, with no option.
    let p = write(
        &dir,
        "x.csv",
        "Diameter,10,mm\nStrain,Force\n(mm/mm),(stone)\n0,0\n",
    );
    let err = read_export(&p, &fe, None).unwrap_err();
    assert!(
        matches!(
            &err,
            ImportError::UnknownUnit {
                line: 3,
                quantity: "force",
                ..
            }
        ),
        "{err}"
    );
    // No cross-section anywhere.
    let p = write(&dir, "n.csv", "Strain,Force\n0,0\n");
    let err = read_export(&p, &fe, None).unwrap_err();
    assert!(
        matches!(
            &err,
            ImportError::MissingGeometry {
                what: "cross-section",
                ..
            }
        ),
        "{err}"
    );
    // A thousands-grouped cell is not a number.
    let p = write(&dir, "t.csv", "Diameter;10;mm\nStrain;Force\n0;1.234,5\n");
    let err = read_export(&p, &fe, None).unwrap_err();
    assert!(
        matches!(&err, ImportError::NotANumber { line: 3, .. }),
        "{err}"
    );
}
