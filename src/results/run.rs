//! The results of the run itself (`exec`, the recorder, the rig's link):
//! life, tracking, the amplitude control, the rainflow count, the
//! recorder's counts and the settings kept as results; the families.

use super::declared::{Check, Declared, Family, Group, Param, Rounding};
use super::names::FLAG_NO_OFFSET_CROSSING;

const L: Group = Group::Life;
const TR: Group = Group::Tracking;
const AC: Group = Group::AmplitudeControl;
const LK: Group = Group::Link;
const IN: Group = Group::Inputs;
const O: Group = Group::Other;
const EXEC: &str = "servotest's own (exec)";
const AMPLITUDE: &str = "servotest's own (exec::amplitude)";
const LINK: &str = "servotest's own (rig::link)";
const RAINFLOW: &str = "ASTM E1049-85 rainflow count (exec::rainflow)";
const RECORDER: &str = "servotest's own (store::recorder)";
const ISE_SRC: &str = "thesis 7.3: integral square error of x_m - x";

// ---- Life (shown in this order).

/// Cycles to failure: the fracture's cycle (ISO 12106 / ASTM E606 N_f).
pub static CYCLES_TO_FAILURE: Declared = Declared::new(
    "cycles_to_failure",
    "1",
    L,
    "ISO 12106 / ASTM E606 N_f (exec::fracture)",
);
/// 1: a runout (the test reached its cycle count unbroken).
pub static RUNOUT: Declared = Declared::new("runout", "1", L, "ASTM E606 runout (exec)");
/// Cycles run.
pub static CYCLES_COMPLETED: Declared = Declared::new("cycles_completed", "1", L, EXEC);
/// The first cycle whose stiffness dropped by the failure fraction.
pub static CYCLES_TO_FAILURE_STIFFNESS: Declared = Declared::new(
    "cycles_to_failure_stiffness",
    "1",
    L,
    "ISO 12106 (stiffness drop criterion; analysis::record)",
);
/// The first cycle whose load amplitude dropped by the failure fraction.
pub static CYCLES_TO_FAILURE_PEAK_LOAD: Declared = Declared::new(
    "cycles_to_failure_peak_load",
    "1",
    L,
    "ASTM E606 (load drop criterion; analysis::record)",
);
/// Cycles counted from peaks and valleys.
pub static CYCLES_COUNTED_PEAK_VALLEY: Declared =
    Declared::new("cycles_counted_peak_valley", "1", L, EXEC);
/// The cycle at half the cycles run.
pub static STABLE_CYCLE: Declared = Declared::new(
    "stable_cycle",
    "1",
    L,
    "ISO 12106 (stable cycle at half-life; analysis::record)",
);
/// The load amplitude of [`STABLE_CYCLE`].
pub static STABLE_CYCLE_AMPLITUDE: Declared = Declared::new(
    "stable_cycle_amplitude_kn",
    "kN",
    L,
    "ISO 12106 (analysis::record)",
);
/// The cycle the stable-cycle detector found.
pub static STABLE_FOUND_CYCLE: Declared = Declared::new(
    "stable_found_cycle",
    "1",
    L,
    "servotest's own (exec::stable)",
);
/// Its load amplitude.
pub static STABLE_FOUND_AMPLITUDE: Declared = Declared::new(
    "stable_found_amplitude_kn",
    "kN",
    L,
    "servotest's own (exec::stable)",
);
/// The worst peak or valley error of any cycle.
pub static MAX_ABS_AMPLITUDE_ERROR: Declared = Declared::new(
    "max_abs_amplitude_error_kn",
    "kN",
    L,
    "servotest's own (analysis::record)",
);
/// The last cycle's peak error.
pub static PEAK_ERROR_LAST_CYCLE: Declared = Declared::new(
    "peak_error_last_cycle_kn",
    "kN",
    L,
    "servotest's own (analysis::record)",
);
/// The last cycle's valley error (shown with the others).
pub static VALLEY_ERROR_LAST_CYCLE: Declared = Declared::new(
    "valley_error_last_cycle_kn",
    "kN",
    O,
    "servotest's own (analysis::record)",
);

