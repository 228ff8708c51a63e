//! Tensile properties from a stress-strain curve, the ISO 6892-1 way:
//! Young's modulus by the Annex G regression between R1 and R2 (10-40 % of
//! Rp0.2, by iteration), flagged at R² <= 0.9995, Sm(rel) >= 1 % or fewer
//! than 50 points; the offset yield Rp (0.2 %); the proportional limit as
//! Rp0.01; Rm only once the maximum was passed (`super::iso`), else
//! `max_stress_mpa` with `flag_rm_not_reached`; Agt, Ag, At, A, Rt0.5 and n
//! from `super::iso`, ReH, ReL and Ae from `super::yield_point`. Only the
//! loading curve up to Rm is searched. The construction of each: see
//! docs/guide/tensile.md, "How the modulus, Rp and the proportional limit
//! are found".

use super::iso::{IsoResults, iso_results};
use super::line_fit::{AnalysisError, ModulusFit, fit_line};
use super::yield_point::{YieldPointResults, yield_point};
use crate::record::ResultValue;
use crate::results as res;

/// Options of [`analyze_tensile`]. Defaults are ISO 6892-1's.
#[derive(Debug, Clone, PartialEq)]
pub struct TensileOptions {
    /// Supply E instead of fitting it, MPa (for example 68 948 MPa = 10 000 ksi).
    pub modulus_mpa: Option<f64>,
    /// Offset strain for Rp. Default 0.002 (0.2 %).
    pub offset: f64,
    /// Lower end of the modulus window as a fraction of Rp. Default 0.10.
    pub r1_fraction: f64,
    /// Upper end of the modulus window as a fraction of Rp. Default 0.40.
    pub r2_fraction: f64,
    /// Departure from linearity that defines the proportional limit, as a strain offset. Default 1e-4.
    pub proportional_tolerance_strain: f64,
    /// Fewer points than this in the modulus window raise a flag. Default 50.
    pub min_fit_points: usize,
}

impl Default for TensileOptions {
    fn default() -> Self {
        TensileOptions {
            modulus_mpa: None,
            offset: 0.002,
            r1_fraction: 0.10,
            r2_fraction: 0.40,
            proportional_tolerance_strain: 1e-4,
            min_fit_points: 50,
        }
    }
}

/// First crossing of the curve below the line `sigma = e (eps - offset) + b`,
/// interpolated linearly between the bracketing samples; the stress there.
/// The analysis uses [`offset_crossing_at`]; this whole-curve form is for tests.
#[cfg(test)]
fn offset_crossing(
    strain: &[f64],
    stress: &[f64],
    e_mpa: f64,
    b_mpa: f64,
    offset: f64,
) -> Option<f64> {
    offset_crossing_at(strain, stress, e_mpa, b_mpa, offset, 1).map(|(_, s)| s)
}

/// [`offset_crossing`] searching only the segments that end at index `start`
/// or later; returns the segment's end index and the stress.
fn offset_crossing_at(
    strain: &[f64],
    stress: &[f64],
    e_mpa: f64,
    b_mpa: f64,
    offset: f64,
    start: usize,
) -> Option<(usize, f64)> {
    let g = |i: usize| stress[i] - (e_mpa * (strain[i] - offset) + b_mpa);
    (start.max(1)..strain.len()).find_map(|i| {
        let (g0, g1) = (g(i - 1), g(i));
        (g0 > 0.0 && g1 <= 0.0).then(|| {
            let f = g0 / (g0 - g1);
            (i, stress[i - 1] + f * (stress[i] - stress[i - 1]))
        })
    })
}

