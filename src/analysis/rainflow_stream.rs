//! Rainflow counting one sample at a time, in bounded memory, for the
//! control loop (`exec`): the same ASTM E1049-85 clause 5.4.4 count as
//! [`super::rainflow`] (its reversal gate, its three-point stack, the
//! residue as half cycles), into a range-mean histogram allocated before
//! the loop. [`StreamingRainflow::add`] allocates nothing. The stack holds
//! [`STACK_POINTS`] reversals (at most one per distinct range: 4096 on a
//! 12-bit converter; on overflow the oldest range is a half cycle, counted
//! in `overflow`). Bins as [`super::bin_cycles`], within ±`max_abs`
//! (outside: the edge bin, counted in `clamped`). Why the stack is bounded
//! so: see docs/guide/blocks-spectrum-rainflow.md, "The streaming count".

use super::RainflowCycle;

/// Reversals the stack holds at most.
pub const STACK_POINTS: usize = 8192;

/// A streaming rainflow counter with its histogram.
#[derive(Debug, Clone)]
pub struct StreamingRainflow {
    gate: f64,
    width: f64,
    n_range: usize,
    n_mean: usize,
    /// The mean bin of mean 0 (bins below it hold negative means).
    mean_zero: i64,
    counts: Vec<f64>,
    stack: Vec<f64>,
    started: bool,
    first: f64,
    lo: f64,
    hi: f64,
    extreme: f64,
    dir: i8,
    /// Ranges counted early because the stack was full.
    pub overflow: u64,
    /// Cycles whose range or mean lay outside the histogram.
    pub clamped: u64,
    /// Full cycles and half cycles counted so far.
    pub full_cycles: u64,
    /// Half cycles counted so far.
    pub half_cycles: u64,
}

impl StreamingRainflow {
    /// A counter with reversal gate `gate`, bins of `width` and values
    /// within ±`max_abs` (all in the history's unit).
    pub fn new(gate: f64, width: f64, max_abs: f64) -> StreamingRainflow {
        let n_half = (max_abs / width).ceil().max(1.0) as usize;
        let n_range = 2 * n_half + 1;
        let n_mean = 2 * n_half;
        StreamingRainflow {
            gate,
            width,
            n_range,
            n_mean,
            mean_zero: n_half as i64,
            counts: vec![0.0; n_range * n_mean],
            stack: Vec::with_capacity(STACK_POINTS),
            started: false,
            first: 0.0,
            lo: 0.0,
            hi: 0.0,
            extreme: 0.0,
            dir: 0,
            overflow: 0,
            clamped: 0,
            full_cycles: 0,
            half_cycles: 0,
        }
    }

    /// Adds one sample (non-finite ones are skipped, as in the batch count).
    #[inline]
    pub fn add(&mut self, v: f64) {
        if !v.is_finite() {
            return;
        }
        if !self.started {
            self.started = true;
            (self.first, self.lo, self.hi, self.extreme) = (v, v, v, v);
            return;
        }
        let g = self.gate;
        match self.dir {
            0 => {
                self.lo = self.lo.min(v);
                self.hi = self.hi.max(v);
                if v == self.hi && v - self.lo > g && v > self.lo {
                    self.reversal(self.lo);
                    self.dir = 1;
                    self.extreme = v;
                } else if v == self.lo && self.hi - v > g && v < self.hi {
                    self.reversal(self.hi);
                    self.dir = -1;
                    self.extreme = v;
                }
            }
            1 => {
                if v > self.extreme {
                    self.extreme = v;
                } else if self.extreme - v > g && v < self.extreme {
                    self.reversal(self.extreme);
                    self.dir = -1;
                    self.extreme = v;
                }
            }
            _ => {
                if v < self.extreme {
                    self.extreme = v;
                } else if v - self.extreme > g && v > self.extreme {
                    self.reversal(self.extreme);
                    self.dir = 1;
                    self.extreme = v;
                }
            }
        }
    }

    /// One reversal onto the stack, counting what it closes (clause 5.4.4).
    fn reversal(&mut self, p: f64) {
        if self.stack.len() == self.stack.capacity() {
            let (a, b) = (self.stack[0], self.stack[1]);
            self.count(a, b, 0.5);
            self.stack.remove(0);
            self.overflow += 1;
        }
        self.stack.push(p);
        while self.stack.len() >= 3 {
            let n = self.stack.len();
            let s = &self.stack;
            let x = (s[n - 1] - s[n - 2]).abs();
            let y = (s[n - 2] - s[n - 3]).abs();
            if x < y {
                break;
            }
            if n == 3 {
                let (a, b) = (s[0], s[1]);
                self.count(a, b, 0.5);
                self.stack.remove(0);
            } else {
                let (a, b) = (s[n - 3], s[n - 2]);
                self.count(a, b, 1.0);
                self.stack.drain(n - 3..n - 1);
            }
        }
    }

