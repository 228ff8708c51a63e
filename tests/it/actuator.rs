//! The actuator rig (thesis ch. 5, `rig::actuator`) and its controllers,
//! against independent implementations written out here without the
//! library: the plant [A] by partial fractions (an integrator and one
//! complex mode, each discretised exactly under ZOH with scalar complex
//! exponentials instead of nalgebra's matrix exponential), P+DFB as (5.16)
//! and second-order MCS as (5.17)-(5.23) of actuator-rig-digest.md.

use servotest::control::{
    AdaptationLaw, AntiWindup, Controller, Mcs, McsSettings, OutputWeight, Pdfb, PdfbSettings,
    VelocityEstimate,
};
use servotest::rig::{ActuatorRig, ActuatorSensors, ActuatorSettings, Rig};

const D: f64 = 0.005;

/// Complex numbers as (re, im), enough for one mode.
#[derive(Clone, Copy)]
struct C(f64, f64);
impl C {
    fn mul(self, o: C) -> C {
        C(self.0 * o.0 - self.1 * o.1, self.0 * o.1 + self.1 * o.0)
    }
    fn div(self, o: C) -> C {
        let n = o.0 * o.0 + o.1 * o.1;
        C(
            (self.0 * o.0 + self.1 * o.1) / n,
            (self.1 * o.0 - self.0 * o.1) / n,
        )
    }
    fn exp(self) -> C {
        let m = self.0.exp();
        C(m * self.1.cos(), m * self.1.sin())
    }
}

/// G_A(s) = 2830 / (s (s - p)(s - p*)), p = -8.8 + j16 (Table 5.1 [1] /
/// paper Table 1 [A]): y = r0 x0 + 2 Re(r1 z) with x0' = u, z' = p z + u.
struct PlantA {
    r0: f64,
    r1: C,
    e: C,
    g: C,
    x0: f64,
    z: C,
}

impl PlantA {
    fn new() -> PlantA {
        let p = C(-8.8, 16.0);
        // r0 = 2830 / (p p*) = 2830 / |p|^2; r1 = 2830 / (p (p - p*)).
        let r0 = 2830.0 / (p.0 * p.0 + p.1 * p.1);
        let r1 = C(2830.0, 0.0).div(p.mul(C(0.0, 2.0 * p.1)));
        let e = C(p.0 * D, p.1 * D).exp();
        PlantA {
            r0,
            r1,
            e,
            g: C(e.0 - 1.0, e.1).div(p),
            x0: 0.0,
            z: C(0.0, 0.0),
        }
    }
    /// The position as the ±10 V A/D reads it (no quantisation).
    fn y(&self) -> f64 {
        (self.r0 * self.x0 + 2.0 * self.r1.mul(self.z).0).clamp(-10.0, 10.0)
    }
    fn step(&mut self, u: f64) {
        let u = u.clamp(-2.5, 2.5);
        self.x0 += D * u;
        let ez = self.e.mul(self.z);
        self.z = C(ez.0 + self.g.0 * u, ez.1 + self.g.1 * u);
    }
}

fn exact_rig() -> ActuatorRig {
    ActuatorRig::new(
        ActuatorSettings::default(),
        ActuatorSensors {
            position_noise_v: 0.0,
            quantise: false,
        },
        D,
        1,
    )
    .unwrap()
}

fn square(k: usize, amp: f64) -> f64 {
    // 0.25 Hz at D = 5 ms: 800 ticks per period.
    if (k / 400).is_multiple_of(2) {
        amp
    } else {
        -amp
    }
}

#[test]
fn plant_a_equals_independent_zoh_over_1000_ticks() {
    let mut rig = exact_rig();
    let mut ind = PlantA::new();
    let mut worst = 0.0f64;
    for k in 0..1000 {
        let y = rig.read().unwrap().load_v;
        worst = worst.max((y - ind.y()).abs());
        // A command with steps, a sine and the amplifier limit.
        let t = k as f64 * D;
        let u = 0.8 * (2.0 * std::f64::consts::PI * 1.3 * t).sin() + square(k, 0.3)
            - if (600..640).contains(&k) { 4.0 } else { 0.0 };
        rig.apply(u).unwrap();
        ind.step(u);
    }
    assert!(ind.y().abs() > 0.1, "the trace moved: {}", ind.y());
    assert!(worst < 1e-9, "largest difference {worst:e} V");
}

