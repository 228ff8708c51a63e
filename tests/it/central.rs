//! The lab's central PostgreSQL store (issue 19), against a real server:
//! two frames into one store, idempotent and resumable sync (SIGKILL at
//! random points), a server that is down, secrets that never show, a
//! newer central schema refused, read-only `sql` and its `--frame`
//! (`central/sql.rs`), TLS as libpq's sslmode (`central/tls.rs`), the
//! rainflow histogram (`central/rainflow.rs`).
//!
//! Each frame is a frame definition (`frame_store::frame_def`: esh-thesis
//! with its id changed, in the test's folder), given as `--frame PATH`; the
//! record and the central store label its tests with that id.
//!
//! The server is `SERVOTEST_TEST_PG_URL` (a superuser's URL; `.ci/run`
//! starts a private cluster with `scripts/pg-test-cluster` and exports
//! it). Each test makes its own database on it. Without the variable the
//! tests print a notice and pass, except under `CI=true`, where they fail.

use std::path::Path;
use std::process::{Command, Output, Stdio};

use rand::{Rng, SeedableRng};

use crate::common;

mod frames;
mod rainflow;
mod sql;
mod tls;

/// The server's URL, or `None` (with a notice) outside CI.
fn server() -> Option<String> {
    match std::env::var("SERVOTEST_TEST_PG_URL") {
        Ok(u) if !u.trim().is_empty() => Some(u.trim().to_string()),
        _ => {
            assert!(
                std::env::var("CI").as_deref() != Ok("true"),
                "CI=true but SERVOTEST_TEST_PG_URL is not set: .ci/run must start PostgreSQL"
            );
            eprintln!(
                "note: SERVOTEST_TEST_PG_URL is not set: skipping this PostgreSQL test \
                 (see README, `scripts/pg-test-cluster`)"
            );
            None
        }
    }
}

/// `base` with its database replaced by `db`.
fn with_db(base: &str, db: &str) -> String {
    let (head, query) = base
        .split_once('?')
        .map_or((base, None), |(h, q)| (h, Some(q)));
    let scheme_end = head.find("://").expect("URL") + 3;
    let head = match head[scheme_end..].find('/') {
        Some(i) => &head[..scheme_end + i],
        None => head,
    };
    match query {
        Some(q) => format!("{head}/{db}?{q}"),
        None => format!("{head}/{db}"),
    }
}

/// A fresh, empty database `st19_NAME` on the server; its URL.
fn fresh_db(base: &str, name: &str) -> String {
    let db = format!("st19_{name}");
    let mut c = postgres::Client::connect(base, postgres::NoTls).expect("connect to test server");
    c.batch_execute(&format!("DROP DATABASE IF EXISTS {db} WITH (FORCE)"))
        .unwrap();
    c.batch_execute(&format!("CREATE DATABASE {db}")).unwrap();
    with_db(base, &db)
}

fn client(url: &str) -> postgres::Client {
    postgres::Client::connect(url, postgres::NoTls).unwrap()
}

fn sync(db: &Path, url: &str, extra: &[&str]) -> Output {
    common::bin()
        .args(["sync", "--json", "--to", url, "--db"])
        .arg(db)
        .args(extra)
        .output()
        .unwrap()
}

