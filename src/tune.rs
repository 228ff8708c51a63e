//! P+I gains designed from an identified model (`servotest tune`), by the
//! root placement of thesis 6.11.1, and the tuning records they are stored
//! as. Campaigns use it through [`prepare_campaign`] (identify each
//! specimen, tune, and run its P+I with the tuned gains).
//!
//! # The rule, and how it reads the thesis
//!
//! The thesis designs its P+I on G_p = 2900/(s^2 + 110 s + 2000): "the
//! corresponding first order dominant root is then assigned to s = -11
//! rad/s, corresponding [to] a step-response settling time of about 0.35 s
//! ... To get a reasonably damped response, the controller zero is placed
//! at s = -k_i/k_p = -12", giving k_p = 2, k_i = 24 (6.11.1, fig. 6.14).
//! Taken literally the two statements disagree: with k_i/k_p = 12 the real
//! closed-loop root of the continuous loop is at -10.27 rad/s (and at
//! -11.99 rad/s in the loop as run, ZOH at D = 20 ms); placing it exactly
//! at -11 with the zero at -12 needs k_p = 3.46, 73 % above the thesis's 2.
//! The real root sits between the origin and the zero whatever k_p, so
//! its position fixes k_p badly.
//!
//! What does fix it: with a P+I on b0/(s^2 + a1 s + a0) the closed loop is
//! `s^3 + a1 s^2 + (a0 + b0 k_p) s + b0 k_i`, whose three roots always sum
//! to -a1. Assigning the dominant real root to -sigma and giving the other
//! pair the damping zeta, `(s + sigma)(s^2 + 2 zeta w s + w^2)`, determines
//! both gains:
//!
//! * `w = (a1 - sigma) / (2 zeta)`,
//! * `k_p = (w^2 + 2 zeta w sigma - a0) / b0`,
//! * `k_i = sigma w^2 / b0`.
//!
//! servotest reads the thesis as sigma = 11 rad/s (its dominant root) and
//! zeta = 0.6 for "reasonably damped" (the thesis does not give a number;
//! its own gains give the pair a damping of 0.606 on G_p). On G_p this
//! gives k_p = 2.03 and k_i = 25.8 (zero at -12.7 rad/s): within 2 % and 8 %
//! of the thesis's 2 and 24. Both targets can be changed
//! (`--dominant-root-rad-s`, `--damping`).
//!
//! The design is continuous, as the thesis's; the loop runs discretely
//! (velocity form, `control::pi`), so the report also gives the closed-loop
//! poles of the discrete loop at the identification's interval, and a
//! design whose discrete loop is unstable is refused.

use std::path::Path;
use std::sync::atomic::AtomicBool;

use nalgebra::{Complex, DMatrix, Matrix3};
use serde_json::json;

use crate::exec::CampaignTest;
use crate::identify::{self, IdentifyRequest, SecondOrder};
use crate::linalg::zoh;
use crate::store::{Store, StoreError, TuningRef, TuningRow};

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

