//! Identification of the machine under load control (thesis 6.9): runs the
//! swept-sine test of `procedures/identify.toml` under proportional load
//! control through the executive (so every limit, the link and the record
//! work as for any test), checks that the test stayed linear, fits
//! `b0/(s^2 + a1 s + a0)` from valve command to load by output error
//! ([`fit`]) and stores the identification as a record of its own, linked
//! to the test that holds its samples.
//!
//! The fit is from the recorded command to the measured load, not from the
//! demand: the plant is what lies between them. The choices where the thesis
//! is silent (6.9 gives the specimen, the supply pressure, the 0.8 V
//! amplitude and the method only) and the closed-loop bias:
//! docs/guide/identification-tuning.md, "How the test and the fit are built".

mod fit;

use std::path::PathBuf;
use std::sync::atomic::AtomicBool;

use serde_json::json;

pub use fit::{FitError, FitReport, SecondOrder, Whiteness, fit_output_error};

use crate::control::ControllerKind;
use crate::record::{Sample, Status};
use crate::rig::RigChoice;
use crate::session::{SessionError, TestRequest, run_request};
use crate::store::{IdentificationRow, Store, StoreError, StoredTest};

/// The shipped identification procedure (`procedures/identify.toml`).
pub const PROCEDURE: &str = "identify";

/// One identification to run.
#[derive(Debug, Clone)]
pub struct IdentifyRequest {
    /// Procedure name or path (default [`PROCEDURE`]).
    pub procedure: String,
    /// Specimen name or path.
    pub specimen: String,
    /// Specimen overrides (`KEY=VALUE`), as in campaigns.
    pub specimen_sets: Vec<String>,
    /// Rig.
    pub rig: RigChoice,
    /// Noise seed of the simulated rigs.
    pub seed: u64,
    /// Procedure overrides (`KEY=VALUE`).
    pub sets: Vec<String>,
    /// Database file.
    pub db: PathBuf,
    /// Where the definitions are looked up.
    pub definitions: crate::locate::Roots,
    /// Who runs it (recorded with the identification test).
    pub operator: String,
}

