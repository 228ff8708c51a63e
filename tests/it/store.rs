//! Integration tests of the SQLite test record (`servotest::store`).

use std::path::{Path, PathBuf};

use servotest::record::{ResultValue, Sample, Status, TestHeader, TestOutcome};
use servotest::store::{
    INTERRUPTED_REASON, Recorder, RecorderStats, SCHEMA_VERSION, Store, StoreError, TestFilter,
};

use crate::common::allocations_on_this_thread as allocs_on_this_thread;

mod query;

fn db_path(dir: &tempfile::TempDir) -> PathBuf {
    dir.path().join("nested/dir/record.db")
}

fn header(specimen: &str, procedure: &str, controller: &str, seed: u64) -> TestHeader {
    TestHeader {
        specimen: specimen.into(),
        procedure: procedure.into(),
        controller: controller.into(),
        rig: "esh".into(),
        seed,
        procedure_json: serde_json::json!({"name": procedure, "cycles": 10, "amplitude_kn": 12.5}),
        specimen_json: serde_json::json!({"name": specimen, "stiffness_kn_per_mm": 80.0}),
        controller_json: serde_json::json!({"kind": controller, "gains": [0.1, 0.2]}),
        rig_json: serde_json::json!({"kind": "esh", "interval_s": 0.001}),
    }
}

fn sample(k: u64) -> Sample {
    let t = k as f64 * 0.001;
    Sample {
        tick: k,
        t_s: t,
        demand_v: (t * 6.0).sin(),
        model_v: (t * 6.0 - 0.1).sin() * 0.99,
        load_v: (t * 6.0 - 0.12).sin() * 0.98 + 1e-7 * k as f64,
        load_kn: 5.0 * (t * 6.0 - 0.12).sin() * 0.98,
        stroke_mm: 0.1 / 3.0 * t,
        strain: 1e-6 * k as f64,
        command_v: -0.3 + t / 7.0,
        gain_k1: 1.0 / (1.0 + t),
        gain_k2: 0.0,
        gain_kr: t.sqrt(),
    }
}

fn outcome(status: Status, results: &[(&str, f64, &str)]) -> TestOutcome {
    TestOutcome {
        status,
        reason: "10 cycles done".into(),
        ticks: 12_345,
        duration_s: 12.345,
        results: results
            .iter()
            .map(|&(name, value, unit)| ResultValue {
                name: name.into(),
                value,
                unit: unit.into(),
            })
            .collect(),
    }
}

/// One integer from a read-only query.
fn scalar(store: &Store, sql: &str) -> i64 {
    let t = store.query_readonly(sql).expect(sql);
    assert_eq!(t.rows.len(), 1, "{sql}");
    t.rows[0][0].parse().expect("integer")
}

fn raw_user_version(path: &Path) -> i64 {
    rusqlite::Connection::open(path)
        .and_then(|c| c.pragma_query_value(None, "user_version", |r| r.get(0)))
        .expect("user_version")
}

#[test]
fn migrations_create_tables_and_set_user_version() {
    let dir = tempfile::tempdir().unwrap();
    let path = db_path(&dir);
    let store = Store::open(&path).unwrap();
    assert!(path.exists(), "parent directories and file created");
    let tables = store
        .query_readonly("SELECT name FROM sqlite_master WHERE type = 'table' ORDER BY name")
        .unwrap();
    let names: Vec<&str> = tables.rows.iter().map(|r| r[0].as_str()).collect();
    assert_eq!(
        names,
        [
            "calibrations",
            "campaign_tests",
            "corrections",
            "cycles",
            "decimation",
            "events",
            "frames",
            "identifications",
            "rainflow",
            "results",
            "samples",
            "seals",
            "test_calibrations",
            "test_frame",
            "test_identity",
            "test_series",
            "tests",
            "tunings"
        ]
    );
    // One version per migration file db/NNNN_*.sql (the lead renumbers
    // them at merges, so the count is not written here).
    let files = std::fs::read_dir(Path::new(env!("CARGO_MANIFEST_DIR")).join("db"))
        .unwrap()
        .filter(|e| {
            e.as_ref()
                .is_ok_and(|e| e.file_name().to_string_lossy().ends_with(".sql"))
        })
        .count();
    assert_eq!(SCHEMA_VERSION, files as i64);
    assert_eq!(scalar(&store, "PRAGMA user_version"), SCHEMA_VERSION);
    let mode: String = rusqlite::Connection::open(&path)
        .and_then(|c| c.pragma_query_value(None, "journal_mode", |r| r.get(0)))
        .unwrap();
    assert_eq!(mode, "wal");
    assert_eq!(scalar(&store, "PRAGMA foreign_keys"), 1);
    assert_eq!(scalar(&store, "PRAGMA synchronous"), 1, "NORMAL");
    drop(store);
    // Reopening does not migrate again (CREATE TABLE would fail).
    let store = Store::open(&path).unwrap();
    assert_eq!(scalar(&store, "PRAGMA user_version"), SCHEMA_VERSION);
    assert_eq!(store.interrupted_on_open(), 0);
}

