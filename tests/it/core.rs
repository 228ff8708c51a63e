//! The core, pinned to the thesis. Each test asserts a number the
//! thesis (or the digest's reading of it) gives.

use std::path::Path;
use std::sync::atomic::AtomicBool;

use nalgebra::DMatrix;
use servotest::control::lyapunov::zoh;
use servotest::control::{AnyController, Mcs, McsSettings, Pi, PiSettings};
use servotest::exec::{RunOptions, run_test};
use servotest::procedure::{self, Demand};
use servotest::record::Sample;
use servotest::rig::{EshParams, EshRig, Integrator, NominalRig, Rig};
use servotest::specimen::{self, Specimen};

fn spec(name: &str) -> Specimen {
    specimen::load(name, Path::new("specimens")).unwrap().0
}

fn run(
    rig: &mut impl Rig,
    ctrl: &mut AnyController,
    proc_name: &str,
    sets: &[&str],
    s: &Specimen,
) -> Vec<Sample> {
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    let p = procedure::load(proc_name, Path::new("procedures"), &sets)
        .unwrap()
        .procedure;
    let demand = Demand::new(&p, s).unwrap();
    let mut out = Vec::new();
    let o = run_test(
        rig,
        ctrl,
        &p,
        demand,
        s,
        &mut out,
        &AtomicBool::new(false),
        &RunOptions::default(),
    );
    assert_eq!(
        o.outcome.status,
        servotest::record::Status::Completed,
        "{}",
        o.outcome.reason
    );
    out
}

#[test]
fn ce_matches_thesis_for_both_orders() {
    let d1 = McsSettings::default().derive(0.02).unwrap();
    assert!((d1.ce[0] - 0.35 / 8.0).abs() < 1e-12);
    assert!((d1.ce[0] - 0.04375).abs() < 1e-12);
    let d2 = McsSettings {
        order: 2,
        ts_s: 0.25,
        ..Default::default()
    }
    .derive(0.01)
    .unwrap();
    assert!(
        (d2.ce[0] - 0.01953).abs() < 1e-5 && (d2.ce[1] - 0.01624).abs() < 1e-5,
        "{:?}",
        d2.ce
    );
}

/// P+I (k_p 2, k_i 24) on the ZOH plant at D = 20 ms: the closed-loop
/// dominant root is near -11 to -12 rad/s (6.11.1).
#[test]
fn pi_dominant_pole_near_minus_11() {
    let d = 0.02;
    let a = DMatrix::from_row_slice(2, 2, &[0.0, 1.0, -2000.0, -110.0]);
    let b = DMatrix::from_row_slice(2, 1, &[0.0, 1.0]);
    let (phi, gam) = zoh(&a, &b, d);
    let c = [2900.0, 0.0];
    let (kp, ki) = (2.0, 24.0);
    let cc = kp - ki * d;
    // State [x1, x2, u(k-1), e(k-1)], r = 0: u(k) = u(k-1) - kp C x(k) - cc e(k-1).
    let mut m = DMatrix::<f64>::zeros(4, 4);
    for i in 0..2 {
        for j in 0..2 {
            m[(i, j)] = phi[(i, j)] - gam[(i, 0)] * kp * c[j];
        }
        m[(i, 2)] = gam[(i, 0)];
        m[(i, 3)] = -gam[(i, 0)] * cc;
    }
    for j in 0..2 {
        m[(2, j)] = -kp * c[j];
        m[(3, j)] = -c[j];
    }
    m[(2, 2)] = 1.0;
    m[(2, 3)] = -cc;
    let eig = m.complex_eigenvalues();
    let s: Vec<f64> = eig
        .iter()
        .filter(|z| z.norm() > 1e-9)
        .map(|z| z.norm().ln() / d)
        .collect();
    let dominant = s.iter().cloned().fold(f64::MIN, f64::max);
    assert!(
        eig.iter().all(|z| z.norm() < 1.0),
        "closed loop unstable: {eig:?}"
    );
    assert!(
        (-12.5..=-10.5).contains(&dominant),
        "dominant real part {dominant} rad/s, all {s:?}"
    );
}

