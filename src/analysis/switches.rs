//! What the load did after each programmed control-mode switch, and
//! whether a loading program unloaded the bar when it should not have.
//!
//! Switch excursion: over the first [`SWITCH_WINDOW_S`] after a switch
//! (cut at the next segment or the program's end), how far the load went
//! back against the new demand's direction (either way when it holds). It
//! voids a test past [`switch_bound_kn`] (2 % of the load at the switch, at
//! least [`SWITCH_BOUND_MIN_KN`]) for a switch into load or strain control.
//! Unplanned reversal (segment and ramp programs): the largest fall of the
//! strain below its running maximum in a rising segment, bounded by
//! [`REVERSAL_STRAIN`]. Why these bounds: see docs/guide/verdict.md, "Why
//! the thresholds are where they are".

use crate::record::{Event, EventKind, ResultValue, Sample};
use crate::results as res;

/// The window after a switch, s.
pub const SWITCH_WINDOW_S: f64 = 1.0;
/// The bound on the excursion, as a fraction of the load at the switch.
pub const SWITCH_BOUND_FRACTION: f64 = 0.02;
/// The smallest bound, kN: ten counts of the 12-bit ±50 kN load channel.
pub const SWITCH_BOUND_MIN_KN: f64 = 0.25;
/// The largest fall of the strain in a loading segment, m/m.
pub const REVERSAL_STRAIN: f64 = 0.001;

/// The load after one programmed mode switch.
#[derive(Debug, Clone, PartialEq)]
pub struct SwitchExcursion {
    /// The tick of the switch.
    pub tick: u64,
    /// Its time, s.
    pub t_s: f64,
    /// The event's text (`load -> strain control ...`).
    pub detail: String,
    /// The load at the switch, kN.
    pub load_kn: f64,
    /// The excursion, kN (see the module doc).
    pub excursion_kn: f64,
    /// Its bound, kN.
    pub bound_kn: f64,
}

impl SwitchExcursion {
    /// Whether the switch hands over to load or strain control (the
    /// test's own controller), not to the position loop.
    pub fn into_test_loop(&self) -> bool {
        self.detail.ends_with("-> load control") || self.detail.ends_with("-> strain control")
    }
}

/// The bound on the excursion of a switch at `load_kn`.
pub fn switch_bound_kn(load_kn: f64) -> f64 {
    (SWITCH_BOUND_FRACTION * load_kn.abs()).max(SWITCH_BOUND_MIN_KN)
}

/// The tick at which the program ended other than by running out: the
/// first fracture, limit, interrupt, failed check or action (an unload
/// after a failure); `u64::MAX` if none. Shared with `super::overshoot`.
pub(super) fn program_end_tick(events: &[Event]) -> u64 {
    events
        .iter()
        .filter(|e| {
            matches!(
                e.kind,
                EventKind::Fracture
                    | EventKind::Limit
                    | EventKind::Interrupt
                    | EventKind::Check
                    | EventKind::Action
            )
        })
        .map(|e| e.tick)
        .min()
        .unwrap_or(u64::MAX)
}

/// The ticks at which segments start, in order.
fn segment_ticks(events: &[Event]) -> Vec<u64> {
    let mut t: Vec<u64> = events
        .iter()
        .filter(|e| e.kind == EventKind::Segment)
        .map(|e| e.tick)
        .collect();
    t.sort_unstable();
    t
}

/// The first sample at or after `tick` (samples are in tick order).
fn index_of(samples: &[Sample], tick: u64) -> usize {
    samples.partition_point(|s| s.tick < tick)
}

/// +1 if the demand rises over `w`, -1 if it falls, 0 if it holds.
fn direction(w: &[Sample]) -> f64 {
    match (w.first(), w.last()) {
        (Some(a), Some(b)) if (b.demand_v - a.demand_v).abs() > 1e-9 => {
            (b.demand_v - a.demand_v).signum()
        }
        _ => 0.0,
    }
}