/// A P+I design.
#[derive(Debug, Clone, PartialEq)]
pub struct PiDesign {
    /// k_p, command volts per load volt.
    pub kp: f64,
    /// k_i, command volts per load volt second.
    pub ki: f64,
    /// The controller zero k_i/k_p, rad/s (at -this).
    pub zero_rad_s: f64,
    /// Natural frequency of the placed pair, rad/s.
    pub pair_natural_rad_s: f64,
    /// Roots of the continuous closed loop, rad/s.
    pub closed_loop_poles: Vec<Complex<f64>>,
    /// Roots of the discrete loop as it runs (ZOH at `interval_s`), z-plane.
    pub discrete_poles_z: Vec<Complex<f64>>,
    /// The same mapped by s = ln(z)/D, rad/s (the structural root at z = 0 left out).
    pub discrete_poles_s: Vec<Complex<f64>>,
    /// Control interval D of the discrete check, s.
    pub interval_s: f64,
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

/// Roots of s^3 + c2 s^2 + c1 s + c0 (eigenvalues of the companion matrix).
fn cubic_roots(c2: f64, c1: f64, c0: f64) -> Vec<Complex<f64>> {
    #[rustfmt::skip]
    let m = Matrix3::new(
        -c2, -c1, -c0,
        1.0, 0.0, 0.0,
        0.0, 1.0, 0.0,
    );
    let mut r: Vec<Complex<f64>> = m.complex_eigenvalues().iter().copied().collect();
    r.sort_by(|a, b| a.norm().total_cmp(&b.norm()));
    r
}

/// Roots of the discrete loop: plant ZOH at `d_s`, P+I in its velocity form
/// u(k) = u(k-1) + k_p e(k) - (k_p - k_i D) e(k-1) (6.11.1), r = 0; state
/// (x1, x2, u(k-1), e(k-1)).
fn discrete_roots(m: &SecondOrder, kp: f64, ki: f64, d_s: f64) -> Vec<Complex<f64>> {
    let a = DMatrix::from_row_slice(2, 2, &[0.0, 1.0, -m.a0, -m.a1]);
    let b = DMatrix::from_row_slice(2, 1, &[0.0, 1.0]);
    let (phi, gam) = zoh(&a, &b, d_s);
    let u = [-kp * m.b0, 0.0, 1.0, -(kp - ki * d_s)];
    let mut cl = DMatrix::zeros(4, 4);
    for j in 0..4 {
        let x_part = |r: usize| if j < 2 { phi[(r, j)] } else { 0.0 };
        cl[(0, j)] = x_part(0) + gam[(0, 0)] * u[j];
        cl[(1, j)] = x_part(1) + gam[(1, 0)] * u[j];
        cl[(2, j)] = u[j];
    }
    cl[(3, 0)] = -m.b0;
    let mut r: Vec<Complex<f64>> = cl.complex_eigenvalues().iter().copied().collect();
    r.sort_by(|a, b| b.norm().total_cmp(&a.norm()));
    r
}

/// The P+I for `m` by the rule of the module doc, checked in the discrete
/// loop at `interval_s`. Refuses an unstable or sign-inverted model and
/// targets the plant cannot meet.
pub fn design(m: &SecondOrder, t: &DesignTargets, interval_s: f64) -> Result<PiDesign, TuneError> {
    let refuse = |s: String| Err(TuneError::Refused(s));
    if !(m.b0.is_finite() && m.a1.is_finite() && m.a0.is_finite()) {
        return refuse(format!("the model {m:?} is not finite"));
    }
    if !m.is_stable() {
        return refuse(format!(
            "the identified model is unstable (a1 = {:.4}, a0 = {:.4}: poles {}); a P+I designed on it would be meaningless: repeat the identification",
            m.a1,
            m.a0,
            fmt_poles(&m.poles())
        ));
    }
    if !(m.b0 > 0.0) {
        return refuse(format!(
            "the identified gain is not positive (b0 = {:.4}, DC gain {:.4}): load falls as the command rises, a non-minimum-phase or inverted fit that no positive P+I can control; check the valve and load-cell polarity and repeat the identification",
            m.b0,
            m.dc_gain()
        ));
    }
    let (sigma, zeta) = (t.dominant_root_rad_s, t.damping);
    if !(sigma > 0.0 && sigma.is_finite() && zeta > 0.0 && zeta.is_finite()) {
        return refuse(format!(
            "the targets must be positive: dominant root {sigma} rad/s, damping {zeta}"
        ));
    }
    if m.a1 <= sigma {
        return refuse(format!(
            "the closed-loop roots sum to -a1 = {:.3} rad/s, so a dominant root at -{sigma} leaves nothing for the other pair: choose a dominant root below {:.3} rad/s",
            -m.a1, m.a1
        ));
    }
    let w = (m.a1 - sigma) / (2.0 * zeta);
    let kp = (w * w + 2.0 * zeta * w * sigma - m.a0) / m.b0;
    let ki = sigma * w * w / m.b0;
    if !(kp > 0.0) {
        return refuse(format!(
            "the plant alone is faster than the targets (k_p would be {kp:.4}): choose a faster dominant root or a lower damping"
        ));
    }
    let z = discrete_roots(m, kp, ki, interval_s);
    if let Some(worst) = z.first().filter(|r| r.norm() >= 1.0) {
        return refuse(format!(
            "k_p = {kp:.4}, k_i = {ki:.4} make the discrete loop at D = {interval_s} s unstable (|z| = {:.4}): choose a slower dominant root",
            worst.norm()
        ));
    }
    Ok(PiDesign {
        kp,
        ki,
        zero_rad_s: ki / kp,
        pair_natural_rad_s: w,
        closed_loop_poles: cubic_roots(m.a1, m.a0 + m.b0 * kp, m.b0 * ki),
        discrete_poles_s: z
            .iter()
            .filter(|r| r.norm() > 1e-9)
            .map(|r| r.ln() / interval_s)
            .collect(),
        discrete_poles_z: z,
        interval_s,
    })
}

fn fmt_poles(p: &[Complex<f64>]) -> String {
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
    let pi = design(&identify::model_of(&ident), targets, d)?;
    let poles = |v: &[Complex<f64>]| identify::poles_json(v);
    let mut row = TuningRow {
        id: 0,
        identification_id: ident.id,
        created: String::new(),
        specimen: ident.specimen.clone(),
        rig: ident.rig.clone(),
        rule: format!(
            "root placement on the identified model (thesis 6.11.1, servotest::tune): dominant real root -{} rad/s, pair damping {}",
            targets.dominant_root_rad_s, targets.damping
        ),
        kp: pi.kp,
        ki: pi.ki,
        report: json!({
            "dominant_root_rad_s": targets.dominant_root_rad_s,
            "damping": targets.damping,
            "zero_rad_s": -pi.zero_rad_s,
            "pair_natural_rad_s": pi.pair_natural_rad_s,
            "closed_loop_poles": poles(&pi.closed_loop_poles),
            "discrete_poles_z": poles(&pi.discrete_poles_z),
            "discrete_poles_s": poles(&pi.discrete_poles_s),
            "interval_s": pi.interval_s,
            "identification_fit_pct": ident.fit_pct,
        }),
    };
    row.id = store.insert_tuning(&row)?;
    // The stored row, with the `created` time the store gave it.
    if let Some(stored) = store.tuning(row.id)? {
        row = stored;
    }
    Ok((row, pi))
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
                let (row, _) = tune(
                    db,
                    &ident.row.specimen,
                    Some(ident.row.id),
                    &Default::default(),
                )?;
                notes.push(format!(
                    "{} on {} (seed {}): identification {} (fit {:.1} %), tuning {}: k_p = {:.4}, k_i = {:.4}",
                    ident.row.specimen, key.1, key.2, ident.row.id, ident.row.fit_pct, row.id, row.kp, row.ki
                ));
                done.push((key.0, key.1, key.2, key.3, row.id));
                row.id
            }
        };
        t.request.tuning = Some(TuningRef::Id(id));
    }
    Ok(notes)
}

