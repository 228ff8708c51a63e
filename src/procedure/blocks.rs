//! Block loading: the `[[blocks]]` of a `waveform = "blocks"` procedure
//! (each block an amplitude, a mean, a cycle count, a frequency and a
//! shape), repeated `repeat` times, and the demand generator that plays
//! them ([`BlockProgram`]).
//!
//! The generator works on turning points: cycle c rises from the middle of
//! the last rise into its block's peak P_c, falls to V_c and rises towards
//! P_(c+1), each half cycle a haversine a + (b - a)(1 - cos(pi s))/2 (sine
//! blocks) or a straight line (triangle blocks). Within a block this is
//! exactly mean + amp sin(2 pi f t); across a change the rise from the old
//! block's last valley to the new first peak is one half cycle, so the
//! demand is continuous and never leaves the two blocks' peaks and valleys.
//! Square blocks hold P_c, then V_c. Why: see
//! docs/guide/blocks-spectrum-rainflow.md, "How the demand is generated".

use std::path::Path;

use serde::{Deserialize, Serialize};

use super::waveform::CyclicWave;
use super::{Blocks, MAX_CYCLES, ProcedureFile};
use crate::error::DefinitionError;
use crate::frame::ChannelScale;
use crate::specimen::Specimen;

/// The shape of one block's cycles.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum BlockWave {
    /// Haversine half cycles between turning points (a sine within a block).
    #[default]
    Sine,
    /// Straight lines between turning points (a triangle within a block).
    Triangle,
    /// The peak for the first half cycle, the valley for the second.
    Square,
}

/// One `[[blocks]]` table.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Block {
    /// A name for the block's results and events (default `block N`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub name: Option<String>,
    /// Load amplitude, kN (or `amplitude_mpa`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub amplitude_kn: Option<f64>,
    /// Stress amplitude, MPa (times the specimen's area).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub amplitude_mpa: Option<f64>,
    /// Mean load, kN (or `r_ratio`; neither: the procedure's `mean_kn` or
    /// `r_ratio`, else 0).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mean_kn: Option<f64>,
    /// Load ratio R = min/max.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub r_ratio: Option<f64>,
    /// Cycles of the block, a whole number >= 1.
    pub cycles: u64,
    /// Frequency, Hz (default the procedure's `frequency_hz`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub frequency_hz: Option<f64>,
    /// Shape (`sine`, `triangle`, `square`; default `sine`).
    #[serde(default)]
    pub waveform: BlockWave,
}

/// The largest number of `[[blocks]]` a procedure may list (each gets its
/// own results; a longer program is a spectrum, `waveform = "spectrum"`).
pub const MAX_BLOCKS: usize = 100;

/// The 1-based line of `key` inside the `n`-th (0-based) `[[blocks]]`
/// table of `text`, else of that table's header.
fn line_in_block(text: &str, n: usize, key: &str) -> Option<usize> {
    let mut seen = 0usize;
    let mut header = None;
    for (i, raw) in text.lines().enumerate() {
        let l = raw.trim();
        if l.starts_with('[') {
            if header.is_some() {
                break;
            }
            if l.trim_matches(|c| c == '[' || c == ']').trim() == "blocks" && l.starts_with("[[") {
                if seen == n {
                    header = Some(i + 1);
                }
                seen += 1;
            }
            continue;
        }
        if header.is_some()
            && let Some((k, _)) = l.split_once('=')
            && k.trim().trim_matches('"') == key
        {
            return Some(i + 1);
        }
    }
    header
}

/// An error at `key` of block `n` (0-based), naming `blocks[n].key`.
fn block_err(file: &Path, text: &str, n: usize, key: &str, msg: String) -> DefinitionError {
    DefinitionError {
        file: file.to_path_buf(),
        line: line_in_block(text, n, key),
        field: Some(format!("blocks[{}].{key}", n + 1)),
        message: msg,
    }
}

