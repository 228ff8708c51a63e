//! Discontinuous yielding (ISO 6892-1:2019): the upper and lower yield
//! strengths ReH (3.10.2.1) and ReL (3.10.2.2) and the percentage yield
//! point extension Ae (3.7), from the engineering stress-strain curve up to
//! its maximum.
//!
//! ReH is the first maximum (at least [`MIN_REH_FRACTION`] of the curve's
//! maximum, by [`MAX_REH_STRAIN`] of strain) after which the stress falls by
//! more than [`DROP_FRACTION`] and stays at or below it for
//! [`MIN_YIELD_STRAIN`]; else `flag_no_discontinuous_yield`. ReL is the
//! lowest stress after the initial transient (the fall's first minimum and
//! the recovery to the plateau's median level). Ae ends where the plateau's
//! level meets the regression line of the hardening points between
//! [`HARDENING_FROM`] and [`HARDENING_TO`] above it (Figure 7). Why each
//! bound is where it is: see docs/guide/tensile.md, "How the yield point is
//! found (ReH, ReL, Ae)".

use super::line_fit::fit_line;

/// Lowest ReH as a fraction of the highest stress of the curve.
pub const MIN_REH_FRACTION: f64 = 0.5;
/// Fall below a maximum, as a fraction of it, that is the first decrease in force.
pub const DROP_FRACTION: f64 = 0.005;
/// Strain over which the curve must stay at or below ReH after the fall.
pub const MIN_YIELD_STRAIN: f64 = 0.001;
/// The largest strain at which an upper yield point is looked for.
pub const MAX_REH_STRAIN: f64 = 0.02;
/// Lower end of the work-hardening band above ReL (fraction of ReL).
pub const HARDENING_FROM: f64 = 0.01;
/// Upper end of the work-hardening band above ReL (fraction of ReL).
pub const HARDENING_TO: f64 = 0.04;

/// ReH, ReL and Ae of a curve with a discontinuous yield.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct YieldPointResults {
    /// Upper yield strength ReH, MPa.
    pub reh_mpa: f64,
    /// Lower yield strength ReL, MPa.
    pub rel_mpa: f64,
    /// Percentage yield point extension Ae, %.
    pub ae_pct: f64,
}

/// The yield point of the curve `strain`, `stress` (up to and including
/// its maximum), or `None` without a discontinuous yield (module doc).
pub fn yield_point(strain: &[f64], stress: &[f64]) -> Option<YieldPointResults> {
    let n = stress.len();
    let top = stress.iter().copied().fold(f64::MIN, f64::max);
    // ReH: the first running maximum followed by a fall of DROP_FRACTION.
    let mut best = f64::MIN;
    let mut i_h = None;
    let mut i = 0;
    while i < n {
        if stress[i] > best {
            best = stress[i];
            if strain[i] > MAX_REH_STRAIN {
                break;
            }
            if best >= MIN_REH_FRACTION * top {
                // Does the curve fall by the fraction before passing stress[i]?
                let fall = (i + 1..n)
                    .take_while(|&j| stress[j] <= best)
                    .find(|&j| stress[j] < (1.0 - DROP_FRACTION) * best);
                if let Some(j) = fall {
                    // ... is it passed later (work hardening), and only
                    // after MIN_YIELD_STRAIN (a plateau, not a wobble)?
                    match (j..n).find(|&k| stress[k] > best) {
                        Some(k) if strain[k] - strain[i] >= MIN_YIELD_STRAIN => {
                            i_h = Some(i);
                            break;
                        }
                        Some(_) => {}
                        None => return None,
                    }
                }
            }
        }
        i += 1;
    }
    let i_h = i_h?;
    let reh = stress[i_h];
    // The plateau ends where the curve passes ReH for good; search before.
    let i_end = (i_h + 1..n).find(|&k| stress[k] > reh).unwrap_or(n);
    let yielding = &stress[(i_h + 1).min(i_end)..i_end];
    // The plateau's level: its median stress (dips of a hunting loop and
    // the transient's undershoot do not move it).
    let mut sorted = yielding.to_vec();
    sorted.sort_by(f64::total_cmp);
    let level = sorted.get(sorted.len() / 2).copied().unwrap_or(reh);
    let (i_min, after_transient) =
        initial_transient(stress, i_h, i_end, level, DROP_FRACTION * reh);
    let rel = if after_transient < i_end {
        stress[after_transient..i_end]
            .iter()
            .copied()
            .fold(f64::MAX, f64::min)
    } else {
        stress[i_min]
    };
    // Start of work hardening: the intersection of the level with the
    // hardening line just past the last plateau point.
    let band_lo = (1.0 + HARDENING_FROM) * level;
    let band_hi = (1.0 + HARDENING_TO) * level;
    let i_hard = (i_min..n).find(|&k| stress[k] > band_hi).unwrap_or(n);
    let i_last = (i_min..i_hard.min(i_end))
        .rev()
        .find(|&k| stress[k] <= band_lo)
        .unwrap_or(i_min);
    let after = (i_last + 1).min(n);
    let e_w = match fit_line(
        &strain[after..i_hard.max(after)],
        &stress[after..i_hard.max(after)],
        band_lo,
        band_hi,
    ) {
        Ok(f) if f.points >= 5 && f.slope_mpa > 0.0 => {
            // Inside the plateau (max/min, not clamp: a noisy strain may
            // put its end before ReH's strain, and clamp panics then).
            let (lo, hi) = (strain[i_h], strain[(i_hard.min(n) - 1).max(i_h)]);
            ((level - f.intercept_mpa) / f.slope_mpa).min(hi).max(lo)
        }
        _ => strain[i_last],
    };
    // A yield point has a yield-point extension: a fall that work hardening
    // passes at once is a wobble of a flat curve, not a Lüders plateau.
    let ae = e_w - strain[i_h];
    (ae >= MIN_YIELD_STRAIN).then_some(YieldPointResults {
        reh_mpa: reh,
        rel_mpa: rel,
        ae_pct: 100.0 * ae,
    })
}