/// The results that say a test's purpose was its life.
pub static LIFE_MARKS: &[&Declared] = &[
    &CYCLES_TO_FAILURE,
    &RUNOUT,
    &CYCLES_TO_FAILURE_STIFFNESS,
    &CYCLES_TO_FAILURE_PEAK_LOAD,
];

// ---- Tracking (shown in this order).

/// ISE of the load, in load volts.
pub static ISE: Declared = Declared::new("ise_v2s", "V^2 s", TR, ISE_SRC);
/// ISE of the load in kN.
pub static ISE_KN: Declared = Declared::new("ise_kn2s", "kN^2 s", TR, ISE_SRC);
/// Rms tracking error.
pub static RMS_ERROR: Declared = Declared::new("rms_error_kn", "kN", TR, EXEC);
/// Largest tracking error.
pub static MAX_ABS_ERROR: Declared = Declared::new("max_abs_error_kn", "kN", TR, EXEC);
/// ISE of the first cycle.
pub static ISE_FIRST_CYCLE: Declared = Declared::new("ise_first_cycle_v2s", "V^2 s", TR, ISE_SRC);
/// ISE of the last cycle.
pub static ISE_LAST_CYCLE: Declared = Declared::new("ise_last_cycle_v2s", "V^2 s", TR, ISE_SRC);
/// Largest measured load.
pub static PEAK_LOAD: Declared = Declared::new("peak_load_kn", "kN", TR, EXEC);
/// Largest measured strain magnitude.
pub static MAX_ABS_STRAIN: Declared = Declared::new("max_abs_strain", "1", TR, EXEC);
/// A valve command at its limit in more of the ticks than this, percent,
/// voids the test (`analysis::verdict` says why).
pub const MAX_COMMAND_AT_LIMIT_PCT: f64 = 50.0;
/// Share of the program's ticks with the valve command at its limit.
pub static COMMAND_AT_LIMIT: Declared = Declared::new("command_at_limit_pct", "%", O, EXEC)
    .checks(&[Check::Finite, Check::AtMost(MAX_COMMAND_AT_LIMIT_PCT)]);

// ---- The amplitude control (exec::amplitude).

/// The target's peak (a setting).
pub static AMPLITUDE_CONTROL_TARGET_PEAK: Declared =
    Declared::new("amplitude_control_target_peak_kn", "kN", IN, AMPLITUDE);
/// The target's valley (a setting).
pub static AMPLITUDE_CONTROL_TARGET_VALLEY: Declared =
    Declared::new("amplitude_control_target_valley_kn", "kN", IN, AMPLITUDE);
/// The compensated command's amplitude.
pub static AMPLITUDE_CONTROL_COMMAND_AMPLITUDE: Declared = Declared::new(
    "amplitude_control_command_amplitude_kn",
    "kN",
    AC,
    AMPLITUDE,
);
/// The compensated command's mean.
pub static AMPLITUDE_CONTROL_COMMAND_MEAN: Declared =
    Declared::new("amplitude_control_command_mean_kn", "kN", AC, AMPLITUDE);
/// 1: it converged.
pub static AMPLITUDE_CONTROL_CONVERGED: Declared =
    Declared::new("amplitude_control_converged", "1", AC, AMPLITUDE);
/// The cycle it converged at.
pub static AMPLITUDE_CONTROL_CYCLES_TO_CONVERGE: Declared =
    Declared::new("amplitude_control_cycles_to_converge", "1", AC, AMPLITUDE);
/// 1: it gave up (voids the test, analysis::verdict).
pub static AMPLITUDE_CONTROL_GAVE_UP: Declared =
    Declared::new("amplitude_control_gave_up", "1", AC, AMPLITUDE)
        .checks(&[Check::Finite, Check::AtMost(0.0)]);
