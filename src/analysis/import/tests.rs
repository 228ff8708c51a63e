//! Unit tests of the CSV import.

use super::*;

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