/// The initial transient after ReH at `i_h` (module doc): the index of its
/// first local minimum (risen from by more than `rise_mpa`) and the first
/// index after it where the stress is back at `level` (when it never is
/// before `i_end`, where the curve passes ReH: the index after the minimum).
fn initial_transient(
    stress: &[f64],
    i_h: usize,
    i_end: usize,
    level: f64,
    rise_mpa: f64,
) -> (usize, usize) {
    let mut i_min = (i_h + 1).min(i_end.saturating_sub(1)).max(i_h);
    let mut confirmed = None;
    for k in i_h + 1..i_end {
        if stress[k] < stress[i_min] {
            i_min = k;
        } else if stress[k] > stress[i_min] + rise_mpa {
            confirmed = Some(k);
            break;
        }
    }
    let Some(k0) = confirmed else {
        // No rise from the fall before the plateau ends: the minimum is the transient.
        return (i_min, (i_min + 1).min(i_end));
    };
    let back = (k0..i_end).find(|&k| stress[k] >= level);
    (i_min, back.unwrap_or((i_min + 1).min(i_end)))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Elastic to 400 MPa (E 210 GPa), a fall to 375 with an undershoot to
    /// 370, a plateau at 380 +/- 0.5 to 2 % strain, then hardening.
    fn curve() -> (Vec<f64>, Vec<f64>) {
        let e = 210_000.0;
        let (mut x, mut y) = (Vec::new(), Vec::new());
        for i in 0..=100 {
            let s = 400.0 * i as f64 / 100.0;
            x.push(s / e);
            y.push(s);
        }
        let e_h = 400.0 / e;
        for (k, s) in [390.0, 375.0, 370.0, 379.0].iter().enumerate() {
            x.push(e_h + 1e-5 * (k + 1) as f64);
            y.push(*s);
        }
        let e0 = e_h + 5e-5;
        for k in 0..400 {
            let eps = e0 + (0.02 - e0) * k as f64 / 400.0;
            x.push(eps);
            y.push(380.0 + 0.5 * (k as f64 * 1.7).sin());
        }
        for k in 1..=400 {
            let eps = 0.02 + 0.14 * k as f64 / 400.0;
            x.push(eps);
            y.push(380.0 + 160.0 * (1.0 - (1.0 - (eps - 0.02) / 0.14).powi(2)));
        }
        (x, y)
    }

    #[test]
    fn reh_rel_and_ae_of_a_yield_point_curve() {
        let (x, y) = curve();
        let r = yield_point(&x, &y).expect("a yield point");
        assert_eq!(r.reh_mpa, 400.0);
        // The undershoot to 370 is the transient; the plateau's lowest is ~379.5.
        assert!((r.rel_mpa - 379.5).abs() < 0.01, "{r:?}");
        let want = 100.0 * (0.02 - 400.0 / 210_000.0);
        assert!((r.ae_pct - want).abs() < 0.05, "{r:?} want {want}");
    }

    /// A loop that rings as it catches the fall (346, up to 361, down to
    /// 355, then back at the level) rings inside the initial transient; a
    /// dip of a hunting loop later on the plateau (to 370) is ReL.
    #[test]
    fn a_ringing_transient_is_ignored_and_a_later_dip_is_rel() {
        let (mut x, mut y) = curve();
        let e_h = 400.0 / 210_000.0;
        for (k, s) in [380.0, 346.0, 361.0, 355.0, 372.0].iter().enumerate() {
            x[101 + k] = e_h + 1e-5 * (k + 1) as f64;
            y[101 + k] = *s;
        }
        y[300] = 370.0;
        let r = yield_point(&x, &y).expect("a yield point");
        assert_eq!(r.rel_mpa, 370.0, "{r:?}");
        y[300] = 380.0;
        let r = yield_point(&x, &y).expect("a yield point");
        assert!((r.rel_mpa - 379.5).abs() < 0.01, "{r:?}");
    }

    #[test]
    fn a_smooth_curve_has_no_yield_point() {
        let x: Vec<f64> = (0..2000).map(|i| i as f64 * 1e-4).collect();
        let y: Vec<f64> = x
            .iter()
            .map(|e| (210_000.0 * e).min(300.0 + 2000.0 * e))
            .collect();
        assert!(yield_point(&x, &y).is_none());
    }
}
