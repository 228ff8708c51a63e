//! A killed process (SIGKILL, power loss) keeps every committed sample: the
//! next open marks the test `interrupted`, the samples are there from tick 0
//! without gaps, and the database passes `PRAGMA integrity_check`.
//! (Part of the safety issue; the recorder commits at least every 0.5 s.)

use crate::common;

use std::time::Duration;

use common::{run_short, spawn_realtime, sql1 as sql, wait_until_above};

#[test]
fn sigkill_keeps_committed_samples_and_the_database_intact() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("k.sqlite");
    // A paced test (real time) that would run for a minute.
    let mut child = spawn_realtime(&db, "elastic", "al-d10", "pi", &["cycles=100"]);
    // Wait until samples have been committed (bounded), then kill -9.
    wait_until_above(
        &db,
        "SELECT count(*) FROM samples",
        49.0,
        Duration::from_secs(30),
    );
    std::thread::sleep(Duration::from_millis(700));
    child.kill().unwrap(); // SIGKILL on Unix
    child.wait().unwrap();

    // Before any read-write open, the test is still `running`.
    assert_eq!(sql(&db, "SELECT status FROM tests WHERE id = 1"), "running");
    let committed: u64 = sql(&db, "SELECT count(*) FROM samples WHERE test_id = 1")
        .parse()
        .unwrap();
    assert!(committed >= 50, "{committed} samples committed");
    // Contiguous from tick 0: nothing committed was lost in the middle.
    assert_eq!(
        sql(
            &db,
            "SELECT min(tick), max(tick) FROM samples WHERE test_id = 1"
        ),
        format!("0,{}", committed - 1)
    );
    assert_eq!(sql(&db, "PRAGMA integrity_check"), "ok");

    // The next start (any read-write open: here `run` of another test) marks it interrupted.
    let o = run_short(&db);
    assert!(o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("marked interrupted"));
    assert_eq!(
        sql(&db, "SELECT status FROM tests WHERE id = 1"),
        "interrupted"
    );
    let after: u64 = sql(&db, "SELECT count(*) FROM samples WHERE test_id = 1")
        .parse()
        .unwrap();
    assert_eq!(after, committed, "samples of the killed test kept");
    assert_eq!(
        sql(&db, "SELECT ticks FROM tests WHERE id = 1"),
        committed.to_string()
    );
    assert_eq!(sql(&db, "PRAGMA integrity_check"), "ok");

    // `results` lists it as interrupted (human and JSON) ...
    let out = |args: &[&str]| {
        common::bin()
            .args(args)
            .arg("--db")
            .arg(&db)
            .output()
            .unwrap()
    };
    let o = out(&["results"]);
    let text = String::from_utf8_lossy(&o.stdout);
    let row = text
        .lines()
        .find(|l| l.trim_start().starts_with("1 "))
        .unwrap_or_else(|| panic!("no test 1 in:\n{text}"));
    assert!(row.contains("interrupted"), "{row}");
    let v: serde_json::Value =
        serde_json::from_slice(&out(&["results", "--json", "--status", "interrupted"]).stdout)
            .unwrap();
    assert_eq!(v.as_array().map(Vec::len), Some(1), "{v}");
    assert_eq!(v[0]["id"], 1, "{v}");
    // ... and `export` writes every committed sample, ticks 0.. in order.
    let csv = dir.path().join("killed.csv");
    let o = out(&["export", "1", "--csv", csv.to_str().unwrap()]);
    assert!(
        String::from_utf8_lossy(&o.stderr).contains(&format!("wrote {committed} samples")),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let text = std::fs::read_to_string(&csv).unwrap();
    let mut lines = text.lines();
    assert!(lines.next().unwrap().starts_with("tick,"), "header row");
    let exported: Vec<u64> = lines
        .map(|l| l.split(',').next().unwrap().parse().unwrap())
        .collect();
    assert_eq!(exported, (0..committed).collect::<Vec<_>>());
}
