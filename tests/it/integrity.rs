//! A record a lab can trust (issue 18): seals and `verify`, triggers that
//! refuse edits of ended tests, corrections as new rows, calibration in
//! force, a full database, bad database files, and several processes on
//! one database at once.

use crate::common;

use std::path::{Path, PathBuf};
use std::process::{Output, Stdio};

use common::{bin, json, run_command, run_short, sql1 as sql};
use rusqlite::Connection;

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// `servotest ARGS... --db DB`.
fn cmd(db: &Path, args: &[&str]) -> Output {
    bin().args(args).arg("--db").arg(db).output().unwrap()
}

/// A raw connection, as `sqlite3` would open the file.
fn raw(db: &Path) -> Connection {
    Connection::open(db).unwrap()
}

fn tmp_db(dir: &tempfile::TempDir, name: &str) -> PathBuf {
    dir.path().join(name)
}

#[test]
fn sealed_rows_are_refused_and_tampering_behind_the_triggers_is_named() {
    let dir = tempfile::tempdir().unwrap();
    let db = tmp_db(&dir, "t.sqlite");
    assert!(run_short(&db).status.success());
    assert!(run_short(&db).status.success());
    let v = json(&cmd(&db, &["verify", "--all", "--json"]));
    assert_eq!(v["ok"], true, "{v}");
    assert_eq!(v["tests"][0]["state"], "intact", "{v}");

    // The database refuses edits of an ended test, from any client.
    let c = raw(&db);
    for (sql, what) in [
        (
            "UPDATE samples SET load_kn = 0 WHERE test_id = 1 AND tick = 10",
            "samples cannot be changed",
        ),
        (
            "DELETE FROM results WHERE test_id = 1",
            "results cannot be deleted",
        ),
        (
            "DELETE FROM samples WHERE test_id = 1",
            "samples cannot be deleted",
        ),
        (
            "UPDATE tests SET status = 'completed' WHERE id = 1",
            "record a correction",
        ),
        ("DELETE FROM tests WHERE id = 1", "cannot be deleted"),
        ("DELETE FROM seals", "seals cannot be deleted"),
    ] {
        let err = c.execute(sql, []).expect_err(sql).to_string();
        assert!(err.contains(what), "{sql}: {err}");
    }
    assert_eq!(json(&cmd(&db, &["verify", "--all", "--json"]))["ok"], true);

    // Behind the triggers' back: drop them and change one sample.
    c.execute_batch(
        "DROP TRIGGER samples_frozen_update; \
         UPDATE samples SET load_kn = load_kn + 1e-9 WHERE test_id = 1 AND tick = 10;",
    )
    .unwrap();
    let o = cmd(&db, &["verify", "--all"]);
    assert_eq!(o.status.code(), Some(1), "{}", stdout(&o));
    let text = stdout(&o);
    // The table: test, state, detail (a header row first).
    let row = |id: &str| {
        text.lines()
            .find(|l| l.split_whitespace().next() == Some(id))
            .unwrap_or_else(|| panic!("no row for test {id}: {text}"))
            .to_string()
    };
    assert!(
        text.lines()
            .next()
            .is_some_and(|l| l.split_whitespace().eq(["test", "state", "detail"])),
        "{text}"
    );
    assert!(
        row("1").split_whitespace().nth(1) == Some("altered")
            && row("1").contains("samples altered"),
        "{text}"
    );
    assert_eq!(row("2").split_whitespace().nth(1), Some("intact"), "{text}");
    assert!(text.contains("samples_frozen_update"), "{text}");

    // A result and a definition text changed: named as such.
    c.execute_batch(
        "DROP TRIGGER results_frozen_update; DROP TRIGGER tests_frozen_update; \
         UPDATE results SET value = 1 WHERE test_id = 2 AND name = 'rms_error_kn'; \
         UPDATE tests SET procedure_text = procedure_text || ' ' WHERE id = 2;",
    )
    .unwrap();
    let v = json(&cmd(&db, &["verify", "2", "--json"]));
    assert_eq!(v["ok"], false);
    assert_eq!(
        v["tests"][0]["altered"],
        serde_json::json!(["definitions", "results"]),
        "{v}"
    );

    // A removed seal breaks the chain.
    c.execute_batch("DROP TRIGGER seals_append_only_delete; DELETE FROM seals WHERE test_id = 1;")
        .unwrap();
    let v = json(&cmd(&db, &["verify", "--all", "--json"]));
    assert!(
        v["chain_breaks"][0].as_str().unwrap().contains("test 2"),
        "{v}"
    );
}

