//! The stable cycle of a cyclic test and the ends measured from it: the
//! first cycle at which the load amplitude and/or the cycle stiffness have
//! stayed within `end.stable_band_pct` of their mean over the last
//! `end.stable_window_cycles` cycles, and the failure ends on a percentage
//! drop from those stable values (`end.load_amplitude_drop_pct`,
//! `end.stiffness_drop_pct`).
//!
//! The window is a ring preallocated at the start of the test, so closing a
//! cycle allocates nothing.

use crate::procedure::{EndCriteria, StableOn};
use crate::record::CycleRow;

/// The values of the stable cycle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct StableValues {
    /// The last cycle of the first steady window.
    pub(super) cycle: u64,
    /// The window's mean load amplitude, kN.
    pub(super) load_amplitude_kn: f64,
    /// The window's mean cycle stiffness, N/mm (NaN if not measured).
    pub(super) stiffness_n_per_mm: f64,
}

/// Finds the stable cycle and, after it, the drops from it.
#[derive(Debug)]
pub(super) struct StableCycle {
    band: f64,
    on: StableOn,
    /// (load amplitude kN, stiffness N/mm) of the last cycles, a ring.
    window: Vec<(f64, f64)>,
    len: usize,
    next: usize,
    pub(super) found: Option<StableValues>,
    amplitude_drop_pct: Option<f64>,
    stiffness_drop_pct: Option<f64>,
}

/// The mean of `xs` and whether every one lies within `band` (a fraction)
/// of it; a non-finite value is never steady.
fn steady(xs: impl Iterator<Item = f64> + Clone, n: usize, band: f64) -> (f64, bool) {
    let mean = xs.clone().sum::<f64>() / n as f64;
    let ok = mean.is_finite() && mean > 0.0 && xs.clone().all(|x| (x - mean).abs() <= band * mean);
    (mean, ok)
}

impl StableCycle {
    /// For the end criteria `e` of a cyclic test.
    pub(super) fn new(e: &EndCriteria) -> StableCycle {
        let n = e.stable_window_cycles.max(2) as usize;
        StableCycle {
            band: e.stable_band_pct / 100.0,
            on: e.stable_on,
            window: vec![(0.0, 0.0); n],
            len: 0,
            next: 0,
            found: None,
            amplitude_drop_pct: e.load_amplitude_drop_pct,
            stiffness_drop_pct: e.stiffness_drop_pct,
        }
    }

    /// A cycle closed: adds it to the window. Returns the stable values the
    /// first time the window is steady.
    pub(super) fn on_cycle(&mut self, row: &CycleRow) -> Option<StableValues> {
        if self.found.is_some() {
            return None;
        }
        let amp = 0.5 * (row.peak_kn - row.valley_kn);
        let n = self.window.len();
        self.window[self.next] = (amp, row.stiffness_n_per_mm);
        self.next = (self.next + 1) % n;
        self.len = (self.len + 1).min(n);
        if self.len < n {
            return None;
        }
        let (a_mean, a_ok) = steady(self.window.iter().map(|w| w.0), n, self.band);
        let (k_mean, k_ok) = steady(self.window.iter().map(|w| w.1), n, self.band);
        let ok = match self.on {
            StableOn::LoadAmplitude => a_ok,
            StableOn::Stiffness => k_ok,
            StableOn::Both => a_ok && k_ok,
        };
        if !ok {
            return None;
        }
        let v = StableValues {
            cycle: row.cycle,
            load_amplitude_kn: a_mean,
            stiffness_n_per_mm: if k_mean.is_finite() { k_mean } else { f64::NAN },
        };
        self.found = Some(v);
        Some(v)
    }

