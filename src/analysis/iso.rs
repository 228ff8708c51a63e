//! ISO 6892-1 results beyond E, Rp and the highest stress, from the same
//! engineering stress-strain curve (strain from the extensometer). Clause
//! numbers are those of ISO 6892-1:2019 (terms and definitions, clause 3).
//!
//! Rm = Fm / S0 (3.10) only once the maximum force was passed (3.8): the
//! strain goes [`PASSED_STRAIN`] beyond it with the stress
//! [`PASSED_DROP_FRACTION`] below it, or the curve breaks. Fracture (3.14):
//! a fall by half of Rm within [`FRACTURE_SAMPLES`] samples. A flat
//! maximum (points within [`PLATEAU_FRACTION`] spanning [`PLATEAU_STRAIN`])
//! gives Agt and Ag at its middle (clause 13) with `flag_ag_plateau`, on a
//! stress averaged over ±[`PLATEAU_SMOOTH_STRAIN`] when the top is noisy
//! ([`noisy_top`]). n-value: ISO 10275:2020, clauses 3 and 8. Why, with
//! the measurements: docs/guide/tensile.md, "How Rm, Ag, the fracture, the
//! rates and the crosshead strain are read".

/// Drop below the maximum, as a fraction of it, that shows it was passed.
pub const PASSED_DROP_FRACTION: f64 = 0.005;
/// Strain beyond the strain at the maximum that the curve must reach with
/// the lower stress: 0.2 %, well above the noise of a 12-bit extensometer
/// (a few counts of about 1e-4 strain each on a 22 mm gauge), so that the
/// first samples of an unload, whose strain is still within noise of the
/// maximum's, do not count as necking.
pub const PASSED_STRAIN: f64 = 0.002;
/// Samples within which a fall by half of Rm is a fracture.
pub const FRACTURE_SAMPLES: usize = 3;
/// Band below the maximum, as a fraction of it, that makes the plateau.
pub const PLATEAU_FRACTION: f64 = 0.001;
/// Strain span of the band beyond which the maximum is flat.
pub const PLATEAU_STRAIN: f64 = 0.01;
/// Half-width in strain of the average the plateau's band is drawn on.
pub const PLATEAU_SMOOTH_STRAIN: f64 = 0.005;
/// Band below the maximum, as a fraction of it, whose samples tell its noise.
pub const NOISE_SPAN_FRACTION: f64 = 0.02;
/// Default lower end of the n-value range, total strain.
pub const N_VALUE_FROM_STRAIN: f64 = 0.02;

/// What the curve says beyond E, Rp and the highest stress.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct IsoResults {
    /// True if the test passed its maximum force (see the module doc).
    pub rm_reached: bool,
    /// Index of the fracture point, if the curve ends in one.
    pub fracture: Option<usize>,
    /// Agt (3.6.4): percentage total extension at maximum force, %.
    pub agt_pct: Option<f64>,
    /// Ag (3.6.5): percentage plastic extension at maximum force, %
    /// (Agt minus Rm / E, the elastic part).
    pub ag_pct: Option<f64>,
    /// True if the maximum is a plateau (module doc).
    pub plateau: bool,
    /// Index of the last sample Agt and Ag were taken from: the
    /// maximum's, or the plateau's last point.
    pub agt_last_index: Option<usize>,
    /// At (3.6.6): percentage total extension at fracture, %.
    pub at_pct: Option<f64>,
    /// A (3.4.2) from the extensometer: the extension at fracture with
    /// the elastic part (stress at fracture / E) removed, %.
    pub a_pct: Option<f64>,
    /// Rt0.5 (3.12): stress at a total extension of 0.5 %, MPa.
    pub rt05_mpa: Option<f64>,
    /// n-value (ISO 10275) with the total-strain range it was fitted over.
    pub n_value: Option<(f64, f64, f64)>,
}

/// Stress at total strain `at` on the loading curve (first crossing),
/// interpolated linearly.
fn stress_at_strain(strain: &[f64], stress: &[f64], at: f64) -> Option<f64> {
    (1..strain.len()).find_map(|i| {
        let (e0, e1) = (strain[i - 1], strain[i]);
        (e0 < at && e1 >= at).then(|| {
            let f = (at - e0) / (e1 - e0);
            stress[i - 1] + f * (stress[i] - stress[i - 1])
        })
    })
}

/// The fracture point after `i_rm` (module doc): the point before the
/// first sample that lies more than half of Rm below one of the
/// [`FRACTURE_SAMPLES`] samples before it.
fn fracture_point(stress: &[f64], i_rm: usize, rm: f64) -> Option<usize> {
    (i_rm + 1..stress.len())
        .find(|&j| {
            let from = j.saturating_sub(FRACTURE_SAMPLES).max(i_rm);
            stress[from..j].iter().any(|&s| s - stress[j] > 0.5 * rm)
        })
        .map(|j| j - 1)
}