#[test]
fn a_correction_is_a_new_row_and_the_original_stays() {
    let dir = tempfile::tempdir().unwrap();
    let db = tmp_db(&dir, "c.sqlite");
    assert!(run_short(&db).status.success());
    let before = sql(
        &db,
        "SELECT value FROM results WHERE test_id = 1 AND name = 'rms_error_kn'",
    );
    let o = bin()
        .args(["correct", "1", "--result", "rms_error_kn", "--value", "0.5"])
        .args([
            "--reason",
            "transcription check",
            "--operator",
            "qa-lead",
            "--db",
        ])
        .arg(&db)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(
        sql(
            &db,
            "SELECT value FROM results WHERE test_id = 1 AND name = 'rms_error_kn'"
        ),
        before,
        "the stored result is not edited"
    );
    let v = json(&cmd(&db, &["show", "1", "--json"]));
    let c = &v["corrections"][0];
    assert_eq!(
        (
            c["target"].as_str(),
            c["operator"].as_str(),
            c["reason"].as_str()
        ),
        (
            Some("result rms_error_kn"),
            Some("qa-lead"),
            Some("transcription check")
        ),
        "{v}"
    );
    assert!(c["new_value"].as_str().unwrap().starts_with("0.5 "), "{c}");
    assert_eq!(json(&cmd(&db, &["verify", "1", "--json"]))["ok"], true);
    // A correction without a reason, or of a result that does not exist, is refused.
    for args in [
        ["--result", "rms_error_kn", "--reason", " "],
        ["--result", "no_such", "--reason", "x"],
    ] {
        let o = bin()
            .args(["correct", "1", "--value", "1"])
            .args(args)
            .arg("--db")
            .arg(&db)
            .output()
            .unwrap();
        assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
        assert!(stderr(&o).contains("correct: --"), "{}", stderr(&o));
    }
    // Editing the correction behind the triggers is found.
    raw(&db)
        .execute_batch(
            "DROP TRIGGER corrections_append_only_update; UPDATE corrections SET new_value = '9 kN';",
        )
        .unwrap();
    let v = json(&cmd(&db, &["verify", "1", "--json"]));
    assert_eq!(
        v["tests"][0]["altered"],
        serde_json::json!(["corrections"]),
        "{v}"
    );
}

#[test]
fn the_record_keeps_operator_definitions_and_their_hashes() {
    let dir = tempfile::tempdir().unwrap();
    let db = tmp_db(&dir, "p.sqlite");
    let o = run_command(
        &db,
        "elastic",
        "al-d10",
        "pi",
        &["--operator", "j.doe", "--json"],
        &["cycles=1"],
    )
    .output()
    .unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    let v = json(&o);
    assert_eq!(v["operator"], "j.doe");
    assert_eq!(v["overrides"], serde_json::json!(["cycles=1"]));
    let text = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("procedures/elastic.toml"),
    )
    .unwrap();
    let stored = servotest::store::Store::open_readonly(&db)
        .unwrap()
        .get_test(1)
        .unwrap()
        .unwrap();
    assert_eq!(stored.procedure_text, text);
    assert_eq!(stored.procedure_sha256, servotest::store::sha256_hex(&text));
    assert_eq!(v["procedure_sha256"], stored.procedure_sha256);
    assert_eq!(stored.procedure_sha256.len(), 64);
    let spec = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("specimens/al-d10.toml"),
    )
    .unwrap();
    assert_eq!(stored.specimen_text, spec);
    assert_eq!(stored.specimen_sha256, servotest::store::sha256_hex(&spec));
    assert!(!v["host"].as_str().unwrap().is_empty());
}

