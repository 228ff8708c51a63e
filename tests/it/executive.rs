//! The executive driven by a scripted fake rig (no physics): each tick's
//! reading is a function of the tick and the last command, so every phase
//! and end of `run_test` is reached on purpose: specimen protect, a limit
//! trip and its action, a fracture and an interruption.

use std::cell::Cell;
use std::path::Path;
use std::rc::Rc;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use servotest::control::{AnyController, Pi, PiSettings};
use servotest::exec::{RunOptions, RunReport, run_test};
use servotest::procedure::{self, Demand};
use servotest::record::{Sample, Status};
use servotest::rig::{Reading, Rig, RigError};
use servotest::specimen::{self, Specimen};

/// Tick, the load of a plain lag driven by the commands (V) -> reading.
type Script = Box<dyn Fn(u64, f64) -> Reading>;

struct ScriptedRig {
    k: u64,
    /// y(k+1) = 0.9 y(k) + 0.145 u(k): G_p's DC gain 1.45, a 0.19 s lag.
    lag_v: f64,
    script: Script,
    /// Sets the stop flag when the rig reaches this tick (Ctrl-C).
    stop_at: Option<(u64, Arc<AtomicBool>)>,
    /// Grip misfit imposed by the executive, per call.
    misfits: Rc<Cell<(u64, f64)>>,
    safe: Rc<Cell<bool>>,
}

impl ScriptedRig {
    fn new(script: Script) -> ScriptedRig {
        ScriptedRig {
            k: 0,
            lag_v: 0.0,
            script,
            stop_at: None,
            misfits: Rc::new(Cell::new((0, 0.0))),
            safe: Rc::new(Cell::new(false)),
        }
    }
}

impl Rig for ScriptedRig {
    fn read(&mut self) -> Result<Reading, RigError> {
        if let Some((k, flag)) = &self.stop_at
            && self.k >= *k
        {
            flag.store(true, Ordering::Relaxed);
        }
        Ok((self.script)(self.k, self.lag_v))
    }
    fn apply(&mut self, u_v: f64) -> Result<(), RigError> {
        self.lag_v = 0.9 * self.lag_v + 0.145 * u_v;
        self.k += 1;
        Ok(())
    }
    fn make_safe(&mut self) {
        self.safe.set(true);
    }
    fn set_grip_misfit_mm(&mut self, mm: f64) {
        let (n, _) = self.misfits.get();
        self.misfits.set((n + 1, mm));
    }
    fn describe(&self) -> serde_json::Value {
        serde_json::json!({"kind": "scripted"})
    }
}

/// The lag's load and nothing else.
fn follows(lag_v: f64) -> Reading {
    Reading {
        load_v: lag_v,
        ..Reading::default()
    }
}

fn spec() -> Specimen {
    specimen::load("al-d10", Path::new("specimens")).unwrap().0
}

fn run(rig: &mut ScriptedRig, sets: &[&str], stop: &AtomicBool) -> (RunReport, Vec<Sample>) {
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    let p = procedure::load("elastic", Path::new("procedures"), &sets)
        .unwrap()
        .procedure;
    let s = spec();
    let demand = Demand::new(&p, &s).unwrap();
    let mut ctrl = AnyController::Pi(Pi::new(PiSettings::default(), p.interval_s));
    let mut out = Vec::new();
    let report = run_test(
        rig,
        &mut ctrl,
        &p,
        demand,
        &s,
        &mut out,
        stop,
        &RunOptions::default(),
    );
    (report, out)
}

fn has_event(r: &RunReport, kind: &str, text: &str) -> Option<u64> {
    r.events
        .iter()
        .find(|e| e.kind == kind && e.detail.contains(text))
        .map(|e| e.tick)
}

/// Protect: 0.2 s of set-up (10 ticks) with 2 kN on the closing grips. The
/// valve gets the relief -0.4 V/kN on the 1.5 kN beyond the band at once,
/// the misfit is closed in 10 equal steps, and the program starts at tick 10.
#[test]
fn protect_relieves_the_grip_load_then_the_program_starts() {
    let mut rig = ScriptedRig::new(Box::new(|k, u| {
        if k < 10 {
            Reading {
                load_v: 0.4,
                ..Reading::default()
            }
        } else {
            follows(u)
        }
    }));
    let misfits = rig.misfits.clone();
    let stop = AtomicBool::new(false);
    let (r, s) = run(
        &mut rig,
        &[
            "setup.grip_close_s=0.2",
            "setup.grip_misfit_mm=0.1",
            "cycles=1",
        ],
        &stop,
    );
    assert_eq!(r.outcome.status, Status::Completed, "{}", r.outcome.reason);
    // 10 ticks of closing (the load reads 2 kN, beyond the 0.5 kN band),
    // then settling until the load has stayed in the band for 0.1 s.
    let start = has_event(&r, "setup", "within the specimen-protect band").unwrap();
    assert!((15..=110).contains(&start), "{start}");
    assert_eq!(misfits.get(), (start, 0.1));
    assert_eq!(has_event(&r, "setup", "grips closing"), Some(0));
    assert_eq!(has_event(&r, "setup", "program starts"), Some(start));
    assert_eq!(has_event(&r, "mode", "position -> load"), Some(start));
    // The first tick's command is the relief, -0.4 V/kN * (2 - 0.5) kN, plus
    // the position loop's answer to its demand moving back by 0.1 s worth
    // of the excess: a little more negative, never positive.
    assert!((-0.7..-0.6).contains(&s[0].command_v), "{}", s[0].command_v);
    // One cycle at 0.4 Hz after the set-up: 125 program ticks.
    assert_eq!(s.len() as u64, start + 125);
    assert!(rig.safe.get());
}

