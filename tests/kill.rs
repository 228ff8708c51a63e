//! A killed process (SIGKILL, power loss) keeps every committed sample: the
//! next open marks the test `interrupted`, the samples are there from tick 0
//! without gaps, and the database passes `PRAGMA integrity_check`.
//! (Part of the safety issue; the recorder commits at least every 0.5 s.)

use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

fn servotest() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_servotest"));
    c.current_dir(env!("CARGO_MANIFEST_DIR"));
    c
}

fn sql(db: &std::path::Path, q: &str) -> String {
    let o = servotest()
        .args(["sql", q, "--csv", "--db"])
        .arg(db)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    String::from_utf8_lossy(&o.stdout)
        .lines()
        .nth(1)
        .unwrap_or_default()
        .to_string()
}

#[test]
fn sigkill_keeps_committed_samples_and_the_database_intact() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("k.sqlite");
    // A paced test (real time) that would run for a minute.
    let mut child = servotest()
        .args([
            "run",
            "elastic",
            "--specimen",
            "al-d10",
            "--controller",
            "pi",
            "--realtime",
            "--set",
            "cycles=100",
            "--db",
        ])
        .arg(&db)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    // Wait until samples have been committed (bounded), then kill -9.
    let t0 = Instant::now();
    loop {
        std::thread::sleep(Duration::from_millis(200));
        let n: u64 = if db.exists() {
            let o = servotest()
                .args(["sql", "SELECT count(*) FROM samples", "--csv", "--db"])
                .arg(&db)
                .output()
                .unwrap();
            String::from_utf8_lossy(&o.stdout)
                .lines()
                .nth(1)
                .and_then(|l| l.trim().parse().ok())
                .unwrap_or(0)
        } else {
            0
        };
        if n >= 50 || t0.elapsed() > Duration::from_secs(30) {
            break;
        }
    }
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
    let o = servotest()
        .args([
            "run",
            "elastic",
            "--specimen",
            "al-d10",
            "--controller",
            "pi",
            "--set",
            "cycles=1",
            "--db",
        ])
        .arg(&db)
        .output()
        .unwrap();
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
}