#[test]
fn newer_schema_is_refused_and_left_alone() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("future.db");
    rusqlite::Connection::open(&path)
        .and_then(|c| c.pragma_update(None, "user_version", 999))
        .unwrap();
    for result in [Store::open(&path), Store::open_readonly(&path)] {
        let err = result.expect_err("newer schema must be refused");
        assert!(
            matches!(
                err,
                StoreError::SchemaTooNew {
                    found: 999,
                    supported: SCHEMA_VERSION,
                    ..
                }
            ),
            "{err:?}"
        );
        let msg = err.to_string();
        assert!(
            msg.contains(&format!(
                "database schema version 999 is newer than this servotest supports ({SCHEMA_VERSION}); upgrade servotest"
            )),
            "{msg}"
        );
        assert!(msg.contains("future.db"), "{msg}");
    }
    assert_eq!(raw_user_version(&path), 999);
    let tables: i64 = rusqlite::Connection::open(&path)
        .and_then(|c| c.query_row("SELECT count(*) FROM sqlite_master", [], |r| r.get(0)))
        .unwrap();
    assert_eq!(tables, 0, "nothing was created in the refused database");
}

#[test]
fn open_readonly_requires_an_existing_file_and_cannot_write() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("missing.db");
    let err = Store::open_readonly(&path).expect_err("missing file");
    assert!(matches!(err, StoreError::NotFound { .. }), "{err:?}");
    assert!(!path.exists(), "open_readonly must not create the file");

    let id = Store::open(&path)
        .and_then(|s| s.create_test(&header("s", "p", "mcs", 1), "h", "v", "r"))
        .unwrap();
    let ro = Store::open_readonly(&path).unwrap();
    assert_eq!(ro.get_test(id).unwrap().unwrap().status, Status::Running);
    assert_eq!(ro.interrupted_on_open(), 0, "read-only open marks nothing");
    assert!(
        ro.create_test(&header("s", "p", "mcs", 2), "h", "v", "r")
            .is_err()
    );
    assert!(
        ro.finish_test(id, &outcome(Status::Completed, &[]))
            .is_err()
    );
    assert_eq!(scalar(&ro, "SELECT count(*) FROM tests"), 1);
}

