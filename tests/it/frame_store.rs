//! The lab store's side of frames (issue 33, item 7): `--frame` names a
//! definition and the record is labelled with its id; a test records the
//! definition it ran on (text and SHA-256, inside its seal, shown by
//! `show --json`); calibrations belong to transducers, so a calibration of
//! one load cell does not count for a frame with another.

use std::path::Path;

use crate::common;
use crate::integrity::{V1_DEFINITIONS, stated_digest, stated_seal};

/// The shipped esh-thesis definition's path.
fn thesis_file() -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("frames/esh-thesis.toml")
}

/// A frame definition `id`: frames/esh-thesis.toml with its `id` changed
/// and each `(from, to)` of `edits` replaced, written to `dir/ID.toml`
/// (once); its path, to give as `--frame` (the tests of the lab store that
/// used bare labels name such copies).
pub fn frame_def(dir: &Path, id: &str, edits: &[(&str, &str)]) -> String {
    let path = dir.join(format!("{id}.toml"));
    if !path.exists() {
        let mut text = std::fs::read_to_string(thesis_file()).unwrap().replacen(
            "id = \"esh-thesis\"",
            &format!("id = \"{id}\""),
            1,
        );
        for (from, to) in edits {
            assert!(text.contains(from), "{from} is not in esh-thesis.toml");
            text = text.replace(from, to);
        }
        std::fs::write(&path, text).unwrap();
    }
    path.to_str().unwrap().to_string()
}

fn sha256_hex(bytes: &[u8]) -> String {
    use sha2::{Digest, Sha256};
    Sha256::digest(bytes)
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect()
}

fn show(db: &Path, id: i64) -> serde_json::Value {
    common::json(&common::on_db(db, &["show", &id.to_string(), "--json"]))
}

fn run_on(db: &Path, args: &[&str], sets: &[&str]) -> std::process::Output {
    common::run_command(db, "elastic", "al-d10", "pi", args, sets)
        .output()
        .unwrap()
}

fn stderr(o: &std::process::Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Without `--frame` a test runs on esh-thesis and is labelled
/// `esh-thesis` (not the host name); with `--frame PATH` it is labelled
/// with the definition's id. Each records the exact text and its SHA-256,
/// shown by `show --json`; one row per distinct definition.
#[test]
fn a_test_records_the_frame_definition_it_ran_on() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("f.sqlite");
    let copy = frame_def(dir.path(), "esh-copy", &[]);
    for args in [
        &[][..],
        &["--frame", &copy][..],
        &["--frame", "esh-thesis"][..],
    ] {
        let o = run_on(&db, args, &["cycles=1"]);
        assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    }
    let thesis = std::fs::read(thesis_file()).unwrap();
    let t1 = show(&db, 1);
    assert_eq!(t1["frame"], "esh-thesis");
    assert_eq!(t1["frame_definition"]["id"], "esh-thesis");
    assert_eq!(t1["frame_definition"]["sha256"], sha256_hex(&thesis));
    assert_eq!(
        t1["frame_definition"]["text"].as_str().unwrap().as_bytes(),
        thesis
    );
    let t2 = show(&db, 2);
    assert_eq!(t2["frame"], "esh-copy");
    assert_eq!(t2["frame_definition"]["id"], "esh-copy");
    let copy_text = std::fs::read(&copy).unwrap();
    assert_eq!(t2["frame_definition"]["sha256"], sha256_hex(&copy_text));
    assert_eq!(show(&db, 3)["frame_definition"], t1["frame_definition"]);
    assert_eq!(common::sql1(&db, "SELECT count(*) FROM frames"), "2");
    let human = String::from_utf8_lossy(&common::on_db(&db, &["show", "2"]).stdout).into_owned();
    assert!(
        human.contains(&format!(
            "frame: esh-copy (definition sha256 {})",
            sha256_hex(&copy_text)
        )),
        "{human}"
    );
}

