//! The link's statistics for the test record: the receive-to-send latency
//! histogram (allocated once) and the packet counters.

use std::time::Duration;

/// Receive-to-send latency histogram, allocated once: 0.1 µs bins up to
/// 1 ms, 10 µs bins from 1 ms to 100 ms, one overflow bin; the maximum is
/// kept exactly.
#[derive(Debug, Clone)]
pub struct LatencyHistogram {
    bins: Box<[u32]>,
    count: u64,
    max_ns: u64,
}

const FINE_BINS: usize = 10_000; // 100 ns each, to 1 ms
const COARSE_BINS: usize = 9_900; // 10 µs each, 1 ms to 100 ms

impl Default for LatencyHistogram {
    fn default() -> Self {
        LatencyHistogram::new()
    }
}

impl LatencyHistogram {
    /// An empty histogram (the only allocation it makes).
    pub fn new() -> LatencyHistogram {
        LatencyHistogram {
            bins: vec![0u32; FINE_BINS + COARSE_BINS + 1].into_boxed_slice(),
            count: 0,
            max_ns: 0,
        }
    }

    /// Adds one latency.
    #[inline]
    pub fn record(&mut self, d: Duration) {
        let ns = d.as_nanos().min(u64::MAX as u128) as u64;
        let i = if ns < 1_000_000 {
            (ns / 100) as usize
        } else if ns < 100_000_000 {
            FINE_BINS + ((ns - 1_000_000) / 10_000) as usize
        } else {
            FINE_BINS + COARSE_BINS
        };
        if let Some(b) = self.bins.get_mut(i) {
            *b = b.saturating_add(1);
        }
        self.count += 1;
        self.max_ns = self.max_ns.max(ns);
    }

    /// Number of latencies recorded.
    pub fn count(&self) -> u64 {
        self.count
    }

    /// The largest latency, µs.
    pub fn max_us(&self) -> f64 {
        self.max_ns as f64 / 1e3
    }

    /// The nearest-rank `p` quantile (0 < p <= 1) in µs, as the middle of its
    /// bin (never above the maximum); `None` if empty.
    pub fn quantile_us(&self, p: f64) -> Option<f64> {
        if self.count == 0 {
            return None;
        }
        let rank = ((p.clamp(0.0, 1.0) * self.count as f64).ceil() as u64).max(1);
        let mut seen = 0u64;
        for (i, &n) in self.bins.iter().enumerate() {
            seen += n as u64;
            if seen >= rank {
                let mid_us = if i < FINE_BINS {
                    (i * 100 + 50) as f64 / 1e3
                } else if i < FINE_BINS + COARSE_BINS {
                    (1_000_000 + (i - FINE_BINS) * 10_000 + 5_000) as f64 / 1e3
                } else {
                    self.max_us()
                };
                return Some(mid_us.min(self.max_us()));
            }
        }
        Some(self.max_us())
    }
}

/// Link counters for the record.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct LinkCounters {
    /// Samples delivered to the loop.
    pub samples_received: u64,
    /// Commands sent in answer to samples.
    pub commands_sent: u64,
    /// Sample sequence numbers that never arrived (gaps).
    pub missed_samples: u64,
    /// Intervals whose command the front end did not have in time (its own
    /// count, from the last sample).
    pub late_commands: u64,
    /// Samples repeated or older than the last one accepted, whose ticks
    /// had their own sample.
    pub duplicate_packets: u64,
    /// Samples that arrived after their tick had been filled in (reordered
    /// behind a newer one): lost for the loop, and already counted in
    /// `missed_samples`.
    pub reordered_samples: u64,
    /// Sequence jumps of [`super::LOST_LINK_INTERVALS`] or more that the next
    /// sample did not continue: stray samples, dropped.
    pub rejected_jumps: u64,
    /// Datagrams from the front end's address that did not decode as a sample.
    pub malformed_packets: u64,
    /// Datagrams from any other address.
    pub foreign_packets: u64,
}