#[test]
fn create_finish_get_round_trip() {
    let dir = tempfile::tempdir().unwrap();
    let store = Store::open(&db_path(&dir)).unwrap();
    let h = header("al6061-a", "sine-10", "mcs", u64::MAX - 6);
    let id = store
        .create_test(&h, "bench-3", "0.1.0", "abc1234")
        .unwrap();

    let t = store.get_test(id).unwrap().expect("stored");
    assert_eq!(t.id, id);
    assert_eq!(t.status, Status::Running);
    assert_eq!(
        (t.reason.as_str(), t.ticks, t.finished.as_deref()),
        ("", 0, None)
    );
    assert_eq!(
        (
            t.host.as_str(),
            t.software_version.as_str(),
            t.git_revision.as_str()
        ),
        ("bench-3", "0.1.0", "abc1234")
    );
    assert_eq!(
        (
            t.specimen.as_str(),
            t.procedure.as_str(),
            t.controller.as_str(),
            t.rig.as_str()
        ),
        ("al6061-a", "sine-10", "mcs", "esh")
    );
    assert_eq!(t.seed, u64::MAX - 6, "seeds above i64::MAX survive");
    assert_eq!(t.procedure_json, h.procedure_json);
    assert_eq!(t.specimen_json, h.specimen_json);
    assert_eq!(t.controller_json, h.controller_json);
    assert_eq!(t.rig_json, h.rig_json);
    assert!(t.results.is_empty());
    let c = t.created.as_bytes();
    assert_eq!(c.len(), 20, "{}", t.created);
    assert_eq!(
        (c[4], c[7], c[10], c[13], c[16], c[19]),
        (b'-', b'-', b'T', b':', b':', b'Z')
    );

    // Results come back in the order given (not sorted by name), NaN included.
    let first = outcome(
        Status::Fractured,
        &[
            ("rms_error_kn", 0.25, "kN"),
            ("ise_v2s", 1.5e-3, "V^2 s"),
            ("cycles_to_failure", f64::NAN, "1 (no fracture seen)"),
        ],
    );
    store.finish_test(id, &first).unwrap();
    let t = store.get_test(id).unwrap().unwrap();
    assert_eq!(t.status, Status::Fractured);
    assert_eq!(t.reason, "10 cycles done");
    assert_eq!((t.ticks, t.duration_s), (12_345, 12.345));
    assert_eq!(t.finished.as_ref().map(String::len), Some(20));
    let names: Vec<&str> = t.results.iter().map(|r| r.name.as_str()).collect();
    assert_eq!(names, ["rms_error_kn", "ise_v2s", "cycles_to_failure"]);
    assert_eq!(t.results[..2], first.results[..2]);
    assert!(t.results[2].value.is_nan());
    assert_eq!(t.results[2].unit, "1 (no fracture seen)");

    // Finishing again is refused: the record is sealed and frozen.
    let err = store
        .finish_test(id, &outcome(Status::Completed, &[("peak_kn", 49.5, "kN")]))
        .expect_err("finished twice");
    assert!(matches!(err, StoreError::Sealed { .. }), "{err:?}");
    let t = store.get_test(id).unwrap().unwrap();
    assert_eq!((t.status, t.results.len()), (Status::Fractured, 3));
    assert!(t.seal.is_some(), "sealed when it ended");

    // A duplicate result name fails and changes nothing (one transaction).
    let id2 = store
        .create_test(&h, "bench-3", "0.1.0", "abc1234")
        .unwrap();
    let dup = outcome(Status::Limit, &[("a", 1.0, "1"), ("a", 2.0, "1")]);
    let err = store.finish_test(id2, &dup).expect_err("duplicate result");
    assert!(matches!(err, StoreError::DuplicateResult { .. }), "{err:?}");
    let t = store.get_test(id2).unwrap().unwrap();
    assert_eq!((t.status, t.results.len()), (Status::Running, 0));

    assert!(store.get_test(id + 100).unwrap().is_none());
    let err = store
        .finish_test(id + 100, &outcome(Status::Completed, &[]))
        .expect_err("no such test");
    assert!(
        matches!(err, StoreError::NoSuchTest(n) if n == id + 100),
        "{err:?}"
    );
    assert_eq!(err.to_string(), format!("no test with id {}", id + 100));
}

#[test]
fn list_filters_and_orders_by_creation() {
    let dir = tempfile::tempdir().unwrap();
    let store = Store::open(&db_path(&dir)).unwrap();
    let specs = [
        ("a", "sine", "mcs"),
        ("b", "sine", "pi"),
        ("a", "ramp", "pi"),
        ("a", "sine", "mcs"),
    ];
    let ids: Vec<i64> = specs
        .iter()
        .enumerate()
        .map(|(i, (s, p, c))| {
            store
                .create_test(&header(s, p, c, i as u64), "h", "v", "r")
                .unwrap()
        })
        .collect();
    store
        .finish_test(ids[1], &outcome(Status::Completed, &[]))
        .unwrap();
    store
        .finish_test(ids[3], &outcome(Status::Limit, &[]))
        .unwrap();

    let list = |f: TestFilter| -> Vec<i64> {
        store
            .list_tests(&f)
            .unwrap()
            .into_iter()
            .map(|t| t.id)
            .collect()
    };
    let some = |s: &str| Some(s.to_string());
    assert_eq!(list(TestFilter::default()), ids);
    assert_eq!(
        list(TestFilter {
            specimen: some("a"),
            ..Default::default()
        }),
        [ids[0], ids[2], ids[3]]
    );
    assert_eq!(
        list(TestFilter {
            specimen: some("a"),
            procedure: some("sine"),
            controller: some("mcs"),
            ..Default::default()
        }),
        [ids[0], ids[3]]
    );
    assert_eq!(
        list(TestFilter {
            controller: some("pi"),
            status: some("running"),
            ..Default::default()
        }),
        [ids[2]]
    );
    assert_eq!(
        list(TestFilter {
            status: some("limit"),
            ..Default::default()
        }),
        [ids[3]]
    );
    assert!(
        list(TestFilter {
            specimen: some("zzz"),
            ..Default::default()
        })
        .is_empty()
    );
    let err = store
        .list_tests(&TestFilter {
            status: some("complete"),
            ..Default::default()
        })
        .expect_err("typo in status");
    assert!(matches!(err, StoreError::UnknownStatus(_)), "{err:?}");

    let all = store.list_tests(&TestFilter::default()).unwrap();
    let b = &all[1];
    assert_eq!(
        (
            b.specimen.as_str(),
            b.procedure.as_str(),
            b.controller.as_str(),
            b.rig.as_str()
        ),
        ("b", "sine", "pi", "esh")
    );
    assert_eq!((b.seed, b.status, b.ticks), (1, Status::Completed, 12_345));
    assert_eq!(b.reason, "10 cycles done");
    let json = serde_json::to_value(b).unwrap();
    assert_eq!(json["status"], "completed");
}

