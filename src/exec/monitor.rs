//! The limit monitor: checks every limit each tick, notes each trip's
//! onset as an event, counts trips and picks the most severe action.

use super::action::severity;
use super::events::EventLog;
use crate::procedure::{LIMIT_NAMES, Limits, Trip};
use crate::record::{EventKind, ResultValue, Sample};

/// Per limit: first trip time, trips counted (onsets), tripped last tick.
#[derive(Debug, Default)]
pub(super) struct LimitMonitor {
    first_trip_s: [Option<f64>; 4],
    trip_count: [u64; 4],
    tripped_before: [bool; 4],
}

impl LimitMonitor {
    /// Checks `sample` (and the tracking error `err_kn`) against `limits`
    /// at tick `k`; every onset is an event. Returns the tripped limit with
    /// the most severe action.
    pub(super) fn check(
        &mut self,
        limits: &Limits,
        sample: &Sample,
        err_kn: f64,
        log: &mut EventLog,
    ) -> Option<Trip> {
        if self.tripped_before == [false; 4] && !limits.any_exceeded(sample, err_kn) {
            return None;
        }
        let trips = limits.check_all(sample, err_kn);
        let mut worst: Option<Trip> = None;
        for (i, t) in trips.iter().enumerate() {
            let Some(t) = t else {
                self.tripped_before[i] = false;
                continue;
            };
            if !self.tripped_before[i] {
                self.trip_count[i] += 1;
                self.first_trip_s[i].get_or_insert(sample.t_s);
                log.note(
                    sample.tick,
                    sample.t_s,
                    EventKind::Limit,
                    format!(
                        "limit {} tripped: |{}| = {:.4} > {}; action {}",
                        t.limit,
                        t.limit,
                        t.value,
                        t.threshold,
                        t.action.as_str()
                    ),
                );
            }
            self.tripped_before[i] = true;
            if worst.is_none_or(|w| severity(t.action) > severity(w.action)) {
                worst = Some(*t);
            }
        }
        worst
    }

    /// `limit_*_first_tripped_at_s` and `limit_*_trips` of every limit that tripped.
    pub(super) fn results(&self, out: &mut Vec<ResultValue>) {
        for (i, name) in LIMIT_NAMES.iter().enumerate() {
            if let Some(t) = self.first_trip_s[i] {
                out.push(ResultValue::new(
                    &format!("limit_{name}_first_tripped_at_s"),
                    t,
                    "s",
                ));
                out.push(ResultValue::new(
                    &format!("limit_{name}_trips"),
                    self.trip_count[i] as f64,
                    "1",
                ));
            }
        }
    }
}
