//! The specimen check: the bar's stiffness measured in the first cycles (or
//! the first part of a ramp) against the stiffness its definition expects,
//! so that a wrong specimen or a wrong rig is caught before the test loads
//! the bar further (no standard states such a check; ISO 6892-1 10.3 asks
//! for the specimen's identity and dimensions to be checked, not how).
//!
//! The estimator of the stored `stiffness_n_per_mm`, online in running
//! sums; decided at the close of cycle 1, 2 or 3 once the fit has
//! [`MIN_POINTS`] points over a quarter of the elastic window (ramps: at
//! half the window); ramps, segment programs and cyclic tests within the
//! proportional limit only; band `end.stiffness_check_pct`. An extensometer
//! moving fewer than [`MIN_COUNTS`] counts makes no check. Why, with the
//! measurements: docs/guide/verdict.md, "Why the thresholds are where they
//! are".

use crate::frame::ChannelScale;
use crate::specimen::Specimen;

/// Fewest points for the check's fit (as the record analysis's
/// `MIN_STIFFNESS_POINTS`).
pub(super) const MIN_POINTS: f64 = 20.0;
/// Fewest extensometer counts the fit's strain must span: below, its
/// quantisation alone moves the stiffness by more than the band.
pub(super) const MIN_COUNTS: f64 = 10.0;
/// The latest cycle at which a cyclic test is checked.
pub(super) const LAST_CYCLE: u64 = 3;

/// The specimen check of one run.
#[derive(Debug, Clone, Copy)]
pub(super) struct StiffnessCheck {
    /// Band as a fraction; 0: no check.
    band: f64,
    expected_n_per_mm: f64,
    /// Elastic-window bound on |load|, N.
    window_n: f64,
    /// Extensometer rail, as strain.
    strain_rail: f64,
    length_mm: f64,
    /// The smallest strain span the fit accepts ([`MIN_COUNTS`]).
    min_strain_span: f64,
    cyclic: bool,
    /// Ramps: decide once |load| passes this (N) ...
    trigger_n: f64,
    /// ... or |strain| passes this.
    trigger_strain: f64,
    /// Still to decide.
    pending: bool,
    last_demand_abs: f64,
    n: f64,
    sx: f64,
    sy: f64,
    sxx: f64,
    sxy: f64,
    x_min: f64,
    x_max: f64,
    e_min: f64,
    e_max: f64,
    /// The stiffness the check measured, N/mm, once decided.
    pub(super) measured_n_per_mm: Option<f64>,
}

/// A failed check: the measured and expected stiffness, N/mm.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct CheckFailure {
    pub(super) measured_n_per_mm: f64,
    pub(super) expected_n_per_mm: f64,
    pub(super) band_pct: f64,
}

impl CheckFailure {
    /// The reason, in words with values and units.
    pub(super) fn describe(&self, specimen: &str, when: &str) -> String {
        let dev = 100.0 * (self.measured_n_per_mm / self.expected_n_per_mm - 1.0);
        format!(
            "specimen check failed {when}: measured stiffness {:.0} N/mm is {dev:+.1} % from the {:.0} N/mm expected of specimen `{specimen}` (band ±{} %): wrong specimen, wrong rig, a slipping grip or a loop that does not follow?",
            self.measured_n_per_mm, self.expected_n_per_mm, self.band_pct
        )
    }
}

impl StiffnessCheck {
    /// The check of a test on `spec` with a demand whose peak is
    /// `demand_peak_kn`, `cyclic` or not, with a band of `band_pct` percent,
    /// read through the frame's extensometer `ext`.
    pub(super) fn new(
        spec: &Specimen,
        ext: &ChannelScale,
        demand_peak_kn: f64,
        cyclic: bool,
        band_pct: f64,
    ) -> Self {
        let area = spec.area_mm2();
        let window_n =
            crate::analysis::ELASTIC_WINDOW_FRACTION * spec.proportional_limit_mpa * area;
        let prop_limit_kn = spec.proportional_limit_mpa * area / 1e3;
        let expected = spec.stiffness_n_per_mm();
        let applies =
            band_pct > 0.0 && expected > 0.0 && (!cyclic || demand_peak_kn.abs() <= prop_limit_kn);
        let trigger_n = 0.5 * window_n;
        StiffnessCheck {
            band: band_pct / 100.0,
            expected_n_per_mm: expected,
            window_n,
            strain_rail: 0.999 * ext.span_v * ext.per_v / spec.gauge_length_mm,
            length_mm: spec.length_mm,
            min_strain_span: MIN_COUNTS * ext.per_v / ext.counts_per_v / spec.gauge_length_mm,
            cyclic,
            trigger_n,
            trigger_strain: trigger_n / expected / spec.length_mm,
            pending: applies,
            last_demand_abs: 0.0,
            n: 0.0,
            sx: 0.0,
            sy: 0.0,
            sxx: 0.0,
            sxy: 0.0,
            x_min: f64::INFINITY,
            x_max: f64::NEG_INFINITY,
            e_min: f64::INFINITY,
            e_max: f64::NEG_INFINITY,
            measured_n_per_mm: None,
        }
    }