#[test]
fn running_test_is_marked_interrupted_on_reopen_with_samples_kept() {
    let dir = tempfile::tempdir().unwrap();
    let path = db_path(&dir);
    let (dead, done) = {
        let mut store = Store::open(&path).unwrap();
        let dead = store
            .create_test(&header("s", "p", "mcs", 7), "h", "v", "r")
            .unwrap();
        let done = store
            .create_test(&header("s", "p", "pi", 8), "h", "v", "r")
            .unwrap();
        let samples: Vec<Sample> = (0..250).map(sample).collect();
        store.insert_samples(dead, &samples).unwrap();
        store
            .finish_test(done, &outcome(Status::Completed, &[]))
            .unwrap();
        // The recorder's own connection must not mark its running test.
        let rec = Recorder::start(&path, dead, 16).unwrap();
        assert_eq!(
            store.get_test(dead).unwrap().unwrap().status,
            Status::Running
        );
        assert_eq!(
            rec.finish().unwrap(),
            RecorderStats {
                max_factor: 1,
                ..RecorderStats::default()
            }
        );
        (dead, done)
        // Dropped without finish_test: the process "died".
    };
    let store = Store::open(&path).unwrap();
    assert_eq!(store.interrupted_on_open(), 1);
    let t = store.get_test(dead).unwrap().unwrap();
    assert_eq!(t.status, Status::Interrupted);
    assert_eq!(t.reason, INTERRUPTED_REASON);
    assert_eq!(
        t.reason,
        "the process recording it ended before the test did (found by its released lock)"
    );
    assert_eq!(t.ticks, 250, "last recorded tick + 1");
    assert_eq!(t.duration_s, sample(249).t_s);
    assert_eq!(t.finished, None);
    assert_eq!(
        store.samples(dead).unwrap(),
        (0..250).map(sample).collect::<Vec<_>>()
    );
    let other = store.get_test(done).unwrap().unwrap();
    assert_eq!(
        (other.status, other.finished.is_some()),
        (Status::Completed, true)
    );
    drop(store);
    assert_eq!(Store::open(&path).unwrap().interrupted_on_open(), 0);
}

