//! Every table the command line prints starts with a header row naming its
//! columns (issue 21, item 7): one test per kind of table, on short runs.

use std::path::Path;

use crate::common::{bin, on_db};

/// Standard output of `servotest ARGS --db DB`, which must succeed.
fn out(db: &Path, args: &[&str]) -> String {
    let o = on_db(db, args);
    assert!(
        o.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    String::from_utf8(o.stdout).unwrap()
}

/// A short elastic test (2 s) into `db`, with a 3 kN `indicate` load limit
/// that the 4.5 kN demand trips (an event, the test goes on); its `run` output.
fn short_run(db: &Path) -> String {
    out(
        db,
        &[
            "run",
            "elastic",
            "--specimen",
            "al-d10",
            "--controller",
            "pi",
            "--set",
            "duration_s=2",
            "--set",
            "limits.load_kn={ max = 3, action = \"indicate\" }",
        ],
    )
}

/// The words of `line`.
fn words(line: &str) -> Vec<&str> {
    line.split_whitespace().collect()
}

/// The line after the one that is exactly `title` (trimmed).
fn after<'a>(text: &'a str, title: &str) -> &'a str {
    let mut lines = text.lines();
    lines
        .position(|l| l.trim() == title)
        .unwrap_or_else(|| panic!("no `{title}` in:\n{text}"));
    lines
        .next()
        .unwrap_or_else(|| panic!("nothing after `{title}`:\n{text}"))
}

#[test]
fn run_and_show_results_and_events_have_headers() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("h.sqlite");
    for text in [short_run(&db), out(&db, &["show", "1"])] {
        let lines: Vec<&str> = text.lines().collect();
        // The results: a header row, then the groups ("tracking:", ...).
        let h = lines
            .iter()
            .position(|l| words(l) == ["result", "value", "unit"])
            .unwrap_or_else(|| panic!("no results header:\n{text}"));
        assert!(
            lines[h + 1].ends_with(':'),
            "a group title after the header:\n{text}"
        );
        assert!(text.contains("ise_v2s"), "{text}");
        // The events (the indicated limit trip): a header row first.
        assert_eq!(
            words(after(&text, "events:")),
            ["t", "s", "tick", "kind", "detail"],
            "{text}"
        );
    }
}

#[test]
fn verify_has_a_header() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("v.sqlite");
    short_run(&db);
    let text = out(&db, &["verify", "--all"]);
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(words(lines[0]), ["test", "state", "detail"], "{text}");
    assert_eq!(words(lines[1])[..2], ["1", "intact"], "{text}");
}

#[test]
fn calibration_list_has_headers_for_both_tables() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("c.sqlite");
    out(
        &db,
        &[
            "calibration",
            "add",
            "--channel",
            "load",
            "--class",
            "1",
            "--verified",
            "2026-01-02",
            "--due",
            "2099-01-02",
        ],
    );
    let text = out(&db, &["calibration", "list"]);
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(
        words(lines[0]),
        [
            "id",
            "channel",
            "transducer",
            "class",
            "verified",
            "due",
            "operator",
            "certificate"
        ],
        "{text}"
    );
    assert_eq!(
        words(after(&text, "in force today on frame esh-thesis:")),
        ["channel", "transducer", "state", "id", "class", "due"],
        "{text}"
    );
    // Both channels are listed under it, the missing one with dashes.
    let strain = text
        .lines()
        .find(|l| words(l).first() == Some(&"strain"))
        .unwrap_or_else(|| panic!("{text}"));
    assert_eq!(
        words(strain),
        [
            "strain",
            "esh-thesis-extensometer-0",
            "missing",
            "-",
            "-",
            "-"
        ],
        "{text}"
    );
}

/// A two-test campaign (one MCS/P+I pair of 2 s tests) in `dir`.
fn tiny_campaign(dir: &Path) -> std::path::PathBuf {
    let f = dir.join("tiny.toml");
    std::fs::write(
        &f,
        "name = \"tiny\"\ndescription = \"two short tests\"\nsource = \"test\"\nrig = \"esh\"\n\n\
         [[run]]\nlabel = \"short\"\nprocedure = \"elastic\"\nspecimens = [\"al-d10\"]\n\
         controllers = [\"mcs\", \"pi\"]\nsets = [\"duration_s=2\"]\nseed = 3\n",
    )
    .unwrap();
    f
}

#[test]
fn campaign_tables_have_headers_in_text_and_markdown() {
    let dir = tempfile::tempdir().unwrap();
    let f = tiny_campaign(dir.path());
    let db = dir.path().join("k.sqlite");
    let run = |extra: &[&str]| {
        let o = bin()
            .arg("campaign")
            .arg(&f)
            .args(extra)
            .args(["--jobs", "1", "--db"])
            .arg(&db)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        String::from_utf8(o.stdout).unwrap()
    };
    let text = run(&[]);
    let lines: Vec<&str> = text.lines().collect();
    assert!(lines[0].starts_with("campaign tiny: 2 tests"), "{text}");
    assert_eq!(
        words(lines[1])[..6],
        ["#", "id", "set", "specimen", "ctrl", "status"],
        "{text}"
    );
    let cmp = after(
        &text,
        "MCS against P+I (ratio < 1: MCS tracks its reference model better)",
    );
    assert_eq!(words(cmp)[..4], ["set", "specimen", "ISE", "MCS"], "{text}");

    let md = run(&["--markdown"]);
    let lines: Vec<&str> = md.lines().collect();
    assert!(
        lines[0].starts_with("| set | specimen | ISE MCS V² s | ISE P+I V² s | MCS/P+I |"),
        "{md}"
    );
    assert!(
        lines[1]
            .split('|')
            .filter(|c| !c.is_empty())
            .all(|c| c.trim() == "---"),
        "{md}"
    );
    assert!(lines[2].starts_with("| short | al-d10 | "), "{md}");
    // The bar stayed elastic (0.9 V = 4.5 kN on al-d10): k and E are shown.
    assert!(
        lines[0].contains("| k MCS N/mm | k table 7.1 N/mm | E MCS GPa |"),
        "{md}"
    );
    // No ramp: no Rp0.2 columns.
    assert!(!md.contains("Rp0.2"), "{md}");
    assert!(md.contains("MCS has the lower ISE in "), "{md}");
}
