//! Prints how the `esh` model's small-signal response compares with the
//! identified plant G_p = 2900/(s^2+110s+2000) (eq. 6.22) for each shipped
//! specimen: magnitude ratio and phase difference from 0.05 to 5 Hz.
//!
//! `cargo run --release --example calibration`

use std::path::Path;

use servotest::rig::{EshParams, EshRig};

fn main() {
    let params = EshParams::default();
    let cal = params.calibrate();
    println!(
        "K_h = {:.4e} N/m, K_ce = {:.4e} m^3/(s Pa), K_q = {:.4e} m^3/(s V)",
        cal.oil_stiffness_n_per_m, cal.leakage_m3_per_s_pa, cal.valve_gain_m3_per_s_v
    );
    for name in ["al-d10", "al-d7", "en24t-d10", "en24t-d7"] {
        let spec = servotest::specimen::load(name, Path::new("specimens"))
            .expect("specimen")
            .0;
        let rig = EshRig::new(params.clone(), &spec, 0.02, 1).expect("rig");
        println!(
            "\n{name} (k = {:.0} N/mm)\n{:>8} {:>12} {:>12} {:>14}",
            spec.stiffness_n_per_mm(),
            "f Hz",
            "|G|",
            "|G|/|G_p|",
            "phase-phase_p"
        );
        let mut f: f64 = 0.05;
        while f <= 5.0 + 1e-9 {
            let w = std::f64::consts::TAU * f;
            let g = rig.linearised_response(w);
            let jw = nalgebra::Complex::new(0.0, w);
            let gp = nalgebra::Complex::new(2900.0, 0.0) / (jw * jw + jw * 110.0 + 2000.0);
            println!(
                "{f:>8.3} {:>12.4} {:>12.4} {:>12.2} deg",
                g.norm(),
                g.norm() / gp.norm(),
                (g.arg() - gp.arg()).to_degrees()
            );
            f *= 10f64.powf(0.25);
        }
    }
}