#[test]
fn pdfb_on_plant_a_equals_eq_5_16() {
    let (kp, kd) = (1.0, 0.1);
    let mut rig = exact_rig();
    let mut c = Pdfb::new(
        PdfbSettings {
            kp,
            kd,
            command_limit_v: 2.5,
        },
        D,
    );
    let mut ind = PlantA::new();
    let mut y_prev = 0.0;
    let mut worst = 0.0f64;
    for k in 0..1000 {
        let r = square(k, 1.0);
        let y = rig.read().unwrap().load_v;
        let u = c.step(r, y);
        let yi = ind.y();
        // (5.16): u(k) = k_p e(k) - k_p k_d [y(k) - y(k-1)] / D.
        let ui = (kp * (r - yi) - kp * kd * (yi - y_prev) / D).clamp(-2.5, 2.5);
        y_prev = yi;
        worst = worst.max((y - yi).abs()).max((u - ui).abs());
        rig.apply(u).unwrap();
        ind.step(ui);
    }
    assert!((ind.y() - 1.0).abs() < 0.05, "P+DFB settled: {}", ind.y());
    assert!(worst < 1e-6, "largest difference {worst:e} V");
}

fn rig_mcs_settings(alpha: f64, beta: f64) -> McsSettings {
    McsSettings {
        order: 2,
        ts_s: 0.25,
        alpha,
        beta,
        adaptation_scale_per_unit: 1.0,
        adaptation: AdaptationLaw::Thesis,
        output_weight: OutputWeight::Rig,
        velocity: VelocityEstimate::Difference,
        anti_windup: AntiWindup::Lock,
        command_limit_v: 2.5,
        ..McsSettings::default()
    }
}

/// (5.17)-(5.23) written out: returns the closed-loop trace's largest
/// difference from the library's and the largest |u|.
fn mcs_against_digest(alpha: f64, beta: f64, amp: f64, ticks: usize) -> (f64, f64, [f64; 3]) {
    let ts = 0.25;
    let sigma = beta - alpha * D;
    let (c1, c2) = (16.0 / (ts * ts), 4.0 / ts); // (5.20): [256, 16]
    let mut rig = exact_rig();
    let mut c = Mcs::new(rig_mcs_settings(alpha, beta), D).unwrap();
    let mut ind = PlantA::new();
    let (mut kr, mut k1, mut k2) = (0.0, 0.0, 0.0);
    let (mut xm1, mut xm2) = (0.0, 0.0);
    let (mut ye_p, mut x1_p, mut x2_p, mut r_p) = (0.0, 0.0, 0.0, 0.0);
    let mut worst = 0.0f64;
    let mut umax = 0.0f64;
    let mut locked = false;
    for k in 0..ticks {
        let r = square(k, amp);
        let y = rig.read().unwrap().load_v;
        let u = c.step(r, y);
        // Independent: x_1 = y, x_2 the backward difference (digest inference).
        let x1 = ind.y();
        let x2 = (x1 - x1_p) / D;
        if k > 0 {
            // (5.22), (5.23) from the values of tick k-1.
            let (a, b) = (xm1, xm2);
            xm1 = a + D * b;
            xm2 = -16.0 * D / (ts * ts) * a + (1.0 - 8.0 * D / ts) * b + 16.0 * D / (ts * ts) * r_p;
        }
        let ye = c1 * (xm1 - x1) + c2 * (xm2 - x2); // (5.20), (5.21)
        // Anti-windup (paper): while saturated the gains are locked, and
        // released when |u| < 2.5 with the locked gains.
        let u_locked = kr * r + k1 * x1 + k2 * x2;
        let ui = if locked && u_locked.abs() >= 2.5 {
            u_locked
        } else {
            kr += beta * ye * r - sigma * ye_p * r_p; // (5.18)
            k1 += beta * ye * x1 - sigma * ye_p * x1_p; // (5.19)
            k2 += beta * ye * x2 - sigma * ye_p * x2_p;
            let u = kr * r + k1 * x1 + k2 * x2; // (5.17)
            locked = u.abs() >= 2.5;
            u
        };
        let ui = ui.clamp(-2.5, 2.5);
        (ye_p, x1_p, x2_p, r_p) = (ye, x1, x2, r);
        worst = worst.max((y - x1).abs()).max((u - ui).abs());
        umax = umax.max(ui.abs());
        rig.apply(u).unwrap();
        ind.step(ui);
    }
    (worst, umax, [k1, k2, kr])
}