/// 1: it ended frozen.
pub static AMPLITUDE_CONTROL_FROZEN: Declared =
    Declared::new("amplitude_control_frozen", "1", AC, AMPLITUDE);
/// The last closed cycle's amplitude.
pub static AMPLITUDE_CONTROL_STABLE_AMPLITUDE: Declared =
    Declared::new("amplitude_control_stable_amplitude_kn", "kN", AC, AMPLITUDE);
/// The last closed cycle's mean.
pub static AMPLITUDE_CONTROL_STABLE_MEAN: Declared =
    Declared::new("amplitude_control_stable_mean_kn", "kN", AC, AMPLITUDE);
/// Its amplitude error, percent of the target amplitude.
pub static AMPLITUDE_CONTROL_STABLE_AMPLITUDE_ERROR: Declared = Declared::new(
    "amplitude_control_stable_amplitude_error_pct",
    "%",
    AC,
    AMPLITUDE,
);
/// Its mean error, percent of the target amplitude.
pub static AMPLITUDE_CONTROL_STABLE_MEAN_ERROR: Declared = Declared::new(
    "amplitude_control_stable_mean_error_pct",
    "%",
    AC,
    AMPLITUDE,
);
/// The largest peak overshoot, percent of the target peak.
pub static AMPLITUDE_CONTROL_MAX_PEAK_OVERSHOOT: Declared = Declared::new(
    "amplitude_control_max_peak_overshoot_pct",
    "%",
    AC,
    AMPLITUDE,
);

// ---- Rainflow and damage (exec::rainflow).

/// Miner's damage sum of the rainflow histogram (Basquin law of the specimen).
pub static MINER_DAMAGE: Declared = Declared::new(
    "miner_damage",
    "1",
    O,
    "Palmgren-Miner sum over ASTM E1049-85 cycles (analysis::miner)",
);
/// Cycles counted (a half counts 0.5).
pub static RAINFLOW_CYCLES: Declared = Declared::new("rainflow_cycles", "1", O, RAINFLOW);
/// Full cycles counted.
pub static RAINFLOW_FULL_CYCLES: Declared = Declared::new("rainflow_full_cycles", "1", O, RAINFLOW);
/// Half cycles counted.
pub static RAINFLOW_HALF_CYCLES: Declared = Declared::new("rainflow_half_cycles", "1", O, RAINFLOW);
/// Bins in the histogram.
pub static RAINFLOW_BINS: Declared = Declared::new("rainflow_bins", "1", O, RAINFLOW);
/// The bin width (a setting of `[rainflow]`).
pub static RAINFLOW_BIN_WIDTH: Declared = Declared::new("rainflow_bin_width_kn", "kN", O, RAINFLOW);
/// The gate (a setting of `[rainflow]`).
pub static RAINFLOW_GATE: Declared = Declared::new("rainflow_gate_kn", "kN", O, RAINFLOW);
/// Reversals lost to a full stack.
pub static RAINFLOW_STACK_OVERFLOW: Declared =
    Declared::new("rainflow_stack_overflow", "1", O, RAINFLOW);
/// Cycles clamped into the histogram's edge bins.
pub static RAINFLOW_CLAMPED: Declared = Declared::new("rainflow_clamped", "1", O, RAINFLOW);

// ---- The record's bookkeeping.

/// Repetitions of a block program completed.
pub static BLOCKS_REPETITIONS_COMPLETED: Declared = Declared::new(
    "blocks_repetitions_completed",
    "1",
    O,
    "servotest's own (exec::blocks)",
);
/// Events the event log could not keep.
pub static EVENTS_NOT_RECORDED: Declared = Declared::new("events_not_recorded", "1", O, EXEC);
/// Rows the recorder stored.
pub static ROWS_RECORDED: Declared = Declared::new("rows_recorded", "1", O, RECORDER);
/// Rows the recorder dropped.
pub static ROWS_DROPPED: Declared = Declared::new("rows_dropped", "1", O, RECORDER);
/// Rows the recorder decimated away.
pub static ROWS_SKIPPED: Declared = Declared::new("rows_skipped", "1", O, RECORDER);
/// The largest decimation factor it used.
pub static DECIMATION_FACTOR_MAX: Declared =
    Declared::new("decimation_factor_max", "1", O, RECORDER);

