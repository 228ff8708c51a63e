//! `servotest run`: builds the rig, controller and demand from the
//! definitions, opens the record, runs the executive and prints the result.

use std::path::PathBuf;
use std::sync::atomic::AtomicBool;
use std::time::Instant;

use anyhow::{Context, Result};
use clap::{Args, ValueEnum};

use super::{EXIT_EARLY, EXIT_FAILURE, EXIT_OK, EXIT_USAGE, default_db, project_dir};
use crate::control::{AnyController, Mcs, Pi};
use crate::error::DefinitionError;
use crate::exec::{RunOptions, SampleSink, run_test};
use crate::procedure::{self, Demand};
use crate::record::{ResultValue, Sample, Status, TestHeader};
use crate::rig::{AnyRig, EshRig, NominalRig, Rig};
use crate::specimen;
use crate::store::{Recorder, Store};

/// Controller choice.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum ControllerKind {
    /// Minimal Control Synthesis.
    Mcs,
    /// Proportional plus integral.
    Pi,
}

/// Rig choice.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum RigKind {
    /// Nonlinear physical model of the ESH machine (default).
    Esh,
    /// The identified linear plant G_p (eq. 6.22).
    Nominal,
}

/// Arguments of `servotest run`.
#[derive(Debug, Args)]
pub struct RunArgs {
    /// Procedure name (in procedures/) or path to a .toml file.
    pub procedure: String,
    /// Specimen name (in specimens/) or path to a .toml file.
    #[arg(long)]
    pub specimen: String,
    /// Controller.
    #[arg(long, value_enum)]
    pub controller: ControllerKind,
    /// Rig.
    #[arg(long, value_enum, default_value = "esh")]
    pub rig: RigKind,
    /// Seed of the sensor noise.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Database file (default db/servotest.sqlite).
    #[arg(long)]
    pub db: Option<PathBuf>,
    /// Print one JSON object instead of a summary.
    #[arg(long)]
    pub json: bool,
    /// Override a procedure key by dotted path, e.g. mcs.alpha=0.1 (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub sets: Vec<String>,
    /// Pace the loop to the wall clock.
    #[arg(long)]
    pub realtime: bool,
}

/// Adapts the recorder to the executive's sink: on a simulated rig the loop
/// may wait for the writer (backpressure keeps the record complete and
/// deterministic); with `--realtime` it never waits and counts what it drops.
struct RecorderSink {
    rec: Recorder,
    realtime: bool,
}

impl SampleSink for RecorderSink {
    #[inline]
    fn push(&mut self, s: &Sample) {
        if self.realtime {
            self.rec.push_nonblocking(*s);
        } else {
            self.rec.push(*s);
        }
    }
    #[inline]
    fn tick(&mut self, now: Instant) {
        self.rec.tick_flush(now);
    }
}

fn host_name() -> String {
    std::fs::read_to_string("/proc/sys/kernel/hostname")
        .map(|s| s.trim().to_string())
        .or_else(|_| std::env::var("HOSTNAME"))
        .unwrap_or_else(|_| "unknown".into())
}

/// Runs `servotest run`; returns the exit code.
pub fn run(a: RunArgs) -> i32 {
    match run_inner(&a) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("servotest: {e:#}");
            if e.downcast_ref::<DefinitionError>().is_some() {
                EXIT_USAGE
            } else {
                EXIT_FAILURE
            }
        }
    }
}