#[test]
fn order2_mcs_on_plant_a_equals_eqs_5_17_to_5_23() {
    // The paper's weights, a 0.5 V square: the command stays inside the
    // ±2.5 V limit, so the anti-windup (tested below) does not act.
    let (worst, umax, g) = mcs_against_digest(0.001, 0.0001, 0.5, 1000);
    assert!(umax < 2.5, "stayed unsaturated: {umax}");
    assert!(g.iter().all(|v| v.abs() > 1e-4), "the gains adapted: {g:?}");
    assert!(worst < 1e-6, "largest difference {worst:e} V");
    // The thesis sine weights (ten times larger), same agreement.
    let (worst, umax, _) = mcs_against_digest(0.01, 0.001, 0.2, 1000);
    assert!(umax < 2.5, "stayed unsaturated: {umax}");
    assert!(worst < 1e-6, "largest difference {worst:e} V");
}

#[test]
fn lyapunov_and_rig_output_weights_are_selectable() {
    let lyap = McsSettings {
        output_weight: OutputWeight::Lyapunov,
        ..rig_mcs_settings(0.001, 0.0001)
    }
    .derive(D)
    .unwrap();
    assert!((lyap.ce[0] - 0.01953125).abs() < 1e-8 && (lyap.ce[1] - 0.01623535).abs() < 1e-7);
    let rig = rig_mcs_settings(0.001, 0.0001).derive(D).unwrap();
    assert_eq!(rig.ce, vec![256.0, 16.0]);
    let o1 = McsSettings {
        order: 1,
        ..rig_mcs_settings(0.001, 0.0001)
    };
    assert!(o1.derive(D).is_err());
}

#[test]
fn order2_mcs_with_the_papers_anti_windup_equals_the_digest() {
    // Squares from zero gains that reach the ±2.5 V limit: the paper's
    // lock rule acts and must agree too. (With these weights the locked
    // gains latch the command at the limit and the arm runs to the end of
    // the A/D range: the exact law does that on the identified plant.)
    for (alpha, beta, amp) in [(0.001, 0.0001, 1.0), (0.01, 0.001, 2.0)] {
        let (worst, umax, _) = mcs_against_digest(alpha, beta, amp, 1600);
        assert_eq!(umax, 2.5, "the limit was reached");
        assert!(worst < 1e-6, "largest difference {worst:e} V");
    }
}

/// `run` on the actuator rig without a specimen, exact, and its export.
fn exact_run(procedure: &str, controller: &str, sets: &[&str]) -> (serde_json::Value, String) {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("a.sqlite");
    let csv = dir.path().join("a.csv");
    let mut all = vec!["rig.quantise=false", "rig.position_noise_v=0"];
    all.extend_from_slice(sets);
    let o = crate::common::run_command(
        &db,
        procedure,
        "",
        controller,
        &["--rig", "actuator", "--json"],
        &all,
    )
    .output()
    .unwrap();
    let j = crate::common::json(&o);
    let id = j["id"].as_i64().unwrap().to_string();
    let e = crate::common::bin()
        .args(["export", &id, "--csv"])
        .arg(&csv)
        .arg("--db")
        .arg(&db)
        .output()
        .unwrap();
    assert!(e.status.success(), "{}", String::from_utf8_lossy(&e.stderr));
    (j, std::fs::read_to_string(&csv).unwrap())
}

#[test]
fn cli_pdfb_step_is_exact_and_exports_position_v() {
    let (j, csv) = exact_run("actuator-step", "pdfb", &["cycles=1"]);
    assert_eq!(j["status"], "completed", "{j}");
    assert_eq!(j["specimen"], "none");
    let mut lines = csv.lines();
    let head: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |n: &str| head.iter().position(|h| *h == n).unwrap();
    let (pos, dem, cmd) = (col("position_v"), col("demand_v"), col("command_v"));
    // The same loop written out: plant [A] by partial fractions, (5.16).
    let mut ind = PlantA::new();
    let mut y_prev = 0.0;
    let mut n = 0;
    for line in lines {
        let f: Vec<f64> = line.split(',').map(|v| v.parse().unwrap()).collect();
        let (r, y) = (f[dem], ind.y());
        let u = (1.0 * (r - y) - 0.1 * (y - y_prev) / D).clamp(-2.5, 2.5);
        y_prev = y;
        assert!((f[pos] - y).abs() < 1e-6, "tick {n}: {} vs {y}", f[pos]);
        assert!((f[cmd] - u).abs() < 1e-6, "tick {n}: {} vs {u}", f[cmd]);
        ind.step(u);
        n += 1;
    }
    assert_eq!(n, 800, "one 0.25 Hz period at 5 ms");
}