// ---- Settings kept as results.

/// The failure criterion's drop fraction.
pub static FAILURE_DROP_FRACTION: Declared = Declared::new(
    "failure_drop_fraction",
    "1",
    IN,
    "the procedure's end.stiffness_drop_fraction (default 0.5)",
);
/// The test whose final gains this one started from.
pub static INITIAL_GAINS_FROM_TEST: Declared =
    Declared::new("initial_gains_from_test", "1", IN, "mcs.start = \"last\"");
/// The P+I tuning the test used.
pub static PI_TUNING_ID: Declared =
    Declared::new("pi_tuning_id", "1", IN, "servotest's own (tune)");

// ---- The hardware link (rig::link).

/// Median link latency.
pub static LINK_LATENCY_P50: Declared = Declared::new("link_latency_p50_us", "us", LK, LINK);
/// 99th-percentile link latency.
pub static LINK_LATENCY_P99: Declared = Declared::new("link_latency_p99_us", "us", LK, LINK);
/// Largest link latency.
pub static LINK_LATENCY_MAX: Declared = Declared::new("link_latency_max_us", "us", LK, LINK);
/// Samples received.
pub static LINK_SAMPLES_RECEIVED: Declared = Declared::new("link_samples_received", "1", LK, LINK);
/// Commands sent.
pub static LINK_COMMANDS_SENT: Declared = Declared::new("link_commands_sent", "1", LK, LINK);
/// Samples missed.
pub static LINK_MISSED_SAMPLES: Declared = Declared::new("link_missed_samples", "1", LK, LINK);
/// Commands late.
pub static LINK_LATE_COMMANDS: Declared = Declared::new("link_late_commands", "1", LK, LINK);
/// Duplicate packets.
pub static LINK_DUPLICATE_PACKETS: Declared =
    Declared::new("link_duplicate_packets", "1", LK, LINK);
/// Samples out of order.
pub static LINK_REORDERED_SAMPLES: Declared =
    Declared::new("link_reordered_samples", "1", LK, LINK);
/// Sequence jumps rejected.
pub static LINK_REJECTED_JUMPS: Declared = Declared::new("link_rejected_jumps", "1", LK, LINK);
/// Malformed packets.
pub static LINK_MALFORMED_PACKETS: Declared =
    Declared::new("link_malformed_packets", "1", LK, LINK);
/// Packets from another sender.
pub static LINK_FOREIGN_PACKETS: Declared = Declared::new("link_foreign_packets", "1", LK, LINK);
/// The last command, in converter counts.
pub static LINK_LAST_COMMAND_COUNTS: Declared =
    Declared::new("link_last_command_counts", "counts", LK, LINK);

// ---- Families.

/// Offset-yield strength for an offset other than 0.2 % (`rp0.1_mpa`);
/// 0.2 % is [`super::RP02`].
pub static RP_OFFSET: Family = Family::new(
    Param::Number,
    Declared::new("rp{}_mpa", "MPa", O, "ISO 6892-1:2019 3.10.3")
        .flags(&[&FLAG_NO_OFFSET_CROSSING])
        .rounding(Rounding::ToMultiple(1.0)),
);
/// A controller's starting gain (unit: the gain's own, `GainSlot::unit`).
pub static INITIAL_GAIN: Family = Family::new(
    Param::Word,
    Declared::new("initial_gain_{}", "", IN, "the controller's warm start"),
);
/// A controller's final gain (unit: the gain's own).
pub static FINAL_GAIN: Family = Family::new(
    Param::Word,
    Declared::new(
        "final_gain_{}",
        "",
        Group::Controller,
        "thesis 6.11.2 (MCS gains)",
    ),
);
/// When limit {name} first tripped.
pub static LIMIT_FIRST_TRIPPED_AT: Family = Family::new(
    Param::Word,
    Declared::new(
        "limit_{}_first_tripped_at_s",
        "s",
        O,
        "servotest's own (exec::monitor)",
    ),
);
/// How often limit {name} tripped.
pub static LIMIT_TRIPS: Family = Family::new(
    Param::Word,
    Declared::new("limit_{}_trips", "1", O, "servotest's own (exec::monitor)"),
);

