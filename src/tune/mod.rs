//! P+I gains designed from an identified model (`servotest tune`), by the
//! root placement of thesis 6.11.1, and the tuning records they are stored
//! as. Campaigns use it through [`prepare_campaign`] (identify each
//! specimen, tune, and run its P+I with the tuned gains).
//!
//! The rule: a P+I on b0/(s^2 + a1 s + a0) closes the loop
//! `s^3 + a1 s^2 + (a0 + b0 k_p) s + b0 k_i`; its dominant real root at -sigma
//! and the other pair at damping zeta give `w = (a1 - sigma) / (2 zeta)`,
//! `k_p = (w^2 + 2 zeta w sigma - a0) / b0`, `k_i = sigma w^2 / b0`. The
//! thesis's targets read as sigma = 11 rad/s and zeta = 0.6
//! (`--dominant-root-rad-s`, `--damping`), placed in the discrete loop that
//! runs (`src/tune/design.rs`), with a warning when the damping falls more
//! than [`DAMPING_SHORTFALL`] short. How this reads the thesis, with the
//! figures on G_p: docs/guide/identification-tuning.md, "How the design rule
//! reads the thesis".

use std::path::Path;
use std::sync::atomic::AtomicBool;

use nalgebra::Complex;
use serde_json::json;

use crate::control::PiSettings;
use crate::identify::{self, IdentifyRequest, SecondOrder};
use crate::session::CampaignTest;
use crate::store::{Store, StoreError, TuningRef, TuningRow};

mod design;
pub use design::{
    Achieved, ContinuousDesign, DAMPING_SHORTFALL, PiDesign, achieved, continuous, design,
    discrete_roots, pair_damping,
};

/// The dominant closed-loop root the thesis assigns, rad/s (6.11.1: "s = -11 rad/s",
/// a settling time of about 4/11 = 0.36 s).
pub const DOMINANT_ROOT_RAD_S: f64 = 11.0;
/// Damping of the remaining closed-loop pair: "reasonably damped" (6.11.1)
/// read as 0.6; the thesis's k_p = 2, k_i = 24 give 0.606 on G_p.
pub const PAIR_DAMPING: f64 = 0.6;

/// What the design places.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DesignTargets {
    /// The dominant real closed-loop root is at -this, rad/s.
    pub dominant_root_rad_s: f64,
    /// Damping ratio of the other closed-loop pair.
    pub damping: f64,
}

impl Default for DesignTargets {
    fn default() -> Self {
        DesignTargets {
            dominant_root_rad_s: DOMINANT_ROOT_RAD_S,
            damping: PAIR_DAMPING,
        }
    }
}

