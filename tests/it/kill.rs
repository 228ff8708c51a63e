//! A killed process (SIGKILL, power loss) keeps every committed sample, and
//! every reader sees its test as dead at once: `results`, `show`, `export`
//! and `sql` read it `interrupted` without another `run` (the recording
//! process's run lock is gone), `show` reports the samples kept and the
//! time they cover, the samples are there from tick 0 without gaps, the
//! database passes `PRAGMA integrity_check`, and the record is sealed.

use crate::common;

use std::path::Path;
use std::time::Duration;

use common::{json, scalar, spawn_realtime, sql1 as sql, wait_until_above};

/// The stored status of test 1, read raw (a read-only connection that
/// judges nothing).
fn raw_status(db: &Path) -> String {
    servotest::store::Store::open_readonly(db)
        .unwrap()
        .query_readonly("SELECT status FROM tests WHERE id = 1")
        .unwrap()
        .rows[0][0]
        .clone()
}

#[test]
fn sigkill_is_read_as_interrupted_by_every_reader_at_once() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("k.sqlite");
    // A paced test (real time, D = 20 ms) that would run for a minute.
    let mut child = spawn_realtime(&db, "elastic", "al-d10", "pi", &["cycles=100"]);
    // About 3 s in: 150 ticks committed (bounded wait), then kill -9.
    wait_until_above(
        &db,
        "SELECT count(*) FROM samples",
        149.0,
        Duration::from_secs(60),
    );
    child.kill().unwrap(); // SIGKILL on Unix
    child.wait().unwrap();
    let committed = scalar(&db, "SELECT count(*) FROM samples WHERE test_id = 1") as u64;
    assert!(committed >= 150, "{committed} samples committed");
    assert_eq!(raw_status(&db), "running", "nothing has marked it yet");

    let out = |args: &[&str]| {
        common::bin()
            .args(args)
            .arg("--db")
            .arg(&db)
            .output()
            .unwrap()
    };
    // `results --json` (the first reader) sees it dead, and stores it so.
    let v = json(&out(&["results", "--json"]));
    assert_eq!(v[0]["status"], "interrupted", "{v}");
    assert_eq!(v[0]["ticks"], committed, "{v}");
    assert_eq!(raw_status(&db), "interrupted");
    // `show --json` reports the samples kept and the time they cover.
    let v = json(&out(&["show", "1", "--json"]));
    assert_eq!(v["status"], "interrupted", "{v}");
    assert_eq!(v["samples"]["kept"], committed, "{v}");
    assert_eq!(v["samples"]["first_tick"], 0, "{v}");
    assert_eq!(v["samples"]["last_tick"], committed - 1, "{v}");
    let t_last = v["samples"]["t_last_s"].as_f64().unwrap();
    assert!(
        (t_last - 0.02 * (committed - 1) as f64).abs() < 1e-9,
        "{t_last} s for {committed} samples at 20 ms"
    );
    assert_eq!(v["duration_s"].as_f64(), Some(t_last), "{v}");
    assert!(
        v["seal"].is_string(),
        "an interrupted record is sealed: {v}"
    );
    // `sql` reads the stored status.
    assert_eq!(
        sql(&db, "SELECT status, ticks FROM tests WHERE id = 1"),
        format!("interrupted,{committed}")
    );
    // Contiguous from tick 0: nothing committed was lost in the middle.
    assert_eq!(
        sql(
            &db,
            "SELECT min(tick), max(tick) FROM samples WHERE test_id = 1"
        ),
        format!("0,{}", committed - 1)
    );
    assert_eq!(sql(&db, "PRAGMA integrity_check"), "ok");
    // `export` writes every committed sample, ticks 0.. in order.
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
    // The seal holds.
    let o = out(&["verify", "--all"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stdout));
}