    /// Takes one program tick in load or strain control: demand `r_v`,
    /// measured load and strain.
    #[inline]
    pub(super) fn add(&mut self, r_v: f64, load_kn: f64, strain: f64) {
        if !self.pending {
            return;
        }
        let loading = r_v.abs() >= self.last_demand_abs;
        self.last_demand_abs = r_v.abs();
        let x = load_kn * 1e3;
        if loading && x.abs() <= self.window_n && strain.abs() < self.strain_rail {
            let y = strain * self.length_mm;
            self.n += 1.0;
            self.sx += x;
            self.sy += y;
            self.sxx += x * x;
            self.sxy += x * y;
            self.x_min = self.x_min.min(x);
            self.x_max = self.x_max.max(x);
            self.e_min = self.e_min.min(strain);
            self.e_max = self.e_max.max(strain);
        }
    }

    /// The fitted stiffness so far, N/mm, if the fit can be made.
    fn fitted(&self) -> Option<f64> {
        if self.n < MIN_POINTS
            || self.x_max - self.x_min < 0.25 * self.window_n
            || self.e_max - self.e_min < self.min_strain_span
        {
            return None;
        }
        let den = self.n * self.sxx - self.sx * self.sx;
        let c = (self.n * self.sxy - self.sx * self.sy) / den;
        (den > 0.0 && c > 0.0 && c.is_finite()).then(|| 1.0 / c)
    }

    fn decide(&mut self, k: f64) -> Option<CheckFailure> {
        self.pending = false;
        self.measured_n_per_mm = Some(k);
        ((k / self.expected_n_per_mm - 1.0).abs() > self.band).then_some(CheckFailure {
            measured_n_per_mm: k,
            expected_n_per_mm: self.expected_n_per_mm,
            band_pct: self.band * 100.0,
        })
    }

    /// A cyclic test closed `cycle`: decides if the fit can be made (or
    /// gives up after [`LAST_CYCLE`]).
    pub(super) fn on_cycle(&mut self, cycle: u64) -> Option<CheckFailure> {
        if !self.pending || !self.cyclic {
            return None;
        }
        match self.fitted() {
            Some(k) => self.decide(k),
            None => {
                if cycle >= LAST_CYCLE {
                    self.pending = false;
                }
                None
            }
        }
    }

    /// A ramp at `load_kn` and `strain`: decides once the trigger is passed.
    #[inline]
    pub(super) fn on_ramp_tick(&mut self, load_kn: f64, strain: f64) -> Option<CheckFailure> {
        if !self.pending
            || self.cyclic
            || (load_kn.abs() * 1e3 < self.trigger_n && strain.abs() < self.trigger_strain)
        {
            return None;
        }
        match self.fitted() {
            Some(k) => self.decide(k),
            None => {
                // Past the trigger with no fit: the window is too sparse here.
                self.pending = false;
                None
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::Path;

    fn thesis_ext() -> ChannelScale {
        crate::frame::Scales::thesis().strain
    }

    fn al_d10() -> Specimen {
        crate::specimen::load("al-d10", Path::new("specimens"))
            .unwrap()
            .0
    }

    #[test]
    fn a_bar_of_the_expected_stiffness_passes_and_a_stiffer_one_fails() {
        let s = al_d10();
        let k = s.stiffness_n_per_mm();
        for (factor, fails) in [(1.0, false), (1.1, false), (1.45, true), (0.7, true)] {
            let mut c = StiffnessCheck::new(&s, &thesis_ext(), 4.5, true, 15.0);
            // One cycle of a 4.5 kN square wave, 50 ticks per plateau.
            for i in 0..100 {
                let f_kn = if i < 50 { 4.5 } else { -4.5 };
                let ext_mm = f_kn * 1e3 / (k * factor);
                c.add(f_kn / 5.0, f_kn, ext_mm / s.length_mm);
            }
            let r = c.on_cycle(1);
            assert_eq!(r.is_some(), fails, "factor {factor}: {r:?}");
            if let Some(f) = r {
                assert!((f.measured_n_per_mm / (k * factor) - 1.0).abs() < 1e-9);
            }
        }
    }

    #[test]
    fn no_check_beyond_the_proportional_limit_or_without_extension() {
        let s = al_d10();
        let mut c = StiffnessCheck::new(&s, &thesis_ext(), 11.0, true, 15.0);
        for i in 0..100 {
            c.add(1.0, i as f64 * 0.05, 1e-6);
        }
        assert_eq!(c.on_cycle(1), None);
        let mut c = StiffnessCheck::new(&s, &thesis_ext(), 4.5, true, 15.0);
        for i in 0..100 {
            c.add(1.0, i as f64 * 0.05, 0.0);
        }
        assert_eq!(c.on_cycle(1), None);
        assert_eq!(c.on_cycle(3), None);
        assert!(!c.pending, "gives up after cycle 3");
    }
}