fn run_inner(a: &RunArgs) -> Result<i32> {
    let home = project_dir();
    let (spec, spec_path) = specimen::load(&a.specimen, &home.join("specimens"))?;
    let loaded = procedure::load(&a.procedure, &home.join("procedures"), &a.sets)?;
    let proc = &loaded.procedure;
    let d = proc.interval_s;
    let demand = Demand::new(proc, &spec).map_err(|m| DefinitionError::other(&loaded.path, m))?;
    let mut controller = match a.controller {
        ControllerKind::Mcs => AnyController::Mcs(
            Mcs::new(proc.mcs.clone(), d)
                .map_err(|e| DefinitionError::other(&loaded.path, e.to_string()))?,
        ),
        ControllerKind::Pi => AnyController::Pi(Pi::new(proc.pi, d)),
    };
    let mut rig = match a.rig {
        RigKind::Nominal => AnyRig::Nominal(NominalRig::new(
            d,
            spec.stiffness_n_per_mm(),
            spec.length_mm,
            spec.gauge_length_mm,
        )),
        RigKind::Esh => AnyRig::Esh(Box::new(
            EshRig::new(proc.rig.clone(), &spec, d, a.seed)
                .map_err(|m| DefinitionError::other(&spec_path, m))?,
        )),
    };
    if !a.json {
        for w in proc.warnings(&spec) {
            eprintln!("servotest: warning: {}: {w}", loaded.path.display());
        }
    }
    let controller_json = controller_json(&controller, d);
    let header = TestHeader {
        specimen: spec.name.clone(),
        procedure: proc.name.clone(),
        controller: controller.kind().into(),
        rig: match a.rig {
            RigKind::Esh => "esh".into(),
            RigKind::Nominal => "nominal".into(),
        },
        seed: a.seed,
        procedure_json: serde_json::to_value(proc)?,
        specimen_json: serde_json::to_value(&spec)?,
        controller_json,
        rig_json: rig.describe(),
    };
    let db = a.db.clone().unwrap_or_else(default_db);
    let store = Store::open(&db).with_context(|| format!("opening {}", db.display()))?;
    if store.interrupted_on_open() > 0 && !a.json {
        eprintln!(
            "servotest: {} unfinished test(s) found in {} and marked interrupted",
            store.interrupted_on_open(),
            db.display()
        );
    }
    let id = store.create_test(
        &header,
        &host_name(),
        env!("CARGO_PKG_VERSION"),
        env!("SERVOTEST_GIT_REV"),
    )?;
    let rec = Recorder::start(&db, id, 4096)?;
    let mut sink = RecorderSink {
        rec,
        realtime: a.realtime,
    };
    // Ctrl-C / SIGTERM end the test through the executive, which makes the
    // rig safe; the record is then finished as `interrupted`.
    static STOP: AtomicBool = AtomicBool::new(false);
    let _ = ctrlc::set_handler(|| STOP.store(true, std::sync::atomic::Ordering::Relaxed));
    let stop = &STOP;
    let report = run_test(
        &mut rig,
        &mut controller,
        proc,
        demand,
        &spec,
        &mut sink,
        stop,
        &RunOptions {
            realtime: a.realtime,
        },
    );
    let mut outcome = report.outcome;
    let per_tick = match sink.rec.finish() {
        Ok(st) => {
            outcome.results.push(ResultValue {
                name: "rows_recorded".into(),
                value: st.rows_written as f64,
                unit: "1".into(),
            });
            if st.rows_dropped > 0 {
                outcome.results.push(ResultValue {
                    name: "rows_dropped".into(),
                    value: st.rows_dropped as f64,
                    unit: "1".into(),
                });
            }
            st.rows_written == outcome.ticks && st.rows_dropped == 0
        }
        Err(e) => {
            outcome.status = Status::Aborted;
            outcome.reason = format!("recorder failed: {e}; {}", outcome.reason);
            false
        }
    };
    // Analysis reads the stored record (samples only when every tick was kept).
    let mut store = store;
    store.insert_cycles(id, &report.cycles)?;
    let samples = if per_tick {
        store.samples(id)?
    } else {
        Vec::new()
    };
    outcome
        .results
        .extend(crate::analysis::record::analyze_record(
            &samples,
            &report.cycles,
            &spec,
            proc,
        ));
    store.finish_test(id, &outcome)?;
    let stored = store
        .get_test(id)?
        .context("test vanished from the database")?;
    if a.json {
        println!(
            "{}",
            serde_json::to_string_pretty(&super::query::test_json(&stored))?
        );
    } else {
        super::query::print_human(&stored);
    }
    Ok(match outcome.status {
        Status::Completed => EXIT_OK,
        _ => EXIT_EARLY,
    })
}

/// The controller settings actually used, with the derived MCS values.
pub fn controller_json(c: &AnyController, interval_s: f64) -> serde_json::Value {
    match c {
        AnyController::Mcs(m) => {
            let mut v = serde_json::to_value(m.settings()).unwrap_or_default();
            let dv = serde_json::to_value(m.derived()).unwrap_or_default();
            if let (Some(o), Some(dm)) = (v.as_object_mut(), dv.as_object()) {
                o.insert("kind".into(), "mcs".into());
                o.insert("interval_s".into(), interval_s.into());
                for (k, x) in dm {
                    o.insert(k.clone(), x.clone());
                }
            }
            v
        }
        AnyController::Pi(p) => {
            let mut v = serde_json::to_value(p.settings()).unwrap_or_default();
            if let Some(o) = v.as_object_mut() {
                o.insert("kind".into(), "pi".into());
                o.insert("interval_s".into(), interval_s.into());
            }
            v
        }
    }
}
