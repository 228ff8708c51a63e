//! The recorder's `push` never makes the loop wait: a stalled writer
//! (another connection holding the database's write lock, as a slow disk or
//! a busy reader-writer would) leads to decimation that the record
//! describes; a short test is never decimated. No timing assertion: "the
//! loop did not wait" is shown by the loop finishing while the writer could
//! not commit a single row. A simulated run not paced to the wall clock
//! waits for the writer instead (`push_blocking`), so it never drops a
//! sample and one seed gives one record (issue 22 item 4).

use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;

use servotest::control::{AnyController, Pi, PiSettings};
use servotest::exec::{RunOptions, SampleSink, run_test};
use servotest::procedure::{self, Demand};
use servotest::record::{Sample, TestHeader};
use servotest::rig::NominalRig;
use servotest::store::{CHUNK_ROWS, DecimationRange, QUEUE_CHUNKS, Recorder, Store};

fn header() -> TestHeader {
    crate::common::bare_header("al-d10", "elastic")
}

fn sample(k: u64) -> Sample {
    let t = k as f64 * 0.001;
    Sample {
        tick: k,
        t_s: t,
        demand_v: (t * 6.0).sin(),
        load_v: (t * 6.0 - 0.1).sin(),
        strain: 1e-6 * k as f64,
        ..Default::default()
    }
}

fn new_test(dir: &tempfile::TempDir) -> (PathBuf, Store, i64) {
    let path = dir.path().join("r.sqlite");
    let store = Store::open(&path).unwrap();
    let id = store.create_test(&header(), "h", "v", "r").unwrap();
    (path, store, id)
}

/// Another connection holding the write lock: the recorder's writer waits
/// in SQLite's busy handler (5 s) and commits nothing until it is dropped.
struct WriteLock(rusqlite::Connection);

impl WriteLock {
    fn take(path: &Path) -> WriteLock {
        let c = rusqlite::Connection::open(path).unwrap();
        c.execute_batch("BEGIN IMMEDIATE").unwrap();
        WriteLock(c)
    }
    /// Sample rows committed by anyone (the lock holder's view is current).
    fn committed_rows(&self) -> i64 {
        self.0
            .query_row("SELECT count(*) FROM samples", [], |r| r.get(0))
            .unwrap()
    }
}

fn count(store: &Store, sql: &str) -> u64 {
    store.query_readonly(sql).unwrap().rows[0][0]
        .parse()
        .unwrap()
}

/// Checks the stored record against `offered` samples offered in tick
/// order (every tick of 0..offered): rows + skipped = offered, each range
/// holds exactly its `rows_kept` rows, spaced at most `factor` apart, and
/// every stored row is the sample offered for its tick.
fn check_record(store: &Store, id: i64, offered: u64) -> Vec<DecimationRange> {
    let rows = store.samples(id).unwrap();
    let ranges = store.decimation(id).unwrap();
    let skipped: u64 = ranges.iter().map(|d| d.rows_skipped).sum();
    assert_eq!(
        rows.len() as u64 + skipped,
        offered,
        "kept + skipped = offered"
    );
    assert!(rows.iter().all(|s| *s == sample(s.tick)));
    assert!(rows.windows(2).all(|w| w[0].tick < w[1].tick));
    for w in ranges.windows(2) {
        assert!(w[0].last_tick < w[1].first_tick, "{w:?}");
    }
    for d in &ranges {
        assert!(d.factor >= 2, "{d:?}");
        let inside: Vec<u64> = rows
            .iter()
            .map(|s| s.tick)
            .filter(|t| (d.first_tick..=d.last_tick).contains(t))
            .collect();
        assert_eq!(inside.len() as u64, d.rows_kept, "{d:?}");
        assert_eq!(
            d.rows_kept + d.rows_skipped,
            d.last_tick - d.first_tick + 1,
            "{d:?}"
        );
        assert_eq!(
            inside.first(),
            Some(&d.first_tick),
            "a chunk keeps its first sample"
        );
        assert!(inside.windows(2).all(|w| w[1] - w[0] <= d.factor), "{d:?}");
    }
    // Outside the ranges every tick is stored.
    let outside = rows
        .iter()
        .filter(|s| {
            !ranges
                .iter()
                .any(|d| (d.first_tick..=d.last_tick).contains(&s.tick))
        })
        .count() as u64;
    let range_ticks: u64 = ranges.iter().map(|d| d.last_tick - d.first_tick + 1).sum();
    assert_eq!(outside, offered - range_ticks);
    ranges
}