#[test]
fn cli_refuses_no_specimen_on_esh_and_bad_actuator_keys() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("a.sqlite");
    let o = crate::common::run_command(&db, "actuator-step", "", "pdfb", &[], &[])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--specimen is required"));
    let o = crate::common::run_command(
        &db,
        "actuator-step",
        "",
        "mcs",
        &["--rig", "actuator"],
        &["actuator.pressure_drop={start_s=1, ramp_s=6, to_mpa=0.2}"],
    )
    .output()
    .unwrap();
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("to_mpa") && err.contains("[1.4, 11.0]"),
        "{err}"
    );
}

#[test]
fn campaign_ch5_pairs_mcs_with_pdfb() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("c.sqlite");
    let o = crate::common::bin()
        .args(["campaign", "campaign-ch5", "--json", "--db"])
        .arg(&db)
        .output()
        .unwrap();
    let j = crate::common::json(&o);
    let rows = j.as_array().unwrap();
    let tests = rows.iter().filter(|r| r["row"] == "test").count();
    assert_eq!(tests, 6, "{j}");
    // Each of the three tests with both controllers, on the actuator rig.
    for proc in ["actuator-step", "actuator-sine", "actuator-pressure-drop"] {
        let mut ctl: Vec<&str> = rows
            .iter()
            .filter(|r| r["row"] == "test" && r["procedure"] == proc)
            .map(|r| r["controller"].as_str().unwrap())
            .collect();
        ctl.sort();
        assert_eq!(ctl, ["mcs", "pdfb"], "{proc}: {j}");
    }
    let pairs: Vec<_> = rows.iter().filter(|r| r["row"] == "pair").collect();
    assert_eq!(pairs.len(), 3);
    for p in pairs {
        let r = p["ratio_mcs_over_pi"].as_f64().unwrap();
        let (m, f) = (
            p["ise_mcs_v2s"].as_f64().unwrap(),
            p["ise_pi_v2s"].as_f64().unwrap(),
        );
        assert!(r > 0.0 && (r - m / f).abs() < 1e-9 * r, "{p}");
    }
}

/// The actuator rig behind `rig-emulator` is the in-process rig: a clean
/// link run gives the same positions and commands (same seed and noise).
#[test]
fn actuator_behind_the_emulator_equals_in_process() {
    use servotest::control::ControllerKind;
    use servotest::rig::{Emulator, EmulatorConfig, RigChoice};
    use servotest::session::{TestRequest, run_request};
    use servotest::specimen::Specimen;
    use std::sync::atomic::AtomicBool;
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("t.sqlite");
    // The emulator serves the actuator frame, and the host runs on it: a
    // version-2 front end describes its channels (issue 33, item 6).
    let (frame, _) = servotest::frame::load(
        "actuator-rig",
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("frames"),
    )
    .unwrap();
    let mut cfg = EmulatorConfig::on_frame(frame, Specimen::no_specimen());
    cfg.actuator = Some(ActuatorSettings::default());
    cfg.seed = 3;
    // A long interval leaves the loaded CI machine 50 ms to answer each sample.
    cfg.interval_s = 0.05;
    let emu = Emulator::bind("127.0.0.1:0", cfg).unwrap().spawn().unwrap();
    let req = |rig: RigChoice| TestRequest {
        procedure: "actuator-step".into(),
        specimen: String::new(),
        controller: ControllerKind::Pdfb,
        rig,
        seed: 3,
        sets: vec!["interval_s=0.05".into(), "duration_s=1.5".into()],
        specimen_sets: Vec::new(),
        realtime: false,
        db: db.clone(),
        definitions: env!("CARGO_MANIFEST_DIR").into(),
        live: None,
        tuning: None,
        operator: "actuator-test".into(),
        frame: Some("actuator-rig".into()),
        series: None,
    };
    let stop = AtomicBool::new(false);
    let link = run_request(&req(RigChoice::Udp(emu.local_addr().to_string())), &stop).unwrap();
    let local = run_request(&req(RigChoice::Actuator), &stop).unwrap();
    emu.stop().unwrap();
    assert_eq!(link.stored.ticks, 30, "{}", link.stored.reason);
    let store = servotest::store::Store::open(&db).unwrap();
    let (a, b) = (
        store.samples(link.stored.id).unwrap(),
        store.samples(local.stored.id).unwrap(),
    );
    assert_eq!(a.len(), b.len());
    for (x, y) in a.iter().zip(&b) {
        assert!((x.load_v - y.load_v).abs() < 1e-9, "tick {}", x.tick);
        assert!((x.command_v - y.command_v).abs() < 1e-9, "tick {}", x.tick);
    }
    assert!(a.iter().any(|s| s.load_v > 0.5), "the arm moved");
}