/// MCS order 1 from zero gains on `nominal`, 0.9 V square at 0.4 Hz for 40 s,
/// thesis law and settings at the default 50/V: gains settle and
/// ISE(x_m - y) < 0.35 V^2 s (0.247 by the thesis equations), against
/// ~2.5 V^2 s for P+I on the same demand.
#[test]
fn mcs_order1_converges_on_nominal() {
    let s = spec("al-d10");
    let sets = ["cycles=16"];
    let mut rig = NominalRig::new(0.02, s.stiffness_n_per_mm(), s.length_mm, s.gauge_length_mm);
    let mut c = AnyController::Mcs(Mcs::new(McsSettings::default(), 0.02).unwrap());
    let out = run(&mut rig, &mut c, "elastic", &sets, &s);
    assert_eq!(out.len(), 2000);
    let ise: f64 = out
        .iter()
        .map(|x| (x.model_v - x.load_v).powi(2) * 0.02)
        .sum();
    assert!(ise < 0.35, "MCS ISE {ise}");
    assert!(
        ise > 0.1,
        "MCS ISE {ise} implausibly small for the thesis law at 50/V"
    );
    // K = integral(alpha y_e x) + beta y_e x: the beta term spikes at every
    // step, so "settled" is judged on K at the same phase of each cycle
    // (the end of the cycle, 125 ticks at 0.4 Hz and D = 20 ms), over the last 10 s.
    let ends: Vec<f64> = (1499..2000).step_by(125).map(|k| out[k].gain_k1).collect();
    assert_eq!(ends.len(), 5);
    let kmax = ends.iter().cloned().fold(f64::MIN, f64::max);
    let kmin = ends.iter().cloned().fold(f64::MAX, f64::min);
    assert!(kmin > 0.0, "{ends:?}");
    // At 50/V K still creeps by about 6 % over 30-40 s (0.138..0.146; at
    // the old 204.8 it was within 5 %): settled to 10 %.
    assert!(
        (kmax - kmin) / kmin < 0.10,
        "K varied {kmin}..{kmax} over the last 10 s"
    );
    // ... while it did change a lot in the first cycles (it adapted from zero).
    assert!(
        out[124].gain_k1 - kmin > 0.05 * kmin,
        "{} vs {kmin}",
        out[124].gain_k1
    );

    let mut rig = NominalRig::new(0.02, s.stiffness_n_per_mm(), s.length_mm, s.gauge_length_mm);
    let mut c = AnyController::Pi(Pi::new(PiSettings::default(), 0.02));
    let out = run(&mut rig, &mut c, "elastic", &sets, &s);
    let ise_pi: f64 = out
        .iter()
        .map(|x| (x.model_v - x.load_v).powi(2) * 0.02)
        .sum();
    assert!((2.0..3.0).contains(&ise_pi), "P+I ISE {ise_pi}");
}

fn gp(omega: f64) -> nalgebra::Complex<f64> {
    let jw = nalgebra::Complex::new(0.0, omega);
    nalgebra::Complex::new(2900.0, 0.0) / (jw * jw + jw * 110.0 + 2000.0)
}