#[test]
fn stalled_writer_decimates_and_the_pushes_never_wait() {
    let dir = tempfile::tempdir().unwrap();
    let (path, store, id) = new_test(&dir);
    let mut rec = Recorder::start(&path, id, CHUNK_ROWS).unwrap();
    let lock = WriteLock::take(&path);
    // Three times what the queue holds.
    let n = 3 * ((QUEUE_CHUNKS + 2) * CHUNK_ROWS) as u64;
    for k in 0..n {
        rec.push(sample(k));
    }
    // Every push returned while the writer could not commit anything.
    assert_eq!(lock.committed_rows(), 0);
    assert!(rec.factor() >= 2, "factor {}", rec.factor());
    drop(lock);
    let st = rec.finish().unwrap();
    assert_eq!(st.rows_dropped, 0);
    assert_eq!(st.rows_written + st.rows_skipped, n);
    assert!(st.rows_skipped > 0 && st.max_factor >= 2, "{st:?}");
    let ranges = check_record(&store, id, n);
    assert!(!ranges.is_empty());
    assert_eq!(
        ranges.iter().map(|d| d.rows_skipped).sum::<u64>(),
        st.rows_skipped
    );
    assert_eq!(ranges.iter().map(|d| d.factor).max(), Some(st.max_factor));
    // At least the first 33 chunks (the queue plus the chunk being filled)
    // went in whole before anything was skipped.
    assert!(ranges[0].first_tick >= ((QUEUE_CHUNKS + 1) * CHUNK_ROWS) as u64);
    assert_eq!(
        count(
            &store,
            &format!("SELECT count(*) FROM samples WHERE test_id = {id}")
        ),
        st.rows_written
    );
}

#[test]
fn short_test_is_never_decimated_even_with_the_writer_stalled() {
    let dir = tempfile::tempdir().unwrap();
    let (path, store, id) = new_test(&dir);
    let mut rec = Recorder::start(&path, id, CHUNK_ROWS).unwrap();
    let lock = WriteLock::take(&path);
    let n = 100_000u64;
    for k in 0..n {
        rec.push(sample(k));
    }
    assert_eq!(lock.committed_rows(), 0);
    assert_eq!(rec.factor(), 1);
    drop(lock);
    let st = rec.finish().unwrap();
    assert_eq!(
        (
            st.rows_written,
            st.rows_skipped,
            st.rows_dropped,
            st.max_factor
        ),
        (n, 0, 0, 1)
    );
    assert!(store.decimation(id).unwrap().is_empty());
    check_record(&store, id, n);
}

#[test]
fn decimation_returns_to_every_sample_once_the_writer_catches_up() {
    let dir = tempfile::tempdir().unwrap();
    let (path, store, id) = new_test(&dir);
    let (chunk, queue) = (64usize, 4usize);
    let mut rec = Recorder::start_with_queue(&path, id, chunk, queue).unwrap();
    let lock = WriteLock::take(&path);
    let mut k = 0u64;
    while rec.factor() < 8 {
        rec.push(sample(k));
        k += 1;
    }
    drop(lock);
    // Keep offering until a chunk starts at factor 1 again (the writer has
    // emptied the queue); bounded so that a hung writer fails the test.
    while rec.factor() != 1 {
        assert!(k < 100_000_000, "never caught up");
        rec.push(sample(k));
        rec.tick_flush(std::time::Instant::now());
        k += 1;
    }
    // A stretch of 10 chunks at factor 1, pushed slowly enough that the
    // queue never fills: each is sent, then we wait for a commit.
    let committed = || {
        count(
            &store,
            &format!("SELECT count(*) FROM samples WHERE test_id = {id}"),
        )
    };
    for _ in 0..10 {
        for _ in 0..chunk {
            rec.push(sample(k));
            k += 1;
        }
        let before = committed();
        // Sends the full chunk (the last send is more than 0.5 s "ago").
        rec.tick_flush(std::time::Instant::now() + std::time::Duration::from_secs(1));
        while committed() == before {
            std::thread::sleep(std::time::Duration::from_millis(1));
        }
        assert_eq!(rec.factor(), 1);
    }
    let st = rec.finish().unwrap();
    assert_eq!(st.rows_written + st.rows_skipped, k);
    assert!(st.max_factor >= 8);
    let ranges = check_record(&store, id, k);
    let last = ranges.last().unwrap();
    assert!(
        last.last_tick < k - 9 * chunk as u64,
        "the end is whole: {last:?}"
    );
}

