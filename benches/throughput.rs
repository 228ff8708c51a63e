//! Throughput of whole pieces: the ch7 campaign (16 tests), a fatigue run on
//! `esh` at 1 kHz (P+I and MCS; MCS also with the old RK4 integrator), the nominal MCS loop alone, and the
//! analysis of a 10^6-sample record. Recorder ingest into SQLite is in
//! `benches/recorder.rs`.
//!
//! `cargo bench --bench throughput`

use std::path::Path;
use std::sync::atomic::AtomicBool;
use std::time::Duration;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use servotest::analysis::analyze_record;
use servotest::control::{AnyController, Controller, Mcs, McsSettings, Pi};
use servotest::exec::{NullSink, RunOptions, run_test};
use servotest::procedure::{self, Demand};
use servotest::record::Sample;
use servotest::rig::{EshParams, EshRig, Integrator, NominalRig, Rig};
use servotest::store::Store;

fn bench(c: &mut Criterion) {
    let spec = servotest::specimen::load("al-d10", Path::new("specimens"))
        .unwrap()
        .0;
    let stop = AtomicBool::new(false);

    let mut g = c.benchmark_group("loop");
    g.sample_size(10);
    // The nominal MCS order-1 loop alone, no recording: ticks per second.
    let n = 1_000_000u64;
    g.throughput(Throughput::Elements(n));
    g.bench_function("nominal-mcs1-1e6-ticks", |b| {
        b.iter(|| {
            let mut rig = NominalRig::new(
                0.02,
                spec.stiffness_n_per_mm(),
                spec.length_mm,
                spec.gauge_length_mm,
            );
            let mut ctrl = Mcs::new(McsSettings::default(), 0.02).unwrap();
            let mut y = 0.0;
            for k in 0..n {
                let r = if (k / 62).is_multiple_of(2) {
                    0.9
                } else {
                    -0.9
                };
                let u = ctrl.step(r, y);
                rig.apply(u).unwrap();
                y = rig.read().unwrap().load_v;
            }
            y
        })
    });
    // The fatigue procedure on esh at 1 kHz, 10 Hz: 10 000 cycles = 10^6 ticks
    // through the executive (per-cycle rows, no recording). The default
    // (exponential) integrator, and MCS with the old RK4 side by side.
    let fatigue = procedure::load("fatigue", Path::new("procedures"), &["cycles=10000".into()])
        .unwrap()
        .procedure;
    g.throughput(Throughput::Elements(1_000_000));
    for (kind, integrator, suffix) in [
        ("pi", Integrator::Exponential, ""),
        ("mcs", Integrator::Exponential, ""),
        ("mcs", Integrator::Rk4, "-rk4"),
    ] {
        g.bench_function(format!("esh-fatigue-1kHz-1e6-ticks-{kind}{suffix}"), |b| {
            b.iter(|| {
                let params = EshParams {
                    integrator,
                    ..Default::default()
                };
                let mut rig = EshRig::new(params, &spec, 0.001, 1).unwrap();
                let mut ctrl = if kind == "pi" {
                    AnyController::Pi(Pi::new(fatigue.pi, 0.001))
                } else {
                    AnyController::Mcs(Mcs::new(fatigue.mcs.clone(), 0.001).unwrap())
                };
                let d = Demand::new(&fatigue, &spec).unwrap();
                let ticks = run_test(
                    &mut rig,
                    &mut ctrl,
                    &fatigue,
                    d,
                    &spec,
                    &mut NullSink,
                    &stop,
                    &RunOptions::default(),
                )
                .outcome
                .ticks;
                assert_eq!(ticks, 1_000_000);
                ticks
            })
        });
    }
    g.finish();

    let mut g = c.benchmark_group("pieces");
    g.sample_size(10).measurement_time(Duration::from_secs(5));
    // Analysis of a 10^6-sample record (stiffness fits and cycle summary).
    let samples: Vec<Sample> = (0..1_000_000u64)
        .map(|k| {
            let t = k as f64 * 1e-3;
            let load = 4.0 * (std::f64::consts::TAU * 10.0 * t).sin();
            Sample {
                tick: k,
                t_s: t,
                demand_v: load / 5.0,
                model_v: load / 5.0,
                load_v: load / 5.0,
                load_kn: load,
                strain: load * 1e3 / (72_000.0 * spec.area_mm2()),
                stroke_mm: load * 1e3 / spec.stiffness_n_per_mm(),
                ..Default::default()
            }
        })
        .collect();
    g.throughput(Throughput::Elements(samples.len() as u64));
    g.bench_function("analysis-1e6-samples", |b| {
        b.iter(|| analyze_record(&samples, &[], &spec, &fatigue).len())
    });
    // The ch7 campaign, 16 tests on 2 workers, into a fresh database.
    g.throughput(Throughput::Elements(16));
    g.bench_function("campaign-ch7-16-tests-jobs2", |b| {
        b.iter_with_setup(
            || tempfile::tempdir().unwrap(),
            |dir| {
                let (camp, _) =
                    servotest::procedure::load_campaign("campaign-ch7", Path::new("procedures"))
                        .unwrap();
                let db = dir.path().join("c.sqlite");
                Store::open(&db).unwrap();
                let tests = servotest::session::expand_campaign(&camp, &db, &".".into());
                let runs = servotest::session::run_campaign(&tests, 2, &stop, &|_, _| {});
                assert!(runs.iter().all(|r| r.is_ok()));
                runs.len()
            },
        )
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
