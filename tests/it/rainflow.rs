//! `servotest rainflow FILE --column COL --json` end to end: the ASTM
//! E1049-85 worked example (figure 6, table 4), bins, the gate, and bad
//! input named by file, line and column.

use crate::common;

fn rainflow(dir: &std::path::Path, csv: &str, args: &[&str]) -> std::process::Output {
    let path = dir.join("h.csv");
    std::fs::write(&path, csv).unwrap();
    common::bin()
        .arg("rainflow")
        .arg(&path)
        .args(args)
        .output()
        .unwrap()
}

const ASTM: &str = "t,load\n0,-2\n1,1\n2,-3\n3,5\n4,-1\n5,3\n6,-4\n7,4\n8,-2\n";

fn cycles(o: &std::process::Output) -> Vec<(f64, f64, f64)> {
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    common::json(o)["cycles"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| {
            (
                c["range"].as_f64().unwrap(),
                c["mean"].as_f64().unwrap(),
                c["count"].as_f64().unwrap(),
            )
        })
        .collect()
}

/// ASTM E1049-85 table 4: ranges 3 (0.5), 4 (1.5), 6 (0.5), 8 (1.0), 9 (0.5).
#[test]
fn the_astm_e1049_example_counts_as_the_standard_says() {
    let dir = tempfile::tempdir().unwrap();
    let c = cycles(&rainflow(dir.path(), ASTM, &["--column", "load", "--json"]));
    let mut by_range = std::collections::BTreeMap::<i64, f64>::new();
    for (r, _, n) in &c {
        *by_range.entry(*r as i64).or_default() += n;
    }
    assert_eq!(
        by_range.into_iter().collect::<Vec<_>>(),
        [(3, 0.5), (4, 1.5), (6, 0.5), (8, 1.0), (9, 0.5)]
    );
    assert_eq!(c.iter().filter(|x| x.2 == 1.0).count(), 1);
    // Bins of 2: ranges to upper edges 4, 4, 8, 4, 10, 8, 6.
    let b = cycles(&rainflow(
        dir.path(),
        ASTM,
        &["--column", "load", "--json", "--bin-width", "2"],
    ));
    let ranges: Vec<f64> = b.iter().map(|x| x.0).collect();
    assert_eq!(ranges, [4.0, 4.0, 4.0, 8.0, 10.0, 8.0, 6.0]);
    // A gate of 4.5 keeps the reversals -3, 5, -4, 4, -2 (the -1/3 pair and
    // the first point inside the gate go): half cycles 8, 9, 8, 6.
    let g = cycles(&rainflow(
        dir.path(),
        ASTM,
        &["--column", "load", "--json", "--gate", "4.5"],
    ));
    let gr: Vec<f64> = g.iter().map(|x| x.0).collect();
    assert_eq!(gr, [8.0, 9.0, 8.0, 6.0], "{g:?}");
}

#[test]
fn bad_input_names_the_file_line_and_column() {
    let dir = tempfile::tempdir().unwrap();
    let o = rainflow(dir.path(), "t,load\n0,1\n1,x\n", &["--column", "load"]);
    assert!(!o.status.success());
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(
        e.contains("h.csv") && e.contains("line 3") && e.contains("`load`"),
        "{e}"
    );
    let o = rainflow(dir.path(), "t,load\n0,1\n", &["--column", "force"]);
    assert!(!o.status.success());
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(
        e.contains("no column `force`") && e.contains("t, load"),
        "{e}"
    );
    let o = rainflow(dir.path(), ASTM, &["--column", "load", "--bin-width", "-1"]);
    assert_eq!(o.status.code(), Some(2));
}
