//! Recorder ingest into SQLite, rows per second:
//!
//! * `recorder-ingest-1e6-rows`: 10^6 samples through [`Recorder`] (the
//!   bounded queue and the writer thread, `CHUNK_ROWS`-row chunks, one transaction
//!   each), from the first push to the last commit. `push_blocking`, so that
//!   every row is written and the figure is the writer's rate, not how fast
//!   decimation can skip;
//! * `insert-samples-1e6-rows`: the writer's work alone, `Store::insert_samples`
//!   on `CHUNK_ROWS`-row chunks on the calling thread;
//! * `single-row-insert-1e6-rows`: the same rows with the one-row prepared
//!   `INSERT` per sample that the store used before the multi-row insert
//!   (the reference the speed-up is measured against);
//! * `push-nonblocking-decimating`: the loop side of [`Recorder::push`]
//!   while the writer is stalled (another connection holds the write lock),
//!   so the recorder decimates: the cost per sample the loop pays when the
//!   disk falls behind.
//!
//!
//! The `recorder-cpu` group runs the ingest and the single-row reference
//! again, timed in CPU seconds of the whole process (both threads, from
//! `/proc/self/stat`, 10 ms resolution) instead of wall time: on a shared
//! machine the wall-time figures move with the other load, the CPU cost
//! per row much less. Its "throughput" is rows per CPU-second.
//!
//! `cargo bench --bench recorder`

use std::path::{Path, PathBuf};
use std::time::Duration;

use criterion::measurement::{Measurement, ValueFormatter, WallTime};
use criterion::{BatchSize, Criterion, Throughput, criterion_group, criterion_main};
use servotest::record::{Sample, TestHeader};
use servotest::store::{CHUNK_ROWS, Recorder, Store};

const ROWS: u64 = 1_000_000;

fn sample(k: u64) -> Sample {
    let t = k as f64 * 1e-3;
    Sample {
        tick: k,
        t_s: t,
        demand_v: 0.9,
        model_v: 0.89,
        load_v: 0.5 + 1e-6 * k as f64,
        load_kn: 2.5,
        stroke_mm: 0.01 * t,
        strain: 1e-6 * k as f64,
        command_v: -0.3,
        gain_k1: 1.0,
        gain_k2: 0.0,
        gain_kr: 0.5,
    }
}

/// A fresh database with one `running` test.
fn fresh() -> (tempfile::TempDir, PathBuf, i64) {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("r.sqlite");
    let store = Store::open(&path).unwrap();
    let h = TestHeader {
        specimen: "s".into(),
        procedure: "p".into(),
        controller: "pi".into(),
        rig: "esh".into(),
        seed: 1,
        procedure_json: serde_json::json!({}),
        specimen_json: serde_json::json!({}),
        controller_json: serde_json::json!({}),
        rig_json: serde_json::json!({}),
    };
    let id = store.create_test(&h, "h", "v", "r").unwrap();
    (dir, path, id)
}

/// The pre-batching insert: one single-row prepared statement per sample,
/// one transaction per `CHUNK_ROWS`-row chunk, on a connection set up like the
/// store's (WAL, synchronous=NORMAL, foreign keys on).
fn single_row_insert(path: &Path, id: i64, rows: &[Sample]) {
    let mut c = rusqlite::Connection::open(path).unwrap();
    c.pragma_update(None, "journal_mode", "WAL").unwrap();
    c.pragma_update(None, "synchronous", "NORMAL").unwrap();
    c.pragma_update(None, "foreign_keys", true).unwrap();
    for chunk in rows.chunks(CHUNK_ROWS) {
        let tx = c.transaction().unwrap();
        {
            let mut ins = tx
                .prepare_cached(
                    "INSERT INTO samples (test_id, tick, t_s, demand_v, model_v, load_v, \
                     load_kn, stroke_mm, strain, command_v, gain_k1, gain_k2, gain_kr) \
                     VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11, ?12, ?13)",
                )
                .unwrap();
            for s in chunk {
                ins.execute(rusqlite::params![
                    id,
                    s.tick as i64,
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
                ])
                .unwrap();
            }
        }
        tx.commit().unwrap();
    }
}

/// CPU time (user + system) of this process, all threads.
struct ProcessCpu;