/// Checks the `[[blocks]]` of a `blocks` procedure and its `repeat`.
pub(super) fn validate(p: &ProcedureFile, file: &Path, text: &str) -> Result<(), DefinitionError> {
    let top = |f: &str, m: String| DefinitionError::field(file, text, f, m);
    if p.blocks.is_empty() {
        return Err(top(
            "blocks",
            "waveform = \"blocks\" needs at least one [[blocks]] table (amplitude_kn, cycles, ...)"
                .into(),
        ));
    }
    if p.blocks.len() > MAX_BLOCKS {
        return Err(top(
            "blocks",
            format!(
                "at most {MAX_BLOCKS} blocks, got {} (a longer program is a spectrum)",
                p.blocks.len()
            ),
        ));
    }
    if p.cycles.is_some() {
        return Err(top(
            "cycles",
            "a blocks procedure counts its cycles per block (blocks[].cycles) and `repeat`; remove `cycles`".into(),
        ));
    }
    if p.end.load_amplitude_drop_pct.is_some() {
        return Err(top(
            "end.load_amplitude_drop_pct",
            "cannot end a blocks procedure: its load amplitude changes from block to block by design; use end.stiffness_drop_pct".into(),
        ));
    }
    let max_f = 0.25 / p.interval_s;
    for (n, b) in p.blocks.iter().enumerate() {
        let e = |k: &str, m: String| block_err(file, text, n, k, m);
        let pos = |k: &str, v: f64| {
            if v > 0.0 && v.is_finite() {
                Ok(())
            } else {
                Err(e(k, format!("must be a positive number, got {v}")))
            }
        };
        match (b.amplitude_kn, b.amplitude_mpa) {
            (Some(a), None) => pos("amplitude_kn", a)?,
            (None, Some(a)) => pos("amplitude_mpa", a)?,
            (Some(_), Some(_)) => {
                return Err(e(
                    "amplitude_kn",
                    "give amplitude_kn or amplitude_mpa, not both".into(),
                ));
            }
            (None, None) => {
                return Err(e("cycles", "needs amplitude_kn or amplitude_mpa".into()));
            }
        }
        if b.mean_kn.is_some() && b.r_ratio.is_some() {
            return Err(e("r_ratio", "give mean_kn or r_ratio, not both".into()));
        }
        if let Some(m) = b.mean_kn
            && !m.is_finite()
        {
            return Err(e(
                "mean_kn",
                format!("must be a finite number of kN, got {m}"),
            ));
        }
        if let Some(r) = b.r_ratio
            && !(r < 1.0 && r.is_finite())
        {
            return Err(e("r_ratio", format!("must be below 1, got {r}")));
        }
        if b.cycles == 0 {
            return Err(e("cycles", "must be a whole number >= 1, got 0".into()));
        }
        let Some(f) = b.frequency_hz.or(p.frequency_hz) else {
            return Err(e(
                "frequency_hz",
                "needs frequency_hz (in the block or the procedure)".into(),
            ));
        };
        pos("frequency_hz", f)?;
        if f > max_f {
            return Err(e(
                "frequency_hz",
                format!(
                    "must be at most {max_f} (a quarter of the loop rate 1/interval_s: 4 ticks a cycle at least), got {f}"
                ),
            ));
        }
    }
    let repeat = p.repeat.unwrap_or(1);
    if repeat == 0 {
        return Err(top("repeat", "must be a whole number >= 1, got 0".into()));
    }
    let per_rep: f64 = p.blocks.iter().map(|b| b.cycles as f64).sum();
    if per_rep * repeat as f64 > MAX_CYCLES {
        return Err(top(
            "repeat",
            format!(
                "{repeat} repetitions of {per_rep} cycles is more than {MAX_CYCLES} cycles (a gigacycle test, the longest fatigue tests run)"
            ),
        ));
    }
    Ok(())
}