/// Why no gains were designed.
#[derive(Debug, thiserror::Error)]
pub enum TuneError {
    /// The model or the targets do not allow the design.
    #[error("{0}")]
    Refused(String),
    /// No identification to design from.
    #[error("{0}")]
    NotFound(String),
    /// The database failed.
    #[error(transparent)]
    Store(#[from] StoreError),
    /// The identification of a campaign's specimen failed.
    #[error(transparent)]
    Identify(#[from] identify::IdentifyError),
}

pub(crate) fn fmt_poles(p: &[Complex<f64>]) -> String {
    p.iter()
        .map(|c| {
            if c.im.abs() < 1e-12 {
                format!("{:.3}", c.re)
            } else {
                format!("{:.3}{:+.3}j", c.re, c.im)
            }
        })
        .collect::<Vec<_>>()
        .join(", ")
}

/// Designs the P+I for `specimen` from identification `from` (default: the
/// specimen's newest) in `db`, stores it as a tuning and returns it.
pub fn tune(
    db: &Path,
    specimen: &str,
    from: Option<i64>,
    targets: &DesignTargets,
) -> Result<(TuningRow, PiDesign), TuneError> {
    let how = format!("`servotest identify --specimen {specimen}` makes one");
    if !db.exists() {
        return Err(TuneError::NotFound(format!(
            "{}: no database, so no identification of `{specimen}`: {how}",
            db.display()
        )));
    }
    let store = Store::open(db)?;
    let ident = match from {
        Some(id) => store.identification(id)?.ok_or_else(|| {
            TuneError::NotFound(format!("{}: no identification {id}", db.display()))
        })?,
        None => store.latest_identification(specimen)?.ok_or_else(|| {
            TuneError::NotFound(format!(
                "{}: no identification of `{specimen}`: {how}",
                db.display()
            ))
        })?,
    };
    if ident.specimen != specimen {
        return Err(TuneError::Refused(format!(
            "identification {} is of specimen `{}`, not `{specimen}`",
            ident.id, ident.specimen
        )));
    }
    let d = ident.report["test"]["interval_s"].as_f64().unwrap_or(0.02);
    let model = identify::model_of(&ident);
    let pi = design(&model, targets, d)?;
    let mut row = TuningRow {
        id: 0,
        identification_id: ident.id,
        created: String::new(),
        specimen: ident.specimen.clone(),
        rig: ident.rig.clone(),
        rule: format!(
            "root placement in the discrete loop on the identified model (ZOH at D = {d} s, velocity-form P+I, targets mapped by z = exp(s D); thesis 6.11.1, servotest::tune): dominant real root -{} rad/s, pair damping {}",
            targets.dominant_root_rad_s, targets.damping
        ),
        kp: pi.kp,
        ki: pi.ki,
        report: design_report(&model, &pi, targets, ident.fit_pct),
    };
    row.id = store.insert_tuning(&row)?;
    // The stored row, with the `created` time the store gave it.
    if let Some(stored) = store.tuning(row.id)? {
        row = stored;
    }
    Ok((row, pi))
}

/// The stored report of a design: the targets, what the discrete loop
/// achieves (from its poles, s = ln(z)/D), the continuous design at the
/// same targets and the thesis's fixed gains in the same loop.
fn design_report(
    m: &SecondOrder,
    pi: &PiDesign,
    t: &DesignTargets,
    fit_pct: f64,
) -> serde_json::Value {
    let poles = |v: &[Complex<f64>]| identify::poles_json(v);
    let as_run = |a: &Achieved| {
        json!({
            "dominant_root_rad_s": a.real_root_rad_s,
            "damping": a.damping,
            "real_root_dominant": a.real_root_dominant,
            "poles": poles(&a.poles_s),
        })
    };
    let a = &pi.achieved;
    let continuous = pi.continuous.as_ref().map(|c| {
        json!({
            "kp": c.kp,
            "ki": c.ki,
            "zero_rad_s": -c.ki / c.kp,
            "pair_natural_rad_s": c.pair_natural_rad_s,
            "closed_loop_poles": poles(&c.closed_loop_poles),
            "as_run": as_run(&c.as_run),
        })
    });
    let thesis = PiSettings::default();
    let z1 = (-t.dominant_root_rad_s * pi.interval_s).exp();
    let fixed = achieved(m, thesis.kp, thesis.ki, pi.interval_s, z1);
    json!({
        "method": "discrete",
        "dominant_root_rad_s": t.dominant_root_rad_s,
        "damping": t.damping,
        "achieved_dominant_root_rad_s": a.real_root_rad_s,
        "achieved_damping": a.damping,
        "real_root_dominant": a.real_root_dominant,
        "targets_met": pi.exact,
        "damping_shortfall_warning": DAMPING_SHORTFALL,
        "warnings": pi.warnings,
        "zero_rad_s": -pi.zero_rad_s,
        "closed_loop_poles": poles(&a.poles_s),
        "discrete_poles_z": poles(&a.poles_z),
        "interval_s": pi.interval_s,
        "continuous": continuous,
        "thesis_gains": json!({"kp": thesis.kp, "ki": thesis.ki, "as_run": as_run(&fixed)}),
        "identification_fit_pct": fit_pct,
    })
}

/// The JSON `servotest tune --json` prints for a stored tuning.
pub fn tuning_json(row: &TuningRow) -> serde_json::Value {
    let mut v = json!({
        "id": row.id,
        "identification": row.identification_id,
        "kp": row.kp,
        "ki": row.ki,
        "closed_loop_poles": row.report["closed_loop_poles"],
        "specimen": row.specimen,
        "rig": row.rig,
        "rule": row.rule,
        "created": row.created,
    });
    if let (Some(o), Some(r)) = (v.as_object_mut(), row.report.as_object()) {
        for (k, x) in r {
            o.entry(k.clone()).or_insert_with(|| x.clone());
        }
    }
    v
}

/// For every campaign test that asks for a tuned P+I (`tuning = "identify"`),
/// identifies its specimen on its rig with its seed (once per specimen,
/// rig, seed and specimen overrides), tunes with the default targets and
/// points the test at the tuning. Runs before the campaign's tests, in
/// campaign order, so the tunings do not depend on `--jobs`. Returns one
/// line per tuning made.
pub fn prepare_campaign(
    tests: &mut [CampaignTest],
    db: &Path,
    stop: &AtomicBool,
) -> Result<Vec<String>, TuneError> {
    let mut done: Vec<(String, String, u64, Vec<String>, i64)> = Vec::new();
    let mut notes = Vec::new();
    for t in tests.iter_mut().filter(|t| t.identify_first) {
        let r = &t.request;
        let key = (
            r.specimen.clone(),
            r.rig.as_str(),
            r.seed,
            r.specimen_sets.clone(),
        );
        let found = done
            .iter()
            .find(|d| (&d.0, &d.1, d.2, &d.3) == (&key.0, &key.1, key.2, &key.3));
        let id = match found {
            Some(d) => d.4,
            None => {
                let ident = identify::identify(
                    &IdentifyRequest {
                        procedure: identify::PROCEDURE.into(),
                        specimen: r.specimen.clone(),
                        specimen_sets: r.specimen_sets.clone(),
                        rig: r.rig.clone(),
                        seed: r.seed,
                        sets: Vec::new(),
                        db: db.to_path_buf(),
                        definitions: r.definitions.clone(),
                        operator: r.operator.clone(),
                    },
                    stop,
                )?;
                let (row, pi) = tune(
                    db,
                    &ident.row.specimen,
                    Some(ident.row.id),
                    &Default::default(),
                )?;
                notes.push(format!(
                    "{} on {} (seed {}): identification {} (fit {:.1} %), tuning {}: k_p = {:.4}, k_i = {:.4}, discrete loop: real root -{:.3} rad/s, pair damping {:.3}",
                    ident.row.specimen, key.1, key.2, ident.row.id, ident.row.fit_pct, row.id, row.kp, row.ki,
                    pi.achieved.real_root_rad_s, pi.achieved.damping
                ));
                notes.extend(
                    pi.warnings
                        .iter()
                        .map(|w| format!("{}: warning: {w}", ident.row.specimen)),
                );
                done.push((key.0, key.1, key.2, key.3, row.id));
                row.id
            }
        };
        t.request.tuning = Some(TuningRef::Id(id));
    }
    Ok(notes)
}