    /// The failure end of the cycle `row` (after the stable cycle): its
    /// load amplitude or stiffness has fallen more than the stated
    /// percentage below the stable value. Returns the description.
    pub(super) fn drop_end(&self, row: &CycleRow) -> Option<String> {
        let s = self.found?;
        if row.cycle <= s.cycle {
            return None;
        }
        let amp = 0.5 * (row.peak_kn - row.valley_kn);
        if let Some(p) = self.amplitude_drop_pct
            && amp < (1.0 - p / 100.0) * s.load_amplitude_kn
        {
            return Some(format!(
                "failure: cycle {} load amplitude {:.3} kN is {:.1} % below the stable cycle's {:.3} kN (cycle {}; criterion {p} %)",
                row.cycle,
                amp,
                (1.0 - amp / s.load_amplitude_kn) * 100.0,
                s.load_amplitude_kn,
                s.cycle
            ));
        }
        let k = row.stiffness_n_per_mm;
        if let Some(p) = self.stiffness_drop_pct
            && s.stiffness_n_per_mm > 0.0
            && k < (1.0 - p / 100.0) * s.stiffness_n_per_mm
        {
            return Some(format!(
                "failure: cycle {} stiffness {:.0} N/mm is {:.1} % below the stable cycle's {:.0} N/mm (cycle {}; criterion {p} %)",
                row.cycle,
                k,
                (1.0 - k / s.stiffness_n_per_mm) * 100.0,
                s.stiffness_n_per_mm,
                s.cycle
            ));
        }
        None
    }

    /// The event text of the stable cycle `v`.
    pub(super) fn describe(&self, v: &StableValues, e: &EndCriteria) -> String {
        format!(
            "stable cycle {}: {} within {} % over {} cycles (load amplitude {:.3} kN, stiffness {:.0} N/mm)",
            v.cycle,
            self.on.as_str(),
            e.stable_band_pct,
            e.stable_window_cycles,
            v.load_amplitude_kn,
            v.stiffness_n_per_mm
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(cycle: u64, amp: f64, k: f64) -> CycleRow {
        CycleRow {
            cycle,
            peak_kn: 5.0 + amp,
            valley_kn: 5.0 - amp,
            stiffness_n_per_mm: k,
            ..CycleRow::default()
        }
    }

    fn criteria() -> EndCriteria {
        EndCriteria {
            stable_band_pct: 2.0,
            stable_window_cycles: 5,
            load_amplitude_drop_pct: Some(10.0),
            stiffness_drop_pct: Some(20.0),
            ..EndCriteria::default()
        }
    }

    #[test]
    fn a_ramp_is_not_stable_and_a_steady_window_is() {
        let e = criteria();
        let mut s = StableCycle::new(&e);
        // Amplitude ramps 2, 2.5, ..., then holds at 4 +- 0.5 %.
        let amps = [2.0, 2.5, 3.0, 3.5, 4.0, 4.02, 3.98, 4.0, 4.01, 4.0];
        let mut found = None;
        for (i, a) in amps.iter().enumerate() {
            if let Some(v) = s.on_cycle(&row(i as u64 + 1, *a, 47_000.0)) {
                found = Some(v);
                break;
            }
        }
        let v = found.expect("stable");
        // Window 5..=9 (4.0 .. 4.01): cycle 9, the first steady window.
        assert_eq!(v.cycle, 9);
        assert!((v.load_amplitude_kn - 4.002).abs() < 1e-9);
        assert_eq!(v.stiffness_n_per_mm, 47_000.0);
        // 3.7 kN is 7.5 % down: no end; 3.5 kN is 12.5 % down: the end.
        assert!(s.drop_end(&row(10, 3.7, 47_000.0)).is_none());
        let m = s.drop_end(&row(11, 3.5, 47_000.0)).unwrap();
        assert!(
            m.contains("load amplitude 3.500 kN") && m.contains("cycle 9"),
            "{m}"
        );
        // Stiffness 21 % down ends, 19 % does not.
        assert!(s.drop_end(&row(12, 4.0, 0.81 * 47_000.0)).is_none());
        assert!(s.drop_end(&row(12, 4.0, 0.79 * 47_000.0)).is_some());
    }

    #[test]
    fn stiffness_only_ignores_the_amplitude_and_nan_is_never_steady() {
        let e = EndCriteria {
            stable_on: StableOn::Stiffness,
            ..criteria()
        };
        let mut s = StableCycle::new(&e);
        for c in 1..=4 {
            assert!(s.on_cycle(&row(c, c as f64, 47_000.0)).is_none());
        }
        assert_eq!(s.on_cycle(&row(5, 5.0, 47_000.0)).unwrap().cycle, 5);
        let mut s = StableCycle::new(&e);
        for c in 1..=20 {
            assert!(s.on_cycle(&row(c, 4.0, f64::NAN)).is_none());
        }
        assert!(
            s.drop_end(&row(21, 0.1, 1.0)).is_none(),
            "no stable cycle, no drop end"
        );
    }
}
