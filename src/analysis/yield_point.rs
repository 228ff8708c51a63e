//! Discontinuous yielding (ISO 6892-1:2019): the upper and lower yield
//! strengths ReH (3.10.2.1) and ReL (3.10.2.2) and the percentage yield
//! point extension Ae (3.7), from the engineering stress-strain curve up to
//! its maximum.
//!
//! Choices where the standard leaves room, and why:
//! * **The first decrease in force** (ReH is "the maximum value of stress
//!   prior to the first decrease in force"): a sample that is the highest so
//!   far, at least [`MIN_REH_FRACTION`] (50 %) of the curve's maximum (a
//!   start-up wiggle of the controller in the toe is no yield point), after
//!   which the stress falls by more than [`DROP_FRACTION`] (0.5 %) of it
//!   before it is exceeded, and is exceeded later (the curve work-hardens
//!   past it). 0.5 % is above the noise of the 12-bit load channel (one
//!   count of 50 kN / 2048 = 24 N, 0.1 % of a 25 kN force) and below every
//!   drop of a steel with a yield point (ReH - ReL is 3-10 % of ReH). The
//!   curve must then stay at or below that maximum for at least
//!   [`MIN_YIELD_STRAIN`] (0.1 %) of strain: under strain control on a
//!   12-bit extensometer (1.2e-4 strain per count on a 10 mm gauge, 25 MPa
//!   of elastic stress on steel) the elastic line itself wobbles by more
//!   than 0.5 %, but it passes each wobble within a count or two, while a
//!   yield-point extension lasts 1-10 % of strain. A
//!   curve without such a fall has no discontinuous yield: no ReH, ReL or
//!   Ae, and the flag `flag_no_discontinuous_yield`.
//! * **ReL, ignoring the initial transient**: the lowest stress on the
//!   plateau (from ReH to where the curve passes ReH again), after the
//!   fall's own undershoot: the lowest point within [`FALL_STRAIN`] (0.1 %)
//!   of strain after ReH, as the machine catches the fall. When the
//!   plateau holds no sample beyond it, that point itself. A loop that
//!   hunts on the plateau (elastic unloads of a few MPa as it catches the
//!   flowing bar) lowers ReL by the depth of its dips: ReL is the lowest
//!   stress, as ISO 6892-1 defines it.
//! * **Start of uniform work hardening** (Ae, 3.7, and the construction of
//!   its Figure 7): the intersection of a horizontal line at the plateau's
//!   level (its median stress, which the dips of a hunting loop do not
//!   move; ISO draws it through the last local minimum) with the
//!   regression line of the work-hardening curve just past the plateau,
//!   the points after the last plateau point whose stress lies between
//!   [`HARDENING_FROM`] (1 %) and [`HARDENING_TO`] (4 %) above the level.
//!   Ae is the strain there minus the strain at ReH, in percent. With fewer
//!   than 5 points in that band, the last plateau point (stress within 1 %
//!   of the level) is taken instead.

use super::tensile::fit_line;

/// Lowest ReH as a fraction of the highest stress of the curve.
pub const MIN_REH_FRACTION: f64 = 0.5;
/// Fall below a maximum, as a fraction of it, that is the first decrease in force.
pub const DROP_FRACTION: f64 = 0.005;
/// Strain after ReH within which the lowest stress is the fall's initial
/// transient (ISO 6892-1 3.10.2.2 ignores it).
pub const FALL_STRAIN: f64 = 0.001;
/// Strain over which the curve must stay at or below ReH after the fall.
pub const MIN_YIELD_STRAIN: f64 = 0.001;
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
    // The bottom of the fall, the initial transient: the lowest stress
    // within FALL_STRAIN of strain after ReH.
    let fall_end = (i_h + 1..i_end)
        .find(|&k| strain[k] > strain[i_h] + FALL_STRAIN)
        .unwrap_or(i_end);
    let i_min = (i_h + 1..fall_end.max(i_h + 2).min(n))
        .min_by(|&a, &b| stress[a].total_cmp(&stress[b]))
        .unwrap_or(i_h + 1);
    let plateau = &stress[fall_end.max(i_min + 1).min(i_end)..i_end];
    let rel = if plateau.is_empty() {
        stress[i_min]
    } else {
        plateau.iter().copied().fold(f64::MAX, f64::min)
    };
    // Start of work hardening: the plateau's level (the median stress of
    // the plateau: dips of a hunting loop do not move it), the last
    // plateau point, then the intersection of that level with the
    // hardening line just past it.
    let mut level: Vec<f64> = stress[i_min..i_end].to_vec();
    level.sort_by(f64::total_cmp);
    let level = level.get(level.len() / 2).copied().unwrap_or(rel);
    let band_lo = (1.0 + HARDENING_FROM) * level;
    let i_last = (i_min..i_end)
        .rev()
        .find(|&k| stress[k] <= band_lo)
        .unwrap_or(i_min);
    let after = (i_last + 1).min(n);
    let e_w = match fit_line(
        &strain[after..],
        &stress[after..],
        band_lo,
        (1.0 + HARDENING_TO) * level,
    ) {
        Ok(f) if f.points >= 5 && f.slope_mpa > 0.0 => {
            // Inside the plateau (max/min, not clamp: a noisy strain may
            // put its end before ReH's strain, and clamp panics then).
            let (lo, hi) = (strain[i_h], strain[(i_end - 1).max(i_h)]);
            ((level - f.intercept_mpa) / f.slope_mpa).min(hi).max(lo)
        }
        _ => strain[i_last],
    };
    Some(YieldPointResults {
        reh_mpa: reh,
        rel_mpa: rel,
        ae_pct: 100.0 * (e_w - strain[i_h]),
    })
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
