//! How the `esh` load trace changes when the integration substep halves:
//! the worst difference over a P+I square-wave test, as a fraction of the
//! 10 V full scale, for several substeps and specimens (noise and
//! quantisation off). The convergence test asserts < 0.1 % at the default.
//!
//! `cargo run --release --example convergence`

use std::path::Path;
use std::sync::atomic::AtomicBool;

use servotest::control::{AnyController, Pi, PiSettings};
use servotest::exec::{RunOptions, run_test};
use servotest::procedure::{self, Demand};
use servotest::rig::{EshParams, EshRig};

fn trace(spec: &servotest::specimen::Specimen, proc_name: &str, h: f64) -> Vec<f64> {
    let p = procedure::load(proc_name, Path::new("procedures"), &["cycles=2".into()])
        .expect("procedure")
        .procedure;
    let params = EshParams {
        max_substep_s: h,
        load_noise_v: 0.0,
        stroke_noise_v: 0.0,
        strain_noise_v: 0.0,
        quantise: false,
        ..Default::default()
    };
    let mut rig = EshRig::new(params, spec, p.interval_s, 1).expect("rig");
    let mut c = AnyController::Pi(Pi::new(PiSettings::default(), p.interval_s));
    let mut out = Vec::new();
    let d = Demand::new(&p, spec).expect("demand");
    run_test(
        &mut rig,
        &mut c,
        &p,
        d,
        spec,
        &mut out,
        &AtomicBool::new(false),
        &RunOptions::default(),
    );
    out.iter().map(|s| s.load_v).collect()
}

fn main() {
    println!(
        "{:<10} {:<16} {:>10} {:>22}",
        "specimen", "procedure", "h (s)", "max |y_h - y_h/2| (% FS)"
    );
    for name in ["al-d10", "en24t-d10"] {
        let spec = servotest::specimen::load(name, Path::new("specimens"))
            .expect("specimen")
            .0;
        for proc_name in ["elastic", "elastic-plastic"] {
            for h in [4e-4, 2e-4, 1e-4] {
                let (a, b) = (trace(&spec, proc_name, h), trace(&spec, proc_name, h / 2.0));
                let worst = a
                    .iter()
                    .zip(&b)
                    .map(|(x, y)| (x - y).abs())
                    .fold(0.0, f64::max);
                println!(
                    "{name:<10} {proc_name:<16} {h:>10.0e} {:>22.5}",
                    worst / 10.0 * 100.0
                );
            }
        }
    }
}