/// Everything [`analyze_tensile`] finds.
#[derive(Debug, Clone, PartialEq)]
pub struct TensileResults {
    /// The modulus regression, when the window held enough points.
    pub fit: Option<ModulusFit>,
    /// The E the offset line used, MPa.
    pub modulus_used_mpa: f64,
    /// True if E was supplied rather than fitted.
    pub modulus_supplied: bool,
    /// Offset strain of `rp_mpa`.
    pub offset: f64,
    /// Offset yield, MPa; `None` if the curve never crosses the offset line.
    pub rp_mpa: Option<f64>,
    /// Proportional limit, MPa (see the module doc).
    pub proportional_limit_mpa: Option<f64>,
    /// Highest stress, MPa: Rm when `iso.rm_reached`.
    pub rm_mpa: f64,
    /// Strain at the highest stress.
    pub strain_at_rm: f64,
    /// Whether the maximum was passed, and the elongations, Rt0.5 and n.
    pub iso: IsoResults,
    /// ReH, ReL and Ae when the curve yields discontinuously (`super::yield_point`).
    pub yield_point: Option<YieldPointResults>,
    /// Human-readable warnings (flags).
    pub flags: Vec<String>,
    /// The point count below which the fit was flagged.
    pub min_fit_points: usize,
}

/// The smallest step between distinct strain values of the record: the
/// extensometer's count on a quantised signal (0 for fewer than two).
fn strain_quantum(strain: &[f64]) -> f64 {
    let mut v: Vec<f64> = strain.iter().copied().filter(|e| e.is_finite()).collect();
    v.sort_by(f64::total_cmp);
    v.windows(2)
        .map(|w| w[1] - w[0])
        .filter(|d| *d > 1e-12)
        .reduce(f64::min)
        .unwrap_or(0.0)
}

/// Refuses a curve the analysis cannot read: unequal lengths, empty, or a
/// point that is not finite.
fn check_curve(strain: &[f64], stress_mpa: &[f64]) -> Result<(), AnalysisError> {
    if strain.len() != stress_mpa.len() {
        return Err(AnalysisError::LengthMismatch {
            strain: strain.len(),
            stress: stress_mpa.len(),
        });
    }
    if strain.is_empty() {
        return Err(AnalysisError::Empty);
    }
    if let Some(index) = strain
        .iter()
        .zip(stress_mpa)
        .position(|(e, s)| !e.is_finite() || !s.is_finite())
    {
        return Err(AnalysisError::NonFinite { index });
    }
    Ok(())
}

