//! One control tick: the controller alone, the controller with `nominal`,
//! and the controller with `esh` (50 Hz and 1 kHz control rates), with the
//! default exponential integrator and, side by side, the old RK4 one
//! (`esh-rk4-...`).

use std::hint::black_box;
use std::path::Path;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use servotest::control::{AnyController, Controller, Mcs, McsSettings, Pi, PiSettings};
use servotest::rig::{EshParams, EshRig, Integrator, NominalRig, Rig};

fn controllers() -> Vec<(&'static str, AnyController)> {
    vec![
        (
            "mcs1",
            AnyController::Mcs(Mcs::new(McsSettings::default(), 0.02).unwrap()),
        ),
        (
            "mcs2",
            AnyController::Mcs(
                Mcs::new(
                    McsSettings {
                        order: 2,
                        ..Default::default()
                    },
                    0.02,
                )
                .unwrap(),
            ),
        ),
        (
            "pi",
            AnyController::Pi(Pi::new(PiSettings::default(), 0.02)),
        ),
    ]
}

fn bench(c: &mut Criterion) {
    let spec = servotest::specimen::load("al-d10", Path::new("specimens"))
        .unwrap()
        .0;
    let mut g = c.benchmark_group("tick");
    g.throughput(Throughput::Elements(1));
    for (name, mut ctrl) in controllers() {
        let mut k = 0u64;
        g.bench_function(format!("controller/{name}"), |b| {
            b.iter(|| {
                k += 1;
                let r = if (k / 50).is_multiple_of(2) {
                    0.9
                } else {
                    -0.9
                };
                black_box(ctrl.step(black_box(r), black_box(0.5)))
            })
        });
    }
    for (name, mut ctrl) in controllers() {
        let mut rig = NominalRig::new(
            0.02,
            spec.stiffness_n_per_mm(),
            spec.length_mm,
            spec.gauge_length_mm,
        );
        let mut k = 0u64;
        g.bench_function(format!("nominal/{name}"), |b| {
            b.iter(|| {
                k += 1;
                let r = if (k / 50).is_multiple_of(2) {
                    0.9
                } else {
                    -0.9
                };
                let y = rig.read().unwrap().load_v;
                let u = ctrl.step(r, y);
                rig.apply(u).unwrap();
            })
        });
    }
    for (integrator, tag, dt, label) in [
        (Integrator::Exponential, "esh", 0.02, "50Hz"),
        (Integrator::Exponential, "esh", 0.001, "1kHz"),
        (Integrator::Rk4, "esh-rk4", 0.02, "50Hz"),
        (Integrator::Rk4, "esh-rk4", 0.001, "1kHz"),
    ] {
        for (name, ctrl) in controllers() {
            let mut ctrl = match ctrl {
                AnyController::Mcs(m) => {
                    AnyController::Mcs(Mcs::new(m.settings().clone(), dt).unwrap())
                }
                AnyController::Pi(_) => AnyController::Pi(Pi::new(PiSettings::default(), dt)),
                other => other,
            };
            let params = EshParams {
                integrator,
                ..Default::default()
            };
            let mut rig = EshRig::new(params, &spec, dt, 1).unwrap();
            let period = (1.25 / dt) as u64;
            let mut k = 0u64;
            g.bench_function(format!("{tag}-{label}/{name}"), |b| {
                b.iter(|| {
                    k += 1;
                    let r = if (k / period).is_multiple_of(2) {
                        0.9
                    } else {
                        -0.9
                    };
                    let y = rig.read().unwrap().load_v;
                    let u = ctrl.step(r, y);
                    rig.apply(u).unwrap();
                })
            });
        }
    }
    g.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(30).measurement_time(std::time::Duration::from_secs(2)).warm_up_time(std::time::Duration::from_millis(500));
    targets = bench
}
criterion_main!(benches);
