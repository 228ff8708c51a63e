//! `Store::query_readonly`: the read-only user SQL of `servotest sql`.

use super::*;

#[test]
fn query_readonly_answers_reads_and_refuses_writes() {
    let dir = tempfile::tempdir().unwrap();
    let path = db_path(&dir);
    {
        let mut store = Store::open(&path).unwrap();
        let id = store
            .create_test(&header("s", "p", "mcs", 1), "h", "v", "r")
            .unwrap();
        store
            .insert_samples(id, &(0..10).map(sample).collect::<Vec<_>>())
            .unwrap();
        store
            .finish_test(id, &outcome(Status::Completed, &[("nan", f64::NAN, "1")]))
            .unwrap();
    }
    let ro = Store::open_readonly(&path).unwrap();
    let t = ro
        .query_readonly(
            "-- comment first\nSELECT tick, t_s, NULL AS n, 'x' AS s FROM samples \
             WHERE tick < 3 ORDER BY tick;  ",
        )
        .unwrap();
    assert_eq!(t.columns, ["tick", "t_s", "n", "s"]);
    assert_eq!(
        t.rows,
        [
            ["0", "0", "", "x"],
            ["1", "0.001", "", "x"],
            ["2", "0.002", "", "x"]
        ]
    );
    let t = ro
        .query_readonly("WITH c AS (SELECT count(*) AS n FROM samples) SELECT n, x'00ff' FROM c")
        .unwrap();
    assert_eq!(t.rows, [["10", "x'00ff'"]]);
    assert_eq!(
        ro.query_readonly("SELECT value FROM results").unwrap().rows,
        [[""]]
    );
    assert!(ro.query_readonly("EXPLAIN SELECT * FROM tests").is_ok());
    assert!(
        ro.query_readonly("PRAGMA table_info(samples)")
            .unwrap()
            .rows
            .len()
            == 13
    );

    let before = (
        scalar(&ro, "SELECT count(*) FROM samples"),
        scalar(&ro, "SELECT count(*) FROM tests"),
        scalar(&ro, "SELECT count(*) FROM sqlite_master"),
        scalar(&ro, "PRAGMA user_version"),
    );
    let attach = format!("ATTACH '{}' AS other", dir.path().join("x.db").display());
    let refused = [
        ("INSERT INTO tests (id) VALUES (100)", "read-only"),
        ("UPDATE tests SET status = 'aborted'", "read-only"),
        ("DELETE FROM samples", "read-only"),
        ("DROP TABLE samples", "read-only"),
        ("CREATE TABLE t (x)", "read-only"),
        ("WITH x AS (SELECT 1) DELETE FROM samples", "read-only"),
        ("PRAGMA user_version=5", "read-only"),
        ("pragma user_version = 5;", "read-only"),
        ("PRAGMA user_version(5)", "read-only"),
        ("PRAGMA application_id(7)", "read-only"),
        ("PRAGMA foreign_keys = OFF", "read-only"),
        ("PRAGMA wal_checkpoint(TRUNCATE)", "read-only"),
        ("VACUUM INTO 'copy.db'", "read-only"),
        ("EXPLAIN DELETE FROM samples", "read-only"),
        ("VACUUM", "read-only"),
        ("BEGIN", "read-only"),
        (attach.as_str(), "ATTACH"),
        ("SELECT 1; DELETE FROM samples", "one statement"),
        ("SELECT 1; SELECT 2", "one statement"),
        ("", "no statement"),
        ("  ; -- nothing", "no statement"),
    ];
    // Refused on a read-only store and on a read-write one alike.
    let rw = Store::open(&path).unwrap();
    for store in [&ro, &rw] {
        for (sql, why) in &refused {
            let err = store.query_readonly(sql).expect_err(sql);
            assert!(err.to_string().contains(why), "{sql}: {err}");
        }
    }
    let err = ro.query_readonly("DELETE FROM samples").unwrap_err();
    assert_eq!(
        err.to_string(),
        "sql: only read-only statements are allowed (SELECT, WITH ... SELECT, EXPLAIN, read-only PRAGMA)"
    );
    let after = (
        scalar(&ro, "SELECT count(*) FROM samples"),
        scalar(&ro, "SELECT count(*) FROM tests"),
        scalar(&ro, "SELECT count(*) FROM sqlite_master"),
        scalar(&ro, "PRAGMA user_version"),
    );
    // The objects of the migrations in sqlite_master (14 tables, the
    // autoindexes of `results`, `identifications`, `seals` and
    // `test_identity`, the index of `tunings`, the 21 triggers of 0007, the
    // 2 of 0008, the 1 of 0009_identity_sealed, 0010's `test_series`
    // with its index and 2 triggers, 0011's `rainflow` with its
    // autoindex and 3 triggers, and 0012's `frames` and `test_frame` with
    // 5 triggers).
    assert_eq!(before, (10, 1, 59, SCHEMA_VERSION));
    assert_eq!(after, before);
    assert!(!dir.path().join("x.db").exists(), "ATTACH never ran");
    assert!(!Path::new("copy.db").exists(), "VACUUM INTO never ran");
    assert!(ro.query_readonly("SELECT * FROM no_such_table").is_err());
}