/// Every programmed switch of a per-tick record.
pub fn switch_excursions(samples: &[Sample], events: &[Event]) -> Vec<SwitchExcursion> {
    let end = program_end_tick(events);
    let segments = segment_ticks(events);
    let mut out = Vec::new();
    for e in events
        .iter()
        .filter(|e| e.kind == EventKind::Mode && e.tick < end && segments.contains(&e.tick))
    {
        let next = segments
            .iter()
            .copied()
            .find(|&t| t > e.tick)
            .unwrap_or(u64::MAX);
        let a = index_of(samples, e.tick);
        let Some(first) = samples.get(a) else {
            continue;
        };
        let w: Vec<Sample> = samples[a..]
            .iter()
            .take_while(|s| s.tick < end.min(next) && s.t_s <= first.t_s + SWITCH_WINDOW_S + 1e-9)
            .copied()
            .collect();
        let d = direction(&w);
        let f0 = first.load_kn;
        let excursion_kn = w
            .iter()
            .map(|s| {
                if d == 0.0 {
                    (s.load_kn - f0).abs()
                } else {
                    d * (f0 - s.load_kn)
                }
            })
            .fold(0.0, f64::max);
        out.push(SwitchExcursion {
            tick: e.tick,
            t_s: e.t_s,
            detail: e.detail.split(" (").next().unwrap_or("").to_string(),
            load_kn: f0,
            excursion_kn,
            bound_kn: switch_bound_kn(f0),
        });
    }
    out
}

/// The largest unplanned fall of the strain (see the module doc), m/m.
pub fn max_strain_reversal(samples: &[Sample], events: &[Event]) -> f64 {
    let end = program_end_tick(events);
    let mut bounds: Vec<usize> = segment_ticks(events)
        .into_iter()
        .map(|t| index_of(samples, t))
        .collect();
    bounds.insert(0, 0);
    bounds.push(index_of(samples, end));
    bounds.dedup();
    let mut worst: f64 = 0.0;
    for pair in bounds.windows(2) {
        let seg = &samples[pair[0]..pair[1].max(pair[0])];
        if direction(seg) <= 0.0 {
            continue;
        }
        let top = seg.iter().enumerate().fold(0, |best, (i, s)| {
            if s.demand_v > seg[best].demand_v {
                i
            } else {
                best
            }
        });
        let mut high = f64::NEG_INFINITY;
        for s in &seg[..=top] {
            high = high.max(s.strain);
            worst = worst.max(high - s.strain);
        }
    }
    worst
}