fn sync_json(db: &Path, url: &str) -> serde_json::Value {
    let o = sync(db, url, &[]);
    assert!(
        o.status.success(),
        "sync: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    common::json(&o)
}

/// The definition of frame `id` beside `db` (esh-thesis with that id): its
/// path, for `--frame`.
fn frame_of(db: &Path, id: &str) -> String {
    crate::frame_store::frame_def(db.parent().expect("db in a folder"), id, &[])
}

/// A short run on `db` on frame `frame` (an id: its definition beside `db`).
fn run(db: &Path, frame: &str, procedure: &str, controller: &str, sets: &[&str]) -> Output {
    let o = common::run_command(
        db,
        procedure,
        "al-d10",
        controller,
        &["--frame", &frame_of(db, frame), "--json"],
        sets,
    )
    .output()
    .unwrap();
    assert!(
        matches!(o.status.code(), Some(0 | 3)),
        "run: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    o
}

/// Tables copied (each local row is one central row).
const TABLES: [&str; 15] = [
    "tests",
    "samples",
    "results",
    "events",
    "cycles",
    "rainflow",
    "decimation",
    "campaign_tests",
    "test_calibrations",
    "seals",
    "corrections",
    "identifications",
    "tunings",
    "calibrations",
    "test_series",
];

fn local_count(db: &Path, table: &str) -> i64 {
    common::sql1(db, &format!("SELECT count(*) FROM {table}"))
        .parse()
        .unwrap()
}

fn central_count(url: &str, table: &str) -> i64 {
    client(url)
        .query_one(&format!("SELECT count(*) FROM {table}"), &[])
        .unwrap()
        .get(0)
}

/// Records a verification of the transducer of `channel` on frame `frame`
/// (an id: its definition beside `db`) in the frame's database `db`.
fn calibrate(db: &Path, frame: &str, channel: &str, class: &str) {
    let o = common::bin()
        .args(["calibration", "add", "--channel", channel, "--class", class])
        .args(["--frame", &frame_of(db, frame)])
        .args(["--verified", "2026-01-10", "--due", "2099-01-10"])
        .args(["--certificate", "DKD-K-19 0419", "--db"])
        .arg(db)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

/// A campaign of two short runs (one specimen, MCS and P+I).
fn campaign_file(dir: &Path) -> std::path::PathBuf {
    let camp = dir.join("c19.toml");
    std::fs::write(
        &camp,
        "name = \"c19\"\ndescription = \"two short runs\"\nsource = \"test\"\nrig = \"nominal\"\n\
         [[run]]\nlabel = \"one\"\nprocedure = \"elastic\"\nspecimens = [\"al-d10\"]\n\
         sets = [\"cycles=1\"]\nseed = 3\n",
    )
    .unwrap();
    camp
}

/// Frame A: two runs and a two-test campaign, its load cell and
/// extensometer verified; frame B: two runs, its load cell verified.
fn two_frames(dir: &Path) -> (std::path::PathBuf, std::path::PathBuf) {
    let a = dir.join("frame-a.sqlite");
    let b = dir.join("frame-b.sqlite");
    calibrate(&a, "frame-a", "load", "0.5");
    calibrate(&a, "frame-a", "strain", "1");
    calibrate(&b, "frame-b", "load", "1");
    run(&a, "frame-a", "elastic", "pi", &["cycles=1"]);
    run(
        &a,
        "frame-a",
        "elastic",
        "mcs",
        &["cycles=1", "waveform=sine"],
    );
    let series = dir.join("batch-7.csv");
    std::fs::write(
        &series,
        "id,specimen,diameter_mm\nb7-1,al-d10,10.02\nb7-2,al-d10,9.97\n",
    )
    .unwrap();
    let o = common::bin()
        .args(["run", "elastic", "--controller", "pi", "--set", "cycles=1"])
        .args(["--frame", &frame_of(&a, "frame-a"), "--json", "--series"])
        .arg(&series)
        .arg("--db")
        .arg(&a)
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "series: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    let camp = campaign_file(dir);
    let o = common::bin()
        .args(["campaign"])
        .arg(&camp)
        .args([
            "--frame",
            &frame_of(&a, "frame-a"),
            "--jobs",
            "1",
            "--json",
            "--db",
        ])
        .arg(&a)
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "campaign: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    run(
        &b,
        "frame-b",
        "elastic",
        "pi",
        &["cycles=1", "waveform=sine"],
    );
    run(&b, "frame-b", "elastic", "pi", &["cycles=1"]);
    (a, b)
}

#[test]
fn two_frames_sync_to_one_store_idempotently_and_export_identically() {
    let Some(base) = server() else { return };
    let url = fresh_db(&base, "two_frames");
    let dir = tempfile::tempdir().unwrap();
    let (a, b) = two_frames(dir.path());
    assert!(
        local_count(&a, "campaign_tests") >= 2,
        "the campaign recorded its tests"
    );
    assert_eq!(local_count(&a, "test_series"), 2, "the series' two tests");

    let ra = sync_json(&a, &url);
    let rb = sync_json(&b, &url);
    assert_eq!(ra["sent"], local_count(&a, "tests"));
    assert_eq!(rb["sent"], 2);
    assert_eq!(
        (ra["failed"].as_u64(), rb["failed"].as_u64()),
        (Some(0), Some(0))
    );
    for table in TABLES {
        assert_eq!(
            central_count(&url, table),
            local_count(&a, table) + local_count(&b, table),
            "rows of {table}"
        );
    }
    assert!(central_count(&url, "samples") > 0);
    frames::each_definition_once_and_linked(&url, &[(&a, &ra), (&b, &rb)]);
    assert_eq!(
        (
            ra["calibrations_sent"].as_u64(),
            rb["calibrations_sent"].as_u64()
        ),
        (Some(2), Some(1))
    );
    // Each frame's calibrations under its frame, and a test's calibration
    // in force names its own frame's record.
    let per_frame: Vec<(String, i64)> = client(&url)
        .query(
            "SELECT frame, count(*) FROM calibrations GROUP BY frame ORDER BY frame",
            &[],
        )
        .unwrap()
        .iter()
        .map(|r| (r.get(0), r.get(1)))
        .collect();
    assert_eq!(per_frame, [("frame-a".into(), 2), ("frame-b".into(), 1)]);
    let joined: i64 = client(&url)
        .query_one(
            "SELECT count(*) FROM test_calibrations tc JOIN tests t ON t.uuid = tc.test_uuid \
             JOIN calibrations c ON c.frame = t.frame AND c.local_id = tc.calibration_id",
            &[],
        )
        .unwrap()
        .get(0);
    let in_force = common::sql1(
        &a,
        "SELECT count(*) FROM test_calibrations WHERE calibration_id IS NOT NULL",
    )
    .parse::<i64>()
    .unwrap()
        + common::sql1(
            &b,
            "SELECT count(*) FROM test_calibrations WHERE calibration_id IS NOT NULL",
        )
        .parse::<i64>()
        .unwrap();
    assert!(
        in_force >= 6,
        "the tests recorded their calibrations in force"
    );
    assert_eq!(joined, in_force);

    // Idempotent: nothing more the second time.
    for db in [&a, &b] {
        let again = sync_json(db, &url);
        assert_eq!(again["sent"], 0);
        assert_eq!(again["skipped"], local_count(db, "tests"));
        assert_eq!(again["late_rows_sent"], 0);
        assert_eq!(again["calibrations_sent"], 0);
        assert_eq!(again["frames_sent"], 0);
    }
    assert_eq!(
        central_count(&url, "tests"),
        local_count(&a, "tests") + local_count(&b, "tests")
    );

    // results across frames, with their frame ids; --frame filters.
    let o = common::bin()
        .args(["results", "--json", "--db", &url])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let list = common::json(&o);
    let frames: Vec<&str> = list
        .as_array()
        .unwrap()
        .iter()
        .map(|t| t["frame"].as_str().unwrap())
        .collect();
    assert_eq!(
        frames.iter().filter(|f| **f == "frame-a").count() as i64,
        local_count(&a, "tests")
    );
    assert_eq!(frames.iter().filter(|f| **f == "frame-b").count(), 2);
    let o = common::bin()
        .args(["results", "--json", "--frame", "frame-b", "--db", &url])
        .output()
        .unwrap();
    assert_eq!(common::json(&o).as_array().unwrap().len(), 2);
    sql::sql_sees_one_frame(&url, &b, "frame-b");

    // export from the central store is byte-identical to the frame's.
    for (db, frame) in [(&a, "frame-a"), (&b, "frame-b")] {
        let local = dir.path().join(format!("{frame}-local.csv"));
        let central = dir.path().join(format!("{frame}-central.csv"));
        let o = common::bin()
            .args(["export", "2", "--csv"])
            .arg(&local)
            .arg("--db")
            .arg(db)
            .output()
            .unwrap();
        assert!(o.status.success());
        let o = common::bin()
            .args(["export", "2", "--frame", frame, "--db", &url, "--csv"])
            .arg(&central)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let (l, c) = (
            std::fs::read(&local).unwrap(),
            std::fs::read(&central).unwrap(),
        );
        assert!(l.len() > 1000);
        assert!(
            l == c,
            "central export of {frame} test 2 differs from the frame's"
        );
    }
    // Test 1 exists on both frames: without --frame the id is ambiguous.
    let o = common::bin()
        .args(["show", "1", "--db", &url])
        .output()
        .unwrap();
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("--frame"));

    // show from the central store matches the frame's show, but for nothing.
    let local = common::json(
        &common::bin()
            .args(["show", "1", "--json", "--db"])
            .arg(&b)
            .output()
            .unwrap(),
    );
    let o = common::bin()
        .args(["show", "1", "--json", "--frame", "frame-b", "--db", &url])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(common::json(&o), local);
}

#[test]
fn sync_killed_at_ten_random_points_leaves_exactly_one_copy() {
    let Some(base) = server() else { return };
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("frame.sqlite");
    for (i, sets) in [["cycles=3"], ["cycles=2"], ["cycles=3"], ["cycles=2"]]
        .iter()
        .enumerate()
    {
        let c = if i % 2 == 0 { "pi" } else { "mcs" };
        run(&db, "frame-k", "elastic", c, sets);
    }
    let n_tests = local_count(&db, "tests");
    // The span of one whole sync, measured on a scratch database, sets the
    // range of the kill points (the assertions below do not depend on it).
    let scratch = fresh_db(&base, "kill_scratch");
    let t0 = std::time::Instant::now();
    sync_json(&db, &scratch);
    let span_ms = (t0.elapsed().as_millis() as u64).max(20);

    let url = fresh_db(&base, "kill");
    let uuids: Vec<(String, i64)> = (1..=n_tests)
        .map(|id| {
            let u = common::sql1(
                &db,
                &format!("SELECT uuid FROM test_identity WHERE test_id = {id}"),
            );
            let n: i64 = common::sql1(
                &db,
                &format!("SELECT count(*) FROM samples WHERE test_id = {id}"),
            )
            .parse()
            .unwrap();
            (u, n)
        })
        .collect();
    // No test is ever seen with part of its samples. A kill during the first
    // sync's migration leaves no schema at all (the migration is one
    // transaction): then neither the migrations table nor `tests` exists.
    let whole = |url: &str| {
        let mut c = client(url);
        let schema: (Option<String>, Option<String>) = {
            let row = c
                .query_one(
                    "SELECT to_regclass('servotest_migrations')::text, \
                     to_regclass('tests')::text",
                    &[],
                )
                .unwrap();
            (row.get(0), row.get(1))
        };
        match schema {
            (None, None) => return,
            (Some(_), Some(_)) => {}
            partial => panic!("a killed migration left part of the schema: {partial:?}"),
        }
        for (u, n) in &uuids {
            let u = uuid::Uuid::parse_str(u).unwrap();
            let row = c
                .query_one(
                    "SELECT (SELECT count(*) FROM tests WHERE uuid = $1), \
                     (SELECT count(*) FROM samples WHERE test_uuid = $1)",
                    &[&u],
                )
                .unwrap();
            let (t, s): (i64, i64) = (row.get(0), row.get(1));
            assert!(
                t == 0 && s == 0 || t == 1 && s == *n,
                "test {u}: {t} rows, {s} of {n} samples"
            );
        }
    };
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(19);
    for _ in 0..10 {
        let mut child = common::bin()
            .args(["sync", "--json", "--to", &url, "--db"])
            .arg(&db)
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap();
        let wait_ms = rng.gen_range(0..span_ms * 3 / 2);
        std::thread::sleep(std::time::Duration::from_millis(wait_ms));
        let _ = Command::new("kill")
            .args(["-KILL", &child.id().to_string()])
            .status();
        let _ = child.wait();
        whole(&url);
        // The rerun completes.
        let r = sync_json(&db, &url);
        assert_eq!(r["failed"], 0);
        assert_eq!(central_count(&url, "tests"), n_tests);
        whole(&url);
        // Start the next round from an empty store again, half of the time,
        // so kills land in the first tests too.
        if rng.gen_bool(0.5) {
            client(&url).batch_execute("DELETE FROM tests").unwrap();
        }
    }
    sync_json(&db, &url);
    for table in TABLES {
        assert_eq!(
            central_count(&url, table),
            local_count(&db, table),
            "rows of {table}"
        );
    }
}

#[test]
fn campaign_sync_to_sends_each_test_and_a_server_down_leaves_it_unaffected() {
    let Some(base) = server() else { return };
    let url = fresh_db(&base, "campaign");
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("frame.sqlite");
    let camp = campaign_file(dir.path());
    let frame_c = frame_of(&db, "frame-c");
    let campaign = |to: &str| {
        common::bin()
            .arg("campaign")
            .arg(&camp)
            .args([
                "--frame",
                &frame_c,
                "--jobs",
                "1",
                "--json",
                "--sync-to",
                to,
                "--db",
            ])
            .arg(&db)
            .output()
            .unwrap()
    };
    let down = format!(
        "postgresql://servotest:downsecret19@127.0.0.1:{}/lab",
        dead_port()
    );
    let o = campaign(&down);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(0), "{err}");
    assert_eq!(err.matches("warning").count(), 1, "{err}");
    assert!(err.contains("recorded locally"), "{err}");
    assert!(
        !err.contains("downsecret19")
            && !String::from_utf8_lossy(&o.stdout).contains("downsecret19")
    );
    let first = local_count(&db, "tests");
    assert!(first >= 2, "the campaign ran its tests");
    let rows = common::json(&o);
    assert_eq!(
        rows.as_array()
            .unwrap()
            .iter()
            .filter(|r| r["row"] == "test")
            .count() as i64,
        first
    );

    // Server up: the tests go as they end (the first campaign's with them:
    // the catch-up), and the campaign's rows at the end.
    let o = campaign(&url);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(0), "{err}");
    assert!(!err.contains("warning"), "{err}");
    let n = local_count(&db, "tests");
    assert_eq!(n, 2 * first);
    assert!(
        err.contains(&format!(
            "{n} sent as the tests ended, {n} of this database's tests there"
        )),
        "{err}"
    );
    for table in TABLES {
        assert_eq!(
            central_count(&url, table),
            local_count(&db, table),
            "rows of {table}"
        );
    }
    assert_eq!(sync_json(&db, &url)["sent"], 0);
}