/// Analyses a stress-strain curve (`strain` dimensionless, `stress_mpa` in MPa).
pub fn analyze_tensile(
    strain: &[f64],
    stress_mpa: &[f64],
    opts: &TensileOptions,
) -> Result<TensileResults, AnalysisError> {
    check_curve(strain, stress_mpa)?;
    let (i_rm, rm) =
        stress_mpa.iter().enumerate().fold(
            (0, f64::MIN),
            |(bi, bv), (i, &v)| if v > bv { (i, v) } else { (bi, bv) },
        );
    let (eps, sig) = (&strain[..=i_rm], &stress_mpa[..=i_rm]);
    let mut flags = Vec::new();
    // Crossings count only once the curve has first reached 10 % of Rm:
    // scatter in the toe region (or a controller's start-up transient) can
    // dip below the offset line at meaningless, even negative, stresses.
    let start = sig.iter().position(|&v| v >= 0.1 * rm).unwrap_or(0);
    let floor = 0.1 * rm;
    let crossing = |e: f64, b: f64, off: f64| {
        let mut from = start;
        // Skip crossings below the 10 % floor (an oscillating curve); take the first real one.
        loop {
            let found = offset_crossing_at(eps, sig, e, b, off, from)?;
            if found.1 >= floor {
                return Some(found.1);
            }
            from = found.0 + 1;
        }
    };

    // Fit the modulus; iterate the window on Rp (three passes are plenty:
    // the window moves by a fraction of the Rp change each time).
    let mut reference = rm;
    let mut fit = None;
    let mut fit_err = None;
    for _ in 0..4 {
        match fit_line(
            eps,
            sig,
            opts.r1_fraction * reference,
            opts.r2_fraction * reference,
        ) {
            Ok(f) => {
                let rp = if f.slope_mpa > 0.0 {
                    crossing(f.slope_mpa, f.intercept_mpa, opts.offset)
                } else {
                    None
                };
                let next = rp.unwrap_or(rm);
                let done = (next - reference).abs() <= 1e-9 * rm.abs().max(1.0);
                fit = Some(f);
                reference = next;
                if done {
                    break;
                }
            }
            Err(e) => {
                fit_err = Some(e);
                break;
            }
        }
    }
    let (e_used, b_used, supplied) = match (opts.modulus_mpa, fit) {
        (Some(e), _) => (e, 0.0, true),
        (None, Some(f)) if f.slope_mpa > 0.0 => (f.slope_mpa, f.intercept_mpa, false),
        (None, Some(f)) => return Err(AnalysisError::BadModulus(f.slope_mpa)),
        (None, None) => return Err(fit_err.unwrap_or(AnalysisError::Empty)),
    };
    if let Some(f) = fit {
        if f.r_squared <= 0.9995 {
            flags.push(format!("modulus: R^2 = {:.6} <= 0.9995", f.r_squared));
        }
        if f.sm_rel_pct >= 1.0 {
            flags.push(format!("modulus: Sm(rel) = {:.3} % >= 1 %", f.sm_rel_pct));
        }
        if f.points < opts.min_fit_points {
            flags.push(format!(
                "modulus: only {} points in the window (< {})",
                f.points, opts.min_fit_points
            ));
        }
    }
    let rp = crossing(e_used, b_used, opts.offset);
    if rp.is_none() {
        flags.push(format!(
            "the curve never crosses the {} % offset line: no Rp (the test stayed elastic?)",
            opts.offset * 100.0
        ));
    }
    // A departure from linearity smaller than the extensometer resolves is
    // noise: the S355 bars' 12-bit, 10 mm gauge counts 1.2e-4, more than
    // the 1e-4 default, and their curve, linear to 400 MPa, crossed it at
    // 56-70 MPa. The tolerance is at least three of the record's counts.
    let tolerance = opts
        .proportional_tolerance_strain
        .max(3.0 * strain_quantum(strain));
    // A departure inside the modulus window (below its upper end, r2 of Rp)
    // contradicts the line fitted there: noise or the extensometer's counts,
    // not a proportional limit (s355-flat read 70 MPa on a curve linear to
    // 400). None is reported then.
    let window_top = opts.r2_fraction * rp.unwrap_or(rm);
    let proportional = crossing(e_used, b_used, tolerance);
    if proportional.is_some_and(|p| p < window_top) {
        flags.push(format!(
            "the curve leaves the fitted line inside the modulus window (below {window_top:.1} MPa): no proportional limit"
        ));
    }
    let proportional = proportional.filter(|p| *p >= window_top);
    let iso = iso_results(strain, stress_mpa, i_rm, rm, e_used);
    let yield_point = yield_point(eps, sig);
    if yield_point.is_none() {
        flags.push("no discontinuous yield: no ReH, ReL or Ae".into());
    }
    if !iso.rm_reached {
        flags.push(format!(
            "the curve never passes its maximum force (highest stress {rm:.3} MPa at strain {:.6}): no Rm, Ag or Agt",
            strain[i_rm]
        ));
    }
    if iso.plateau {
        flags.push("the maximum is a plateau: Agt and Ag are taken at its middle".into());
    }
    Ok(TensileResults {
        fit,
        modulus_used_mpa: e_used,
        modulus_supplied: supplied,
        offset: opts.offset,
        rp_mpa: rp,
        proportional_limit_mpa: proportional,
        rm_mpa: rm,
        strain_at_rm: strain[i_rm],
        iso,
        yield_point,
        flags,
        min_fit_points: opts.min_fit_points,
    })
}