/// Block `{n}`'s families, in the order they are stored.
macro_rules! block {
    ($id:ident, $name:literal, $unit:literal, $doc:literal) => {
        #[doc = $doc]
        pub static $id: Family = Family::new(
            Param::Index,
            Declared::new($name, $unit, O, "servotest's own (exec::blocks)"),
        );
    };
}
block!(
    BLOCK_TARGET_AMPLITUDE,
    "block_{}_target_amplitude_kn",
    "kN",
    "Block n's target amplitude."
);
block!(
    BLOCK_TARGET_MEAN,
    "block_{}_target_mean_kn",
    "kN",
    "Block n's target mean."
);
block!(
    BLOCK_CYCLES,
    "block_{}_cycles",
    "1",
    "Cycles run in block n."
);
block!(
    BLOCK_ACHIEVED_AMPLITUDE,
    "block_{}_achieved_amplitude_kn",
    "kN",
    "Block n's settled amplitude."
);
block!(
    BLOCK_ACHIEVED_MEAN,
    "block_{}_achieved_mean_kn",
    "kN",
    "Block n's settled mean."
);
block!(
    BLOCK_AMPLITUDE_ERROR,
    "block_{}_amplitude_error_pct",
    "%",
    "Block n's amplitude error, % of its target amplitude."
);
block!(
    BLOCK_MEAN_ERROR,
    "block_{}_mean_error_pct",
    "%",
    "Block n's mean error, % of its target amplitude."
);
block!(
    BLOCK_MAX_PEAK,
    "block_{}_max_peak_kn",
    "kN",
    "Block n's highest peak."
);
block!(
    BLOCK_MIN_VALLEY,
    "block_{}_min_valley_kn",
    "kN",
    "Block n's lowest valley."
);

/// A strain segment's rate family (analysis::rates, ISO 6892-1:2019 10.3).
macro_rules! rate {
    ($id:ident, $name:literal, $doc:literal) => {
        #[doc = $doc]
        pub static $id: Family = Family::new(
            Param::Index,
            Declared::new($name, "1/s", O, "ISO 6892-1:2019 10.3 (analysis::rates)"),
        );
    };
}
rate!(
    STRAIN_RATE_SET,
    "strain_rate_seg{}_set_per_s",
    "Segment n's set strain rate."
);
rate!(
    STRAIN_RATE,
    "strain_rate_seg{}_per_s",
    "Segment n's mean achieved strain rate."
);
rate!(
    STRAIN_RATE_MIN,
    "strain_rate_seg{}_min_per_s",
    "Segment n's lowest achieved strain rate."
);
rate!(
    STRAIN_RATE_MAX,
    "strain_rate_seg{}_max_per_s",
    "Segment n's highest achieved strain rate."
);
/// Segment n's rate left its ±20 % tolerance.
pub static FLAG_STRAIN_RATE_SEG: Family = Family::new(
    Param::Index,
    Declared::flag("flag_strain_rate_seg{}", "ISO 6892-1:2019 10.3 (±20 %)"),
);

