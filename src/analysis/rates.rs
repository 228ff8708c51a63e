//! The achieved strain rate of each strain- or position-controlled
//! segment, checked against ISO 6892-1:2019 method A (10.3): every range's
//! rate (range 2: 0.00025 /s, range 4: 0.0067 /s, ...) has a tolerance of
//! ±20 % ([`RATE_TOLERANCE`]). A strain segment controls the extensometer's
//! rate e_Le (method A1 closed loop); a position segment the estimated
//! rate over the parallel length e_Lc = v_c / L_c (10.3.1, asked for
//! through a discontinuous yield by 10.3.3). The mean rate and the rate of
//! every window of [`WINDOW_STRAIN`] after the first [`SETTLE_WINDOWS`]
//! must lie within it, else `flag_strain_rate_segN` and
//! `flag_strain_rate_out_of_tolerance`. Why: see docs/guide/tensile.md,
//! "How Rm, Ag, the fracture, the rates and the crosshead strain are read".

use super::line_fit::fit_line;
use crate::procedure::{ControlMode, Program, TestSpec};
use crate::record::{Event, EventKind, ResultValue, Sample};
use crate::results as res;

/// ISO 6892-1:2019 10.3: ±20 % on every strain-rate range of method A1.
pub const RATE_TOLERANCE: f64 = 0.2;
/// Strain at the set rate that one local-rate window spans.
pub const WINDOW_STRAIN: f64 = 0.0025;
/// Windows at a segment's start left out while the loop settles.
pub const SETTLE_WINDOWS: usize = 1;

/// What one strain-controlled segment achieved.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SegmentRate {
    /// 1-based segment number.
    pub segment: usize,
    /// The procedure's rate, 1/s.
    pub set_per_s: f64,
    /// Least-squares rate over the segment (after settling), 1/s.
    pub mean_per_s: f64,
    /// Lowest and highest local rate, 1/s.
    pub min_per_s: f64,
    /// Highest local rate, 1/s.
    pub max_per_s: f64,
}

impl SegmentRate {
    /// True if the mean and every local rate are within the tolerance.
    pub fn within(&self) -> bool {
        let ok = |r: f64| (r / self.set_per_s - 1.0).abs() <= RATE_TOLERANCE;
        ok(self.mean_per_s) && ok(self.min_per_s) && ok(self.max_per_s)
    }
}

/// Slope of strain on time over `s` (at least 3 samples): the
/// extensometer's, or the stroke over `lc_mm` when given.
fn slope(s: &[Sample], lc_mm: Option<f64>) -> Option<f64> {
    let t: Vec<f64> = s.iter().map(|x| x.t_s).collect();
    let e: Vec<f64> = s
        .iter()
        .map(|x| lc_mm.map_or(x.strain, |l| x.stroke_mm / l))
        .collect();
    // fit_line fits its second argument on the first over a band of the
    // second: strain on time with every point in the band.
    fit_line(&t, &e, f64::NEG_INFINITY, f64::INFINITY)
        .ok()
        .map(|f| f.slope_mpa)
}

/// The rate of every strain- or position-controlled segment with a rate of
/// `proc`'s program, from the record's `samples` and `events`, for a bar
/// of length `lc_mm` between the grips.
pub fn segment_rates(
    samples: &[Sample],
    events: &[Event],
    proc: &TestSpec,
    lc_mm: f64,
) -> Vec<SegmentRate> {
    let starts: Vec<u64> = events
        .iter()
        .filter(|e| e.kind == EventKind::Segment)
        .map(|e| e.tick)
        .collect();
    let fracture = events
        .iter()
        .find(|e| e.kind == EventKind::Fracture)
        .map_or(u64::MAX, |e| e.tick);
    let interval = proc.interval_s;
    let mut out = Vec::new();
    let segments: &[_] = match &proc.program {
        Program::Segments(s) => s,
        _ => &[],
    };
    for (i, seg) in segments.iter().enumerate() {
        let (rate, lc) = match seg.mode {
            ControlMode::Strain => (seg.rate_per_s, None),
            ControlMode::Position => (seg.rate_mm_per_s.map(|v| v / lc_mm), Some(lc_mm)),
            ControlMode::Load => (None, None),
        };
        let (Some(&from), Some(rate)) = (starts.get(i), rate) else {
            continue;
        };
        if rate <= 0.0 {
            continue;
        }
        // Stop a few ticks before the fracture is confirmed: the collapse
        // itself is not the loop's doing.
        let to = starts
            .get(i + 1)
            .copied()
            .unwrap_or(u64::MAX)
            .min(fracture.saturating_sub(5));
        let part: Vec<Sample> = samples
            .iter()
            .filter(|s| s.tick >= from && s.tick < to)
            .copied()
            .collect();
        let window = ((WINDOW_STRAIN / rate / interval).ceil() as usize).max(3);
        let chunks: Vec<&[Sample]> = part.chunks_exact(window).skip(SETTLE_WINDOWS).collect();
        if chunks.is_empty() {
            continue;
        }
        let settled = &part[SETTLE_WINDOWS * window..];
        let Some(mean) = slope(settled, lc) else {
            continue;
        };
        let local: Vec<f64> = chunks.iter().filter_map(|c| slope(c, lc)).collect();
        out.push(SegmentRate {
            segment: i + 1,
            set_per_s: rate,
            mean_per_s: mean,
            min_per_s: local.iter().copied().fold(f64::INFINITY, f64::min),
            max_per_s: local.iter().copied().fold(f64::NEG_INFINITY, f64::max),
        });
    }
    out
}

/// The named results of [`segment_rates`] with their flags.
pub fn rate_results(
    samples: &[Sample],
    events: &[Event],
    proc: &TestSpec,
    lc_mm: f64,
) -> Vec<ResultValue> {
    let rates = segment_rates(samples, events, proc, lc_mm);
    let mut v = Vec::new();
    for s in &rates {
        let n = s.segment;
        v.push(res::STRAIN_RATE_SET.of(n, s.set_per_s));
        v.push(res::STRAIN_RATE.of(n, s.mean_per_s));
        v.push(res::STRAIN_RATE_MIN.of(n, s.min_per_s));
        v.push(res::STRAIN_RATE_MAX.of(n, s.max_per_s));
        if !s.within() {
            v.push(res::FLAG_STRAIN_RATE_SEG.of(n, 1.0));
        }
    }
    if rates.iter().any(|s| !s.within()) {
        v.push(ResultValue::of(
            &res::FLAG_STRAIN_RATE_OUT_OF_TOLERANCE,
            1.0,
        ));
    }
    v
}
