//! The inputs of an S-N campaign's Basquin fit, from its stored tests:
//! one point per test (a failure at its cycles to failure, a runout at its
//! cycles, or excluded and why), the fit on the failures
//! (`analysis::fit_basquin`, ASTM E739) and the specimen model's own
//! constants beside it.

use crate::analysis::{BasquinFit, SnPoint, fit_basquin, sn_exclusion, sn_point};
use crate::store::StoredTest;

/// What one test of the campaign gives the S-N diagram.
#[derive(Debug, Clone, PartialEq)]
pub struct SnRow {
    /// Its stress amplitude, MPa.
    pub amplitude_mpa: f64,
    /// Its point: none when excluded (or when the test did not run).
    pub point: Option<SnPoint>,
    /// Why the analysis left it out, if it did.
    pub excluded_because: Option<&'static str>,
}

/// An S-N campaign's points and fit.
#[derive(Debug, Clone)]
pub struct SnAssembly {
    /// One row per test with an amplitude, in test order.
    pub rows: Vec<SnRow>,
    /// The points of the fit and the diagram (failures and runouts).
    pub points: Vec<SnPoint>,
    /// The Basquin fit on the failures, if there are enough.
    pub fit: Option<BasquinFit>,
    /// Failures among the points.
    pub failures: usize,
    /// Runouts among the points.
    pub runouts: usize,
    /// The specimen model's Basquin exponent b (NaN if none ran).
    pub specimen_b: f64,
    /// The specimen model's fatigue strength coefficient sigma_f', MPa.
    pub specimen_sf_mpa: f64,
}

/// Assembles the S-N diagram from `tests`: each test's amplitude (MPa)
/// and its stored record (none when it did not run).
pub fn assemble_sn<'a>(
    tests: impl IntoIterator<Item = (f64, Option<&'a StoredTest>)>,
) -> SnAssembly {
    let mut rows = Vec::new();
    let mut specimen_b = f64::NAN;
    let mut specimen_sf_mpa = f64::NAN;
    for (a, stored) in tests {
        let excluded_because = stored.and_then(sn_exclusion);
        let point = stored.and_then(|t| {
            let s = &t.specimen_json;
            specimen_b = s["fatigue_strength_exponent"].as_f64().unwrap_or(f64::NAN);
            specimen_sf_mpa = s["fatigue_strength_coefficient_mpa"]
                .as_f64()
                .unwrap_or(f64::NAN);
            sn_point(a, t)
        });
        rows.push(SnRow {
            amplitude_mpa: a,
            point,
            excluded_because,
        });
    }
    let points: Vec<SnPoint> = rows.iter().filter_map(|r| r.point).collect();
    let fit = fit_basquin(&points);
    let failures = points.iter().filter(|p| !p.runout).count();
    SnAssembly {
        runouts: points.len() - failures,
        rows,
        points,
        fit,
        failures,
        specimen_b,
        specimen_sf_mpa,
    }
}