/// Checks `amplitude_control.enabled`, which only cyclic waveforms and
/// blocks take (the program keys are `program`'s business).
pub(super) fn validate_program_keys(
    p: &ProcedureFile,
    file: &Path,
    text: &str,
) -> Result<(), DefinitionError> {
    use super::Waveform;
    let err = |f: &str, m: String| DefinitionError::field(file, text, f, m);
    if p.amplitude_control.enabled
        && CyclicWave::of(p.waveform).is_none()
        && p.waveform != Waveform::Blocks
    {
        let why = if p.waveform == Waveform::Spectrum {
            " (a spectrum's peaks and valleys differ reversal by reversal: there is no one amplitude to hold)"
        } else {
            ""
        };
        return Err(err(
            "amplitude_control.enabled",
            format!(
                "needs a cyclic waveform (sine, square, triangle or blocks), got {:?}{why}",
                p.waveform
            ),
        ));
    }
    Ok(())
}

/// One block in load volts.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BlockPlan {
    /// Amplitude, kN (as given).
    pub amp_kn: f64,
    /// Mean, kN (as given, or from R).
    pub mean_kn: f64,
    /// Peak, V.
    pub peak_v: f64,
    /// Valley, V.
    pub valley_v: f64,
    /// Frequency, Hz.
    pub freq_hz: f64,
    /// Cycles per repetition.
    pub cycles: u64,
    /// Shape.
    pub wave: BlockWave,
}

impl BlockPlan {
    /// Amplitude, kN.
    pub fn amplitude_kn(&self) -> f64 {
        self.amp_kn
    }

    /// Mean, kN.
    pub fn mean_kn(&self) -> f64 {
        self.mean_kn
    }
}

/// A cycle the program closed on the last tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ClosedCycle {
    /// Its block, 0-based.
    pub block: usize,
    /// The repetition, 0-based.
    pub rep: u64,
    /// Its number within the block's repetition, 1-based.
    pub n_in_block: u64,
}

/// The running state of a `blocks` program (allocates nothing per tick).
#[derive(Debug, Clone)]
pub struct BlockProgram {
    /// The blocks, in order.
    pub plans: Vec<BlockPlan>,
    /// The block names (for results and events).
    pub names: Vec<String>,
    /// Repetitions of the sequence.
    pub repeat: u64,
    interval_s: f64,
    index: usize,
    rep: u64,
    tick_in: u64,
    cycle_in: u64,
    prev_valley_v: f64,
    last_v: f64,
    done: bool,
    /// The cycle closed on the last tick, if one did.
    pub closed: Option<ClosedCycle>,
    /// The last tick started a block: (block, repetition), 0-based.
    pub started: Option<(usize, u64)>,
}

/// The value of a half cycle from `a` to `b` at `s` in [0, 1].
#[inline]
fn half(wave: BlockWave, a: f64, b: f64, s: f64) -> f64 {
    match wave {
        BlockWave::Triangle => a + (b - a) * s,
        _ => a + (b - a) * 0.5 * (1.0 - (std::f64::consts::PI * s).cos()),
    }
}

impl BlockProgram {
    /// The blocks of `program` for `specimen`, at control interval
    /// `interval_s`, in the volts of the frame's load cell `load`.
    pub fn new(
        program: &Blocks,
        interval_s: f64,
        specimen: &Specimen,
        load: &ChannelScale,
    ) -> BlockProgram {
        let plans: Vec<BlockPlan> = program
            .blocks
            .iter()
            .map(|b| {
                let amp = b
                    .amplitude_kn
                    .or(b.amplitude_mpa.map(|s| s * specimen.area_mm2() / 1e3))
                    .unwrap_or(0.0);
                let mean = match (b.mean_kn, b.r_ratio) {
                    (Some(m), _) => m,
                    (None, Some(r)) => amp * (1.0 + r) / (1.0 - r),
                    (None, None) => program.mean.kn(amp),
                };
                BlockPlan {
                    amp_kn: amp,
                    mean_kn: mean,
                    peak_v: load.to_v(mean + amp),
                    valley_v: load.to_v(mean - amp),
                    freq_hz: b.frequency_hz.or(program.frequency_hz).unwrap_or(1.0),
                    cycles: b.cycles,
                    wave: b.waveform,
                }
            })
            .collect();
        let names = program
            .blocks
            .iter()
            .enumerate()
            .map(|(i, b)| b.name.clone().unwrap_or_else(|| format!("block {}", i + 1)))
            .collect();
        BlockProgram::start(plans, names, program.repeats(), interval_s)
    }

