//! The rainflow count of the measured load during a test
//! (`[rainflow]`, on by default for block and spectrum programs): the
//! loop feeds each program tick's load in load control to an
//! `analysis::StreamingRainflow` allocated before the loop; at the end the
//! residue is counted, the histogram goes to the record (table
//! `rainflow`) and the Miner sum against the specimen's S-N curve
//! (`analysis::miner_damage`, Basquin with SWT) becomes `miner_damage`.

use crate::analysis::{RainflowCycle, StreamingRainflow, miner_damage};
use crate::procedure::{Program, TestSpec};
use crate::record::ResultValue;
use crate::results as res;
use crate::specimen::Specimen;

/// The counter of `proc`, if its rainflow count is on.
pub(super) fn counter(proc: &TestSpec) -> Option<StreamingRainflow> {
    let on = proc.rainflow.enabled.unwrap_or(matches!(
        proc.program,
        Program::Blocks(_) | Program::Spectrum(_)
    ));
    on.then(|| {
        StreamingRainflow::new(
            proc.rainflow.gate_kn,
            proc.rainflow.bin_width_kn,
            // The load channel's full scale, kN: its converter's span.
            proc.scales.load.range(),
        )
    })
}

/// The results of the count `rf` with histogram `bins` on `specimen`.
pub(super) fn results(
    rf: &StreamingRainflow,
    bins: &[RainflowCycle],
    proc: &TestSpec,
    specimen: &Specimen,
    out: &mut Vec<ResultValue>,
) {
    let r = ResultValue::of;
    let damage = miner_damage(
        bins,
        specimen.area_mm2(),
        specimen.fatigue_strength_coefficient_mpa,
        specimen.fatigue_strength_exponent,
    );
    out.push(r(&res::MINER_DAMAGE, damage));
    let total: f64 = bins.iter().map(|c| c.count).sum();
    out.push(r(&res::RAINFLOW_CYCLES, total));
    out.push(r(&res::RAINFLOW_FULL_CYCLES, rf.full_cycles as f64));
    out.push(r(&res::RAINFLOW_HALF_CYCLES, rf.half_cycles as f64));
    out.push(r(&res::RAINFLOW_BINS, bins.len() as f64));
    out.push(r(&res::RAINFLOW_BIN_WIDTH, proc.rainflow.bin_width_kn));
    out.push(r(&res::RAINFLOW_GATE, proc.rainflow.gate_kn));
    if rf.overflow > 0 {
        out.push(r(&res::RAINFLOW_STACK_OVERFLOW, rf.overflow as f64));
    }
    if rf.clamped > 0 {
        out.push(r(&res::RAINFLOW_CLAMPED, rf.clamped as f64));
    }
}