/// The ISO results of the curve whose maximum `rm` is at `i_rm`, with the
/// modulus `e_mpa` the offset line used.
pub fn iso_results(strain: &[f64], stress: &[f64], i_rm: usize, rm: f64, e_mpa: f64) -> IsoResults {
    let mut r = IsoResults {
        fracture: fracture_point(stress, i_rm, rm),
        ..IsoResults::default()
    };
    let necked = (i_rm..strain.len()).any(|i| {
        strain[i] >= strain[i_rm] + PASSED_STRAIN && stress[i] <= (1.0 - PASSED_DROP_FRACTION) * rm
    });
    r.rm_reached = necked || r.fracture.is_some();
    r.rt05_mpa = stress_at_strain(&strain[..=i_rm], &stress[..=i_rm], 0.005);
    if !r.rm_reached {
        return r;
    }
    let end = r.fracture.map_or(strain.len(), |f| f + 1);
    let strain_at_fm = match plateau(&strain[..end], &stress[..end]) {
        Some((lo, hi, last)) => {
            r.plateau = true;
            r.agt_last_index = Some(last);
            0.5 * (lo + hi)
        }
        None => {
            r.agt_last_index = Some(i_rm);
            strain[i_rm]
        }
    };
    r.agt_pct = Some(100.0 * strain_at_fm);
    r.ag_pct = Some(100.0 * (strain_at_fm - rm / e_mpa));
    if let Some(f) = r.fracture {
        r.at_pct = Some(100.0 * strain[f]);
        r.a_pct = Some(100.0 * (strain[f] - stress[f] / e_mpa));
    }
    let from = N_VALUE_FROM_STRAIN;
    r.n_value = n_value(
        &strain[..=i_rm],
        &stress[..=i_rm],
        e_mpa,
        from,
        strain_at_fm,
    )
    .map(|n| (n, from, strain_at_fm));
    r
}

/// The plateau of the maximum (module doc): the lowest and highest strain
/// of the points whose stress (averaged when [`noisy_top`]) is within the
/// band of the highest, and the last such point; `None` when they span
/// [`PLATEAU_STRAIN`] or less. The average of a point is over the points
/// whose running maximum strain lies within ±[`PLATEAU_SMOOTH_STRAIN`] of
/// its own (a monotonic stand-in for the noisy strain, so the window is
/// one run of samples, found by two pointers).
fn plateau(strain: &[f64], stress: &[f64]) -> Option<(f64, f64, usize)> {
    let h = if noisy_top(stress) {
        PLATEAU_SMOOTH_STRAIN
    } else {
        0.0
    };
    let mut run = Vec::with_capacity(strain.len());
    let mut top = f64::NEG_INFINITY;
    for &e in strain {
        top = top.max(e);
        run.push(top);
    }
    let mut sum = vec![0.0];
    for &s in stress {
        sum.push(sum[sum.len() - 1] + s);
    }
    let (mut a, mut b) = (0, 0);
    let avg: Vec<f64> = (0..strain.len())
        .map(|i| {
            if h == 0.0 {
                return stress[i];
            }
            while run[a] < run[i] - h {
                a += 1;
            }
            while b < strain.len() && run[b] <= run[i] + h {
                b += 1;
            }
            (sum[b] - sum[a]) / (b - a) as f64
        })
        .collect();
    let band = (1.0 - PLATEAU_FRACTION) * avg.iter().copied().fold(f64::MIN, f64::max);
    let (mut lo, mut hi, mut last) = (f64::INFINITY, f64::NEG_INFINITY, 0);
    for (i, _) in avg.iter().enumerate().filter(|(_, v)| **v >= band) {
        lo = lo.min(strain[i]);
        hi = hi.max(strain[i]);
        last = i;
    }
    (hi - lo > PLATEAU_STRAIN).then_some((lo, hi, last))
}

/// True when the samples near the maximum (within [`NOISE_SPAN_FRACTION`]
/// of it) scatter by more than a quarter of the plateau's band: their
/// noise from the mean absolute successive difference, sd = mean |d|
/// sqrt(pi) / 2 for white Gaussian noise, with the largest tenth of the
/// differences left out (a kink where the curve meets its plateau, a
/// spike) and at least 10 of them. Not a median: where the converter's
/// counts change in fewer than half of the samples it would read 0.
fn noisy_top(stress: &[f64]) -> bool {
    let top = stress.iter().copied().fold(f64::MIN, f64::max);
    let near = |s: f64| s >= (1.0 - NOISE_SPAN_FRACTION) * top;
    let mut d: Vec<f64> = stress
        .windows(2)
        .filter(|w| near(w[0]) && near(w[1]))
        .map(|w| (w[1] - w[0]).abs())
        .collect();
    if d.len() < 10 {
        return false;
    }
    d.sort_by(f64::total_cmp);
    let kept = &d[..d.len() - d.len() / 10];
    let sd = kept.iter().sum::<f64>() / kept.len() as f64 * std::f64::consts::PI.sqrt() / 2.0;
    4.0 * sd > PLATEAU_FRACTION * top
}