#[test]
fn recorder_writes_every_row_across_chunks_and_csv_is_reproducible() {
    let dir = tempfile::tempdir().unwrap();
    let path = db_path(&dir);
    let n = 10_001u64;
    let store = Store::open(&path).unwrap();
    let mut ids = Vec::new();
    for seed in [1, 2] {
        let id = store
            .create_test(&header("s", "p", "mcs", seed), "h", "v", "r")
            .unwrap();
        let mut rec = Recorder::start(&path, id, 4096).unwrap();
        for k in 0..n {
            rec.push(sample(k));
        }
        let stats = rec.finish().unwrap();
        assert_eq!(
            stats,
            RecorderStats {
                rows_written: n,
                rows_dropped: 0,
                rows_skipped: 0,
                max_factor: 1,
                commits: 3
            }
        );
        ids.push(id);
    }
    let count = format!("SELECT count(*) FROM samples WHERE test_id = {}", ids[0]);
    assert_eq!(scalar(&store, &count), n as i64);
    let back = store.samples(ids[0]).unwrap();
    assert_eq!(back.len(), n as usize);
    assert!(back.iter().zip(0..).all(|(s, k)| *s == sample(k)));
    let mut streamed = 0u64;
    store
        .for_each_sample(ids[1], |s| {
            assert_eq!(*s, sample(streamed));
            streamed += 1;
        })
        .unwrap();
    assert_eq!(streamed, n);

    let csv = |id| {
        let mut out = Vec::new();
        let rows = store.export_csv(id, &mut out).unwrap();
        assert_eq!(rows, n);
        String::from_utf8(out).unwrap()
    };
    let (a, b) = (csv(ids[0]), csv(ids[1]));
    assert_eq!(
        a.as_bytes(),
        b.as_bytes(),
        "identical samples, identical CSV"
    );
    let lines: Vec<&str> = a.lines().collect();
    assert_eq!(lines.len(), n as usize + 1);
    assert_eq!(
        lines[0],
        "tick,t_s,demand_v,model_v,load_v,load_kn,stroke_mm,strain,command_v,gain_k1,gain_k2,gain_kr"
    );
    let s = sample(1234);
    let expected = format!(
        "1234,{},{},{},{},{},{},{},{},{},{},{}",
        s.t_s,
        s.demand_v,
        s.model_v,
        s.load_v,
        s.load_kn,
        s.stroke_mm,
        s.strain,
        s.command_v,
        s.gain_k1,
        s.gain_k2,
        s.gain_kr
    );
    assert_eq!(lines[1235], expected);
    // Shortest round-trip Display: parsing the text gives the same bits.
    let fields: Vec<f64> = lines[1235].split(',').map(|f| f.parse().unwrap()).collect();
    assert_eq!(fields[6].to_bits(), s.stroke_mm.to_bits());

    let err = store.export_csv(999, Vec::new()).expect_err("no such test");
    assert!(matches!(err, StoreError::NoSuchTest(999)), "{err:?}");
}

#[test]
fn recorder_tick_flush_and_partial_chunks_are_written() {
    let dir = tempfile::tempdir().unwrap();
    let path = db_path(&dir);
    let store = Store::open(&path).unwrap();
    let id = store
        .create_test(&header("s", "p", "mcs", 1), "h", "v", "r")
        .unwrap();
    let mut rec = Recorder::start(&path, id, 100).unwrap();
    let t0 = std::time::Instant::now();
    for k in 0..30 {
        rec.push(sample(k));
    }
    rec.tick_flush(t0); // too early: nothing sent
    rec.tick_flush(t0 + std::time::Duration::from_secs(2)); // sends the 30 rows
    for k in 30..50 {
        rec.push(sample(k));
    }
    let stats = rec.finish().unwrap();
    assert_eq!((stats.rows_written, stats.commits), (50, 2));
    assert_eq!(store.samples(id).unwrap().len(), 50);
}

#[test]
fn nonblocking_recorder_accounts_for_every_sample() {
    let dir = tempfile::tempdir().unwrap();
    let path = db_path(&dir);
    let store = Store::open(&path).unwrap();
    let id = store
        .create_test(&header("s", "p", "mcs", 1), "h", "v", "r")
        .unwrap();
    let n = 50_000u64;
    // A small queue (2 chunks of 64 rows): whether it decimates depends on
    // the machine; the accounting must hold either way.
    let mut rec = Recorder::start_with_queue(&path, id, 64, 2).unwrap();
    for k in 0..n {
        rec.push(sample(k));
    }
    let stats = rec.finish().unwrap();
    assert_eq!(stats.rows_dropped, 0);
    assert_eq!(stats.rows_written + stats.rows_skipped, n);
    let skipped: u64 = store
        .decimation(id)
        .unwrap()
        .iter()
        .map(|d| d.rows_skipped)
        .sum();
    assert_eq!(skipped, stats.rows_skipped);
    let stored = store.samples(id).unwrap();
    assert_eq!(stored.len() as u64, stats.rows_written);
    assert!(stored.windows(2).all(|w| w[0].tick < w[1].tick));
    assert!(stored.iter().all(|s| *s == sample(s.tick)));
}

