//! The limit monitor: checks every limit each tick, notes each trip's
//! onset as an event, counts trips and picks the most severe action.

use super::action::severity;
use super::events::EventLog;
use crate::procedure::{LIMIT_NAMES, Limits, Trip};
use crate::record::{EventKind, ResultValue, Sample};
use crate::results as res;

/// The leak of the tracking limit's time over, s.
const TRACKING_LEAK_S: f64 = 1.0;

/// Per limit: first trip time, trips counted (onsets), tripped last tick.
#[derive(Debug, Default)]
pub(super) struct LimitMonitor {
    first_trip_s: [Option<f64>; 5],
    trip_count: [u64; 5],
    tripped_before: [bool; 5],
    /// Time the tracking error has spent past its limit, s, leaking with
    /// [`TRACKING_LEAK_S`], and the time of the last check.
    tracking_over_s: f64,
    last_t_s: Option<f64>,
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
        // The tracking limit trips once the error has spent
        // `tracking_error_persist_s` past it, the time over leaking away
        // with TRACKING_LEAK_S while it is back inside: a square edge's
        // 0.1-0.2 s never adds up, a loop that stays out trips within about
        // 0.43 s, and one that oscillates through the limit half the time
        // within about 1.2 s.
        let over = limits
            .tracking_error_kn
            .is_some_and(|l| err_kn.abs() > l.max);
        let dt = self.last_t_s.map_or(0.0, |t| (sample.t_s - t).max(0.0));
        self.last_t_s = Some(sample.t_s);
        // The leak costs an exp only while there is time over to leak: a
        // loop that never leaves the limit pays nothing per tick.
        if self.tracking_over_s > 0.0 {
            self.tracking_over_s *= (-dt / TRACKING_LEAK_S).exp();
            if self.tracking_over_s < 1e-6 {
                self.tracking_over_s = 0.0;
            }
        }
        if over {
            self.tracking_over_s += dt;
        }
        let err_kn = if over && self.tracking_over_s + 1e-9 < limits.tracking_error_persist_s {
            0.0
        } else {
            err_kn
        };
        if self.tripped_before == [false; 5] && !limits.any_exceeded(sample, err_kn) {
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
                        "limit {} tripped: {}; action {}",
                        t.limit,
                        t.comparison(),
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
                out.push(res::LIMIT_FIRST_TRIPPED_AT.of(name, t));
                out.push(res::LIMIT_TRIPS.of(name, self.trip_count[i] as f64));
            }
        }
    }
}
