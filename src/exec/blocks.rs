//! The runtime of a block program (`procedure::BlockProgram`): each
//! block's achieved amplitude and mean against its commanded ones, the
//! block events, and the amplitude control's start at each block change.
//!
//! Achieved per block: the mean of the cycle amplitudes (peak - valley)/2
//! and means (peak + valley)/2 over the second half of each repetition (its
//! settled half, as ASTM E606 takes the stable cycle at half-life), and the
//! largest peak and smallest valley. At a block change the outer loop
//! starts from the ratio it settled on in this block, else the previous
//! block's (same frequency and shape), else `start_fraction`, times
//! 1 - 2 `tolerance_fraction`; the mean offset gets [`MEAN_FEED_FORWARD`]
//! times the change of mean. Nothing here allocates on a tick. Why, and the
//! measurements: docs/guide/blocks-spectrum-rainflow.md, "The amplitude
//! control at a block change, measured".

use crate::procedure::{BlockPlan, BlockProgram, ClosedCycle};
use crate::record::{CycleRow, EventKind, ResultValue};
use crate::results as res;

use super::amplitude::AmplitudeLoop;
use super::events::EventLog;

/// The share of a block change's mean change added to the new block's
/// commanded mean offset (module doc): the P+I's slow root leaves 0.245 kN
/// of the 2.44 kN fall of fatigue-blocks in the first peak (esh, al-d10,
/// seed 1, simulated), 0.10 of it.
const MEAN_FEED_FORWARD: f64 = 0.1;

/// One block's sums over its cycles.
#[derive(Debug, Clone, Copy)]
struct BlockStats {
    cycles: u64,
    settled: u64,
    sum_amp_kn: f64,
    sum_mean_kn: f64,
    max_peak_kn: f64,
    min_valley_kn: f64,
}

/// The blocks of one run.
#[derive(Debug)]
pub(super) struct BlockBook {
    plans: Vec<BlockPlan>,
    names: Vec<String>,
    repeat: u64,
    stats: Vec<BlockStats>,
    /// Per block: the settled command (ratio, mean offset kN) at its end.
    memory: Vec<Option<(f64, f64)>>,
    current: Option<usize>,
    repetitions_done: u64,
}

impl BlockBook {
    /// The book of `program` (allocated here, before the loop).
    pub(super) fn new(program: &BlockProgram) -> BlockBook {
        let n = program.plans.len();
        BlockBook {
            plans: program.plans.clone(),
            names: program.names.clone(),
            repeat: program.repeat,
            stats: vec![
                BlockStats {
                    cycles: 0,
                    settled: 0,
                    sum_amp_kn: 0.0,
                    sum_mean_kn: 0.0,
                    max_peak_kn: f64::NEG_INFINITY,
                    min_valley_kn: f64::INFINITY,
                };
                n
            ],
            memory: vec![None; n],
            current: None,
            repetitions_done: 0,
        }
    }

    /// Block `block` of repetition `rep` (0-based) starts at tick `k`,
    /// `t_s`, before its first command: the amplitude control is
    /// re-targeted (module doc) and, in the first repetition, an event says so.
    pub(super) fn on_start(
        &mut self,
        block: usize,
        rep: u64,
        amplitude: Option<&mut AmplitudeLoop>,
        k: u64,
        t_s: f64,
        log: &mut EventLog,
    ) {
        let p = self.plans[block];
        let prev = self.current.replace(block);
        let mut start = String::new();
        if let Some(a) = amplitude
            && let Some(prev) = prev
        {
            if a.settled() {
                self.memory[prev] = Some(a.command_ratio());
            }
            let s = *a.settings();
            let margin = 1.0 - 2.0 * s.tolerance_fraction;
            let q = self.plans[prev];
            let same = q.freq_hz == p.freq_hz && q.wave == p.wave;
            let (ratio, offset, why) = match self.memory[block] {
                Some((r, o)) => (r * margin, o, "its settled command of the last repetition"),
                None if same => (
                    a.command_ratio().0 * margin,
                    0.0,
                    "the ratio of the block before (same frequency)",
                ),
                None => (s.start_fraction, 0.0, "start_fraction (a new frequency)"),
            };
            // The feed-forward of the mean change (module doc).
            let offset = offset + MEAN_FEED_FORWARD * (p.mean_kn() - q.mean_kn());
            a.retarget(p.amplitude_kn(), p.mean_kn(), ratio, offset);
            start = format!(
                "; amplitude control starts it at {:.3} x the amplitude, from {why}",
                ratio
            );
        }
        if rep == 0 {
            let msg = format!(
                "block {} `{}` starts: amplitude {:.3} kN about {:.3} kN, {} cycles at {} Hz (repetition 1 of {}){start}",
                block + 1,
                self.names[block],
                p.amplitude_kn(),
                p.mean_kn(),
                p.cycles,
                p.freq_hz,
                self.repeat
            );
            log.note(k, t_s, EventKind::Segment, msg);
        }
    }

    /// A cycle `c` of the program closed with the measured `row`.
    pub(super) fn on_cycle(&mut self, c: ClosedCycle, row: &CycleRow) {
        let p = self.plans[c.block];
        let s = &mut self.stats[c.block];
        s.cycles += 1;
        s.max_peak_kn = s.max_peak_kn.max(row.peak_kn);
        s.min_valley_kn = s.min_valley_kn.min(row.valley_kn);
        if 2 * c.n_in_block > p.cycles {
            s.settled += 1;
            s.sum_amp_kn += 0.5 * (row.peak_kn - row.valley_kn);
            s.sum_mean_kn += 0.5 * (row.peak_kn + row.valley_kn);
        }
        if c.block + 1 == self.plans.len() && c.n_in_block == p.cycles {
            self.repetitions_done = c.rep + 1;
        }
    }

    /// The per-block results `block_N_*` (N from 1) and
    /// `blocks_repetitions_completed`.
    pub(super) fn results(&self, out: &mut Vec<ResultValue>) {
        let r = ResultValue::of;
        out.push(r(
            &res::BLOCKS_REPETITIONS_COMPLETED,
            self.repetitions_done as f64,
        ));
        for (i, (p, s)) in self.plans.iter().zip(&self.stats).enumerate() {
            let n = i + 1;
            let (at, mt) = (p.amplitude_kn(), p.mean_kn());
            out.push(res::BLOCK_TARGET_AMPLITUDE.of(n, at));
            out.push(res::BLOCK_TARGET_MEAN.of(n, mt));
            out.push(res::BLOCK_CYCLES.of(n, s.cycles as f64));
            if s.settled > 0 {
                let a = s.sum_amp_kn / s.settled as f64;
                let m = s.sum_mean_kn / s.settled as f64;
                out.push(res::BLOCK_ACHIEVED_AMPLITUDE.of(n, a));
                out.push(res::BLOCK_ACHIEVED_MEAN.of(n, m));
                out.push(res::BLOCK_AMPLITUDE_ERROR.of(n, (a - at) / at * 100.0));
                out.push(res::BLOCK_MEAN_ERROR.of(n, (m - mt) / at * 100.0));
            }
            if s.cycles > 0 {
                out.push(res::BLOCK_MAX_PEAK.of(n, s.max_peak_kn));
                out.push(res::BLOCK_MIN_VALLEY.of(n, s.min_valley_kn));
            }
        }
    }
}