#[test]
fn recorder_loop_side_does_not_allocate_per_sample() {
    let dir = tempfile::tempdir().unwrap();
    let path = db_path(&dir);
    let store = Store::open(&path).unwrap();
    let id = store
        .create_test(&header("s", "p", "mcs", 1), "h", "v", "r")
        .unwrap();
    let mut rec = Recorder::start(&path, id, 256).unwrap();
    let mut k = 0u64;
    // Warm-up: first sends, first waits (std's channel keeps a per-thread
    // context and a waiter list that are allocated once).
    for _ in 0..20_000 {
        rec.push(sample(k));
        k += 1;
    }
    let before = allocs_on_this_thread();
    let n = 200_000;
    for _ in 0..n {
        rec.push(sample(k));
        rec.tick_flush(std::time::Instant::now());
        k += 1;
    }
    let allocs = allocs_on_this_thread() - before;
    // Zero in practice; a handful of one-time std allocations would be fine,
    // one per chunk (782 chunks) or per sample would not.
    assert!(allocs < 16, "{allocs} allocations for {n} samples");
    // Again with the writer stalled (another connection holds the write
    // lock), so that the pushes go through the decimation path.
    let lock = rusqlite::Connection::open(&path).unwrap();
    lock.execute_batch("BEGIN IMMEDIATE").unwrap();
    let before = allocs_on_this_thread();
    for _ in 0..n {
        rec.push(sample(k));
        rec.tick_flush(std::time::Instant::now());
        k += 1;
    }
    let allocs = allocs_on_this_thread() - before;
    assert!(rec.factor() > 1, "decimating");
    assert!(
        allocs < 16,
        "{allocs} allocations for {n} decimated samples"
    );
    drop(lock);
    let stats = rec.finish().unwrap();
    assert!(stats.rows_skipped > 0);
    assert_eq!(
        stats.rows_written + stats.rows_skipped + stats.rows_dropped,
        k
    );
    let count = format!("SELECT count(*) FROM samples WHERE test_id = {id}");
    assert_eq!(scalar(&store, &count) as u64, stats.rows_written);
}

#[test]
fn recorder_writer_error_surfaces_from_finish() {
    let dir = tempfile::tempdir().unwrap();
    let path = db_path(&dir);
    let store = Store::open(&path).unwrap();
    let err = Recorder::start(&path, 42, 8).expect_err("no test 42");
    assert!(matches!(err, StoreError::NoSuchTest(42)), "{err:?}");

    let id = store
        .create_test(&header("s", "p", "mcs", 1), "h", "v", "r")
        .unwrap();
    let mut rec = Recorder::start(&path, id, 1).unwrap();
    rec.push(sample(0));
    rec.push(sample(0)); // duplicate tick: the writer fails on this chunk
    for k in 1..1000 {
        rec.push(sample(k)); // must not panic (nor block forever)
        rec.push_blocking(sample(k + 1000));
    }
    let err = rec.finish().expect_err("writer error must surface");
    assert!(matches!(err, StoreError::Sql { .. }), "{err:?}");
    assert!(
        err.to_string().contains("UNIQUE constraint failed"),
        "{err}"
    );
    assert_eq!(store.samples(id).unwrap(), [sample(0)]);
}

#[test]
fn integrity_check_is_ok_after_writes() {
    let dir = tempfile::tempdir().unwrap();
    let path = db_path(&dir);
    let mut store = Store::open(&path).unwrap();
    for seed in 0..3 {
        let id = store
            .create_test(&header("s", "p", "pi", seed), "h", "v", "r")
            .unwrap();
        store
            .insert_samples(id, &(0..1000).map(sample).collect::<Vec<_>>())
            .unwrap();
        store
            .finish_test(id, &outcome(Status::Completed, &[("x", 1.0, "1")]))
            .unwrap();
    }
    let err = store
        .insert_samples(99, &[sample(0)])
        .expect_err("foreign key");
    assert!(err.to_string().contains("FOREIGN KEY"), "{err}");
    let check = store.query_readonly("PRAGMA integrity_check").unwrap();
    assert_eq!(check.rows, [["ok"]]);
    let fk = store.query_readonly("PRAGMA foreign_key_check").unwrap();
    assert!(fk.rows.is_empty());
    assert_eq!(scalar(&store, "SELECT count(*) FROM samples"), 3000);
}