/// Percentage reduction of area Z (3.11): 100 (S0 - Su) / S0, with Su the
/// minimum cross-section after fracture, measured by the technician.
pub fn reduction_of_area_pct(s0_mm2: f64, su_mm2: f64) -> f64 {
    100.0 * (s0_mm2 - su_mm2) / s0_mm2
}

/// ISO 10275 n-value: least-squares slope of ln(true stress) on ln(true
/// plastic strain) over the points with total strain in [`from`, `to`];
/// true stress = R (1 + e), true plastic strain = ln(1 + e) - true stress / E.
/// `None` with fewer than 5 points or a non-positive plastic strain.
pub fn n_value(strain: &[f64], stress: &[f64], e_mpa: f64, from: f64, to: f64) -> Option<f64> {
    let mut pts = Vec::new();
    for (&e, &s) in strain.iter().zip(stress) {
        if e < from || e > to || s <= 0.0 {
            continue;
        }
        let sigma_true = s * (1.0 + e);
        let eps_p = (1.0 + e).ln() - sigma_true / e_mpa;
        if eps_p <= 0.0 {
            return None;
        }
        pts.push((eps_p.ln(), sigma_true.ln()));
    }
    if pts.len() < 5 {
        return None;
    }
    let n = pts.len() as f64;
    let (mx, my) = pts
        .iter()
        .fold((0.0, 0.0), |(a, b), p| (a + p.0 / n, b + p.1 / n));
    let (sxx, sxy) = pts.iter().fold((0.0, 0.0), |(a, b), p| {
        (a + (p.0 - mx).powi(2), b + (p.0 - mx) * (p.1 - my))
    });
    (sxx > 0.0).then(|| sxy / sxx)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Elastic to 300 MPa (E 200 GPa), Hollomon hardening sigma_true =
    /// K eps_p^n (n = 0.2) to the maximum at eps = 0.15, a 20 % fall, then
    /// fracture.
    fn curve(fracture: bool) -> (Vec<f64>, Vec<f64>, usize) {
        let e_mpa = 200_000.0;
        let (mut x, mut y) = (Vec::new(), Vec::new());
        for i in 0..=200 {
            let e = 0.0015 * i as f64 / 200.0;
            x.push(e);
            y.push(e_mpa * e);
        }
        let mut i_rm = 0;
        let mut prev = 0.0;
        for i in 1..=3000 {
            let e = 0.0015 + 0.2 * i as f64 / 3000.0;
            let s = if e <= 0.15 {
                // Voce-like rise, concave, reaching its top at 0.15.
                300.0 + 200.0 * (1.0 - ((e - 0.0015) / 0.1485 - 1.0).powi(2))
            } else {
                500.0 * (1.0 - 2.0 * (e - 0.15))
            };
            if s > prev {
                i_rm = x.len();
            }
            prev = s;
            x.push(e);
            y.push(s);
        }
        if fracture {
            x.push(0.2015);
            y.push(2.0);
        }
        (x, y, i_rm)
    }

    #[test]
    fn agt_ag_a_and_at_of_a_curve_to_fracture() {
        let (x, y, i_rm) = curve(true);
        let rm = y[i_rm];
        let r = iso_results(&x, &y, i_rm, rm, 200_000.0);
        assert!(r.rm_reached && !r.plateau);
        assert!((r.agt_pct.unwrap() - 15.0).abs() < 0.01, "{r:?}");
        assert!((r.ag_pct.unwrap() - (15.0 - 100.0 * 500.0 / 200_000.0)).abs() < 0.01);
        let f = r.fracture.unwrap();
        assert_eq!(f, x.len() - 2);
        assert!((r.at_pct.unwrap() - 20.15).abs() < 1e-9);
        let want_a = 100.0 * (x[f] - y[f] / 200_000.0);
        assert!((r.a_pct.unwrap() - want_a).abs() < 1e-9);
        // Rt0.5 on the rising part.
        let want = 300.0 + 200.0 * (1.0 - ((0.005 - 0.0015) / 0.1485 - 1.0_f64).powi(2));
        assert!((r.rt05_mpa.unwrap() - want).abs() < 0.1);
    }

    #[test]
    fn a_test_stopped_before_the_maximum_has_no_rm() {
        let (x, y, _) = curve(false);
        // Stop at 1 % strain and unload elastically.
        let k = x.iter().position(|&e| e > 0.01).unwrap();
        let (mut x, mut y) = (x[..k].to_vec(), y[..k].to_vec());
        let (e_top, s_top) = (x[k - 1], y[k - 1]);
        for i in 1..=100 {
            let s = s_top * (1.0 - i as f64 / 100.0);
            x.push(e_top - (s_top - s) / 200_000.0);
            y.push(s);
        }
        let r = iso_results(&x, &y, k - 1, s_top, 200_000.0);
        assert!(
            !r.rm_reached && r.agt_pct.is_none() && r.fracture.is_none(),
            "{r:?}"
        );
    }

    #[test]
    fn a_flat_maximum_is_flagged_and_taken_at_its_middle() {
        let mut x: Vec<f64> = (0..=100).map(|i| 0.002 * i as f64 / 100.0).collect();
        let mut y: Vec<f64> = x.iter().map(|e| 200_000.0 * e).collect();
        for i in 1..=200 {
            x.push(0.002 + 0.05 * i as f64 / 200.0);
            y.push(400.0);
        }
        x.push(0.0521);
        y.push(0.0);
        let r = iso_results(&x, &y, 100, 400.0, 200_000.0);
        assert!(r.plateau && r.rm_reached);
        assert!((r.agt_pct.unwrap() - 2.7).abs() < 1e-9, "{r:?}");
        assert_eq!(r.agt_last_index, Some(300));
    }

    /// A saturating curve (Armstrong-Frederick, 130 to 210 MPa) to fracture
    /// at 12 %, read through a 12-bit load channel on a 7 mm bar (0.63 MPa
    /// a count) with 0.2 MPa of noise, and one sample two counts high at
    /// 5 %: the plateau is the noise-free curve's within 0.5 % of strain.
    /// On the raw samples the band (0.21 MPa) held that sample alone: no
    /// plateau, and Agt at 5 %.
    #[test]
    fn a_noisy_plateau_is_the_curves_not_its_highest_samples() {
        let count = 0.634;
        let mut state = 12345u64;
        let mut uniform = || {
            state ^= state >> 12;
            state ^= state << 25;
            state ^= state >> 27;
            (state.wrapping_mul(0x2545_f491_4f6c_dd1d) >> 11) as f64 / (1u64 << 53) as f64
        };
        let curve = |noisy: bool, uniform: &mut dyn FnMut() -> f64| {
            let (mut x, mut y) = (Vec::new(), Vec::new());
            for i in 0..=1200 {
                let e = 1e-4 * i as f64;
                let law = 130.0 + 80.0 * (1.0 - (-300.0 * (e - 0.0018).max(0.0)).exp());
                let mut s = (72_000.0 * e).min(law);
                if noisy {
                    // A sum of four uniforms: roughly Gaussian, sd 0.2 MPa.
                    s += 0.35 * ((0..4).map(|_| uniform()).sum::<f64>() - 2.0);
                    s = (s / count).round() * count;
                    if i == 500 {
                        s = (210.0 / count).floor() * count + 2.0 * count;
                    }
                }
                x.push(e);
                y.push(s);
            }
            x.push(0.1201);
            y.push(0.0);
            let i_rm = (0..y.len()).fold(0, |b, i| if y[i] > y[b] { i } else { b });
            iso_results(&x, &y, i_rm, y[i_rm], 72_000.0)
        };
        let exact = curve(false, &mut uniform);
        let noisy = curve(true, &mut uniform);
        assert!(exact.plateau && noisy.plateau, "{noisy:?}");
        let (a, b) = (exact.agt_pct.unwrap(), noisy.agt_pct.unwrap());
        assert!((a - 7.1).abs() < 0.2, "{exact:?}");
        assert!((b - a).abs() < 0.5, "{b} vs {a}");
    }

    #[test]
    fn n_value_of_a_hollomon_curve() {
        // True stress K eps_p^0.2 written as engineering values.
        let (k, n, e_mpa) = (800.0, 0.2, 200_000.0);
        let (mut x, mut y) = (Vec::new(), Vec::new());
        for i in 1..=400 {
            let eps_p: f64 = 0.001 + 0.2 * i as f64 / 400.0;
            let s_true = k * eps_p.powf(n);
            let eps_true = eps_p + s_true / e_mpa;
            let e = eps_true.exp() - 1.0;
            x.push(e);
            y.push(s_true / (1.0 + e));
        }
        let got = n_value(&x, &y, e_mpa, 0.02, 0.2).unwrap();
        assert!((got - n).abs() < 1e-6, "{got}");
    }
}
