//! How the `esh` load trace depends on the integrator and its substep: the
//! worst difference from a fine-step reference (RK4 at 1/8 of its default
//! substep, 3.125e-5 s) over a P+I test, as a fraction of the 10 V full
//! scale, for both integrators at several substeps and specimens (noise and
//! quantisation off). The convergence test asserts < 0.1 % at the defaults.
//!
//! `cargo run --release --example convergence`

use std::path::Path;
use std::sync::atomic::AtomicBool;

use servotest::control::{AnyController, Pi, PiSettings};
use servotest::exec::{RunOptions, run_test};
use servotest::procedure::{self, Demand};
use servotest::rig::{EshParams, EshRig, Integrator};

fn trace(
    spec: &servotest::specimen::Specimen,
    proc_name: &str,
    sets: &[String],
    integrator: Integrator,
    h: f64,
) -> Vec<f64> {
    let p = procedure::load(proc_name, Path::new("procedures"), sets)
        .expect("procedure")
        .procedure;
    let params = EshParams {
        integrator,
        max_substep_s: h,
        exponential_max_substep_s: h,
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
        "{:<10} {:<16} {:<12} {:>10} {:>24}",
        "specimen", "procedure", "integrator", "h (s)", "max |y - y_ref| (% FS)"
    );
    let cases: [(&str, Vec<String>); 3] = [
        ("elastic", vec!["cycles=2".into()]),
        ("elastic-plastic", vec!["cycles=2".into()]),
        (
            "fatigue",
            vec!["cycles=20".into(), "amplitude_control.enabled=false".into()],
        ),
    ];
    for name in ["al-d10", "en24t-d10"] {
        let spec = servotest::specimen::load(name, Path::new("specimens"))
            .expect("specimen")
            .0;
        for (proc_name, sets) in &cases {
            let reference = trace(&spec, proc_name, sets, Integrator::Rk4, 2.5e-4 / 8.0);
            let rows: [(Integrator, &[f64]); 2] = [
                (Integrator::Rk4, &[4e-4, 2.5e-4, 1e-4]),
                (Integrator::Exponential, &[2e-3, 1e-3, 5e-4, 2.5e-4]),
            ];
            for (integrator, hs) in rows {
                for &h in hs {
                    let a = trace(&spec, proc_name, sets, integrator, h);
                    let worst = a
                        .iter()
                        .zip(&reference)
                        .map(|(x, y)| (x - y).abs())
                        .fold(0.0, f64::max);
                    println!(
                        "{name:<10} {proc_name:<16} {:<12} {h:>10.1e} {:>24.5}",
                        format!("{integrator:?}").to_lowercase(),
                        worst / 10.0 * 100.0
                    );
                }
            }
        }
    }
}