fn process_cpu() -> Duration {
    let stat = std::fs::read_to_string("/proc/self/stat").unwrap();
    // Fields after the command name (which ends with the last ')').
    let rest = &stat[stat.rfind(')').unwrap() + 2..];
    let f: Vec<&str> = rest.split(' ').collect();
    // utime and stime are fields 14 and 15 of stat(5): 12 and 13 here.
    let ticks: u64 = f[11].parse::<u64>().unwrap() + f[12].parse::<u64>().unwrap();
    Duration::from_millis(ticks * 10) // USER_HZ = 100 (getconf CLK_TCK)
}

static WALL: WallTime = WallTime;

impl Measurement for ProcessCpu {
    type Intermediate = Duration;
    type Value = Duration;
    fn start(&self) -> Duration {
        process_cpu()
    }
    fn end(&self, i: Duration) -> Duration {
        process_cpu().saturating_sub(i)
    }
    fn add(&self, a: &Duration, b: &Duration) -> Duration {
        *a + *b
    }
    fn zero(&self) -> Duration {
        Duration::ZERO
    }
    fn to_f64(&self, v: &Duration) -> f64 {
        v.as_nanos() as f64
    }
    fn formatter(&self) -> &dyn ValueFormatter {
        WALL.formatter()
    }
}

fn bench_cpu(c: &mut Criterion<ProcessCpu>) {
    let rows: Vec<Sample> = (0..ROWS).map(sample).collect();
    let mut g = c.benchmark_group("recorder-cpu");
    g.sample_size(10).measurement_time(Duration::from_secs(10));
    g.throughput(Throughput::Elements(ROWS));
    g.bench_function("recorder-ingest-1e6-rows", |b| {
        b.iter_batched(
            fresh,
            |(dir, path, id)| {
                let mut rec = Recorder::start(&path, id, CHUNK_ROWS).unwrap();
                for s in &rows {
                    rec.push_blocking(*s);
                }
                (dir, rec.finish().unwrap())
            },
            BatchSize::PerIteration,
        )
    });
    g.bench_function("single-row-insert-1e6-rows", |b| {
        b.iter_batched(
            fresh,
            |(dir, path, id)| {
                single_row_insert(&path, id, &rows);
                dir
            },
            BatchSize::PerIteration,
        )
    });
    g.finish();
}

fn bench(c: &mut Criterion) {
    let rows: Vec<Sample> = (0..ROWS).map(sample).collect();
    let mut g = c.benchmark_group("recorder");
    g.sample_size(10).measurement_time(Duration::from_secs(10));
    g.throughput(Throughput::Elements(ROWS));
    g.bench_function("recorder-ingest-1e6-rows", |b| {
        b.iter_batched(
            fresh,
            |(dir, path, id)| {
                let mut rec = Recorder::start(&path, id, CHUNK_ROWS).unwrap();
                for s in &rows {
                    rec.push_blocking(*s);
                }
                let st = rec.finish().unwrap();
                assert_eq!(st.rows_written, ROWS);
                (dir, st)
            },
            BatchSize::PerIteration,
        )
    });
    g.bench_function("insert-samples-1e6-rows", |b| {
        b.iter_batched(
            fresh,
            |(dir, path, id)| {
                let mut store = Store::open(&path).unwrap();
                for chunk in rows.chunks(CHUNK_ROWS) {
                    store.insert_samples(id, chunk).unwrap();
                }
                (dir, store)
            },
            BatchSize::PerIteration,
        )
    });
    g.bench_function("single-row-insert-1e6-rows", |b| {
        b.iter_batched(
            fresh,
            |(dir, path, id)| {
                single_row_insert(&path, id, &rows);
                dir
            },
            BatchSize::PerIteration,
        )
    });
    // Loop side while the writer is stalled: 10^6 pushes, decimating.
    g.bench_function("push-nonblocking-decimating-1e6", |b| {
        b.iter_batched(
            || {
                let (dir, path, id) = fresh();
                let rec = Recorder::start(&path, id, CHUNK_ROWS).unwrap();
                let lock = rusqlite::Connection::open(&path).unwrap();
                lock.execute_batch("BEGIN IMMEDIATE").unwrap();
                (lock, rec, dir)
            },
            |(lock, mut rec, dir)| {
                for s in &rows {
                    rec.push(*s);
                }
                // Dropped outside the timing, in this order: the lock
                // first, then the recorder (which waits for its writer).
                (lock, rec, dir)
            },
            BatchSize::PerIteration,
        )
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_group! {
    name = cpu;
    config = Criterion::default().with_measurement(ProcessCpu);
    targets = bench_cpu
}
criterion_main!(benches, cpu);
