//! The overshoot of a load-controlled square wave: how far the measured
//! load went past the demand's extremes, as a percentage of the demand's
//! range (for a square wave, the classical step-response overshoot of
//! each edge).
//!
//! The bound, [`MAX_OVERSHOOT_PCT`] = 25 %, is the overshoot of a
//! second-order loop with damping 0.4 (exp(-pi z / sqrt(1 - z^2))). No
//! standard gives one for square waves; the thesis calls the overshoots of
//! its P+I "small" (7.4.3), and its design asks for 0.6 ("reasonably
//! damped", 6.11.1). A loop below 0.4 rings through every edge, and its
//! peaks load the bar past what the procedure names.

use crate::record::{Event, ResultValue, Sample};
use crate::results as res;

/// The largest overshoot a valid test may show, % of the demand's range.
pub const MAX_OVERSHOOT_PCT: f64 = 25.0;

/// The overshoot of the program's samples (before any fracture, limit,
/// interrupt or failed check), %; `None` without a demand range. The
/// demand is in loop units of `kn_per_unit` kN.
pub fn overshoot_pct(samples: &[Sample], events: &[Event], kn_per_unit: f64) -> Option<f64> {
    let end = super::switches::program_end_tick(events);
    let program = samples.iter().take_while(|s| s.tick < end);
    let (mut d_lo, mut d_hi, mut y_lo, mut y_hi) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    for s in program {
        let d = s.demand_v * kn_per_unit;
        d_lo = d_lo.min(d);
        d_hi = d_hi.max(d);
        y_lo = y_lo.min(s.load_kn);
        y_hi = y_hi.max(s.load_kn);
    }
    let range = d_hi - d_lo;
    (range > 0.0).then(|| 100.0 * (y_hi - d_hi).max(d_lo - y_lo).max(0.0) / range)
}

/// `overshoot_pct`, and `flag_overshoot` above [`MAX_OVERSHOOT_PCT`].
pub fn overshoot_results(
    samples: &[Sample],
    events: &[Event],
    kn_per_unit: f64,
) -> Vec<ResultValue> {
    let Some(pct) = overshoot_pct(samples, events, kn_per_unit) else {
        return Vec::new();
    };
    let mut v = vec![ResultValue::of(&res::OVERSHOOT, pct)];
    if pct > MAX_OVERSHOOT_PCT {
        v.push(ResultValue::of(&res::FLAG_OVERSHOOT, 1.0));
    }
    v
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_overshoot_is_a_share_of_the_demand_range() {
        // A +-1 V (+-5 kN) square whose load peaks at 6.5 kN: 1.5 of 10 kN.
        let samples: Vec<Sample> = (0..100)
            .map(|k| {
                let d = if (k / 25) % 2 == 0 { 1.0 } else { -1.0 };
                let y = if k == 3 { 6.5 } else { 5.0 * d };
                Sample {
                    tick: k,
                    demand_v: d,
                    load_kn: y,
                    ..Default::default()
                }
            })
            .collect();
        let pct = overshoot_pct(&samples, &[], 5.0).unwrap();
        assert!((pct - 15.0).abs() < 1e-9, "{pct}");
        assert!(overshoot_results(&samples, &[], 5.0).len() == 1);
        let mut hot = samples.clone();
        hot[60].load_kn = -8.0; // 3 kN under the -5 kN valley: 30 %
        let r = overshoot_results(&hot, &[], 5.0);
        assert_eq!(r[1].name, "flag_overshoot");
    }
}