    fn count(&mut self, a: f64, b: f64, count: f64) {
        let range = (a - b).abs();
        let mean = 0.5 * (a + b);
        let ir = (range / self.width).ceil() as i64;
        let im = (mean / self.width).floor() as i64 + self.mean_zero;
        let irc = ir.clamp(0, self.n_range as i64 - 1);
        let imc = im.clamp(0, self.n_mean as i64 - 1);
        if irc != ir || imc != im {
            self.clamped += 1;
        }
        self.counts[irc as usize * self.n_mean + imc as usize] += count;
        if count == 1.0 {
            self.full_cycles += 1;
        } else {
            self.half_cycles += 1;
        }
    }

    /// Ends the history: the last point is a reversal, and the residue on
    /// the stack is counted as half cycles. Returns the histogram's
    /// non-empty bins (range upper edge, mean centre, count), by range then mean.
    pub fn finish(&mut self) -> Vec<RainflowCycle> {
        if self.started {
            let last = if self.dir == 0 {
                self.first
            } else {
                self.extreme
            };
            self.reversal(last);
            let residue = std::mem::take(&mut self.stack);
            for w in residue.windows(2) {
                self.count(w[0], w[1], 0.5);
            }
            self.started = false;
        }
        let w = self.width;
        let mut out = Vec::new();
        for (i, c) in self.counts.iter().enumerate() {
            if *c > 0.0 {
                let (ir, im) = (i / self.n_mean, i % self.n_mean);
                out.push(RainflowCycle {
                    range: ir as f64 * w,
                    mean: ((im as i64 - self.mean_zero) as f64 + 0.5) * w,
                    count: *c,
                });
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::super::{bin_cycles, rainflow};
    use super::*;

    /// The batch count binned and summed per bin, sorted as `finish` sorts.
    fn batch(h: &[f64], gate: f64, w: f64) -> Vec<(f64, f64, f64)> {
        let mut m = std::collections::BTreeMap::<(i64, i64), (f64, f64, f64)>::new();
        for c in bin_cycles(&rainflow(h, gate), w) {
            let key = ((c.range / w).round() as i64, (c.mean / w).floor() as i64);
            let e = m.entry(key).or_insert((c.range, c.mean, 0.0));
            e.2 += c.count;
        }
        m.into_values().collect()
    }

    #[test]
    fn matches_the_batch_count_bin_for_bin() {
        let mut x: u64 = 0x9E3779B97F4A7C15;
        let mut next = || {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            (x >> 11) as f64 / (1u64 << 53) as f64
        };
        for (gate, w) in [(0.0, 0.5), (0.3, 0.25), (1.0, 0.1)] {
            let h: Vec<f64> = (0..5000)
                .map(|k| 10.0 * (k as f64 * 0.01).sin() + 8.0 * (next() - 0.5))
                .collect();
            let mut s = StreamingRainflow::new(gate, w, 50.0);
            for v in &h {
                s.add(*v);
            }
            let got: Vec<(f64, f64, f64)> = s
                .finish()
                .iter()
                .map(|c| (c.range, c.mean, c.count))
                .collect();
            let want = batch(&h, gate, w);
            assert_eq!(got.len(), want.len(), "gate {gate}");
            for (g, b) in got.iter().zip(&want) {
                assert!(
                    (g.0 - b.0).abs() < 1e-9 && (g.1 - b.1).abs() < 1e-9,
                    "{g:?} {b:?}"
                );
                assert_eq!(g.2, b.2, "{g:?} {b:?}");
            }
            assert_eq!(s.overflow, 0);
        }
    }

    #[test]
    fn astm_example_with_its_residue() {
        let h = [-2.0, 1.0, -3.0, 5.0, -1.0, 3.0, -4.0, 4.0, -2.0];
        let mut s = StreamingRainflow::new(0.0, 1.0, 10.0);
        h.iter().for_each(|v| s.add(*v));
        let bins = s.finish();
        let total: f64 = bins.iter().map(|c| c.count).sum();
        // ASTM E1049-85 table 4: 1 full cycle and 6 half cycles.
        assert_eq!(total, 4.0);
        assert_eq!((s.full_cycles, s.half_cycles), (1, 6));
    }
}