/// A limit trip: the stroke jumps to 49 mm at tick 30 (limit 48 mm). The
/// shipped `elastic` turns the hydraulics off: the test ends on that tick
/// with status `limit`, the trip is one event, and the sample is kept.
#[test]
fn a_stroke_limit_trip_ends_the_test_on_its_tick() {
    let mut rig = ScriptedRig::new(Box::new(|k, u| Reading {
        stroke_v: if k >= 30 { 49.0 / 5.0 } else { 0.0 },
        ..follows(u)
    }));
    let stop = AtomicBool::new(false);
    let (r, s) = run(&mut rig, &[], &stop);
    assert_eq!(r.outcome.status, Status::Limit, "{}", r.outcome.reason);
    assert!(r.outcome.reason.contains("stroke_mm") && r.outcome.reason.contains("hydraulics off"));
    assert_eq!(has_event(&r, "limit", "stroke_mm"), Some(30));
    assert_eq!(s.len(), 31);
    let trips = r
        .outcome
        .results
        .iter()
        .find(|v| v.name == "limit_stroke_mm_trips")
        .unwrap();
    assert_eq!(trips.value, 1.0);
    // With `position-hold` the action holds 1 s (50 ticks) in position control.
    let mut rig = ScriptedRig::new(Box::new(|k, u| Reading {
        stroke_v: if (30..32).contains(&k) {
            49.0 / 5.0
        } else {
            0.0
        },
        ..follows(u)
    }));
    let (r, s) = run(&mut rig, &["limits.action=position-hold"], &stop);
    assert_eq!(r.outcome.status, Status::Limit);
    assert_eq!(has_event(&r, "mode", "load -> position"), Some(31));
    assert!(has_event(&r, "action", "done").is_some());
    // The hold runs from the trip's tick for 50 ticks.
    assert_eq!(s.len(), 30 + 50);
}

/// A fracture: the load follows the command until tick 40, then reads
/// zero. After 50 ms (2.5 ticks, so 3) below 2 % of the peak, the test ends
/// `fractured`, holding position for `end.fracture_hold_s` (1 s, 50 ticks).
#[test]
fn a_load_collapse_is_a_fracture() {
    let mut rig = ScriptedRig::new(Box::new(|k, u| {
        if k < 40 {
            follows(u)
        } else {
            Reading::default()
        }
    }));
    let stop = AtomicBool::new(false);
    let (r, s) = run(&mut rig, &[], &stop);
    assert_eq!(r.outcome.status, Status::Fractured, "{}", r.outcome.reason);
    assert!(
        r.outcome.reason.contains("fracture"),
        "{}",
        r.outcome.reason
    );
    let t = has_event(&r, "fracture", "fracture").unwrap();
    assert!((40..=43).contains(&t), "fracture at tick {t}");
    assert!(r.outcome.reason.contains("switched to position control"));
    assert_eq!(s.len() as u64, t + 50);
    // With `end.on_fracture = "hydraulics-off"` it ends on the tick.
    let mut rig = ScriptedRig::new(Box::new(|k, u| {
        if k < 40 {
            follows(u)
        } else {
            Reading::default()
        }
    }));
    let (r, s) = run(&mut rig, &["end.on_fracture=hydraulics-off"], &stop);
    assert_eq!(r.outcome.status, Status::Fractured);
    assert_eq!(
        s.len() as u64,
        has_event(&r, "fracture", "fracture").unwrap() + 1
    );
}

/// An interruption: a stop request (no signal) at tick 20 unloads to zero at 10 kN/s under the
/// fixed-gain P+I, holds 1 s, and the test is `interrupted`.
#[test]
fn ctrl_c_unloads_under_control() {
    let stop = Arc::new(AtomicBool::new(false));
    let mut rig = ScriptedRig::new(Box::new(|_, u| follows(u)));
    rig.stop_at = Some((20, stop.clone()));
    let (r, s) = run(&mut rig, &[], &stop);
    assert_eq!(
        r.outcome.status,
        Status::Interrupted,
        "{}",
        r.outcome.reason
    );
    assert_eq!(
        has_event(&r, "interrupt", "interrupted by a stop request"),
        Some(20)
    );
    // The unload's demand falls from the measured load by 0.2 kN a tick.
    let d: Vec<f64> = s[21..25].iter().map(|x| x.demand_v).collect();
    for w in d.windows(2) {
        assert!((w[0] - w[1] - 0.2 / 5.0).abs() < 1e-9, "{d:?}");
    }
    assert!(s.last().unwrap().demand_v.abs() < 1e-12);
    assert!(rig.safe.get());
}