    /// Cycles of one repetition of the sequence.
    pub fn cycles_per_rep(&self) -> u64 {
        self.plans.iter().map(|p| p.cycles).sum()
    }

    /// Duration of one repetition, s.
    pub fn seconds_per_rep(&self) -> f64 {
        self.plans.iter().map(|p| p.cycles as f64 / p.freq_hz).sum()
    }

    /// All cycles of the program.
    pub fn total_cycles(&self) -> f64 {
        self.cycles_per_rep() as f64 * self.repeat as f64
    }

    /// Time from the start to the end of cycle `n` (at most the whole program), s.
    pub fn seconds_to_cycle(&self, n: f64) -> f64 {
        let per = self.cycles_per_rep() as f64;
        let n = n.min(self.total_cycles()).max(0.0);
        let reps = (n / per).floor();
        let mut left = n - reps * per;
        let mut t = reps * self.seconds_per_rep();
        for p in &self.plans {
            let c = left.min(p.cycles as f64);
            t += c / p.freq_hz;
            left -= c;
            if left <= 0.0 {
                break;
            }
        }
        t
    }

    /// The largest |peak| or |valley| of any block, V.
    pub fn peak_v(&self) -> f64 {
        self.plans
            .iter()
            .map(|p| p.peak_v.abs().max(p.valley_v.abs()))
            .fold(0.0, f64::max)
    }

    /// True once every repetition has been played.
    pub fn done(&self) -> bool {
        self.done
    }

    /// The demand of the next tick, V; sets [`BlockProgram::closed`] and
    /// [`BlockProgram::started`] for it.
    pub fn value(&mut self) -> f64 {
        self.closed = None;
        self.started = None;
        if self.done {
            return self.last_v;
        }
        let p = self.plans[self.index];
        if self.tick_in == 0 && self.cycle_in == 0 {
            self.started = Some((self.index, self.rep));
        }
        let fd = p.freq_hz * self.interval_s;
        let cycle_of = |j: u64| (fd * j as f64 + 1e-9).floor();
        let c = cycle_of(self.tick_in);
        let phi = (fd * self.tick_in as f64 - c).clamp(0.0, 1.0);
        let last_in_block = self.cycle_in + 1 == p.cycles;
        let next_peak = if last_in_block {
            self.next_plan().map_or(p.peak_v, |n| n.peak_v)
        } else {
            p.peak_v
        };
        let prev_valley = if self.cycle_in == 0 {
            self.prev_valley_v
        } else {
            p.valley_v
        };
        let v = match p.wave {
            BlockWave::Square => {
                if phi < 0.5 {
                    p.peak_v
                } else {
                    p.valley_v
                }
            }
            w => {
                if phi < 0.25 {
                    half(w, prev_valley, p.peak_v, 0.5 + 2.0 * phi)
                } else if phi < 0.75 {
                    half(w, p.peak_v, p.valley_v, 2.0 * (phi - 0.25))
                } else {
                    half(w, p.valley_v, next_peak, 2.0 * (phi - 0.75))
                }
            }
        };
        self.last_v = v;
        if cycle_of(self.tick_in + 1) > c {
            self.cycle_in += 1;
            self.closed = Some(ClosedCycle {
                block: self.index,
                rep: self.rep,
                n_in_block: self.cycle_in,
            });
            if self.cycle_in >= p.cycles {
                self.prev_valley_v = p.valley_v;
                self.tick_in = 0;
                self.cycle_in = 0;
                self.index += 1;
                if self.index == self.plans.len() {
                    self.index = 0;
                    self.rep += 1;
                    self.done = self.rep >= self.repeat;
                }
                return v;
            }
        }
        self.tick_in += 1;
        v
    }