/// Why an identification produced no model.
#[derive(Debug, thiserror::Error)]
pub enum IdentifyError {
    /// The test could not run (definitions, database, link).
    #[error(transparent)]
    Session(#[from] SessionError),
    /// The database failed after the test.
    #[error(transparent)]
    Store(#[from] StoreError),
    /// The test ran but cannot be fitted (it ended early, saturated, or
    /// lost samples); its record is kept.
    #[error("identification test {test_id}: {reason}; no model was fitted")]
    Refused {
        /// The test's id.
        test_id: i64,
        /// Why, in words.
        reason: String,
    },
}

/// A stored identification with its fit.
#[derive(Debug, Clone)]
pub struct Identification {
    /// The stored row.
    pub row: IdentificationRow,
    /// The fit's report.
    pub fit: FitReport,
    /// Warnings of the test.
    pub warnings: Vec<String>,
}

/// The proportional gain, amplitude and interval of an identification
/// test, read back from its stored procedure.
fn test_settings(t: &StoredTest) -> (f64, f64, f64) {
    let p = &t.procedure_json;
    let f = |v: &serde_json::Value| v.as_f64().unwrap_or(f64::NAN);
    (
        f(&p["pi"]["kp"]),
        f(&p["interval_s"]),
        f(&p["pi"]["command_limit_v"]),
    )
}

/// Refuses a test the fit cannot use: it must have completed, be recorded
/// at every tick, and never have saturated the command or the load channel.
fn check_linear(t: &StoredTest, samples: &[Sample], limit_v: f64) -> Result<(), String> {
    if t.status != Status::Completed {
        return Err(format!(
            "the test ended `{}`: {}",
            t.status.as_str(),
            t.reason
        ));
    }
    if samples.len() as u64 != t.ticks || !t.decimation.is_empty() {
        return Err(format!(
            "{} of {} ticks were recorded: the fit needs every tick",
            samples.len(),
            t.ticks
        ));
    }
    // Over the link, a command the front end got late was not applied (its
    // DAC held the previous one): the recorded command is then not what the
    // valve saw, and the fit would be wrong.
    let count = |d: &crate::results::Declared| d.in_results(&t.results).unwrap_or(0.0);
    let (late, missed) = (
        count(&crate::results::LINK_LATE_COMMANDS),
        count(&crate::results::LINK_MISSED_SAMPLES),
    );
    if late > 0.0 || missed > 0.0 {
        return Err(format!(
            "the front end reported {late} late commands and {missed} missed samples: the recorded command is not what the valve got; repeat it on a less loaded host"
        ));
    }
    let sat = |pick: fn(&Sample) -> f64, at: f64| {
        let hits: Vec<&Sample> = samples.iter().filter(|s| pick(s).abs() >= at).collect();
        hits.first().map(|s| (s.t_s, hits.len()))
    };
    if let Some((t_s, n)) = sat(|s| s.command_v, limit_v * (1.0 - 1e-9)) {
        return Err(format!(
            "the valve command saturated at ±{limit_v} V ({n} ticks, first at t = {t_s:.3} s): the response is not linear; lower amplitude_v or pi.kp"
        ));
    }
    let span_v = t.scales().load.span_v;
    let rail = 0.999 * span_v;
    if let Some((t_s, n)) = sat(|s| s.load_v, rail) {
        return Err(format!(
            "the load reached the converter's ±{span_v} V range ({n} ticks, first at t = {t_s:.3} s); lower the amplitude"
        ));
    }
    Ok(())
}

/// The model part of the JSON every identification prints and stores.
pub fn model_json(m: &SecondOrder) -> serde_json::Value {
    json!({"num": [m.b0], "den": [1.0, m.a1, m.a0]})
}

/// Poles as `[{"re": .., "im": ..}]`, rad/s.
pub fn poles_json(poles: &[nalgebra::Complex<f64>]) -> serde_json::Value {
    poles
        .iter()
        .map(|p| json!({"re": p.re, "im": p.im}))
        .collect()
}

/// Runs the identification of `req` and stores it.
pub fn identify(req: &IdentifyRequest, stop: &AtomicBool) -> Result<Identification, IdentifyError> {
    let test = TestRequest {
        procedure: req.procedure.clone(),
        specimen: req.specimen.clone(),
        controller: ControllerKind::Pi,
        rig: req.rig.clone(),
        seed: req.seed,
        sets: req.sets.clone(),
        specimen_sets: req.specimen_sets.clone(),
        realtime: false,
        db: req.db.clone(),
        definitions: req.definitions.clone(),
        live: None,
        tuning: None,
        operator: req.operator.clone(),
        frame: None,
        series: None,
    };
    let run = run_request(&test, stop)?;
    let t = &run.stored;
    let store = Store::open(&req.db)?;
    let samples = store.samples(t.id)?;
    let (kp, d_s, limit_v) = test_settings(t);
    check_linear(t, &samples, limit_v).map_err(|reason| IdentifyError::Refused {
        test_id: t.id,
        reason,
    })?;
    let u: Vec<f64> = samples.iter().map(|s| s.command_v).collect();
    let y: Vec<f64> = samples.iter().map(|s| s.load_v).collect();
    let f = fit_output_error(&u, &y, d_s).map_err(|e| IdentifyError::Refused {
        test_id: t.id,
        reason: e.to_string(),
    })?;
    let m = f.model;
    let simulated = !matches!(req.rig, RigChoice::Udp(_));
    let report = json!({
        "model": model_json(&m),
        "poles": poles_json(&m.poles()),
        "std_errors": {"b0": f.std_errors[0], "a1": f.std_errors[1], "a0": f.std_errors[2]},
        "seed_model": model_json(&f.seed_model),
        "rms_error_v": f.rms_error_v,
        "samples": f.samples,
        "iterations": f.iterations,
        "converged": f.converged,
        "stable": m.is_stable(),
        "whiteness": {
            "white": f.whiteness.white(),
            "lags": f.whiteness.lags,
            "bound_99": f.whiteness.bound_99,
            "max_abs_autocorr": f.whiteness.max_abs_autocorr,
            "autocorr_outside": f.whiteness.autocorr_outside,
            "max_abs_crosscorr_u": f.whiteness.max_abs_crosscorr_u,
            "crosscorr_outside": f.whiteness.crosscorr_outside,
            "autocorr": f.whiteness.autocorr,
        },
        "test": {
            "procedure": t.procedure,
            "kp": kp,
            "interval_s": d_s,
            "amplitude_v": t.procedure_json["amplitude_v"],
            "amplitude_kn": t.procedure_json["amplitude_kn"],
            "sweep": t.procedure_json["sweep"],
        },
        "simulated": simulated,
    });
    let mut row = IdentificationRow {
        id: 0,
        test_id: t.id,
        created: String::new(),
        specimen: t.specimen.clone(),
        rig: t.rig.clone(),
        seed: t.seed,
        b0: m.b0,
        a1: m.a1,
        a0: m.a0,
        dc_gain: m.dc_gain(),
        fit_pct: f.fit_pct,
        report,
    };
    row.id = store.insert_identification(&row)?;
    let row = store
        .identification(row.id)?
        .ok_or_else(|| SessionError::Other(format!("identification {} vanished", row.id)))?;
    Ok(Identification {
        row,
        fit: f,
        warnings: run.warnings,
    })
}

/// The model of a stored identification.
pub fn model_of(row: &IdentificationRow) -> SecondOrder {
    SecondOrder {
        b0: row.b0,
        a1: row.a1,
        a0: row.a0,
    }
}

/// The JSON `servotest identify --json` prints for a stored identification:
/// the keys first (`id`, `model`, `poles`, `dc_gain`, `fit_pct`),
/// then the link to its test and the rest of the report.
pub fn identification_json(row: &IdentificationRow) -> serde_json::Value {
    let mut v = json!({
        "id": row.id,
        "model": model_json(&model_of(row)),
        "poles": row.report["poles"],
        "dc_gain": row.dc_gain,
        "fit_pct": row.fit_pct,
        "test_id": row.test_id,
        "specimen": row.specimen,
        "rig": row.rig,
        "seed": row.seed,
        "created": row.created,
    });
    if let (Some(o), Some(r)) = (v.as_object_mut(), row.report.as_object()) {
        for (k, x) in r {
            o.entry(k.clone()).or_insert_with(|| x.clone());
        }
    }
    v
}
