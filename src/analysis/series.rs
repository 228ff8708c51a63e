//! Statistics of a series of tests, per result: n, mean, sample standard
//! deviation (n - 1 in the denominator, as a lab reports the scatter of a
//! batch), min and max, over the tests that have the result. Flags (unit
//! `flag`) are counted, not averaged: their statistic is the number of
//! tests that raised them (n) with mean 1.

use std::collections::BTreeMap;

use serde::Serialize;

use crate::record::ResultValue;

/// The statistics of one result over a series.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SeriesStats {
    /// Tests with this result.
    pub n: usize,
    /// Arithmetic mean.
    pub mean: f64,
    /// Sample standard deviation (0 for n = 1).
    pub sd: f64,
    /// Lowest value.
    pub min: f64,
    /// Highest value.
    pub max: f64,
}

/// The statistics of every finite result of `tests` (each test's results),
/// by result name.
pub fn series_statistics(tests: &[Vec<ResultValue>]) -> BTreeMap<String, SeriesStats> {
    let mut values: BTreeMap<String, Vec<f64>> = BTreeMap::new();
    for t in tests {
        for r in t.iter().filter(|r| r.value.is_finite()) {
            values.entry(r.name.clone()).or_default().push(r.value);
        }
    }
    values
        .into_iter()
        .map(|(name, v)| {
            let n = v.len();
            let mean = v.iter().sum::<f64>() / n as f64;
            let sd = if n > 1 {
                (v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1) as f64).sqrt()
            } else {
                0.0
            };
            let stats = SeriesStats {
                n,
                mean,
                sd,
                min: v.iter().copied().fold(f64::INFINITY, f64::min),
                max: v.iter().copied().fold(f64::NEG_INFINITY, f64::max),
            };
            (name, stats)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn statistics_of_three_tests() {
        let r = |v: f64| ResultValue {
            name: "rm_mpa".into(),
            value: v,
            unit: "MPa".into(),
        };
        let s = series_statistics(&[
            vec![r(540.0)],
            vec![r(542.0)],
            vec![
                r(538.0),
                ResultValue {
                    name: "ae_pct".into(),
                    value: 1.5,
                    unit: "%".into(),
                },
            ],
        ]);
        let rm = s["rm_mpa"];
        assert_eq!(rm.n, 3);
        assert!((rm.mean - 540.0).abs() < 1e-12);
        assert!((rm.sd - 2.0).abs() < 1e-12);
        assert_eq!((rm.min, rm.max), (538.0, 542.0));
        assert_eq!(s["ae_pct"].n, 1);
        assert_eq!(s["ae_pct"].sd, 0.0);
    }
}