    /// The program at rest before its first block: the demand at the first
    /// block's mean, coming from its valley.
    fn start(plans: Vec<BlockPlan>, names: Vec<String>, repeat: u64, interval_s: f64) -> Self {
        let first = plans.first().copied();
        BlockProgram {
            prev_valley_v: first.map_or(0.0, |p| p.valley_v),
            last_v: first.map_or(0.0, |p| 0.5 * (p.peak_v + p.valley_v)),
            plans,
            names,
            repeat,
            interval_s,
            index: 0,
            rep: 0,
            tick_in: 0,
            cycle_in: 0,
            done: false,
            closed: None,
            started: None,
        }
    }

    /// The block after the current one (the first again at a new
    /// repetition), `None` after the last.
    fn next_plan(&self) -> Option<BlockPlan> {
        if self.index + 1 < self.plans.len() {
            Some(self.plans[self.index + 1])
        } else if self.rep + 1 < self.repeat {
            self.plans.first().copied()
        } else {
            None
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn program(blocks: &[(f64, f64, u64, f64)], repeat: u64, d: f64) -> BlockProgram {
        let plans: Vec<BlockPlan> = blocks
            .iter()
            .map(|&(amp, mean, cycles, f)| BlockPlan {
                amp_kn: amp * crate::frame::Scales::thesis().load.per_v,
                mean_kn: mean * crate::frame::Scales::thesis().load.per_v,
                peak_v: mean + amp,
                valley_v: mean - amp,
                freq_hz: f,
                cycles,
                wave: BlockWave::Sine,
            })
            .collect();
        let names = vec![String::new(); plans.len()];
        BlockProgram::start(plans, names, repeat, d)
    }

    #[test]
    fn one_block_is_the_sine_and_closes_each_cycle() {
        let d = 0.001;
        let mut p = program(&[(2.0, 1.0, 5, 10.0)], 1, d);
        let mut closed = 0;
        for k in 0..500u64 {
            let v = p.value();
            let want = 1.0 + 2.0 * (std::f64::consts::TAU * 10.0 * k as f64 * d).sin();
            assert!((v - want).abs() < 1e-9, "tick {k}: {v} vs {want}");
            if let Some(c) = p.closed {
                closed += 1;
                assert_eq!(c.n_in_block, closed);
                assert_eq!(k % 100, 99);
            }
        }
        assert_eq!(closed, 5);
        assert!(p.done());
    }

    #[test]
    fn block_changes_are_continuous_and_inside_both_blocks() {
        let d = 0.001;
        // 3 cycles of 1 +- 1 at 10 Hz, 2 of 5 +- 4 at 5 Hz, twice.
        let mut p = program(&[(1.0, 1.0, 3, 10.0), (4.0, 5.0, 2, 5.0)], 2, d);
        let mut last = p.value();
        let mut starts = vec![p.started];
        let mut n = 1;
        let (mut lo, mut hi) = (f64::MAX, f64::MIN);
        while !p.done() {
            let v = p.value();
            if p.started.is_some() {
                starts.push(p.started);
            }
            // The steepest half cycle is the 9 V rise from the first
            // block's valley to the second's peak, half of it in a quarter
            // of a 10 Hz cycle: (pi/2)(9/2)/25 = 0.283 V a tick at most.
            assert!((v - last).abs() < 0.29, "step {last} -> {v} at {n}");
            lo = lo.min(v);
            hi = hi.max(v);
            last = v;
            n += 1;
        }
        assert_eq!(n, 2 * (300 + 400));
        assert!(lo >= 0.0 - 1e-12 && hi <= 9.0 + 1e-12, "{lo} {hi}");
        assert_eq!(
            starts,
            [Some((0, 0)), Some((1, 0)), Some((0, 1)), Some((1, 1))]
        );
        assert!((p.seconds_per_rep() - 0.7).abs() < 1e-12);
        assert!((p.seconds_to_cycle(4.0) - 0.5).abs() < 1e-12);
        // Cycle 8: one repetition (0.7 s) and the 3 cycles of the first block.
        assert!((p.seconds_to_cycle(8.0) - 1.0).abs() < 1e-12);
    }
}
