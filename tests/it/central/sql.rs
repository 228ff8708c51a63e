//! `sql` on the central store (read-only, `--frame`), a newer central
//! schema refused, and the frame identity of local tests.

use std::path::Path;

use super::{central_count, client, fresh_db, local_count, run, server, sync, sync_json};
use crate::common;

/// `sql --frame F` on the central store at `url` sees only frame `F`'s
/// rows (`db`: that frame's own file): its tests, its samples (the view
/// over the chunks), its calibrations; a write is still refused, and
/// `--frame` on a frame's file is a usage error.
pub(super) fn sql_sees_one_frame(url: &str, db: &Path, frame: &str) {
    let sql = |q: &str, extra: &[&str]| {
        common::bin()
            .args(["sql", q, "--csv", "--db", url])
            .args(extra)
            .output()
            .unwrap()
    };
    let o = sql(
        "SELECT frame, count(*) FROM tests GROUP BY frame ORDER BY frame",
        &["--frame", frame],
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(
        String::from_utf8_lossy(&o.stdout),
        format!("frame,count\n{frame},{}\n", local_count(db, "tests"))
    );
    for table in [
        "samples",
        "results",
        "events",
        "calibrations",
        "test_calibrations",
    ] {
        let o = sql(
            &format!("SELECT count(*) FROM {table}"),
            &["--frame", frame],
        );
        assert_eq!(
            String::from_utf8_lossy(&o.stdout),
            format!("count\n{}\n", local_count(db, table)),
            "{table} of {frame}"
        );
    }
    // Without --frame the same query sees every frame.
    let o = sql("SELECT count(DISTINCT frame) FROM tests", &[]);
    assert_eq!(String::from_utf8_lossy(&o.stdout), "count\n2\n");
    let o = sql("DELETE FROM tests", &["--frame", frame]);
    assert!(!o.status.success(), "a write with --frame was allowed");
    assert!(central_count(url, "tests") > local_count(db, "tests"));
    let o = common::bin()
        .args(["sql", "SELECT 1", "--frame", frame, "--db"])
        .arg(db)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("central store"));
}

#[test]
fn a_newer_central_schema_is_refused_and_sql_is_read_only() {
    let Some(base) = server() else { return };
    let url = fresh_db(&base, "newer");
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("frame.sqlite");
    run(&db, "frame-n", "elastic", "pi", &["cycles=1"]);
    assert_eq!(sync_json(&db, &url)["sent"], 1);

    for q in [
        "DELETE FROM tests",
        "SELECT 1; DELETE FROM tests",
        "DROP TABLE samples",
    ] {
        let o = common::bin()
            .args(["sql", q, "--db", &url])
            .output()
            .unwrap();
        assert!(!o.status.success(), "{q} was allowed");
    }
    assert_eq!(central_count(&url, "tests"), 1);
    let o = common::bin()
        .args([
            "sql",
            "SELECT frame, count(*) FROM tests GROUP BY frame",
            "--csv",
            "--db",
            &url,
        ])
        .output()
        .unwrap();
    assert_eq!(
        String::from_utf8_lossy(&o.stdout),
        "frame,count\nframe-n,1\n"
    );

    let newer = servotest::store::CENTRAL_SCHEMA_VERSION + 1;
    client(&url)
        .execute(
            "INSERT INTO servotest_migrations (version) VALUES ($1)",
            &[&newer],
        )
        .unwrap();
    let o = sync(&db, &url, &[]);
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains(&format!("schema version {newer}")) && err.contains("upgrade servotest"),
        "{err}"
    );
    let o = common::bin()
        .args(["results", "--db", &url])
        .output()
        .unwrap();
    assert!(!o.status.success());
}

/// Frame identity (no server needed): `--frame` over `SERVOTEST_FRAME`
/// (each naming a frame definition; the label is its id), a distinct UUID
/// per test, shown by `results --json` and `show --json`, and frozen once
/// written.
#[test]
fn every_test_carries_its_frame_and_a_unique_uuid() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("f.sqlite");
    run(&db, "frame-x", "elastic", "pi", &["cycles=1"]);
    let frame_env = crate::frame_store::frame_def(dir.path(), "frame-env", &[]);
    let o = common::run_command(&db, "elastic", "al-d10", "pi", &[], &["cycles=1"])
        .env("SERVOTEST_FRAME", &frame_env)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(0));
    let o = common::bin()
        .args(["results", "--json", "--db"])
        .arg(&db)
        .output()
        .unwrap();
    let list = common::json(&o);
    let list = list.as_array().unwrap();
    assert_eq!(list[0]["frame"], "frame-x");
    assert_eq!(list[1]["frame"], "frame-env");
    let uuids: Vec<uuid::Uuid> = list
        .iter()
        .map(|t| uuid::Uuid::parse_str(t["uuid"].as_str().unwrap()).unwrap())
        .collect();
    assert_ne!(uuids[0], uuids[1]);
    assert_eq!(uuids[0].get_version_num(), 4);
    let show = common::json(
        &common::bin()
            .args(["show", "1", "--json", "--db"])
            .arg(&db)
            .output()
            .unwrap(),
    );
    assert_eq!(show["uuid"], list[0]["uuid"]);
    assert_eq!(show["frame"], "frame-x");
    // --frame on the frame's own file: a filter for results, a check for show.
    let o = common::bin()
        .args(["results", "--json", "--frame", "frame-env", "--db"])
        .arg(&db)
        .output()
        .unwrap();
    let only = common::json(&o);
    assert_eq!(only.as_array().unwrap().len(), 1);
    assert_eq!(only[0]["uuid"], list[1]["uuid"]);
    let o = common::bin()
        .args(["show", "1", "--frame", "frame-env", "--db"])
        .arg(&db)
        .output()
        .unwrap();
    assert!(!o.status.success());
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("is of frame \"frame-x\", not \"frame-env\""),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    // A sealed test's identity is frozen: no update, no delete, and no
    // replacement identity after its row was removed behind the triggers.
    let conn = rusqlite::Connection::open(&db).unwrap();
    for (sql, what) in [
        (
            "UPDATE test_identity SET frame = 'other' WHERE test_id = 1",
            "cannot be changed",
        ),
        (
            "UPDATE test_identity SET uuid = lower(hex(randomblob(16))) WHERE test_id = 1",
            "cannot be changed",
        ),
        (
            "DELETE FROM test_identity WHERE test_id = 1",
            "its identity cannot be deleted",
        ),
    ] {
        let e = conn.execute(sql, []).expect_err(sql).to_string();
        assert!(e.contains(what), "{sql}: {e}");
    }
    conn.execute_batch(
        "DROP TRIGGER test_identity_frozen_delete; DELETE FROM test_identity WHERE test_id = 1;",
    )
    .unwrap();
    let e = conn
        .execute(
            "INSERT INTO test_identity (test_id, uuid, frame) VALUES (1, 'x', 'frame-y')",
            [],
        )
        .expect_err("a new identity for an ended test")
        .to_string();
    assert!(e.contains("its identity cannot be replaced"), "{e}");
    // verify names the dropped trigger.
    let o = common::bin()
        .args(["verify", "--all", "--json", "--db"])
        .arg(&db)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1));
    assert_eq!(
        common::json(&o)["missing_triggers"],
        serde_json::json!(["test_identity_frozen_delete"])
    );
}