/// The rig's tick (read, controller, apply) allocates nothing, through a
/// pressure ramp and with noise and quantisation on.
#[test]
fn actuator_tick_does_not_allocate() {
    let settings = ActuatorSettings {
        pressure_drop: Some(servotest::rig::PressureDrop {
            start_s: 0.1,
            ramp_s: 0.5,
            to_mpa: 1.4,
        }),
        ..ActuatorSettings::default()
    };
    let sensors = ActuatorSensors {
        position_noise_v: 0.002,
        quantise: true,
    };
    let mut rig = ActuatorRig::new(settings, sensors, D, 1).unwrap();
    let mut c = Mcs::new(rig_mcs_settings(0.001, 0.0001), D).unwrap();
    let before = crate::common::allocations_on_this_thread();
    for k in 0..400 {
        let y = rig.read().unwrap().load_v;
        let u = c.step(square(k, 0.5), y);
        rig.apply(u).unwrap();
    }
    assert_eq!(
        crate::common::allocations_on_this_thread() - before,
        0,
        "allocations in 400 ticks"
    );
}

/// Runs `elastic` on `esh`, seed 7, with MCS and `sets`; returns the record.
fn elastic_mcs(db: &std::path::Path, specimen: &str, sets: &[&str]) -> serde_json::Value {
    let o = crate::common::run_command(
        db,
        "elastic",
        specimen,
        "mcs",
        &["--rig", "esh", "--seed", "7", "--json"],
        sets,
    )
    .output()
    .unwrap();
    crate::common::json(&o)
}

/// Issue 20, "Order 2 on the ESH": order-2 MCS completes the ch. 7 elastic
/// set on all four specimens with the shipped procedure (`--set
/// mcs.order=2` and nothing else: the rate in volts, `rate_scale =
/// "model"`, from the 4 Hz filtered difference; the normalised law, the
/// 15 kN tracking guard), and with the thesis law and the paper's lock (the
/// ch. 7 campaign's settings), in control: its command is at the valve
/// limit in under 1 % of the ticks. docs/reproduction.md ("Order 2 on the
/// ESH") has the ISE beside order 1's, printed here with `--nocapture`.
#[test]
fn order2_mcs_completes_the_ch7_elastic_set_in_control() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("o2.sqlite");
    let thesis = ["mcs.adaptation=thesis", "mcs.anti_windup=lock"];
    for s in ["al-d10", "al-d7", "en24t-d10", "en24t-d7"] {
        for (law, base) in [("shipped", &[][..]), ("thesis", &thesis[..])] {
            let mut ise = Vec::new();
            for order in ["mcs.order=1", "mcs.order=2"] {
                let mut sets = base.to_vec();
                sets.push(order);
                let t = elastic_mcs(&db, s, &sets);
                assert_eq!(t["status"], "completed", "{s} {sets:?}: {}", t["reason"]);
                let at_limit = t["results"]["command_at_limit_pct"].as_f64().unwrap();
                assert!(
                    at_limit < 1.0,
                    "{s} {sets:?}: command at its limit {at_limit} %"
                );
                let v = t["results"]["ise_v2s"].as_f64().unwrap();
                assert!(v.is_finite() && v > 0.0, "{s}: {v}");
                ise.push(v);
            }
            eprintln!(
                "{s} ({law} law): ISE order 1 {:.4} V^2 s, order 2 {:.4} V^2 s",
                ise[0], ise[1]
            );
        }
    }
}

/// The order-2 law with the rate in V/s (`rate_scale = "none"`, the
/// thesis's units, as order 2 ran on the ESH before the rate scale
/// existed) adapts its rate gain within a few ticks into a 25 Hz limit
/// cycle with the valve at +-10 V. The test still reaches its 10 cycles
/// (the tracking guard raised), and the verdict calls it what it is:
/// `suspect`, the command at its limit most of the time.
#[test]
fn order2_with_the_rate_in_volts_per_second_is_a_saturated_limit_cycle_and_suspect() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("o2v.sqlite");
    let t = elastic_mcs(
        &db,
        "al-d10",
        &[
            "mcs.adaptation=thesis",
            "mcs.anti_windup=lock",
            "mcs.order=2",
            "mcs.rate_scale=none",
            "mcs.velocity_filter_hz=10",
            "limits.tracking_error_kn=1000",
        ],
    );
    assert_eq!(t["status"], "suspect", "{}", t["reason"]);
    let why = t["reason"].as_str().unwrap();
    assert!(why.contains("valve command sat at its limit"), "{why}");
    let at_limit = t["results"]["command_at_limit_pct"].as_f64().unwrap();
    assert!(at_limit > 90.0, "{at_limit}");
}
