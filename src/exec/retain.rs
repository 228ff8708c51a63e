//! What a per-cycle record keeps at full rate besides one row per cycle:
//! every tick of the cycles on a 1-2-5 logarithmic spacing (1, 2, 5, 10,
//! 20, 50, ...), and a ring buffer of the last `record.ring_s` seconds,
//! written out when the test fails, trips a limit, aborts or is
//! interrupted. So the ticks before a failure are kept however many cycles
//! were planned (the approach to failure a fractographer looks at).
//!
//! The ring is allocated once before the loop; remembering a tick copies
//! one [`Sample`] and allocates nothing.

use crate::record::{Sample, SampleSink};

/// True for 1, 2, 5, 10, 20, 50, 100, ... (the 1-2-5 series).
pub(super) fn on_125_spacing(n: u64) -> bool {
    if n == 0 {
        return false;
    }
    let mut m = n;
    while m.is_multiple_of(10) {
        m /= 10;
    }
    matches!(m, 1 | 2 | 5)
}

/// The full-rate keeper of a per-cycle record.
#[derive(Debug)]
pub(super) struct Retention {
    /// (sample, already pushed to the sink), oldest at `head` once full.
    ring: Vec<(Sample, bool)>,
    head: usize,
    capacity: usize,
    log_cycles: bool,
    flushed: bool,
}

impl Retention {
    /// A keeper of the last `ring_ticks` ticks; `log_cycles` keeps the 1-2-5 cycles.
    pub(super) fn new(ring_ticks: usize, log_cycles: bool) -> Retention {
        Retention {
            ring: Vec::with_capacity(ring_ticks),
            head: 0,
            capacity: ring_ticks,
            log_cycles,
            flushed: false,
        }
    }

    /// Whether every tick of cycle `cycle` (1-based) is kept.
    #[inline]
    pub(super) fn keeps_cycle(&self, cycle: u64) -> bool {
        self.log_cycles && on_125_spacing(cycle)
    }

    /// Remembers tick sample `s`; `pushed` says whether the sink already has it.
    #[inline]
    pub(super) fn remember(&mut self, s: &Sample, pushed: bool) {
        if self.capacity == 0 {
            return;
        }
        if self.ring.len() < self.capacity {
            self.ring.push((*s, pushed));
        } else {
            self.ring[self.head] = (*s, pushed);
            // Not `% capacity`: a 64-bit division every tick was 2.6 % of
            // a fatigue run's profile.
            self.head += 1;
            if self.head == self.capacity {
                self.head = 0;
            }
        }
    }

    /// Pushes every remembered tick the sink does not have yet, oldest
    /// first, once per run. Returns how many were pushed.
    pub(super) fn flush<S: SampleSink>(&mut self, sink: &mut S) -> usize {
        if self.flushed {
            return 0;
        }
        self.flushed = true;
        let n = self.ring.len();
        let mut pushed = 0;
        for i in 0..n {
            let (s, done) = &mut self.ring[(self.head + i) % n];
            if !*done {
                sink.push(s);
                *done = true;
                pushed += 1;
            }
        }
        pushed
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_125_series() {
        let on: Vec<u64> = (0..=1000).filter(|&n| on_125_spacing(n)).collect();
        assert_eq!(on, [1, 2, 5, 10, 20, 50, 100, 200, 500, 1000]);
    }

    #[test]
    fn ring_keeps_the_last_ticks_in_order_and_skips_what_was_pushed() {
        let mut r = Retention::new(4, true);
        for k in 0..10u64 {
            let s = Sample {
                tick: k,
                ..Default::default()
            };
            r.remember(&s, k == 8);
        }
        let mut out: Vec<Sample> = Vec::new();
        assert_eq!(r.flush(&mut out), 3);
        let ticks: Vec<u64> = out.iter().map(|s| s.tick).collect();
        assert_eq!(ticks, [6, 7, 9]);
        assert_eq!(r.flush(&mut out), 0, "flushed once only");
    }
}