/// The results: `mode_switches`, `mode_switch_max_excursion_kn` and its
/// bound at that switch, `flag_mode_switch_excursion` above it;
/// `max_strain_reversal` and `flag_unplanned_reversal` for programs that
/// load monotonically (`monotonic`: ramps and segment programs).
pub fn switch_results(samples: &[Sample], events: &[Event], monotonic: bool) -> Vec<ResultValue> {
    let mut v = Vec::new();
    if samples.is_empty() {
        return v;
    }
    let sw = switch_excursions(samples, events);
    if !sw.is_empty() {
        v.push(ResultValue::of(&res::MODE_SWITCHES, sw.len() as f64));
    }
    let ratio = |s: &&SwitchExcursion| s.excursion_kn / s.bound_kn;
    // Only a switch into the loop under test (load or strain control)
    // voids the test: a hold in position runs the fixed position P+I,
    // whose holds on a flowing bar move the load by 0.2-1.3 kN
    // (tensile-modes, measured) whichever controller is under test; those
    // are reported, not judged.
    if let Some(worst) = sw
        .iter()
        .filter(|s| s.into_test_loop())
        .max_by(|a, b| ratio(a).total_cmp(&ratio(b)))
    {
        v.push(ResultValue::of(
            &res::MODE_SWITCH_MAX_EXCURSION,
            worst.excursion_kn,
        ));
        v.push(ResultValue::of(
            &res::MODE_SWITCH_EXCURSION_BOUND,
            worst.bound_kn,
        ));
        if worst.excursion_kn > worst.bound_kn {
            v.push(ResultValue::of(&res::FLAG_MODE_SWITCH_EXCURSION, 1.0));
        }
    }
    if let Some(hold) = sw
        .iter()
        .filter(|s| !s.into_test_loop())
        .map(|s| s.excursion_kn)
        .reduce(f64::max)
    {
        v.push(ResultValue::of(
            &res::MODE_SWITCH_POSITION_MAX_EXCURSION,
            hold,
        ));
    }
    if monotonic {
        let r = max_strain_reversal(samples, events);
        v.push(ResultValue::of(&res::MAX_STRAIN_REVERSAL, r));
        if r > REVERSAL_STRAIN {
            v.push(ResultValue::of(&res::FLAG_UNPLANNED_REVERSAL, 1.0));
        }
    }
    v
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample(tick: u64, demand_v: f64, load_kn: f64, strain: f64) -> Sample {
        Sample {
            tick,
            t_s: tick as f64 * 0.02,
            demand_v,
            load_kn,
            strain,
            ..Default::default()
        }
    }

    fn event(tick: u64, kind: EventKind, detail: &str) -> Event {
        Event {
            tick,
            t_s: tick as f64 * 0.02,
            kind,
            detail: detail.into(),
        }
    }

    /// A loading segment from tick 100 whose load dips by `dip` kN for
    /// ticks 110-120 and whose strain falls by `fall` there.
    fn record(dip: f64, fall: f64) -> (Vec<Sample>, Vec<Event>) {
        let samples = (0..300)
            .map(|k| {
                let x = k as f64;
                let d = if (110..120).contains(&k) { 1.0 } else { 0.0 };
                sample(k, x, 20.0 + 0.01 * x - dip * d, 1e-4 * x - fall * d)
            })
            .collect();
        let events = vec![
            event(0, EventKind::Segment, "segment 1"),
            event(100, EventKind::Segment, "segment 2"),
            event(
                100,
                EventKind::Mode,
                "position -> strain control (bumpless)",
            ),
        ];
        (samples, events)
    }

    #[test]
    fn a_smooth_switch_is_within_its_bound_and_a_dip_is_not() {
        let (s, e) = record(0.0, 0.0);
        let sw = switch_excursions(&s, &e);
        assert_eq!(sw.len(), 1);
        assert_eq!(sw[0].excursion_kn, 0.0);
        assert_eq!(sw[0].detail, "position -> strain control");
        let (s, e) = record(5.0, 0.0);
        let r = switch_results(&s, &e, true);
        let get = |n: &str| r.iter().find(|x| x.name == n).map(|x| x.value);
        let dip = 5.0 - 0.01 * 10.0; // the ramp has risen 0.1 kN by tick 110
        assert!((get("mode_switch_max_excursion_kn").unwrap() - dip).abs() < 1e-9);
        assert!((get("mode_switch_excursion_bound_kn").unwrap() - 0.42).abs() < 1e-9);
        assert_eq!(get("flag_mode_switch_excursion"), Some(1.0));
        assert_eq!(get("flag_unplanned_reversal"), None);
    }

    #[test]
    fn a_strain_fall_while_loading_is_a_reversal_and_a_planned_unload_is_not() {
        let (s, e) = record(0.0, 0.003);
        let r = max_strain_reversal(&s, &e);
        // Falls 0.003 below the running maximum, less the 1e-4/tick rise
        // of ticks 110-119 before it.
        assert!((r - (0.003 + 1e-4 * 9.0 - 1e-4 * 9.0)).abs() < 2e-3, "{r}");
        assert!(r > REVERSAL_STRAIN);
        // The same record unloading: the demand falls, nothing is counted.
        let down: Vec<Sample> = s
            .iter()
            .map(|x| Sample {
                demand_v: -x.demand_v,
                ..*x
            })
            .collect();
        assert_eq!(max_strain_reversal(&down, &e), 0.0);
    }

    #[test]
    fn a_switch_after_the_fracture_is_not_counted() {
        let (s, mut e) = record(5.0, 0.0);
        e.insert(0, event(50, EventKind::Fracture, "fracture"));
        assert!(switch_excursions(&s, &e).is_empty());
    }
}