/// Calibration (2b): with the aluminium 10 mm specimen at 13.8 MPa, the
/// model's small-signal response matches G_p within 5 % and 5 degrees
/// from 0.05 to 5 Hz, from the linearisation and from a simulated sweep.
#[test]
fn esh_small_signal_matches_gp() {
    let s = spec("al-d10");
    let rig = EshRig::new(EshParams::default(), &s, 0.02, 1).unwrap();
    let mut f = 0.05;
    while f <= 5.0 + 1e-9 {
        let w = std::f64::consts::TAU * f;
        let (m, g) = (rig.linearised_response(w), gp(w));
        let mag = m.norm() / g.norm();
        let dph = (m.arg() - g.arg()).to_degrees();
        assert!((mag - 1.0).abs() < 0.05, "{f} Hz: magnitude ratio {mag}");
        assert!(dph.abs() < 5.0, "{f} Hz: phase difference {dph} deg");
        f *= 1.25;
    }
    // Simulated small-signal sweep of the nonlinear model (noise and
    // quantisation off): 0.1 V sine, fundamental by correlation over whole periods.
    let quiet = EshParams {
        load_noise_v: 0.0,
        stroke_noise_v: 0.0,
        strain_noise_v: 0.0,
        quantise: false,
        ..Default::default()
    };
    for f in [0.1, 1.0, 5.0] {
        let d = 0.001;
        let mut rig = EshRig::new(quiet.clone(), &s, d, 1).unwrap();
        let w = std::f64::consts::TAU * f;
        let settle = (3.0 / f).max(1.0);
        let n_settle = (settle / d).round() as usize;
        let n_meas = ((2.0 / f) / d).round() as usize;
        let (mut si, mut co) = (0.0, 0.0);
        for k in 0..n_settle + n_meas {
            let t = k as f64 * d;
            let y = rig.read().unwrap().load_v;
            if k >= n_settle {
                si += y * (w * t).sin();
                co += y * (w * t).cos();
            }
            // ZOH input: hold u over [t, t + d); compare against G_p with the half-sample delay of the ZOH.
            rig.apply(0.1 * (w * (t + d / 2.0)).sin()).unwrap();
        }
        let resp = nalgebra::Complex::new(si, co) * (2.0 / n_meas as f64) / 0.1;
        let g = gp(w);
        let mag = resp.norm() / g.norm();
        let dph = (resp.arg() - g.arg()).to_degrees();
        assert!(
            (mag - 1.0).abs() < 0.05,
            "sweep {f} Hz: magnitude ratio {mag}"
        );
        assert!(dph.abs() < 5.0, "sweep {f} Hz: phase difference {dph} deg");
    }
}

/// A noiseless P+I load trace of `proc_name` on `esh` with `integrator`
/// at substep `h`.
fn quiet_trace(
    s: &Specimen,
    proc_name: &str,
    sets: &[&str],
    integrator: Integrator,
    h: f64,
) -> Vec<f64> {
    let p = EshParams {
        integrator,
        max_substep_s: h,
        exponential_max_substep_s: h,
        load_noise_v: 0.0,
        stroke_noise_v: 0.0,
        strain_noise_v: 0.0,
        quantise: false,
        ..Default::default()
    };
    let sets_owned: Vec<String> = sets.iter().map(|x| x.to_string()).collect();
    let interval_s = procedure::load(proc_name, Path::new("procedures"), &sets_owned)
        .unwrap()
        .procedure
        .interval_s;
    let mut rig = EshRig::new(p, s, interval_s, 1).unwrap();
    let mut c = AnyController::Pi(Pi::new(PiSettings::default(), interval_s));
    run(&mut rig, &mut c, proc_name, sets, s)
        .iter()
        .map(|x| x.load_v)
        .collect()
}