/// The executive's view: a sink that forwards to the recorder, as the
/// session's does.
struct RecSink(Recorder);

impl SampleSink for RecSink {
    fn push(&mut self, s: &Sample) {
        self.0.push(*s);
    }
    fn tick(&mut self, now: std::time::Instant) {
        self.0.tick_flush(now);
    }
}

#[test]
fn loop_finishes_with_a_stalled_recorder_and_show_reports_the_decimation() {
    let dir = tempfile::tempdir().unwrap();
    let (path, store, id) = new_test(&dir);
    let spec = servotest::specimen::load("al-d10", Path::new("specimens"))
        .unwrap()
        .0;
    // 40 cycles at 0.4 Hz and 50 Hz: 5000 ticks, one sample each.
    let proc = procedure::load("elastic", Path::new("procedures"), &["cycles=40".into()])
        .unwrap()
        .procedure;
    let mut rig = NominalRig::new(
        proc.interval_s,
        spec.stiffness_n_per_mm(),
        spec.length_mm,
        spec.gauge_length_mm,
    );
    let mut ctrl = AnyController::Pi(Pi::new(PiSettings::default(), proc.interval_s));
    // A small queue (4 chunks of 128 rows) so that 5000 ticks overflow it.
    let mut sink = RecSink(Recorder::start_with_queue(&path, id, 128, 4).unwrap());
    let lock = WriteLock::take(&path);
    let report = run_test(
        &mut rig,
        &mut ctrl,
        &proc,
        Demand::new(&proc, &spec).unwrap(),
        &spec,
        &mut sink,
        &AtomicBool::new(false),
        &RunOptions::default(),
    );
    let ticks = report.outcome.ticks;
    assert_eq!(ticks, 5000, "{}", report.outcome.reason);
    assert_eq!(
        lock.committed_rows(),
        0,
        "the loop ran to its end without a commit"
    );
    drop(lock);
    let st = sink.0.finish().unwrap();
    assert_eq!(st.rows_written + st.rows_skipped, ticks);
    assert!(st.rows_skipped > 0);
    let ranges = store.decimation(id).unwrap();
    assert!(!ranges.is_empty());
    let skipped: u64 = ranges.iter().map(|d| d.rows_skipped).sum();
    assert_eq!(skipped, st.rows_skipped);
    store.finish_test(id, &report.outcome).unwrap();

    // `show` and `show --json` carry the decimation record.
    let show = |json: bool| {
        let mut c = crate::common::bin();
        c.args(["show", &id.to_string(), "--db"]).arg(&path);
        if json {
            c.arg("--json");
        }
        let o = c.output().unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        String::from_utf8(o.stdout).unwrap()
    };
    let text = show(false);
    assert!(
        text.contains(&format!("decimated: {skipped} samples skipped")),
        "{text}"
    );
    let d = &ranges[0];
    // Under its header row: first tick, last tick, every, kept, skipped.
    let header = ["first", "tick", "last", "tick", "every", "kept", "skipped"];
    assert!(
        text.lines().any(|l| l.split_whitespace().eq(header)),
        "{text}"
    );
    let want = [
        d.first_tick,
        d.last_tick,
        d.factor,
        d.rows_kept,
        d.rows_skipped,
    ]
    .map(|v| v.to_string());
    assert!(
        text.lines()
            .any(|l| l.split_whitespace().eq(want.iter().map(String::as_str))),
        "{text}"
    );
    let v: serde_json::Value = serde_json::from_str(&show(true)).unwrap();
    let arr = v["decimation"].as_array().unwrap();
    assert_eq!(arr.len(), ranges.len());
    let json_skipped: u64 = arr
        .iter()
        .map(|r| r["rows_skipped"].as_u64().unwrap())
        .sum();
    assert_eq!(json_skipped, skipped);
    assert_eq!(arr[0]["factor"].as_u64(), Some(d.factor));
}