/// `calibration add` on `db`.
fn calibrate(db: &Path, channel: &str, class: &str, verified: &str, due: &str) -> Output {
    bin()
        .args(["calibration", "add", "--channel", channel, "--class", class])
        .args([
            "--verified",
            verified,
            "--due",
            due,
            "--certificate",
            "LAB-42",
        ])
        .arg("--db")
        .arg(db)
        .output()
        .unwrap()
}

#[test]
fn calibration_in_force_is_recorded_and_overdue_warns() {
    let dir = tempfile::tempdir().unwrap();
    let db = tmp_db(&dir, "cal.sqlite");
    let today = chrono::Utc::now().date_naive();
    let ago = |days: i64| (today - chrono::Duration::days(days)).to_string();
    let ahead = |days: i64| (today + chrono::Duration::days(days)).to_string();
    assert!(
        calibrate(&db, "load", "1", &ago(30), &ahead(335))
            .status
            .success()
    );
    // The extensometer's verification ran out yesterday.
    assert!(
        calibrate(&db, "strain", "0.5", &ago(366), &ago(1))
            .status
            .success()
    );
    let o = run_command(&db, "elastic", "al-d10", "pi", &["--json"], &["cycles=1"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    let err = stderr(&o);
    assert!(
        err.contains("warning: calibration of the strain channel is overdue"),
        "{err}"
    );
    assert!(!err.contains("load channel"), "{err}");
    let v = json(&cmd(&db, &["show", "1", "--json"]));
    let cal = |ch: &str| {
        v["calibrations"]
            .as_array()
            .unwrap()
            .iter()
            .find(|c| c["channel"] == ch)
            .cloned()
            .unwrap()
    };
    assert_eq!(cal("load")["state"], "ok");
    assert_eq!(cal("load")["calibration"]["certificate"], "LAB-42");
    assert_eq!(cal("strain")["state"], "overdue");
    assert_eq!(cal("stroke")["state"], "missing");
    assert!(
        v["warnings"][0]
            .as_str()
            .unwrap()
            .contains("strain channel is overdue"),
        "{v}"
    );
    // A later verification changes no record already made.
    assert!(
        calibrate(&db, "strain", "0.5", &today.to_string(), &ahead(365))
            .status
            .success()
    );
    let v2 = json(&cmd(&db, &["show", "1", "--json"]));
    assert_eq!(v2["calibrations"], v["calibrations"]);
    let list = json(&cmd(&db, &["calibration", "list", "--json"]));
    assert_eq!(list["calibrations"].as_array().unwrap().len(), 3);
    assert_eq!(list["in_force"][1]["state"], "ok", "{list}");
    // Bad values name the option and what is allowed; exit 2.
    for (args, what) in [
        (["wheel", "1", "2026-01-01", "2027-01-01"], "--channel"),
        (["load", "x1", "2026-01-01", "2027-01-01"], "--class"),
        (["load", "1", "2026-13-01", "2027-01-01"], "--verified"),
        (["load", "1", "2026-01-02", "2026-01-01"], "--due"),
    ] {
        let o = calibrate(&db, args[0], args[1], args[2], args[3]);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
        assert!(stderr(&o).contains(what), "{args:?}: {}", stderr(&o));
        assert!(!stderr(&o).contains("panicked"));
    }
}

#[test]
fn require_calibration_refuses_to_start_and_writes_no_record() {
    let dir = tempfile::tempdir().unwrap();
    let db = tmp_db(&dir, "req.sqlite");
    let run = |sets: &[&str]| {
        run_command(&db, "elastic", "al-d10", "pi", &[], sets)
            .output()
            .unwrap()
    };
    let o = run(&["cycles=1", "require_calibration=true"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let err = stderr(&o);
    assert!(err.contains("require_calibration"), "{err}");
    assert!(err.contains("no load calibration is on record"), "{err}");
    assert!(
        !db.exists() || sql(&db, "SELECT count(*) FROM tests") == "0",
        "no record"
    );
    // With both in force but a class 2 load cell, class 1 is still refused.
    let today = chrono::Utc::now().date_naive();
    let from = (today - chrono::Duration::days(10)).to_string();
    let to = (today + chrono::Duration::days(300)).to_string();
    assert!(calibrate(&db, "load", "2", &from, &to).status.success());
    assert!(calibrate(&db, "strain", "1", &from, &to).status.success());
    let o = run(&["cycles=1", "calibration_class=1"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("class 2 but class 1 or better"),
        "{}",
        stderr(&o)
    );
    assert_eq!(sql(&db, "SELECT count(*) FROM tests"), "0");
    // Class 2 accepted, and require_calibration passes.
    let o = run(&[
        "cycles=1",
        "calibration_class=2",
        "require_calibration=true",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(sql(&db, "SELECT count(*) FROM tests"), "1");
}

#[test]
fn a_full_database_stops_the_test_early_and_keeps_its_samples() {
    let dir = tempfile::tempdir().unwrap();
    let db = tmp_db(&dir, "full.sqlite");
    // 32 pages of 16 KiB (24 before db/0010 added a table and an index of
    // a page each, 26 before db/0011 added a table, its key's index and
    // three triggers, 29 before db/0012 added two tables of a page each
    // and the test's 6 KB frame definition): the schema and the test's row fit, and a few of
    // the recorder's half-second commits (500 rows each at 1 ms); then the
    // database is full. Planned: 400 cycles at 0.4 Hz, 1 000 000 ticks in
    // real time, so only a stop by the executive ends the run early.
    let o = run_command(
        &db,
        "elastic",
        "al-d10",
        "pi",
        &["--rig", "nominal", "--realtime", "--json"],
        &[
            "cycles=400",
            "interval_s=0.001",
            // Every tick recorded (the plan is above the per-cycle threshold).
            "record.per_cycle_above_ticks=100000000",
        ],
    )
    .env("SERVOTEST_MAX_PAGE_COUNT", "32")
    .output()
    .unwrap();
    assert_eq!(o.status.code(), Some(3), "{}", stderr(&o));
    let v = json(&o);
    assert_eq!(v["status"], "aborted", "{v}");
    let reason = v["reason"].as_str().unwrap();
    assert!(reason.contains("is full"), "{reason}");
    assert!(
        reason.contains(&db.display().to_string()),
        "names the database: {reason}"
    );
    assert!(reason.contains("controlled unload"), "{reason}");
    let ticks = v["ticks"].as_u64().unwrap();
    assert!(ticks < 1_000_000 / 10, "stopped early: {ticks} ticks");
    let events = v["events"].to_string();
    assert!(events.contains("hydraulics off"), "{events}");
    let kept = v["samples"]["kept"].as_u64().unwrap();
    assert!(kept > 0 && kept < ticks, "{v}");
    assert_eq!(v["samples"]["first_tick"], 0);
    assert_eq!(
        v["samples"]["last_tick"],
        kept - 1,
        "contiguous from tick 0"
    );
    assert_eq!(sql(&db, "PRAGMA integrity_check"), "ok");
    assert!(cmd(&db, &["verify", "--all"]).status.success());
}

/// Expects `out` to be exit 1 with one line on stderr naming `db` and
/// containing `what`, and no panic.
fn refused(out: &Output, db: &Path, what: &str) {
    let err = stderr(out);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(!err.contains("panicked"), "{err}");
    assert_eq!(err.trim_end().lines().count(), 1, "one line: {err}");
    assert!(err.contains(&db.display().to_string()), "path named: {err}");
    assert!(err.contains(what), "{what:?} in: {err}");
}

#[test]
fn bad_database_files_get_one_line_with_the_path() {
    let dir = tempfile::tempdir().unwrap();
    // Not SQLite at all.
    let text = tmp_db(&dir, "notes.sqlite");
    std::fs::write(&text, "sample 1: 20.5 kN\n".repeat(400)).unwrap();
    refused(&run_short(&text), &text, "is not a SQLite database");
    refused(&cmd(&text, &["results"]), &text, "is not a SQLite database");
    // Another application's SQLite file: refused, and not migrated.
    let foreign = tmp_db(&dir, "contacts.sqlite");
    raw(&foreign)
        .execute_batch("CREATE TABLE contacts (name TEXT); INSERT INTO contacts VALUES ('x');")
        .unwrap();
    refused(&run_short(&foreign), &foreign, "not a servotest database");
    refused(&cmd(&foreign, &["show", "1"]), &foreign, "tables contacts");
    let tables: i64 = raw(&foreign)
        .query_row("SELECT count(*) FROM sqlite_master", [], |r| r.get(0))
        .unwrap();
    assert_eq!(tables, 1, "left as it was");
    // Truncated: a real database cut to its first pages.
    let cut = tmp_db(&dir, "cut.sqlite");
    assert!(run_short(&cut).status.success());
    raw(&cut)
        .execute_batch("PRAGMA wal_checkpoint(TRUNCATE)")
        .unwrap();
    let len = std::fs::metadata(&cut).unwrap().len();
    std::fs::OpenOptions::new()
        .write(true)
        .open(&cut)
        .unwrap()
        .set_len(len / 3)
        .unwrap();
    let _ = std::fs::remove_file(dir.path().join("cut.sqlite-wal"));
    let _ = std::fs::remove_file(dir.path().join("cut.sqlite-shm"));
    refused(&run_short(&cut), &cut, "damaged");
}

#[test]
fn read_only_and_locked_databases_get_one_line_with_the_path() {
    use std::os::unix::fs::PermissionsExt as _;
    let dir = tempfile::tempdir().unwrap();
    let db = tmp_db(&dir, "ro.sqlite");
    assert!(run_short(&db).status.success());
    // A read-only file: no run, but every reader works.
    std::fs::set_permissions(&db, std::fs::Permissions::from_mode(0o444)).unwrap();
    refused(&run_short(&db), &db, "is read-only (the file is read-only)");
    assert!(cmd(&db, &["results"]).status.success());
    assert!(cmd(&db, &["verify", "--all"]).status.success());
    std::fs::set_permissions(&db, std::fs::Permissions::from_mode(0o644)).unwrap();
    // A read-only folder.
    let sub = dir.path().join("archive");
    std::fs::create_dir(&sub).unwrap();
    let in_ro = sub.join("a.sqlite");
    assert!(run_short(&in_ro).status.success());
    std::fs::set_permissions(&sub, std::fs::Permissions::from_mode(0o555)).unwrap();
    refused(&run_short(&in_ro), &in_ro, "folder");
    assert!(cmd(&in_ro, &["results"]).status.success());
    std::fs::set_permissions(&sub, std::fs::Permissions::from_mode(0o755)).unwrap();
    // Locked past the busy timeout by another connection's write transaction.
    let c = raw(&db);
    c.execute_batch("BEGIN IMMEDIATE").unwrap();
    let o = run_command(&db, "elastic", "al-d10", "pi", &[], &["cycles=1"])
        .env("SERVOTEST_BUSY_TIMEOUT_MS", "300")
        .stdout(Stdio::null())
        .output()
        .unwrap();
    c.execute_batch("ROLLBACK").unwrap();
    refused(&o, &db, "is locked");
    assert_eq!(
        sql(&db, "SELECT count(*) FROM tests"),
        "1",
        "no half record"
    );
}

#[test]
fn a_dead_run_on_a_read_only_database_reads_interrupted_without_a_write() {
    use std::os::unix::fs::PermissionsExt as _;
    let dir = tempfile::tempdir().unwrap();
    let db = tmp_db(&dir, "dead.sqlite");
    {
        // A test created and left running by a "process" that is gone.
        let h = crate::common::bare_header("s", "p");
        let store = servotest::store::Store::open(&db).unwrap();
        store.create_test(&h, "h", "v", "r").unwrap();
        // While the store (the writer) lives, readers see it running.
        let v = json(&cmd(&db, &["results", "--json"]));
        assert_eq!(v[0]["status"], "running", "{v}");
    }
    std::fs::set_permissions(&db, std::fs::Permissions::from_mode(0o444)).unwrap();
    let v = json(&cmd(&db, &["results", "--json"]));
    assert_eq!(v[0]["status"], "interrupted", "{v}");
    assert!(
        v[0]["reason"].as_str().unwrap().contains("read-only"),
        "{v}"
    );
    let o = cmd(&db, &["sql", "SELECT status FROM tests"]);
    assert!(
        stderr(&o).contains("test 1 is stored `running`"),
        "{}",
        stderr(&o)
    );
    std::fs::set_permissions(&db, std::fs::Permissions::from_mode(0o644)).unwrap();
    assert_eq!(sql(&db, "SELECT status FROM tests"), "interrupted");
}

/// The `definitions` queries of servotest-seal-v1 and v2, as
/// docs/reference/record-internals.md states them.
pub(super) const V1_DEFINITIONS: [&str; 2] = [
    "SELECT id, created, host, software_version, git_revision, specimen, procedure, controller, \
     rig, seed, procedure_json, specimen_json, controller_json, rig_json, status, reason, ticks, \
     duration_s, finished, operator, procedure_text, procedure_sha256, specimen_text, \
     specimen_sha256, overrides_json, warnings_json FROM tests WHERE id = ?1",
    "SELECT channel, calibration_id, class, verified, due, certificate, state \
     FROM test_calibrations WHERE test_id = ?1 ORDER BY channel",
];

/// One part's digest as `src/store/seal.rs` states the layout, recomputed
/// here with `sha2` alone (what an auditor would write): each value a type
/// tag and its bytes, each row ending `0xff`, the queries in turn.
pub(super) fn stated_digest(c: &Connection, id: i64, queries: &[&str]) -> [u8; 32] {
    use rusqlite::types::ValueRef;
    use sha2::{Digest, Sha256};
    let mut h = Sha256::new();
    for q in queries {
        let mut stmt = c.prepare(q).unwrap();
        let n = stmt.column_count();
        let mut rows = stmt.query([id]).unwrap();
        while let Some(row) = rows.next().unwrap() {
            for i in 0..n {
                match row.get_ref(i).unwrap() {
                    ValueRef::Null => h.update([0u8]),
                    ValueRef::Integer(v) => {
                        h.update([1u8]);
                        h.update(v.to_le_bytes());
                    }
                    ValueRef::Real(v) => {
                        h.update([2u8]);
                        h.update(v.to_bits().to_le_bytes());
                    }
                    ValueRef::Text(t) => {
                        h.update([3u8]);
                        h.update((t.len() as u64).to_le_bytes());
                        h.update(t);
                    }
                    ValueRef::Blob(b) => {
                        h.update([4u8]);
                        h.update((b.len() as u64).to_le_bytes());
                        h.update(b);
                    }
                }
            }
            h.update([0xffu8]);
        }
    }
    h.finalize().into()
}

/// The seal over five stored digests (hex), as the module doc states it.
pub(super) fn stated_seal(algorithm: &str, id: i64, digests: &[String; 5], prev: &str) -> String {
    use sha2::{Digest, Sha256};
    let mut h = Sha256::new();
    h.update(algorithm.as_bytes());
    h.update(id.to_le_bytes());
    for d in digests {
        let bytes: Vec<u8> = (0..d.len())
            .step_by(2)
            .map(|i| u8::from_str_radix(&d[i..i + 2], 16).unwrap())
            .collect();
        h.update(&bytes);
    }
    h.update(prev.as_bytes());
    h.finalize().iter().map(|b| format!("{b:02x}")).collect()
}

/// New seals (servotest-seal-v3, as v2) cover the rainflow histogram in
/// the `cycles` digest, recomputed here from the stated layout; a changed
/// bin is named `cycles altered`. A record sealed before (servotest-seal-v1,
/// without the histogram, and without the frame in its `definitions`)
/// still verifies by its own algorithm, and an algorithm servotest does
/// not know is an altered seal.
#[test]
fn seals_cover_the_rainflow_histogram_and_old_seals_verify_by_their_own_algorithm() {
    let dir = tempfile::tempdir().unwrap();
    let db = tmp_db(&dir, "t.sqlite");
    let o = run_command(
        &db,
        "fatigue",
        "al-d10",
        "pi",
        &["--json"],
        &["cycles=40", "rainflow.enabled=true"],
    )
    .output()
    .unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    let c = raw(&db);
    let bins: i64 = c
        .query_row("SELECT count(*) FROM rainflow WHERE test_id = 1", [], |r| {
            r.get(0)
        })
        .unwrap();
    assert!(bins > 0, "the run counted no rainflow bins");
    let seal_row = |c: &Connection| -> (String, [String; 5], String, String) {
        c.query_row(
            "SELECT algorithm, definitions_sha256, samples_sha256, results_sha256, \
             events_sha256, cycles_sha256, prev_seal, seal FROM seals WHERE test_id = 1",
            [],
            |r| {
                Ok((
                    r.get(0)?,
                    [r.get(1)?, r.get(2)?, r.get(3)?, r.get(4)?, r.get(5)?],
                    r.get(6)?,
                    r.get(7)?,
                ))
            },
        )
        .unwrap()
    };
    let (alg, digests, prev, seal) = seal_row(&c);
    assert_eq!(alg, "servotest-seal-v3");
    let cycles = "SELECT cycle, t_end_s, peak_kn, valley_kn, demand_peak_kn, demand_valley_kn, \
                  peak_error_kn, valley_error_kn, ise_v2s, stiffness_n_per_mm FROM cycles \
                  WHERE test_id = ?1 ORDER BY cycle";
    let decimation = "SELECT first_tick, last_tick, factor, rows_kept, rows_skipped \
                      FROM decimation WHERE test_id = ?1 ORDER BY first_tick";
    let rainflow = "SELECT range_kn, mean_kn, count FROM rainflow WHERE test_id = ?1 \
                    ORDER BY range_kn, mean_kn";
    let hex = |d: [u8; 32]| -> String { d.iter().map(|b| format!("{b:02x}")).collect() };
    let v2 = hex(stated_digest(&c, 1, &[cycles, decimation, rainflow]));
    assert_eq!(
        v2, digests[4],
        "the cycles digest is not the stated v2 layout"
    );
    assert_eq!(stated_seal(&alg, 1, &digests, &prev), seal);
    let verify = || json(&cmd(&db, &["verify", "--all", "--json"]));
    assert_eq!(verify()["tests"][0]["state"], "intact");

    // One bin changed behind the triggers' back.
    c.execute_batch(
        "DROP TRIGGER rainflow_frozen_update; \
         UPDATE rainflow SET count = count + 0.5 WHERE test_id = 1 \
           AND range_kn = (SELECT max(range_kn) FROM rainflow WHERE test_id = 1);",
    )
    .unwrap();
    let v = verify();
    assert_eq!(
        v["tests"][0]["altered"],
        serde_json::json!(["cycles"]),
        "{v}"
    );

    // The same record sealed as v1 (the layout before, without the
    // histogram, and its definitions without the frame) verifies intact
    // by v1, the changed bin unseen by it.
    let v1 = hex(stated_digest(&c, 1, &[cycles, decimation]));
    let mut d1 = digests.clone();
    d1[4] = v1;
    d1[0] = hex(stated_digest(&c, 1, &V1_DEFINITIONS));
    let seal1 = stated_seal("servotest-seal-v1", 1, &d1, &prev);
    c.execute_batch("DROP TRIGGER seals_append_only_update;")
        .unwrap();
    c.execute(
        "UPDATE seals SET algorithm = 'servotest-seal-v1', cycles_sha256 = ?1, seal = ?2, \
         definitions_sha256 = ?3 WHERE test_id = 1",
        rusqlite::params![d1[4], seal1, d1[0]],
    )
    .unwrap();
    let v = verify();
    assert_eq!(v["tests"][0]["state"], "intact", "{v}");

    // An algorithm servotest does not know.
    c.execute(
        "UPDATE seals SET algorithm = 'servotest-seal-v9' WHERE test_id = 1",
        [],
    )
    .unwrap();
    let v = verify();
    assert_eq!(v["tests"][0]["altered"], serde_json::json!(["seal"]), "{v}");
    assert!(
        v["tests"][0]["detail"]
            .as_str()
            .is_some_and(|d| d.contains("servotest-seal-v9")),
        "{v}"
    );
}