/// A port on 127.0.0.1 where nothing listens.
fn dead_port() -> u16 {
    let l = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    l.local_addr().unwrap().port()
}

#[test]
fn server_down_run_completes_locally_and_next_sync_catches_up() {
    let Some(base) = server() else { return };
    let url = fresh_db(&base, "down");
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("frame.sqlite");
    let down = format!(
        "postgresql://servotest:downsecret19@127.0.0.1:{}/lab",
        dead_port()
    );
    let o = common::run_command(
        &db,
        "elastic",
        "al-d10",
        "pi",
        &["--frame", &frame_of(&db, "frame-d"), "--sync-to", &down],
        &["cycles=1"],
    )
    .output()
    .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(0), "{err}");
    assert_eq!(
        err.matches("warning: the test is recorded locally").count(),
        1,
        "{err}"
    );
    assert!(
        !err.contains("downsecret19")
            && !String::from_utf8_lossy(&o.stdout).contains("downsecret19")
    );
    assert_eq!(local_count(&db, "tests"), 1);
    let r = sync_json(&db, &url);
    assert_eq!(
        (r["sent"].as_u64(), r["failed"].as_u64()),
        (Some(1), Some(0))
    );
    // And with the server up, run --sync-to sends the new test itself.
    let o = common::run_command(
        &db,
        "elastic",
        "al-d10",
        "pi",
        &["--frame", &frame_of(&db, "frame-d"), "--sync-to", &url],
        &["cycles=1"],
    )
    .output()
    .unwrap();
    assert_eq!(o.status.code(), Some(0));
    assert!(String::from_utf8_lossy(&o.stderr).contains("1 sent"));
    assert_eq!(central_count(&url, "tests"), 2);
}