#[test]
fn undecimated_run_shows_an_empty_decimation_list() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("u.sqlite");
    let o = crate::common::bin()
        .args([
            "run",
            "elastic",
            "--specimen",
            "al-d10",
            "--controller",
            "pi",
            "--rig",
            "nominal",
            "--json",
            "--db",
        ])
        .arg(&db)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["decimation"], serde_json::json!([]));
    assert_eq!(
        v["results"]["rows_recorded"].as_f64(),
        v["ticks"].as_u64().map(|t| t as f64)
    );
    assert!(v["results"].get("rows_skipped").is_none());
}

/// (issue 22 item 4) Three same-seed simulated runs of 2 000 000 ticks with
/// every tick recorded keep every sample, have their stiffness and modulus,
/// and export byte-identical CSVs (before, they kept 1.10 M to 1.20 M
/// samples, a different number each time).
#[test]
fn same_seed_simulated_runs_keep_every_sample_and_export_identically() {
    use sha2::{Digest, Sha256};
    let dir = tempfile::tempdir().unwrap();
    let mut digests = Vec::new();
    for i in 0..3 {
        let db = dir.path().join(format!("d{i}.sqlite"));
        let o = crate::common::run_command(
            &db,
            "elastic",
            "al-d10",
            "pi",
            &["--rig", "nominal", "--json"],
            &[
                "interval_s=0.001",
                "cycles=800",
                "record.per_cycle_above_ticks=100000000",
            ],
        )
        .output()
        .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let v = crate::common::json(&o);
        assert_eq!(v["ticks"], 2_000_000, "{}", v["reason"]);
        assert_eq!(v["samples"]["kept"], 2_000_000, "{}", v["samples"]);
        assert_eq!(v["decimation"].as_array().map(|a| a.len()), Some(0));
        for want in ["stiffness_n_per_mm", "modulus_gpa"] {
            let r = v["results"][want].as_f64();
            assert!(r.is_some_and(f64::is_finite), "{want}: {}", v["results"]);
        }
        let csv = dir.path().join(format!("d{i}.csv"));
        let e = crate::common::on_db(&db, &["export", "1", "--csv", csv.to_str().unwrap()]);
        assert!(e.status.success(), "{}", String::from_utf8_lossy(&e.stderr));
        let bytes = std::fs::read(&csv).unwrap();
        digests.push(Sha256::digest(&bytes).to_vec());
        std::fs::remove_file(&csv).unwrap();
        std::fs::remove_file(&db).unwrap();
    }
    assert_eq!(digests[0], digests[1]);
    assert_eq!(digests[1], digests[2]);
}

fn cycle_row(n: u64) -> servotest::record::CycleRow {
    servotest::record::CycleRow {
        cycle: n,
        t_end_s: n as f64 * 0.1,
        peak_kn: 8.9 + 1e-6 * n as f64,
        valley_kn: 0.9,
        demand_peak_kn: 8.889,
        demand_valley_kn: 0.889,
        // The values SQLite does not keep as given: NaN is stored as NULL,
        // -0.0 as 0.0; the seal hashes what was stored.
        ise_v2s: if n.is_multiple_of(7) { -0.0 } else { 1e-3 },
        stiffness_n_per_mm: if n.is_multiple_of(5) {
            f64::NAN
        } else {
            47_000.0
        },
    }
}

