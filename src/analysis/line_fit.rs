//! The one least-squares line of the analysis ([`fit_line`]): the modulus
//! of ISO 6892-1 Annex G over a stress window, the stiffness of a record,
//! the rate of a segment, the yield point's elastic line; and why a curve
//! could not be analysed ([`AnalysisError`]).

/// Why a curve could not be analysed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum AnalysisError {
    /// No points.
    #[error("the curve is empty")]
    Empty,
    /// Strain and stress columns differ in length.
    #[error("strain has {strain} points but stress has {stress}")]
    LengthMismatch {
        /// Strain points.
        strain: usize,
        /// Stress points.
        stress: usize,
    },
    /// A NaN or infinite value.
    #[error("point {index} is not a finite number")]
    NonFinite {
        /// 0-based index of the point.
        index: usize,
    },
    /// The modulus window holds too few points to fit a line.
    #[error(
        "only {points} points between R1 = {r1_mpa:.3} MPa and R2 = {r2_mpa:.3} MPa: too few to fit the modulus (need at least 3)"
    )]
    TooFewPoints {
        /// Points in the window.
        points: usize,
        /// R1, MPa.
        r1_mpa: f64,
        /// R2, MPa.
        r2_mpa: f64,
    },
    /// The modulus came out non-positive.
    #[error("the fitted modulus is not positive ({0} MPa)")]
    BadModulus(f64),
}

/// A least-squares line of stress on strain.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ModulusFit {
    /// Slope E, MPa.
    pub slope_mpa: f64,
    /// Intercept, MPa.
    pub intercept_mpa: f64,
    /// Coefficient of determination.
    pub r_squared: f64,
    /// Relative standard error of the slope, percent (Annex G's Sm(rel)).
    pub sm_rel_pct: f64,
    /// Standard error of the slope, in the slope's units.
    pub slope_se: f64,
    /// Points in the window.
    pub points: usize,
    /// Window lower bound R1, MPa.
    pub r1_mpa: f64,
    /// Window upper bound R2, MPa.
    pub r2_mpa: f64,
}

/// Least-squares fit of `y` on `x` over the points whose `y` lies in [lo, hi]
/// (the one line fit of the analysis: the modulus here, the stiffness in
/// `analysis::record`).
pub fn fit_line(x: &[f64], y: &[f64], lo: f64, hi: f64) -> Result<ModulusFit, AnalysisError> {
    let (mut n, mut sx, mut sy) = (0usize, 0.0, 0.0);
    for (&xi, &yi) in x.iter().zip(y) {
        if yi >= lo && yi <= hi {
            n += 1;
            sx += xi;
            sy += yi;
        }
    }
    if n < 3 {
        return Err(AnalysisError::TooFewPoints {
            points: n,
            r1_mpa: lo,
            r2_mpa: hi,
        });
    }
    let (mx, my) = (sx / n as f64, sy / n as f64);
    let (mut sxx, mut sxy, mut syy) = (0.0, 0.0, 0.0);
    for (&xi, &yi) in x.iter().zip(y) {
        if yi >= lo && yi <= hi {
            sxx += (xi - mx) * (xi - mx);
            sxy += (xi - mx) * (yi - my);
            syy += (yi - my) * (yi - my);
        }
    }
    if sxx <= 0.0 {
        return Err(AnalysisError::TooFewPoints {
            points: n,
            r1_mpa: lo,
            r2_mpa: hi,
        });
    }
    let slope = sxy / sxx;
    let intercept = my - slope * mx;
    let sse = (syy - slope * sxy).max(0.0);
    let r_squared = if syy > 0.0 { 1.0 - sse / syy } else { 1.0 };
    let s_slope = (sse / (n as f64 - 2.0).max(1.0) / sxx).sqrt();
    Ok(ModulusFit {
        slope_mpa: slope,
        intercept_mpa: intercept,
        r_squared,
        sm_rel_pct: 100.0 * s_slope / slope.abs(),
        slope_se: s_slope,
        points: n,
        r1_mpa: lo,
        r2_mpa: hi,
    })
}