fn worst_difference_v(a: &[f64], b: &[f64]) -> f64 {
    assert_eq!(a.len(), b.len());
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

/// Convergence (2c): with the default integrator (exponential) and
/// substep, the load trace differs from a fine-step reference (RK4 at 1/8
/// of its default substep) by less than 0.1 % of full scale (10 V): on a
/// P+I square-wave test with the stiffest specimen (the highest resonance),
/// 50 Hz loop, and on 10 fatigue cycles at 1 kHz (one substep a tick).
/// RK4 itself still moves less than that when its substep halves.
#[test]
fn esh_substep_convergence() {
    let d = EshParams::default();
    assert_eq!(d.integrator, Integrator::Exponential);
    let fine = d.max_substep_s / 8.0;
    let cases: [(&str, &str, &[&str]); 2] = [
        ("en24t-d10", "elastic", &["cycles=2"]),
        (
            "al-d10",
            "fatigue",
            &["cycles=10", "amplitude_control.enabled=false"],
        ),
    ];
    for (name, proc_name, sets) in cases {
        let s = spec(name);
        let reference = quiet_trace(&s, proc_name, sets, Integrator::Rk4, fine);
        let a = quiet_trace(
            &s,
            proc_name,
            sets,
            Integrator::Exponential,
            d.exponential_max_substep_s,
        );
        let worst = worst_difference_v(&a, &reference);
        assert!(
            worst < 0.001 * 10.0,
            "{name} {proc_name}: exponential vs fine RK4, worst difference {worst} V"
        );
        assert!(a.iter().any(|v| v.abs() > 0.5), "trace never loaded");
    }
    let s = spec("en24t-d10");
    let h = d.max_substep_s;
    let (a, b) = (
        quiet_trace(&s, "elastic", &["cycles=2"], Integrator::Rk4, h),
        quiet_trace(&s, "elastic", &["cycles=2"], Integrator::Rk4, h / 2.0),
    );
    let worst = worst_difference_v(&a, &b);
    assert!(
        worst < 0.001 * 10.0,
        "RK4 h vs h/2: worst difference {worst} V"
    );
}

/// The exponential integrator follows a bar through yield: on the
/// elastic-plastic P+I test (en24t-d10, the stiffest) it stays within 0.1 %
/// of full scale of the fine RK4 reference, relinearising as the bar flows.
#[test]
fn esh_exponential_integrator_through_yield() {
    let s = spec("en24t-d10");
    let d = EshParams::default();
    let sets: &[&str] = &["cycles=2"];
    let reference = quiet_trace(
        &s,
        "elastic-plastic",
        sets,
        Integrator::Rk4,
        d.max_substep_s / 8.0,
    );
    let a = quiet_trace(
        &s,
        "elastic-plastic",
        sets,
        Integrator::Exponential,
        d.exponential_max_substep_s,
    );
    let worst = worst_difference_v(&a, &reference);
    assert!(worst < 0.001 * 10.0, "worst difference {worst} V");
}

/// P+I traces on `esh` and `nominal` with the aluminium 10 mm specimen agree
/// within 10 % RMS of the demand amplitude.
#[test]
fn pi_esh_and_nominal_agree() {
    let s = spec("al-d10");
    let mut nom = NominalRig::new(0.02, s.stiffness_n_per_mm(), s.length_mm, s.gauge_length_mm);
    let mut c = AnyController::Pi(Pi::new(PiSettings::default(), 0.02));
    let a = run(&mut nom, &mut c, "elastic", &[], &s);
    let mut esh = EshRig::new(EshParams::default(), &s, 0.02, 7).unwrap();
    let mut c = AnyController::Pi(Pi::new(PiSettings::default(), 0.02));
    let b = run(&mut esh, &mut c, "elastic", &[], &s);
    let rms = (a
        .iter()
        .zip(&b)
        .map(|(x, y)| (x.load_v - y.load_v).powi(2))
        .sum::<f64>()
        / a.len() as f64)
        .sqrt();
    assert!(rms < 0.1 * 0.9, "RMS difference {rms} V");
}

/// Specimen law (section 3): for every shipped specimen, the 0.2 % offset
/// intersection of the simulated monotonic curve (interpolated between the
/// bracketing samples) equals the configured proof stress within 1 %, and
/// the unloading slope equals E within 0.5 %.
#[test]
fn shipped_specimens_hit_their_proof_stress_and_unload_elastically() {
    for name in ["al-d10", "al-d7", "en24t-d10", "en24t-d7"] {
        let s = spec(name);
        let law = s.law().unwrap();
        let e = s.modulus_mpa();
        let mut st = servotest::specimen::MaterialState::default();
        let (mut prev_eps, mut prev_sig, mut rp) = (0.0, 0.0, None);
        let mut eps = 0.0;
        // 1e-5 strain steps: 200 samples per 0.2 % of strain, as a slow test records.
        while eps < 0.006 {
            eps += 1e-5;
            let sig = law.commit(&mut st, eps);
            let (g0, g1) = (prev_sig - e * (prev_eps - 0.002), sig - e * (eps - 0.002));
            if rp.is_none() && g0 > 0.0 && g1 <= 0.0 {
                let f = g0 / (g0 - g1);
                rp = Some(prev_sig + f * (sig - prev_sig));
            }
            (prev_eps, prev_sig) = (eps, sig);
        }
        let rp = rp.unwrap();
        assert!(
            (rp / s.proof_stress_mpa - 1.0).abs() < 0.01,
            "{name}: Rp0.2 {rp} vs {}",
            s.proof_stress_mpa
        );
        let de = 0.5 * prev_sig / e;
        let sig_after = law.commit(&mut st, eps - de);
        let slope = (prev_sig - sig_after) / de;
        assert!(
            (slope / e - 1.0).abs() < 0.005,
            "{name}: unloading slope {slope} vs E {e}"
        );
    }
}

/// The conference paper's anti-windup (`lock`): a demand the loop cannot
/// reach within a 3 V command limit locks the gains at the limit, and they are released (adapting again)
/// once the demand comes back within reach. Slow adaptation (scale 20
/// counts/V) keeps the gains sane so that the test is about the lock alone.
#[test]
fn mcs_gains_lock_at_saturation_and_release() {
    use servotest::control::Controller;
    let s = spec("al-d10");
    let mut rig = NominalRig::new(0.02, s.stiffness_n_per_mm(), s.length_mm, s.gauge_length_mm);
    let settings = McsSettings {
        command_limit_v: 3.0,
        adaptation_scale_per_unit: 20.0,
        anti_windup: servotest::control::AntiWindup::Lock,
        ..Default::default()
    };
    let mut c = Mcs::new(settings, 0.02).unwrap();
    let (mut locked_gains, mut saw_lock) = (None, false);
    for k in 0..4000 {
        let r = if k < 2000 {
            0.9
        } else if k < 2500 {
            5.0
        } else {
            0.9
        };
        let y = rig.read().unwrap().load_v;
        let u = c.step(r, y);
        assert!(u.abs() <= 3.0);
        if k < 2000 {
            assert!(!c.locked(), "locked on a reachable demand at tick {k}");
        }
        if (2100..2500).contains(&k) && c.locked() {
            saw_lock = true;
            match locked_gains {
                None => locked_gains = Some(c.gains()),
                Some(g) => assert_eq!(g, c.gains(), "gains moved while locked"),
            }
        }
        rig.apply(u).unwrap();
    }
    assert!(saw_lock, "never locked on an unreachable 5 V demand");
    assert!(!c.locked(), "lock never released");
    assert_ne!(
        c.gains(),
        locked_gains.unwrap(),
        "gains did not adapt after the release"
    );
}

/// Optional load-frame compliance in series: at a held load the stroke is
/// F (1/k_specimen + 1/k_frame) while the extensometer still sees only the
/// specimen, F / (E A).
#[test]
fn frame_compliance_adds_series_stroke() {
    let s = spec("al-d10");
    let quiet = EshParams {
        frame_stiffness_n_per_mm: 100_000.0,
        load_noise_v: 0.0,
        stroke_noise_v: 0.0,
        strain_noise_v: 0.0,
        quantise: false,
        ..Default::default()
    };
    let mut rig = EshRig::new(quiet, &s, 0.02, 1).unwrap();
    let mut c = AnyController::Pi(Pi::new(PiSettings::default(), 0.02));
    let out = run(&mut rig, &mut c, "elastic", &["cycles=1"], &s);
    // End of the first (positive) half-cycle: settled at +4.5 kN.
    let held = out[61];
    assert!((held.load_kn - 4.5).abs() < 0.01, "{held:?}");
    let f_n = held.load_kn * 1e3;
    let want_stroke = f_n * (1.0 / s.stiffness_n_per_mm() + 1.0 / 100_000.0);
    assert!(
        (held.stroke_mm / want_stroke - 1.0).abs() < 0.01,
        "stroke {} vs {want_stroke}",
        held.stroke_mm
    );
    let want_strain = f_n / (s.modulus_mpa() * s.area_mm2());
    assert!(
        (held.strain / want_strain - 1.0).abs() < 0.01,
        "strain {} vs {want_strain}",
        held.strain
    );
}
