//! The test record: what one run produces, and the types every output shares.
//! Following OpenHTF, the record is the product. A run builds one
//! [`TestHeader`] (configuration snapshots, identity), a stream of
//! [`Sample`]s (one per control tick, or one per cycle for long tests) and,
//! when it ends, a [`TestOutcome`] (status, reason and named [`ResultValue`]s).
//! The SQLite store (`store`) and any other sink consume these types; nothing
//! else defines its own copy of them.

use std::time::Instant;

use serde::{Deserialize, Serialize};

/// How a test ended. Stored as the lowercase string (see [`Status::as_str`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Status {
    /// Still running (or killed before it could finish: see `interrupted`).
    Running,
    /// Ran to its end criterion.
    Completed,
    /// The specimen broke.
    Fractured,
    /// A limit tripped and its action ended the test.
    Limit,
    /// Ctrl-C, or found unfinished when the database was next opened.
    Interrupted,
    /// A rig fault (for example a lost front-end link), or a failed
    /// specimen check (a wrong specimen or rig, caught in the first cycles).
    Aborted,
    /// Ran to its end, but its own checks fail (`analysis::suspect_reasons`:
    /// voided main results, a stop criterion overrun, a stiffness far from
    /// the specimen's, non-finite results); the reason lists them.
    Suspect,
}

impl Status {
    /// Every status, in the order a test can reach them.
    pub const ALL: [Status; 7] = [
        Status::Running,
        Status::Completed,
        Status::Suspect,
        Status::Fractured,
        Status::Limit,
        Status::Interrupted,
        Status::Aborted,
    ];

    /// The string stored in the database and printed in JSON.
    pub fn as_str(self) -> &'static str {
        match self {
            Status::Running => "running",
            Status::Completed => "completed",
            Status::Fractured => "fractured",
            Status::Limit => "limit",
            Status::Interrupted => "interrupted",
            Status::Aborted => "aborted",
            Status::Suspect => "suspect",
        }
    }

    /// Parses the stored string; `None` for anything else.
    pub fn parse(s: &str) -> Option<Status> {
        Some(match s {
            "running" => Status::Running,
            "completed" => Status::Completed,
            "fractured" => Status::Fractured,
            "limit" => Status::Limit,
            "interrupted" => Status::Interrupted,
            "aborted" => Status::Aborted,
            "suspect" => Status::Suspect,
            _ => return None,
        })
    }
}

/// One recorded row. Channels are stored both as the converter volts the
/// controller saw and, where a physical unit is meaningful, in that unit.
///
/// `Copy` and fixed-size so the control loop can hand it to a queue without
/// allocating.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Sample {
    /// Control tick k (0 at the start of the test).
    pub tick: u64,
    /// Time k * interval, in seconds.
    pub t_s: f64,
    /// Demand r(k) in the active loop's volts: load volts (1 V = 5 kN) in
    /// load control, stroke volts in position control, load-equivalent
    /// volts (extensometer volts times the elastic load/strain ratio,
    /// `exec::modes`) in strain control. The `events` of the test say when
    /// the mode changed; a test that never leaves load control has load
    /// volts throughout.
    pub demand_v: f64,
    /// Reference-model output x_m(k), in the same volts as `demand_v`.
    pub model_v: f64,
    /// Measured load y(k), load volts.
    pub load_v: f64,
    /// Measured load y(k) in kN.
    pub load_kn: f64,
    /// Measured actuator stroke in mm.
    pub stroke_mm: f64,
    /// Measured extensometer strain (dimensionless, m/m).
    pub strain: f64,
    /// Valve command u(k) in volts, after the command limit.
    pub command_v: f64,
    /// Adaptive feedback gain K (first element for order 2); 0 for P+I.
    pub gain_k1: f64,
    /// Second element of K for order-2 MCS; 0 otherwise.
    pub gain_k2: f64,
    /// Adaptive feedforward gain K_r; 0 for P+I.
    pub gain_kr: f64,
}

/// Something that happened during a run, at a tick (table `events`): a
/// limit trip and its action, a fracture, a control-mode switch, a segment
/// start, the end of specimen protect, an interruption.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Event {
    /// Control tick.
    pub tick: u64,
    /// Time of the tick, s.
    pub t_s: f64,
    /// What kind of thing happened.
    pub kind: EventKind,
    /// What happened, in words with values and units.
    pub detail: String,
}

/// The kinds of [`Event`]; stored and printed as the lowercase word.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum EventKind {
    /// Specimen protect: the grips close, then the program starts.
    Setup,
    /// A segment of a segment program starts.
    Segment,
    /// A control-mode switch.
    Mode,
    /// A limit tripped (its onset).
    Limit,
    /// An action started or ended (limit action, unload, position hold).
    Action,
    /// A fracture was detected.
    Fracture,
    /// The operator interrupted the test (Ctrl-C).
    Interrupt,
    /// The amplitude control converged, froze or gave up.
    Amplitude,
    /// A check of the test's own validity (the specimen check) failed.
    Check,
    /// The stable cycle of a cyclic test was found (`exec::stable`).
    Stable,
}

impl EventKind {
    /// Every kind, in declaration order.
    pub const ALL: [EventKind; 10] = [
        EventKind::Setup,
        EventKind::Segment,
        EventKind::Mode,
        EventKind::Limit,
        EventKind::Action,
        EventKind::Fracture,
        EventKind::Interrupt,
        EventKind::Amplitude,
        EventKind::Check,
        EventKind::Stable,
    ];

