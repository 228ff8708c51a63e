//! The run plan: the shape of one run in ticks (its length, its cycles,
//! whether it records per cycle), fixed before it starts from the test's
//! spec and its demand. The executive runs to it and the live view
//! decimates by it, so both see the same plan.

use super::{BlockPlan, Demand, Program, TestSpec, WaveShape};

/// The shape of one run in ticks, fixed before it starts.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RunPlan {
    /// Control interval D, s.
    pub d: f64,
    /// Whether the program runs cycles (cyclic waveforms and blocks).
    pub cyclic: bool,
    /// Demand frequency of a cyclic program, Hz (a block program's mean:
    /// its cycles over its seconds); 0 otherwise.
    pub freq_hz: f64,
    /// Planned program length (cycles / frequency; infinite for ramps), s.
    pub planned_s: f64,
    /// Cycles of the program (cyclic).
    pub cycles: f64,
    /// The cycles it ends at (a runout's, when `end.runout_cycles` comes first).
    pub end_cycles: f64,
    /// `duration_s`, or its default (none for cyclic tests and programs
    /// that end themselves, 1 h otherwise), s.
    pub cap_s: f64,
    /// Program ticks at most.
    pub max_ticks: u64,
    /// Record one sample per cycle instead of per tick.
    pub per_cycle: bool,
    /// Preallocated cycle rows.
    pub planned_cycles: usize,
    /// Peak-valley gate of the cycle count, kN.
    pub gate_kn: f64,
    /// The program ends at `end.runout_cycles` (a runout, not a cycle end).
    pub runout: bool,
    /// kN per unit of the load loop's signal (the frame's `[tuning]`): the
    /// unit of the demand and reference model a sample records.
    pub load_unit_kn: f64,
}

impl RunPlan {
    /// The plan of `spec` with its `demand`.
    pub fn new(spec: &TestSpec, demand: &Demand) -> RunPlan {
        let d = spec.interval_s;
        // A block program's frequency is its mean (cycles over seconds) and
        // its gate amplitude the smallest block's.
        let (cyclic, freq_hz, amp_kn, cycles) = match (&demand.shape, &spec.program) {
            (&WaveShape::Cyclic { freq_hz, amp_v, .. }, Program::Cyclic(c)) => {
                (true, freq_hz, spec.scales.load.to_unit(amp_v), c.cycles)
            }
            (WaveShape::Blocks(b), _) => (
                true,
                b.cycles_per_rep() as f64 / b.seconds_per_rep(),
                b.plans
                    .iter()
                    .map(BlockPlan::amplitude_kn)
                    .fold(f64::INFINITY, f64::min),
                b.total_cycles(),
            ),
            _ => (false, 0.0, f64::INFINITY, 1.0),
        };
        let runout = cyclic && spec.end.runout_cycles.is_some_and(|n| n <= cycles);
        let end_cycles = spec.end.runout_cycles.unwrap_or(cycles).min(cycles);
        let planned_s = match &demand.shape {
            WaveShape::Blocks(b) => b.seconds_to_cycle(end_cycles),
            WaveShape::Spectrum(s) => s.total_s(),
            _ if cyclic => end_cycles / freq_hz,
            _ => f64::INFINITY,
        };
        let ends_itself = matches!(demand.shape, WaveShape::Blocks(_) | WaveShape::Spectrum(_));
        let cap_s = spec.duration_s.unwrap_or(if cyclic || ends_itself {
            f64::INFINITY
        } else {
            3600.0
        });
        let run_s = planned_s.min(cap_s);
        let mut max_ticks = (run_s / d).round().max(1.0) as u64;
        if ends_itself && planned_s <= cap_s && !runout {
            // The program ends itself (`Demand::finished`); a margin for
            // the rounding of each block's ticks to the loop's.
            let (blocks, reps) = match &spec.program {
                Program::Blocks(b) => (b.blocks.len() as u64, b.repeats()),
                Program::Spectrum(s) => (1, s.repeats()),
                _ => (1, 1),
            };
            max_ticks = max_ticks.saturating_add(blocks.saturating_mul(reps).saturating_mul(2) + 2);
        }
        RunPlan {
            load_unit_kn: spec.scales.load_unit_kn,
            d,
            cyclic,
            freq_hz,
            planned_s,
            cycles,
            end_cycles,
            cap_s,
            max_ticks,
            per_cycle: cyclic && max_ticks > spec.record.per_cycle_above_ticks,
            // Bounded to 10^7 rows.
            planned_cycles: if cyclic {
                (run_s * freq_hz).ceil().min(1e7) as usize + 1
            } else {
                0
            },
            // Gated at 25 % of the demand's peak-to-peak range so that
            // overshoot ringing (P+I rings at about 15 % of the range on the
            // square waves) is not counted.
            gate_kn: 0.5 * amp_kn,
            runout,
        }
    }
}