/// Every single declaration of this file, in the order results are shown
/// (life and tracking in their report order).
pub(super) static DECLARED: &[&Declared] = &[
    &CYCLES_TO_FAILURE,
    &RUNOUT,
    &CYCLES_COMPLETED,
    &CYCLES_TO_FAILURE_STIFFNESS,
    &CYCLES_TO_FAILURE_PEAK_LOAD,
    &CYCLES_COUNTED_PEAK_VALLEY,
    &STABLE_CYCLE,
    &STABLE_CYCLE_AMPLITUDE,
    &STABLE_FOUND_CYCLE,
    &STABLE_FOUND_AMPLITUDE,
    &MAX_ABS_AMPLITUDE_ERROR,
    &PEAK_ERROR_LAST_CYCLE,
    &ISE,
    &ISE_KN,
    &RMS_ERROR,
    &MAX_ABS_ERROR,
    &ISE_FIRST_CYCLE,
    &ISE_LAST_CYCLE,
    &PEAK_LOAD,
    &MAX_ABS_STRAIN,
    &VALLEY_ERROR_LAST_CYCLE,
    &COMMAND_AT_LIMIT,
    &AMPLITUDE_CONTROL_TARGET_PEAK,
    &AMPLITUDE_CONTROL_TARGET_VALLEY,
    &AMPLITUDE_CONTROL_COMMAND_AMPLITUDE,
    &AMPLITUDE_CONTROL_COMMAND_MEAN,
    &AMPLITUDE_CONTROL_CONVERGED,
    &AMPLITUDE_CONTROL_CYCLES_TO_CONVERGE,
    &AMPLITUDE_CONTROL_GAVE_UP,
    &AMPLITUDE_CONTROL_FROZEN,
    &AMPLITUDE_CONTROL_STABLE_AMPLITUDE,
    &AMPLITUDE_CONTROL_STABLE_MEAN,
    &AMPLITUDE_CONTROL_STABLE_AMPLITUDE_ERROR,
    &AMPLITUDE_CONTROL_STABLE_MEAN_ERROR,
    &AMPLITUDE_CONTROL_MAX_PEAK_OVERSHOOT,
    &MINER_DAMAGE,
    &RAINFLOW_CYCLES,
    &RAINFLOW_FULL_CYCLES,
    &RAINFLOW_HALF_CYCLES,
    &RAINFLOW_BINS,
    &RAINFLOW_BIN_WIDTH,
    &RAINFLOW_GATE,
    &RAINFLOW_STACK_OVERFLOW,
    &RAINFLOW_CLAMPED,
    &BLOCKS_REPETITIONS_COMPLETED,
    &EVENTS_NOT_RECORDED,
    &ROWS_RECORDED,
    &ROWS_DROPPED,
    &ROWS_SKIPPED,
    &DECIMATION_FACTOR_MAX,
    &FAILURE_DROP_FRACTION,
    &INITIAL_GAINS_FROM_TEST,
    &PI_TUNING_ID,
    &LINK_LATENCY_P50,
    &LINK_LATENCY_P99,
    &LINK_LATENCY_MAX,
    &LINK_SAMPLES_RECEIVED,
    &LINK_COMMANDS_SENT,
    &LINK_MISSED_SAMPLES,
    &LINK_LATE_COMMANDS,
    &LINK_DUPLICATE_PACKETS,
    &LINK_REORDERED_SAMPLES,
    &LINK_REJECTED_JUMPS,
    &LINK_MALFORMED_PACKETS,
    &LINK_FOREIGN_PACKETS,
    &LINK_LAST_COMMAND_COUNTS,
];

/// Every family.
pub(super) static FAMILIES: &[&Family] = &[
    &RP_OFFSET,
    &INITIAL_GAIN,
    &FINAL_GAIN,
    &LIMIT_FIRST_TRIPPED_AT,
    &LIMIT_TRIPS,
    &FLAG_STRAIN_RATE_SEG,
    &BLOCK_TARGET_AMPLITUDE,
    &BLOCK_TARGET_MEAN,
    &BLOCK_CYCLES,
    &BLOCK_ACHIEVED_AMPLITUDE,
    &BLOCK_ACHIEVED_MEAN,
    &BLOCK_AMPLITUDE_ERROR,
    &BLOCK_MEAN_ERROR,
    &BLOCK_MAX_PEAK,
    &BLOCK_MIN_VALLEY,
    &STRAIN_RATE_SET,
    &STRAIN_RATE,
    &STRAIN_RATE_MIN,
    &STRAIN_RATE_MAX,
];