/// The seal (servotest-seal-v3) covers the frame label and definition, as
/// record-internals.md states the `definitions` part; a definition changed
/// behind the triggers' back is `definitions altered`, and the triggers
/// refuse the change.
#[test]
fn the_frame_definition_is_inside_the_seal() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("f.sqlite");
    let o = run_on(&db, &[], &["cycles=1"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let c = rusqlite::Connection::open(&db).unwrap();
    let (alg, defs, digests, prev, seal): (String, String, [String; 5], String, String) = c
        .query_row(
            "SELECT algorithm, definitions_sha256, definitions_sha256, samples_sha256, \
             results_sha256, events_sha256, cycles_sha256, prev_seal, seal FROM seals \
             WHERE test_id = 1",
            [],
            |r| {
                Ok((
                    r.get(0)?,
                    r.get(1)?,
                    [r.get(2)?, r.get(3)?, r.get(4)?, r.get(5)?, r.get(6)?],
                    r.get(7)?,
                    r.get(8)?,
                ))
            },
        )
        .unwrap();
    assert_eq!(alg, "servotest-seal-v3");
    let calibrations = V1_DEFINITIONS[1].replace(", state FROM", ", state, serial FROM");
    let frame = "SELECT i.frame, f.sha256, f.text FROM test_identity i \
                 LEFT JOIN test_frame tf ON tf.test_id = i.test_id \
                 LEFT JOIN frames f ON f.sha256 = tf.frame_sha256 WHERE i.test_id = ?1";
    let stated = stated_digest(&c, 1, &[V1_DEFINITIONS[0], &calibrations, frame]);
    let hex: String = stated.iter().map(|b| format!("{b:02x}")).collect();
    assert_eq!(
        hex, defs,
        "the definitions digest is not the stated v3 layout"
    );
    assert_eq!(stated_seal(&alg, 1, &digests, &prev), seal);
    for (sql, what) in [
        ("UPDATE frames SET text = text || ' '", "append-only"),
        ("DELETE FROM frames", "append-only"),
        (
            "UPDATE test_frame SET frame_sha256 = 'x'",
            "cannot be changed",
        ),
        ("DELETE FROM test_frame", "cannot be deleted"),
    ] {
        let e = c.execute(sql, []).expect_err(sql).to_string();
        assert!(e.contains(what), "{sql}: {e}");
    }
    c.execute_batch(
        "DROP TRIGGER frames_append_only_update; \
         UPDATE frames SET text = replace(text, 'noise_v = 0.003', 'noise_v = 0.001');",
    )
    .unwrap();
    let v = common::json(&common::on_db(&db, &["verify", "--all", "--json"]));
    assert_eq!(
        v["tests"][0]["altered"],
        serde_json::json!(["definitions"]),
        "{v}"
    );
    assert_eq!(
        v["missing_triggers"],
        serde_json::json!(["frames_append_only_update"])
    );
}

/// A record made without a frame definition (as before db/0012) reads as
/// "not recorded" and is labelled esh-thesis; a calibration row from before
/// calibrations named their transducer (serial '') counts for esh-thesis's
/// transducers and no other frame's.
#[test]
fn old_records_and_old_calibrations_keep_working() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("f.sqlite");
    {
        let store = servotest::store::Store::open(&db).unwrap();
        let id = store
            .create_test(&common::bare_header("s", "p"), "h", "v", "r")
            .unwrap();
        store
            .finish_test(
                id,
                &servotest::record::TestOutcome {
                    status: servotest::record::Status::Completed,
                    reason: String::new(),
                    ticks: 0,
                    duration_s: 0.0,
                    results: vec![],
                },
            )
            .unwrap();
    }
    let t = show(&db, 1);
    assert_eq!(t["frame"], "esh-thesis");
    assert!(t["frame_definition"].is_null(), "{t}");
    let human = String::from_utf8_lossy(&common::on_db(&db, &["show", "1"]).stdout).into_owned();
    assert!(
        human.contains("frame: esh-thesis (definition not recorded)"),
        "{human}"
    );
    // Calibration rows as entered before db/0012.
    let c = rusqlite::Connection::open(&db).unwrap();
    c.execute_batch(
        "INSERT INTO calibrations (channel, class, verified, due, certificate, operator, created) \
         VALUES ('load', 0.5, '2026-01-10', '2099-01-10', 'old', 'x', '2026-01-10T00:00:00Z'), \
                ('strain', 1, '2026-01-10', '2099-01-10', 'old', 'x', '2026-01-10T00:00:00Z');",
    )
    .unwrap();
    let other = frame_def(
        dir.path(),
        "esh-other",
        &[("esh-thesis-load-cell-0", "lc-other-7")],
    );
    let ok = run_on(&db, &[], &["cycles=1", "require_calibration=true"]);
    assert_eq!(ok.status.code(), Some(0), "{}", stderr(&ok));
    let t = show(&db, 2);
    assert_eq!(t["calibrations"][0]["state"], "ok", "{t}");
    assert_eq!(t["calibrations"][0]["serial"], "esh-thesis-load-cell-0");
    let refused = run_on(
        &db,
        &["--frame", &other],
        &["cycles=1", "require_calibration=true"],
    );
    assert_eq!(refused.status.code(), Some(2), "{}", stderr(&refused));
}