#[cfg(test)]
mod tests {
    use super::*;

    const GP: SecondOrder = SecondOrder {
        b0: 2900.0,
        a1: 110.0,
        a0: 2000.0,
    };

    #[test]
    fn thesis_design_on_gp() {
        let p = design(&GP, &DesignTargets::default(), 0.02).unwrap();
        assert!((p.kp - 2.0).abs() / 2.0 < 0.1, "{p:?}");
        assert!((p.ki - 24.0).abs() / 24.0 < 0.1, "{p:?}");
        // The placed roots are the closed loop's.
        let real: Vec<_> = p
            .closed_loop_poles
            .iter()
            .filter(|c| c.im.abs() < 1e-6)
            .collect();
        assert_eq!(real.len(), 1);
        assert!((real[0].re + 11.0).abs() < 1e-6);
        let pair = p.closed_loop_poles.iter().find(|c| c.im > 1e-6).unwrap();
        assert!((-pair.re / pair.norm() - 0.6).abs() < 1e-9);
        assert!(p.discrete_poles_z.iter().all(|z| z.norm() < 1.0));
    }

    #[test]
    fn refuses_unstable_inverted_and_infeasible() {
        let unstable = SecondOrder { a1: -5.0, ..GP };
        assert!(design(&unstable, &DesignTargets::default(), 0.02).is_err());
        let inverted = SecondOrder { b0: -2900.0, ..GP };
        let e = design(&inverted, &DesignTargets::default(), 0.02).unwrap_err();
        assert!(e.to_string().contains("non-minimum-phase"), "{e}");
        let slow = DesignTargets {
            dominant_root_rad_s: 200.0,
            damping: 0.6,
        };
        assert!(design(&GP, &slow, 0.02).is_err());
    }
}