/// The live cycle writer stores every row in order across several batches
/// (two full ones and the rest at the end), and the digest it reads back
/// on the way is the one `verify` recomputes from the whole table: the
/// test seals intact.
#[test]
fn the_cycle_writer_stores_every_row_and_its_digest_seals_intact() {
    use servotest::store::{CYCLE_BATCH, CycleWriter};
    let dir = tempfile::tempdir().unwrap();
    let (path, store, id) = new_test(&dir);
    let n = 2 * CYCLE_BATCH as u64 + 1808;
    let mut w = CycleWriter::start(&path, id).unwrap();
    for k in 1..=n {
        w.push(&cycle_row(k));
    }
    let written = w.finish();
    assert_eq!(written.through, n);
    let digest = written.digest.expect("the writer read every batch back");
    assert_eq!(digest.through(), Some(n));
    let stored = store.cycles(id).unwrap();
    assert_eq!(stored.len() as u64, n);
    assert_eq!(stored[4999].cycle, 5000);
    assert_eq!(stored[4999].peak_kn, cycle_row(5000).peak_kn);
    let outcome = servotest::record::TestOutcome {
        status: servotest::record::Status::Completed,
        reason: "done".into(),
        ticks: n * 100,
        duration_s: n as f64 * 0.1,
        results: vec![],
    };
    store
        .finish_test_with(
            id,
            &outcome,
            servotest::store::SealPrefixes {
                samples: None,
                cycles: Some(&digest),
            },
        )
        .unwrap();
    let report = store.verify(Some(&[id])).unwrap();
    assert!(report.ok(), "{report:?}");
    assert_eq!(report.tests[0].state, "intact");
}

/// With no free buffer when a batch is full the writer is given up, never
/// waited for: it stored nothing, says so, and the session stores the rows.
#[test]
fn a_cycle_writer_without_a_free_buffer_gives_up_and_stores_nothing() {
    use servotest::store::{CYCLE_BATCH, CycleWriter};
    let dir = tempfile::tempdir().unwrap();
    let (path, store, id) = new_test(&dir);
    let mut w = CycleWriter::start_with_buffers(&path, id, 1).unwrap();
    for k in 1..=(CYCLE_BATCH as u64 + 10) {
        w.push(&cycle_row(k));
    }
    let written = w.finish();
    assert_eq!(written.through, 0);
    assert!(store.cycles(id).unwrap().is_empty());
}

/// The recorder reads its stored samples back into the seal's digest while
/// they come in tick order, and gives it up when a chunk does not (a
/// failure's ring flush can push older ticks late): either way the test
/// seals intact.
#[test]
fn the_recorders_samples_digest_holds_in_tick_order_and_is_dropped_otherwise() {
    for (ticks, in_order) in [
        ((0..300).collect::<Vec<u64>>(), true),
        ((100..300).chain(0..50).collect(), false),
    ] {
        let dir = tempfile::tempdir().unwrap();
        let (path, store, id) = new_test(&dir);
        let mut rec = Recorder::start(&path, id, 64).unwrap();
        for &k in &ticks {
            rec.push_blocking(sample(k));
        }
        let (stats, digest) = rec.finish_with_digest().unwrap();
        assert_eq!(stats.rows_written, ticks.len() as u64);
        assert_eq!(digest.is_some(), in_order, "{ticks:?}");
        if let Some(d) = &digest {
            assert_eq!(d.through(), Some(299));
        }
        let outcome = servotest::record::TestOutcome {
            status: servotest::record::Status::Completed,
            reason: "done".into(),
            ticks: ticks.len() as u64,
            duration_s: 0.3,
            results: vec![],
        };
        let prefixes = servotest::store::SealPrefixes {
            samples: digest.as_ref(),
            cycles: None,
        };
        store.finish_test_with(id, &outcome, prefixes).unwrap();
        let report = store.verify(Some(&[id])).unwrap();
        assert!(report.ok(), "{report:?}");
    }
}