/// Issue 33's check: calibrate esh-thesis's load cell (and extensometer),
/// then a copy of esh-thesis with another load-cell serial and
/// `require_calibration=true` is refused, exit 2, the message naming the
/// frame, the channel and both serials; esh-thesis itself starts.
#[test]
fn a_calibration_of_one_load_cell_does_not_count_for_a_frame_with_another() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("f.sqlite");
    for channel in ["load", "strain"] {
        let o = common::on_db(
            &db,
            &[
                "calibration",
                "add",
                "--channel",
                channel,
                "--class",
                "0.5",
                "--verified",
                "2026-01-10",
                "--due",
                "2099-01-10",
            ],
        );
        assert!(o.status.success(), "{}", stderr(&o));
    }
    let list = common::json(&common::on_db(&db, &["calibration", "list", "--json"]));
    assert_eq!(list["calibrations"][0]["frame"], "esh-thesis");
    assert_eq!(list["calibrations"][0]["serial"], "esh-thesis-load-cell-0");
    let other = frame_def(
        dir.path(),
        "esh-other-cell",
        &[(
            "serial = \"esh-thesis-load-cell-0\"",
            "serial = \"LC-2291-B\"",
        )],
    );
    let o = run_on(
        &db,
        &["--frame", &other],
        &["cycles=1", "require_calibration=true"],
    );
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{err}");
    for needed in [
        "frame \"esh-other-cell\"",
        "load channel",
        "\"LC-2291-B\"",
        "\"esh-thesis-load-cell-0\"",
    ] {
        assert!(err.contains(needed), "{needed}: {err}");
    }
    assert_eq!(
        common::sql1(&db, "SELECT count(*) FROM tests"),
        "0",
        "a refused test leaves no record"
    );
    let o = run_on(&db, &[], &["cycles=1", "require_calibration=true"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let t = show(&db, 1);
    assert_eq!(t["calibrations"][0]["channel"], "load");
    assert_eq!(t["calibrations"][0]["state"], "ok");
    // The copy's extensometer has esh-thesis's serial: its calibration
    // counts there, and `calibration list --frame` says which is missing.
    let list = common::json(&common::on_db(
        &db,
        &["calibration", "list", "--json", "--frame", &other],
    ));
    assert_eq!(list["frame"], "esh-other-cell");
    assert_eq!(list["in_force"][0]["serial"], "LC-2291-B");
    assert_eq!(list["in_force"][0]["state"], "missing");
    assert_eq!(list["in_force"][1]["state"], "ok");
}

/// A `--frame` or `SERVOTEST_FRAME` that names no definition is an error
/// (exit 2) naming the folders searched; no record is made. A calibration
/// of a channel the frame lacks needs `--serial`.
#[test]
fn a_frame_name_without_a_definition_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("f.sqlite");
    let shipped = Path::new(env!("CARGO_MANIFEST_DIR")).join("frames");
    let o = run_on(&db, &["--frame", "frame-a"], &["cycles=1"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(
        stderr(&o).contains(&shipped.display().to_string()),
        "{}",
        stderr(&o)
    );
    let o = common::run_command(&db, "elastic", "al-d10", "pi", &[], &["cycles=1"])
        .env("SERVOTEST_FRAME", "frame-env")
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("frame-env"), "{}", stderr(&o));
    assert!(!db.exists(), "no record");
    let add = |extra: &[&str]| {
        let mut args = vec![
            "calibration",
            "add",
            "--frame",
            "actuator-rig",
            "--channel",
            "load",
            "--class",
            "1",
            "--verified",
            "2026-01-10",
            "--due",
            "2099-01-10",
        ];
        args.extend_from_slice(extra);
        common::on_db(&db, &args)
    };
    let o = add(&[]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("has no \"load\" channel"),
        "{}",
        stderr(&o)
    );
    let o = add(&["--serial", "LC-spare-1"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let list = common::json(&common::on_db(&db, &["calibration", "list", "--json"]));
    assert_eq!(list["calibrations"][0]["frame"], "actuator-rig");
    assert_eq!(list["calibrations"][0]["serial"], "LC-spare-1");
}