    /// The word stored in the database and printed.
    pub fn as_str(self) -> &'static str {
        match self {
            EventKind::Setup => "setup",
            EventKind::Segment => "segment",
            EventKind::Mode => "mode",
            EventKind::Limit => "limit",
            EventKind::Action => "action",
            EventKind::Fracture => "fracture",
            EventKind::Interrupt => "interrupt",
            EventKind::Amplitude => "amplitude",
            EventKind::Check => "check",
            EventKind::Stable => "stable",
        }
    }

    /// The kind named by `word`, if any.
    pub fn parse(word: &str) -> Option<EventKind> {
        EventKind::ALL.into_iter().find(|k| k.as_str() == word)
    }
}

impl std::fmt::Display for EventKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.pad(self.as_str())
    }
}

impl PartialEq<&str> for EventKind {
    fn eq(&self, other: &&str) -> bool {
        self.as_str() == *other
    }
}

/// A named result with its unit, for example `ise_v2s` in `V^2 s`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ResultValue {
    /// Name, carrying its unit as a suffix (`ise_v2s`, `rms_error_kn`).
    pub name: String,
    /// The value (may be NaN only if the analysis says why in `unit`).
    pub value: f64,
    /// Unit written out (`V^2 s`, `kN`, `1`).
    pub unit: String,
}

impl ResultValue {
    /// A result `name` = `value` in `unit`.
    pub fn new(name: &str, value: f64, unit: &str) -> ResultValue {
        ResultValue {
            name: name.into(),
            value,
            unit: unit.into(),
        }
    }
}

/// Everything known about a test when it starts.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct TestHeader {
    /// Specimen name (file stem, or the path given).
    pub specimen: String,
    /// Procedure name.
    pub procedure: String,
    /// Controller kind: `mcs` or `pi`.
    pub controller: String,
    /// Rig kind: `esh`, `nominal`, or a link URL.
    pub rig: String,
    /// Random seed of the run (noise).
    pub seed: u64,
    /// Snapshot of the resolved procedure, as JSON.
    pub procedure_json: serde_json::Value,
    /// Snapshot of the specimen definition, as JSON.
    pub specimen_json: serde_json::Value,
    /// Snapshot of the controller settings actually used, including derived values, as JSON.
    pub controller_json: serde_json::Value,
    /// Snapshot of the rig parameters, as JSON.
    pub rig_json: serde_json::Value,
}

/// How a test ended.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct TestOutcome {
    /// Final status.
    pub status: Status,
    /// Human-readable reason (`"10 cycles done"`, `"load limit 50 kN"`).
    pub reason: String,
    /// Ticks executed.
    pub ticks: u64,
    /// Simulated (or wall, on hardware) test duration in seconds.
    pub duration_s: f64,
    /// Named results.
    pub results: Vec<ResultValue>,
}

/// One bin of a test's rainflow histogram of measured load (table
/// `rainflow`): ASTM E1049-85 cycles binned by range and mean.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct RainflowBin {
    /// The range bin's upper edge, kN.
    pub range_kn: f64,
    /// The mean bin's centre, kN.
    pub mean_kn: f64,
    /// Cycles in the bin (a half cycle counts 0.5).
    pub count: f64,
}

/// One completed cycle of a cyclic test: the stiffness history and the
/// per-cycle tracking figures (table `cycles`).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct CycleRow {
    /// Cycle number, 1-based.
    pub cycle: u64,
    /// Time of the cycle's last tick, s.
    pub t_end_s: f64,
    /// Highest measured load in the cycle, kN.
    pub peak_kn: f64,
    /// Lowest measured load in the cycle, kN.
    pub valley_kn: f64,
    /// Highest demand in the cycle, kN.
    pub demand_peak_kn: f64,
    /// Lowest demand in the cycle, kN.
    pub demand_valley_kn: f64,
    /// ISE of x_m - y over the cycle, V^2 s.
    pub ise_v2s: f64,
    /// (peak - valley) load over the specimen-extension range, N/mm.
    pub stiffness_n_per_mm: f64,
}

impl CycleRow {
    /// Peak amplitude error: measured peak minus demanded peak, kN.
    pub fn peak_error_kn(&self) -> f64 {
        self.peak_kn - self.demand_peak_kn
    }
    /// Valley amplitude error: measured valley minus demanded valley, kN.
    pub fn valley_error_kn(&self) -> f64 {
        self.valley_kn - self.demand_valley_kn
    }
    /// Load amplitude (peak - valley) / 2, kN.
    pub fn amplitude_kn(&self) -> f64 {
        0.5 * (self.peak_kn - self.valley_kn)
    }
}

/// Where samples go (the SQLite recorder, a vector in tests, nothing in benches).
pub trait SampleSink {
    /// Takes one sample. Called from the control loop: no allocation, no blocking I/O.
    fn push(&mut self, s: &Sample);
    /// Called once per tick with the wall clock, so a sink can flush on time.
    fn tick(&mut self, _now: Instant) {}
    /// Takes a cycle's row when the cycle closes (cyclic tests; the complete
    /// list is in the run's report). Called from the control loop: no
    /// allocation, no blocking; may drop.
    fn cycle(&mut self, _row: &CycleRow) {}
    /// Takes one event, when it happens (rare: limit trips, mode switches,
    /// segment starts). Must not block; may drop (the run's report keeps
    /// every event and the session stores them all at the end).
    fn event(&mut self, _e: &Event) {}
    /// True once the sink can no longer store anything (the recorder's
    /// writer stopped on an error). Checked once per tick: must be cheap
    /// (an atomic load), never block and never allocate. The executive
    /// then stops the test under control and ends it `aborted`.
    fn failed(&self) -> bool {
        false
    }
}

/// A sink that keeps everything in memory (tests, analysis).
impl SampleSink for Vec<Sample> {
    fn push(&mut self, s: &Sample) {
        Vec::push(self, *s)
    }
}

/// A sink that drops everything (benchmarks).
pub struct NullSink;
impl SampleSink for NullSink {
    fn push(&mut self, _s: &Sample) {}
}
