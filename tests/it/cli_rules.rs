//! The command line's manners (issue 21, item 7): filters validate their
//! values, errors are said once, `--db` goes before or after the
//! subcommand, results are shown purpose first in the units of the trade,
//! and `report --out FILE.html` writes that file.

use std::path::Path;
use std::process::Output;

use crate::common::{bin, on_db, run_short};

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// A database with one short elastic test (P+I, al-d10, one cycle).
fn one_test(dir: &Path) -> std::path::PathBuf {
    let db = dir.join("c.sqlite");
    let o = run_short(&db);
    assert!(o.status.success(), "{}", stderr(&o));
    db
}

#[test]
fn filters_refuse_values_they_do_not_know_and_name_the_allowed_ones() {
    let dir = tempfile::tempdir().unwrap();
    let db = one_test(dir.path());
    let o = on_db(&db, &["results", "--controller", "xyz"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stdout(&o).is_empty());
    for v in ["mcs", "pi", "pdfb"] {
        assert!(stderr(&o).contains(v), "{}", stderr(&o));
    }
    let o = on_db(&db, &["results", "--status", "done"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("completed") && stderr(&o).contains("suspect"));
    for (flag, known) in [("--specimen", "al-d10"), ("--procedure", "elastic")] {
        let o = on_db(&db, &["results", flag, "nosuch"]);
        assert_eq!(o.status.code(), Some(2), "{flag}: {}", stderr(&o));
        assert!(stderr(&o).contains(known), "{}", stderr(&o));
    }
    // A known value that matches nothing is an empty table, exit 0.
    let o = on_db(&db, &["results", "--status", "suspect", "--json"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert_eq!(crate::common::json(&o), serde_json::json!([]));
    let o = on_db(&db, &["results", "--controller", "pi", "--json"]);
    assert_eq!(crate::common::json(&o).as_array().unwrap().len(), 1);
}

#[test]
fn an_sql_error_is_said_once_and_db_goes_before_the_subcommand() {
    let dir = tempfile::tempdir().unwrap();
    let db = one_test(dir.path());
    let o = on_db(&db, &["sql", "SELECT * FROM nosuch"]);
    assert_eq!(o.status.code(), Some(1));
    let e = stderr(&o);
    assert_eq!(e.matches("no such table: nosuch").count(), 1, "{e}");
    // --db before the subcommand, for every kind of subcommand.
    let o = bin()
        .arg("--db")
        .arg(&db)
        .args(["results", "--json"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert_eq!(crate::common::json(&o).as_array().unwrap().len(), 1);
    let o = bin()
        .arg("--db")
        .arg(&db)
        .args(["sql", "SELECT count(*) AS n FROM tests", "--csv"])
        .output()
        .unwrap();
    assert_eq!(stdout(&o), "n\n1\n", "{}", stderr(&o));
}

#[test]
fn show_puts_the_purpose_first_in_the_units_of_the_trade_and_inputs_apart() {
    let dir = tempfile::tempdir().unwrap();
    let db = one_test(dir.path());
    let o = on_db(&db, &["show", "1"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let out = stdout(&o);
    // The groups, in order: an elastic test measures stiffness.
    let titles: Vec<&str> = out
        .lines()
        .filter(|l| !l.starts_with(' ') && l.ends_with(':') && *l != "events:")
        .collect();
    assert_eq!(titles.first(), Some(&"stiffness:"), "{out}");
    let pos = |t: &str| titles.iter().position(|x| *x == t);
    assert!(pos("tracking:") > pos("stiffness:"), "{out}");
    assert!(
        titles.last().is_some_and(|t| t.starts_with("inputs")),
        "{out}"
    );
    let row = |name: &str| {
        out.lines()
            .find(|l| l.split_whitespace().next() == Some(name))
            .unwrap_or_else(|| panic!("no {name} in {out}"))
            .split_whitespace()
            .skip(1)
            .collect::<Vec<_>>()
            .join(" ")
    };
    assert_eq!(row("cycles_completed"), "1 cycles");
    assert!(
        row("max_abs_strain").ends_with(" %"),
        "{}",
        row("max_abs_strain")
    );
    assert!(row("stiffness_n_per_mm").ends_with(" N/mm"));
    assert!(!out.contains(".000000"), "{out}");
}

#[test]
fn report_out_an_html_file_writes_that_file_with_its_figures_inlined() {
    let dir = tempfile::tempdir().unwrap();
    let db = one_test(dir.path());
    let html = dir.path().join("r.html");
    let o = on_db(&db, &["report", "1", "--out", html.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(html.is_file(), "r.html is not a file");
    let text = std::fs::read_to_string(&html).unwrap();
    assert!(text.contains("<svg"), "no inlined figure");
    assert_eq!(stdout(&o).trim(), html.display().to_string());
    // Nothing else is left beside it: the database, its -wal/-shm, r.html.
    let left: Vec<String> = std::fs::read_dir(dir.path())
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| !n.starts_with("c.sqlite"))
        .collect();
    assert_eq!(left, ["r.html"]);
}
