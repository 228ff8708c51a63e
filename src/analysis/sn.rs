//! The S-N curve of a series of fatigue tests: Basquin's law
//! sigma_a = sigma_f' (2 N_f)^b fitted on the failures by log-log least
//! squares, with 95 % confidence intervals on b and sigma_f'.
//!
//! ASTM E739-10: log10(2 N_f) = A + B log10(sigma_a) by ordinary least
//! squares (clause 7.1, eq. 3-5), b = 1/B, sigma_f' = 10^(-A/B). The
//! interval on B is B +- t s / sqrt(S_xx) (clause 8.1, Student's t, n - 2
//! degrees of freedom), b's its reciprocal; log10 sigma_f' = -A/B's by the
//! delta method (our choice; E739 gives A and B only). Runouts are left out
//! of the fit (clause 1.2), and so are tests that ended otherwise or whose
//! amplitude control gave up. More: docs/guide/sn-campaigns.md.

use serde::Serialize;

use crate::results::{self as res, Declared};

/// One test of an S-N series.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SnPoint {
    /// Stress amplitude of the test, MPa.
    pub amplitude_mpa: f64,
    /// Cycles: to failure, or completed at a runout.
    pub cycles: f64,
    /// The test reached the runout count without failing.
    pub runout: bool,
}

/// The Basquin fit of an S-N series.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct BasquinFit {
    /// Basquin exponent b.
    pub basquin_b: f64,
    /// Fatigue-strength coefficient sigma_f', MPa.
    pub basquin_sf_mpa: f64,
    /// 95 % confidence interval of b, [lo, hi].
    pub ci95_b: [f64; 2],
    /// 95 % confidence interval of sigma_f', MPa, [lo, hi].
    pub ci95_sf_mpa: [f64; 2],
    /// Coefficient of determination of the log-log fit.
    pub r_squared: f64,
    /// Failures in the fit.
    pub failures: usize,
    /// Runouts (left out of the fit).
    pub runouts: usize,
}

/// Why a stored test is no S-N point at its nominal amplitude even though
/// it failed or ran out: its amplitude control gave up (the demand went
/// back to the uncompensated one, so the bar ran at another load; a failure
/// there belongs to no level of the series).
pub fn sn_exclusion(test: &crate::store::StoredTest) -> Option<&'static str> {
    let gave_up = test
        .results
        .iter()
        .any(|r| res::AMPLITUDE_CONTROL_GAVE_UP.is(&r.name) && r.value == 1.0);
    gave_up.then_some("the amplitude control gave up: the bar did not run at its stress amplitude")
}

/// The S-N point of a stored test run at `amplitude_mpa`: a runout when
/// its result `runout` is 1 (cycles: `cycles_completed`), a failure when it
/// has `cycles_to_failure`; `None` otherwise (a limit, an abort, a cycle
/// end that is neither, or an [`sn_exclusion`]).
pub fn sn_point(amplitude_mpa: f64, test: &crate::store::StoredTest) -> Option<SnPoint> {
    if sn_exclusion(test).is_some() {
        return None;
    }
    let get = |d: &Declared| d.in_results(&test.results);
    if get(&res::RUNOUT) == Some(1.0) {
        return Some(SnPoint {
            amplitude_mpa,
            cycles: get(&res::CYCLES_COMPLETED)?,
            runout: true,
        });
    }
    get(&res::CYCLES_TO_FAILURE).map(|n| SnPoint {
        amplitude_mpa,
        cycles: n,
        runout: false,
    })
}

/// Two-sided 95 % quantile t_{0.975} of Student's t with `df` degrees of
/// freedom (`df` >= 1). Values for 1-30 and 40, 60, 120 from the standard
/// table (e.g. NIST/SEMATECH e-Handbook 1.3.6.7.2), interpolated linearly in
/// 1/df between them and towards the normal 1.95996 beyond 120.
pub fn t975(df: usize) -> f64 {
    const T: [f64; 30] = [
        12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228, 2.201, 2.179, 2.160,
        2.145, 2.131, 2.120, 2.110, 2.101, 2.093, 2.086, 2.080, 2.074, 2.069, 2.064, 2.060, 2.056,
        2.052, 2.048, 2.045, 2.042,
    ];
    const TAIL: [(f64, f64); 4] = [(30.0, 2.042), (40.0, 2.021), (60.0, 2.000), (120.0, 1.980)];
    let df = df.max(1);
    if df <= 30 {
        return T[df - 1];
    }
    let x = 1.0 / df as f64;
    for w in TAIL.windows(2) {
        let ((d0, t0), (d1, t1)) = (w[0], w[1]);
        if df as f64 <= d1 {
            let (x0, x1) = (1.0 / d0, 1.0 / d1);
            return t0 + (t1 - t0) * (x - x0) / (x1 - x0);
        }
    }
    let (x0, t0) = (1.0 / 120.0, 1.980);
    t0 + (1.95996 - t0) * (x - x0) / (0.0 - x0)
}

