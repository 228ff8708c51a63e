//! Sample transfer to the central PostgreSQL store (issue 19), rows per
//! second: `sync-one-test-200k-samples` is one `sync_to_central` of a frame
//! database holding one ended test of 200 000 samples, into an empty
//! central store (the previous iteration's copy is deleted in the
//! untimed setup). The time covers reading the rows from SQLite, the
//! binary COPY and the commit of the test's transaction.
//!
//! Needs a server: `SERVOTEST_TEST_PG_URL` (see README); without it the
//! bench prints a notice and measures nothing.
//!
//! `cargo bench --bench central`

use criterion::{BatchSize, Criterion, Throughput, criterion_group, criterion_main};
use servotest::record::{Sample, Status, TestHeader, TestOutcome};
use servotest::store::{Store, sync_to_central};

const ROWS: u64 = 200_000;

/// Sample `k` of a 1 kHz sine test, every measured channel with
/// pseudo-random noise (xorshift64, seed 1) so that the server's
/// compression of the central chunks is not flattered by constant or
/// smooth columns; the gains constant, as a P+I test records them.
fn sample(k: u64, rng: &mut u64) -> Sample {
    let mut noise = || {
        *rng ^= *rng << 13;
        *rng ^= *rng >> 7;
        *rng ^= *rng << 17;
        (*rng >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    };
    let t = k as f64 * 1e-3;
    let demand_v = (t * 6.0).sin();
    Sample {
        tick: k,
        t_s: t,
        demand_v,
        model_v: 0.9 * demand_v + 1e-3 * noise(),
        load_v: demand_v + 2e-3 * noise(),
        load_kn: 25.0 * demand_v + 0.05 * noise(),
        stroke_mm: 0.1 * demand_v + 1e-4 * noise(),
        strain: 1e-3 * demand_v + 1e-7 * noise(),
        command_v: 0.3 * demand_v + 1e-3 * noise(),
        gain_k1: 1.0,
        gain_k2: 0.0,
        gain_kr: 0.5,
    }
}

fn bench(c: &mut Criterion) {
    let Ok(base) = std::env::var("SERVOTEST_TEST_PG_URL") else {
        eprintln!("note: SERVOTEST_TEST_PG_URL is not set: no central bench");
        return;
    };
    let mut admin = postgres::Client::connect(&base, postgres::NoTls).unwrap();
    // Two calls: DROP DATABASE cannot run in the implicit transaction of a
    // multi-statement batch.
    admin
        .batch_execute("DROP DATABASE IF EXISTS st19_bench WITH (FORCE)")
        .unwrap();
    admin.batch_execute("CREATE DATABASE st19_bench").unwrap();
    let url = match base.rsplit_once('/') {
        Some((head, _)) => format!("{head}/st19_bench"),
        None => panic!("URL without a database"),
    };
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("frame.sqlite");
    let mut store = Store::open(&path).unwrap();
    let h = TestHeader {
        specimen: "s".into(),
        procedure: "p".into(),
        controller: "pi".into(),
        rig: "nominal".into(),
        seed: 1,
        procedure_json: serde_json::json!({}),
        specimen_json: serde_json::json!({}),
        controller_json: serde_json::json!({}),
        rig_json: serde_json::json!({}),
    };
    let id = store.create_test(&h, "bench", "0", "x").unwrap();
    let mut rng = 1u64;
    let rows: Vec<Sample> = (0..ROWS).map(|k| sample(k, &mut rng)).collect();
    for chunk in rows.chunks(10_000) {
        store.insert_samples(id, chunk).unwrap();
    }
    let outcome = TestOutcome {
        status: Status::Completed,
        reason: "bench".into(),
        ticks: ROWS,
        duration_s: ROWS as f64 * 1e-3,
        results: Vec::new(),
    };
    store.finish_test(id, &outcome).unwrap();
    let mut central = postgres::Client::connect(&url, postgres::NoTls).unwrap();
    let mut g = c.benchmark_group("central");
    g.sample_size(10);
    g.throughput(Throughput::Elements(ROWS));
    g.bench_function("sync-one-test-200k-samples", |b| {
        b.iter_batched(
            || {
                let _ = central.batch_execute("DELETE FROM tests");
            },
            |()| {
                let r = sync_to_central(&store, &url, "bench").unwrap();
                assert_eq!((r.sent, r.samples_sent), (1, ROWS));
            },
            BatchSize::PerIteration,
        );
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