#[test]
fn the_password_appears_in_no_record_log_or_json() {
    let Some(base) = server() else { return };
    let url = fresh_db(&base, "secret");
    let password = url
        .split("://")
        .nth(1)
        .and_then(|r| r.split('@').next())
        .and_then(|u| u.split(':').nth(1))
        .expect("the test server's URL carries a password")
        .to_string();
    assert!(password.len() >= 8);
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("frame.sqlite");
    let mut outputs = vec![
        common::run_command(
            &db,
            "elastic",
            "al-d10",
            "pi",
            &[
                "--frame",
                &frame_of(&db, "frame-s"),
                "--json",
                "--sync-to",
                &url,
            ],
            &["cycles=1"],
        )
        .output()
        .unwrap(),
    ];
    outputs.push(sync(&db, &url, &[]));
    outputs.push(
        common::bin()
            .args(["sync", "--to", &url, "--db"])
            .arg(&db)
            .output()
            .unwrap(),
    );
    outputs.push(
        common::bin()
            .args(["results", "--json", "--db", &url])
            .output()
            .unwrap(),
    );
    outputs.push(
        common::bin()
            .args(["show", "1", "--json", "--db", &url])
            .output()
            .unwrap(),
    );
    outputs.push(
        common::bin()
            .args(["sql", "SELECT * FROM tests", "--db", &url])
            .output()
            .unwrap(),
    );
    // Failures name the server too: a missing database, a bad statement.
    outputs.push(sync(&db, &with_db(&url, "st19_no_such_db"), &[]));
    outputs.push(
        common::bin()
            .args(["sql", "SELEKT 1", "--db", &url])
            .output()
            .unwrap(),
    );
    outputs.push(
        common::bin()
            .args(["show", "99", "--db", &url])
            .output()
            .unwrap(),
    );
    for (i, o) in outputs.iter().enumerate() {
        for text in [&o.stdout, &o.stderr] {
            assert!(
                !String::from_utf8_lossy(text).contains(&password),
                "output {i} shows the password: {}",
                String::from_utf8_lossy(text)
            );
        }
    }
    assert!(String::from_utf8_lossy(&outputs[6].stderr).contains(":***@"));

    // The password from ~/.pgpass (PGPASSFILE here) or PGPASSWORD, the URL
    // without one; a wrong one is refused.
    let bare = url.replacen(&format!(":{password}@"), "@", 1);
    assert!(!bare.contains(&password));
    let host_port = bare.split('@').nth(1).unwrap().split('/').next().unwrap();
    let (host, port) = host_port.split_once(':').unwrap();
    let pgpass = dir.path().join("pgpass");
    std::fs::write(
        &pgpass,
        format!("# lab\n{host}:{port}:*:servotest:{password}\n"),
    )
    .unwrap();
    let via_file = common::bin()
        .args(["results", "--json", "--db", &bare])
        .env("PGPASSFILE", &pgpass)
        .env_remove("PGPASSWORD")
        .output()
        .unwrap();
    assert!(
        via_file.status.success(),
        "{}",
        String::from_utf8_lossy(&via_file.stderr)
    );
    let via_env = common::bin()
        .args(["results", "--json", "--db", &bare])
        .env("PGPASSWORD", &password)
        .env("PGPASSFILE", dir.path().join("none"))
        .output()
        .unwrap();
    assert!(
        via_env.status.success(),
        "{}",
        String::from_utf8_lossy(&via_env.stderr)
    );
    let wrong = common::bin()
        .args(["results", "--json", "--db", &bare])
        .env("PGPASSWORD", "not-the-password")
        .output()
        .unwrap();
    assert!(!wrong.status.success());
    std::fs::remove_file(&pgpass).unwrap();
    // The local record (file, WAL) and the central rows.
    for entry in std::fs::read_dir(dir.path()).unwrap() {
        let bytes = std::fs::read(entry.unwrap().path()).unwrap_or_default();
        assert!(
            !bytes
                .windows(password.len())
                .any(|w| w == password.as_bytes())
        );
    }
    let dump: String = client(&url)
        .query_one("SELECT string_agg(t::text, ' ') FROM tests t", &[])
        .unwrap()
        .get(0);
    assert!(!dump.contains(&password));
}