impl TensileResults {
    /// Name of the offset-yield result: `rp02_mpa` for 0.2 %, else `rp<pct>_mpa` (`rp0.1_mpa`).
    pub fn rp_name(&self) -> String {
        // Rounded so that 0.23 % is `rp0.23_mpa`, not `rp0.22999999999999998_mpa`.
        let pct = (self.offset * 100.0 * 1e6).round() / 1e6;
        if pct == 0.2 {
            res::RP02.name.into()
        } else {
            res::RP_OFFSET.name(pct)
        }
    }

    /// Named results with units; flags are results of value 1 with unit `flag`.
    pub fn results(&self) -> Vec<ResultValue> {
        let r = ResultValue::of;
        let mut v = Vec::new();
        if let Some(f) = self.fit {
            v.push(r(&res::MODULUS, f.slope_mpa / 1e3));
            v.push(r(&res::MODULUS_INTERCEPT, f.intercept_mpa));
            v.push(r(&res::R_SQUARED, f.r_squared));
            v.push(r(&res::MODULUS_SM_REL, f.sm_rel_pct));
            v.push(r(&res::POINTS_IN_FIT, f.points as f64));
            v.push(r(&res::MODULUS_R1, f.r1_mpa));
            v.push(r(&res::MODULUS_R2, f.r2_mpa));
        }
        v.push(r(&res::OFFSET_LINE_MODULUS, self.modulus_used_mpa / 1e3));
        if let Some(rp) = self.rp_mpa {
            v.push(ResultValue {
                name: self.rp_name(),
                value: rp,
                unit: res::RP02.unit.into(),
            });
        }
        if let Some(p) = self.proportional_limit_mpa {
            v.push(r(&res::PROPORTIONAL_LIMIT, p));
        }
        match self.yield_point {
            Some(y) => {
                v.push(r(&res::REH, y.reh_mpa));
                v.push(r(&res::REL, y.rel_mpa));
                v.push(r(&res::AE, y.ae_pct));
            }
            None => v.push(r(&res::FLAG_NO_DISCONTINUOUS_YIELD, 1.0)),
        }
        let iso = &self.iso;
        if iso.rm_reached {
            v.push(r(&res::RM, self.rm_mpa));
            v.push(r(&res::STRAIN_AT_RM, self.strain_at_rm));
        } else {
            v.push(r(&res::MAX_STRESS, self.rm_mpa));
            v.push(r(&res::STRAIN_AT_MAX_STRESS, self.strain_at_rm));
        }
        for (d, value) in [
            (&res::RT05, iso.rt05_mpa),
            (&res::AGT, iso.agt_pct),
            (&res::AG, iso.ag_pct),
            (&res::AT, iso.at_pct),
            (&res::A, iso.a_pct),
        ] {
            if let Some(x) = value {
                v.push(r(d, x));
            }
        }
        if let Some((n, from, to)) = iso.n_value {
            v.push(r(&res::N_VALUE, n));
            v.push(r(&res::N_VALUE_FROM_STRAIN, from));
            v.push(r(&res::N_VALUE_TO_STRAIN, to));
        }
        if let Some(f) = self.fit {
            if f.r_squared <= 0.9995 {
                v.push(r(&res::FLAG_MODULUS_R_SQUARED, 1.0));
            }
            if f.sm_rel_pct >= 1.0 {
                v.push(r(&res::FLAG_MODULUS_SM_REL, 1.0));
            }
            if f.points < self.min_fit_points {
                v.push(r(&res::FLAG_MODULUS_FEW_POINTS, 1.0));
            }
        }
        if self.rp_mpa.is_none() {
            v.push(r(&res::FLAG_NO_OFFSET_CROSSING, 1.0));
        }
        if !iso.rm_reached {
            v.push(r(&res::FLAG_RM_NOT_REACHED, 1.0));
        } else if iso.fracture.is_none() {
            v.push(r(&res::FLAG_NO_FRACTURE, 1.0));
        }
        if iso.plateau {
            v.push(r(&res::FLAG_AG_PLATEAU, 1.0));
        }
        v
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn line_fit_is_exact_on_a_line() {
        let x: Vec<f64> = (0..100).map(|i| i as f64 * 1e-5).collect();
        let y: Vec<f64> = x.iter().map(|e| 70_000.0 * e + 3.0).collect();
        let f = fit_line(&x, &y, 0.0, 1e9).unwrap();
        assert!((f.slope_mpa - 70_000.0).abs() < 1e-6);
        assert!((f.intercept_mpa - 3.0).abs() < 1e-9);
        assert!((f.r_squared - 1.0).abs() < 1e-12);
        assert!(f.sm_rel_pct < 1e-6);
        assert_eq!(f.points, 100);
    }

    #[test]
    fn crossing_interpolates_between_samples() {
        // Elastic-perfectly plastic at 100 MPa, E = 100 GPa, coarse sampling.
        let strain: Vec<f64> = (0..=40).map(|i| i as f64 * 1e-4).collect();
        let stress: Vec<f64> = strain.iter().map(|e| (100_000.0 * e).min(100.0)).collect();
        let rp = offset_crossing(&strain, &stress, 100_000.0, 0.0, 0.002).unwrap();
        assert!((rp - 100.0).abs() < 1e-9, "{rp}");
        // A hardening curve, where the nearest sample would be wrong.
        let stress: Vec<f64> = strain
            .iter()
            .map(|e| {
                if *e < 1e-3 {
                    1e5 * e
                } else {
                    100.0 + 1e4 * (e - 1e-3)
                }
            })
            .collect();
        let rp = offset_crossing(&strain, &stress, 100_000.0, 0.0, 0.002).unwrap();
        // Exact: 100 + 1e4 (eps - 1e-3) = 1e5 (eps - 0.002) -> eps = 290 / 9e4
        let exact = 100.0 + 1e4 * (290.0 / 9e4 - 1e-3);
        assert!((rp - exact).abs() < 1e-6, "{rp} vs {exact}");
    }

    #[test]
    fn errors_for_bad_input() {
        assert_eq!(
            analyze_tensile(&[], &[], &TensileOptions::default()),
            Err(AnalysisError::Empty)
        );
        assert!(matches!(
            analyze_tensile(&[0.0, 1.0], &[0.0], &TensileOptions::default()),
            Err(AnalysisError::LengthMismatch { .. })
        ));
        assert_eq!(
            analyze_tensile(
                &[0.0, f64::NAN, 1.0],
                &[0.0, 1.0, 2.0],
                &TensileOptions::default()
            ),
            Err(AnalysisError::NonFinite { index: 1 })
        );
        assert!(matches!(
            analyze_tensile(
                &[0.0, 0.01, 0.02],
                &[0.0, 100.0, 200.0],
                &TensileOptions::default()
            ),
            Err(AnalysisError::TooFewPoints { .. })
        ));
    }
}

#[cfg(test)]
mod naming_tests {
    use super::*;

    #[test]
    fn rp_names_round_the_offset() {
        let strain: Vec<f64> = (0..400).map(|i| i as f64 * 2e-5).collect();
        let stress: Vec<f64> = strain
            .iter()
            .map(|e| (70_000.0 * e).min(200.0 + 1000.0 * e))
            .collect();
        for (pct, name) in [
            (0.2, "rp02_mpa"),
            (0.23, "rp0.23_mpa"),
            (0.1, "rp0.1_mpa"),
            (0.45, "rp0.45_mpa"),
        ] {
            let t = analyze_tensile(
                &strain,
                &stress,
                &TensileOptions {
                    offset: pct / 100.0,
                    ..Default::default()
                },
            )
            .unwrap();
            assert_eq!(t.rp_name(), name);
        }
    }
}