/// Fits Basquin's law to the failures of `points`. `None` when fewer than
/// three failures at two or more amplitudes (no interval without a degree
/// of freedom).
pub fn fit_basquin(points: &[SnPoint]) -> Option<BasquinFit> {
    let fails: Vec<(f64, f64)> = points
        .iter()
        .filter(|p| !p.runout && p.cycles > 0.0 && p.amplitude_mpa > 0.0)
        .map(|p| (p.amplitude_mpa.log10(), (2.0 * p.cycles).log10()))
        .collect();
    let runouts = points.iter().filter(|p| p.runout).count();
    let n = fails.len();
    if n < 3 {
        return None;
    }
    let nf = n as f64;
    let xbar = fails.iter().map(|p| p.0).sum::<f64>() / nf;
    let ybar = fails.iter().map(|p| p.1).sum::<f64>() / nf;
    let sxx: f64 = fails.iter().map(|p| (p.0 - xbar).powi(2)).sum();
    let sxy: f64 = fails.iter().map(|p| (p.0 - xbar) * (p.1 - ybar)).sum();
    let syy: f64 = fails.iter().map(|p| (p.1 - ybar).powi(2)).sum();
    if sxx <= 1e-12 * nf {
        return None;
    }
    let slope = sxy / sxx; // B
    let a = ybar - slope * xbar; // A
    let sse: f64 = fails.iter().map(|p| (p.1 - a - slope * p.0).powi(2)).sum();
    let s2 = sse / (nf - 2.0);
    let t = t975(n - 2);
    let var_b = s2 / sxx;
    let var_a = s2 * (1.0 / nf + xbar * xbar / sxx);
    let cov_ab = -xbar * s2 / sxx;
    let half_b = t * var_b.sqrt();
    let (b_lo, b_hi) = (slope - half_b, slope + half_b);
    // b = 1/B: B's interval must not contain 0 for b's to be finite.
    let ci95_b = if b_lo < 0.0 && b_hi < 0.0 || b_lo > 0.0 && b_hi > 0.0 {
        let (u, v) = (1.0 / b_lo, 1.0 / b_hi);
        [u.min(v), u.max(v)]
    } else {
        [f64::NEG_INFINITY, f64::INFINITY]
    };
    // log10 sigma_f' = g(A, B) = -A/B; dg/dA = -1/B, dg/dB = A/B^2.
    let g = -a / slope;
    let (ga, gb) = (-1.0 / slope, a / (slope * slope));
    let var_g = ga * ga * var_a + gb * gb * var_b + 2.0 * ga * gb * cov_ab;
    let half_g = t * var_g.max(0.0).sqrt();
    Some(BasquinFit {
        basquin_b: 1.0 / slope,
        basquin_sf_mpa: 10f64.powf(g),
        ci95_b,
        ci95_sf_mpa: [10f64.powf(g - half_g), 10f64.powf(g + half_g)],
        r_squared: if syy > 0.0 { 1.0 - sse / syy } else { 1.0 },
        failures: n,
        runouts,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn life(sa: f64, sf: f64, b: f64) -> f64 {
        0.5 * (sa / sf).powf(1.0 / b)
    }

    #[test]
    fn exact_basquin_data_give_back_its_constants_and_runouts_stay_out() {
        let mut pts: Vec<SnPoint> = [100.0, 120.0, 140.0, 160.0]
            .iter()
            .map(|&sa| SnPoint {
                amplitude_mpa: sa,
                cycles: life(sa, 927.0, -0.113),
                runout: false,
            })
            .collect();
        // A runout far off the line must not move the fit.
        pts.push(SnPoint {
            amplitude_mpa: 300.0,
            cycles: 10.0,
            runout: true,
        });
        let f = fit_basquin(&pts).unwrap();
        assert!((f.basquin_b + 0.113).abs() < 1e-9, "{f:?}");
        assert!((f.basquin_sf_mpa - 927.0).abs() < 1e-6, "{f:?}");
        assert_eq!((f.failures, f.runouts), (4, 1));
        assert!(f.ci95_b[0] <= f.basquin_b && f.basquin_b <= f.ci95_b[1]);
        assert!((f.r_squared - 1.0).abs() < 1e-12);
    }

    #[test]
    fn scattered_data_have_an_interval_that_holds_the_fit() {
        // Lives off the line by +-20 %: ASTM E739's interval is wide
        // enough to hold the true b here and ordered.
        let sas = [100.0, 100.0, 120.0, 120.0, 140.0, 140.0];
        let scatter = [1.2, 0.8, 0.85, 1.15, 1.1, 0.9];
        let pts: Vec<SnPoint> = sas
            .iter()
            .zip(scatter)
            .map(|(&sa, k)| SnPoint {
                amplitude_mpa: sa,
                cycles: k * life(sa, 500.0, -0.1),
                runout: false,
            })
            .collect();
        let f = fit_basquin(&pts).unwrap();
        assert!(f.ci95_b[0] < -0.1 && -0.1 < f.ci95_b[1], "{f:?}");
        assert!(f.ci95_sf_mpa[0] < f.basquin_sf_mpa && f.basquin_sf_mpa < f.ci95_sf_mpa[1]);
        assert!(f.ci95_b[1] - f.ci95_b[0] > 0.001);
        // Two failures: no fit.
        assert!(fit_basquin(&pts[..2]).is_none());
    }

    #[test]
    fn student_t_matches_the_table() {
        assert_eq!(t975(1), 12.706);
        assert_eq!(t975(10), 2.228);
        assert!((t975(40) - 2.021).abs() < 1e-12);
        assert!((t975(50) - 2.009).abs() < 0.003);
        assert!((t975(100_000) - 1.96).abs() < 0.001);
    }
}
