//! Limits with actions, and end criteria (fracture, stiffness drop).
//!
//! Each limit is a threshold on a measured channel with its own action, as on
//! MTS and Instron controllers: `indicate` (note it and carry on), `hold`
//! (hold the active channel where it is), `ramp-to-zero` (unload in load
//! control), `position-hold` (switch to position control and hold the
//! stroke) or `hydraulics-off` (valve to zero at once). Every action other
//! than `indicate` ends the program; the executive keeps the action going
//! for [`Limits::hold_s`] (after the unload, for `ramp-to-zero`), records it,
//! and then turns the hydraulics off. Actions in load or strain control run
//! on the fixed-gain P+I of `[pi]`, never on MCS: the adaptive loop may be
//! what tripped the limit (`exec::modes`).

use std::fmt;
use std::path::Path;

use serde::de::{self, MapAccess, Visitor};
use serde::{Deserialize, Deserializer, Serialize};

use crate::error::DefinitionError;
use crate::record::Sample;

/// What a tripped limit (or a detected fracture, or Ctrl-C) makes the machine do.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum LimitAction {
    /// Note it in the record and carry on.
    Indicate,
    /// Hold the active control channel at its value when the limit tripped.
    Hold,
    /// Switch (bumplessly) to load control and ramp the load to zero at
    /// [`Limits::unload_rate_kn_per_s`], then hold it there.
    RampToZero,
    /// Switch (bumplessly) to position control and hold the stroke.
    PositionHold,
    /// Valve to zero, hydraulics off, end the test at once. `stop` is the
    /// name earlier versions of servotest used for it.
    #[serde(alias = "stop")]
    HydraulicsOff,
}

impl LimitAction {
    /// The name written in definitions and records.
    pub fn as_str(self) -> &'static str {
        match self {
            LimitAction::Indicate => "indicate",
            LimitAction::Hold => "hold",
            LimitAction::RampToZero => "ramp-to-zero",
            LimitAction::PositionHold => "position-hold",
            LimitAction::HydraulicsOff => "hydraulics-off",
        }
    }
}

/// What the machine does on a detected fracture: the two [`LimitAction`]s
/// that are safe on a broken specimen (holding load, or ramping it to
/// zero, would drive the actuator into its stops chasing a load it can no
/// longer reach; merely indicating would do the same).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum FractureAction {
    /// Switch (bumplessly) to position control, hold the stroke for
    /// [`EndCriteria::fracture_hold_s`], then hydraulics off.
    PositionHold,
    /// Valve to zero, hydraulics off, end the test at once (`stop` is the
    /// name earlier versions of servotest used for it).
    #[serde(alias = "stop")]
    HydraulicsOff,
}

/// How a cyclic test ends on a failure criterion (a stiffness or
/// load-amplitude drop): `[end] on_failure`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum FailureAction {
    /// Ramp the load to zero under control (the fixed-gain P+I in load
    /// control, at `limits.unload_rate_kn_per_s`), hold `limits.hold_s`,
    /// then hydraulics off: a cracked specimen comes out unloaded, as a lab
    /// ends a test. The default.
    #[default]
    Unload,
    /// Valve to zero, hydraulics off, at once (what servotest did before).
    HydraulicsOff,
}

/// Which per-cycle quantity must be steady for the stable cycle:
/// `[end] stable_on`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum StableOn {
    /// The load amplitude (peak - valley) / 2 (the default).
    #[default]
    LoadAmplitude,
    /// The cycle stiffness (load range over extension range).
    Stiffness,
    /// Both: a cycle is stable when neither moves.
    Both,
}

impl StableOn {
    /// The word used in the procedure file.
    pub fn as_str(self) -> &'static str {
        match self {
            StableOn::LoadAmplitude => "load-amplitude",
            StableOn::Stiffness => "stiffness",
            StableOn::Both => "both",
        }
    }
}

/// One limit: the largest allowed absolute value and, optionally, its own
/// action. In TOML either a number (`load_kn = 47.5`, using
/// [`Limits::action`]) or a table (`stroke_mm = { max = 48, action =
/// "position-hold" }`); the load and stroke limits may instead be a share
/// of the frame's capacity (`load_kn = { capacity_pct = 95 }`), which
/// [`Limits::check_frame`] turns into `max` on the frame the test runs on.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct LimitSpec {
    /// Threshold on the absolute value, in the limit's unit (NaN until a
    /// `capacity_pct` limit meets its frame).
    pub max: f64,
    /// Action; `None` takes [`Limits::action`].
    #[serde(skip_serializing_if = "Option::is_none")]
    pub action: Option<LimitAction>,
    /// The threshold as a percentage of the frame's capacity (`[capacity]`
    /// of the frame file), load and stroke limits only.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub capacity_pct: Option<f64>,
}

impl From<f64> for LimitSpec {
    fn from(max: f64) -> Self {
        LimitSpec {
            max,
            action: None,
            capacity_pct: None,
        }
    }
}

impl LimitSpec {
    /// `pct` % of the frame's capacity, with the limits' action.
    pub fn of_capacity(pct: f64) -> LimitSpec {
        LimitSpec {
            max: f64::NAN,
            action: None,
            capacity_pct: Some(pct),
        }
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct LimitTable {
    #[serde(default)]
    max: Option<f64>,
    #[serde(default)]
    capacity_pct: Option<f64>,
    #[serde(default)]
    action: Option<LimitAction>,
}

impl<'de> Deserialize<'de> for LimitSpec {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = LimitSpec;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("a number, or a table { max = NUMBER, action = \"indicate\" | \"hold\" | \"ramp-to-zero\" | \"position-hold\" | \"hydraulics-off\" }")
            }
            fn visit_f64<E: de::Error>(self, v: f64) -> Result<LimitSpec, E> {
                Ok(v.into())
            }
            fn visit_i64<E: de::Error>(self, v: i64) -> Result<LimitSpec, E> {
                Ok((v as f64).into())
            }
            fn visit_u64<E: de::Error>(self, v: u64) -> Result<LimitSpec, E> {
                Ok((v as f64).into())
            }
            fn visit_map<A: MapAccess<'de>>(self, map: A) -> Result<LimitSpec, A::Error> {
                let t = LimitTable::deserialize(de::value::MapAccessDeserializer::new(map))?;
                if t.max.is_none() && t.capacity_pct.is_none() {
                    return Err(de::Error::custom(
                        "a limit table needs `max` (the limit's unit) or `capacity_pct` (% of the frame's capacity)",
                    ));
                }
                Ok(LimitSpec {
                    max: t.max.unwrap_or(f64::NAN),
                    action: t.action,
                    capacity_pct: t.capacity_pct,
                })
            }
        }
        d.deserialize_any(V)
    }
}

/// Per-procedure limits on the measured channels (absolute values).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Limits {
    /// Load limit, kN. Default: 95 % of the frame's force capacity
    /// (47.5 kN of the ±50 kN cell on esh-thesis, 6.7), so the limit can
    /// trip before the channel saturates.
    pub load_kn: Option<LimitSpec>,
    /// Stroke limit, mm. Default: 96 % of the frame's stroke capacity (48
    /// mm, inside the ±50 mm end stops on esh-thesis).
    pub stroke_mm: Option<LimitSpec>,
    /// Strain limit (m/m). Default none.
    pub strain: Option<LimitSpec>,
    /// Tracking-error limit |x_m - y|, in kN of load (in load control; in
    /// the active channel's load-equivalent volts times 5 kN/V otherwise).
    /// Default none.
    pub tracking_error_kn: Option<LimitSpec>,
    /// How long the tracking error must have been past `tracking_error_kn`
    /// before the limit trips, s (the time over leaks away with a 1 s time
    /// constant while the error is back inside, `exec::monitor`). Default 0.35,
    /// the settling time the thesis asks of both loops (t_s of the reference
    /// model, 6.11.2; the P+I's dominant root -11 rad/s, 6.11.1), so a square
    /// demand's edge does not trip it. 0 trips at once. See
    /// docs/guide/limits-modes-interruption.md, "Why the procedure defaults".
    pub tracking_error_persist_s: f64,
    /// Compression limit, kN: trips when the load falls below -max (a bar
    /// under test in tension pushed into compression, which can buckle it
    /// or load the grips the wrong way). Signed, unlike the others.
    /// Default none; every tensile procedure ships one.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub compression_kn: Option<LimitSpec>,
    /// Action of limits that do not name their own. Default `hydraulics-off`.
    pub action: LimitAction,
    /// How long a `hold`, `ramp-to-zero` (after reaching zero) or
    /// `position-hold` action is kept, and recorded, before the executive
    /// turns the hydraulics off and ends the test, s. Default 1 (a batch
    /// executive has no operator to hand the machine to; one second shows
    /// in the record that the hold settled).
    pub hold_s: f64,
    /// Unloading rate of `ramp-to-zero` and of the controlled unload on
    /// Ctrl-C, kN/s. Default 10 (a 47.5 kN load is gone in under 5 s).
    pub unload_rate_kn_per_s: f64,
}

impl Default for Limits {
    fn default() -> Self {
        Limits {
            load_kn: Some(LimitSpec::of_capacity(95.0)),
            stroke_mm: Some(LimitSpec::of_capacity(96.0)),
            strain: None,
            tracking_error_kn: None,
            compression_kn: None,
            tracking_error_persist_s: TRACKING_ERROR_PERSIST_S,
            action: LimitAction::HydraulicsOff,
            hold_s: 1.0,
            unload_rate_kn_per_s: 10.0,
        }
    }
}

/// The limits in the order [`Trip::index`] counts them.
pub const LIMIT_NAMES: [&str; 5] = [
    "load_kn",
    "stroke_mm",
    "strain",
    "tracking_error_kn",
    "compression_kn",
];

/// A tripped limit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Trip {
    /// Which limit (`load_kn`, `stroke_mm`, `strain`, `tracking_error_kn`,
    /// `compression_kn`).
    pub limit: &'static str,
    /// Position of `limit` in [`LIMIT_NAMES`].
    pub index: usize,
    /// Measured value.
    pub value: f64,
    /// Limit value.
    pub threshold: f64,
    /// The action this limit takes.
    pub action: LimitAction,
}

impl Trip {
    /// The comparison that tripped, in words: `|strain| = 0.2451 > 0.245`,
    /// or for the signed compression limit `load_kn = -0.5100 < -0.5`.
    pub fn comparison(&self) -> String {
        if self.limit == "compression_kn" {
            format!("load_kn = {:.4} < -{}", -self.value, self.threshold)
        } else {
            format!("|{}| = {:.4} > {}", self.limit, self.value, self.threshold)
        }
    }
}

/// Default of [`Limits::tracking_error_persist_s`], s.
pub const TRACKING_ERROR_PERSIST_S: f64 = 0.35;

/// The slowest unload `limits.unload_rate_kn_per_s` accepts, kN/s: 47.5 kN
/// (the default load limit, 95 % of the cell) is unloaded within 95 s, so
/// a controlled unload always ends in a time an operator waits for.
pub const MIN_UNLOAD_RATE_KN_PER_S: f64 = 0.5;

impl Limits {
    /// The action of every limit that is set (its own or [`Limits::action`]).
    pub fn actions(&self) -> impl Iterator<Item = LimitAction> + '_ {
        self.specs()
            .into_iter()
            .flatten()
            .map(|s| s.action.unwrap_or(self.action))
    }

    fn specs(&self) -> [Option<LimitSpec>; 5] {
        [
            self.load_kn,
            self.stroke_mm,
            self.strain,
            self.tracking_error_kn,
            self.compression_kn,
        ]
    }

    /// Whether `s` (or the tracking error) exceeds any limit: the loop's
    /// fast path, the same comparisons as [`Limits::check_all`] without
    /// building its trips (the full check was 5 % of a fatigue run's
    /// profile while nothing tripped).
    #[inline]
    pub fn any_exceeded(&self, s: &Sample, tracking_error_kn: f64) -> bool {
        self.specs()
            .iter()
            .zip(checked_values(s, tracking_error_kn))
            .any(|(spec, v)| spec.is_some_and(|spec| v > spec.max))
    }

    /// Every limit that `s` exceeds, by [`LIMIT_NAMES`] index (fixed size,
    /// nothing allocated: the loop calls this every tick). `tracking_error_kn`
    /// is the active loop's x_m - y in kN (load-equivalent in strain control).
    pub fn check_all(&self, s: &Sample, tracking_error_kn: f64) -> [Option<Trip>; 5] {
        let values = checked_values(s, tracking_error_kn);
        let specs = self.specs();
        std::array::from_fn(|index| match specs[index] {
            Some(spec) if values[index] > spec.max => Some(Trip {
                limit: LIMIT_NAMES[index],
                index,
                value: values[index],
                threshold: spec.max,
                action: spec.action.unwrap_or(self.action),
            }),
            _ => None,
        })
    }

    /// The first limit that `s` exceeds, if any, taking the tracking error
    /// as `model_v - load_v` (load control). The executive calls
    /// `check_all` with the error of the active mode; this form is for tests.
    #[cfg(test)]
    pub fn check(&self, s: &Sample) -> Option<Trip> {
        let u_kn = crate::frame::Scales::thesis().load_unit_kn;
        let e_kn = (s.model_v - s.load_v) * u_kn;
        self.check_all(s, e_kn).into_iter().flatten().next()
    }

    /// A `capacity_pct` limit becomes that share of the capacity of the
    /// frame of `scales` (a load limit on a frame without a load cell is
    /// dropped).
    pub fn on_capacity(&mut self, scales: &crate::frame::Scales) {
        let on = |spec: &mut Option<LimitSpec>, capacity: f64| {
            if let Some(s) = spec
                && let Some(p) = s.capacity_pct
            {
                if capacity > 0.0 {
                    s.max = p / 100.0 * capacity;
                } else {
                    *spec = None;
                }
            }
        };
        on(&mut self.load_kn, scales.force_capacity_kn);
        on(&mut self.stroke_mm, scales.stroke_capacity_mm);
    }

    /// The limits on the frame of `scales` ([`Limits::on_capacity`]), and a
    /// load limit above the range of the frame's load cell (its
    /// converter's span at its sensitivity; ±50 kN on esh-thesis, 6.7)
    /// refused: the channel saturates there, so it could never trip.
    /// The error names no file: it is `limits.load_kn`'s, which the caller
    /// places in its procedure file.
    pub fn check_frame(
        &mut self,
        scales: &crate::frame::Scales,
        frame: &str,
    ) -> Result<(), String> {
        self.on_capacity(scales);
        let range_kn = scales.load.range();
        match self.load_kn {
            Some(LimitSpec { max, .. }) if scales.load.present && max > range_kn => Err(format!(
                "must be at most the load cell's range on frame `{frame}`, {range_kn} kN (±{} V at {} kN/V), got {max}",
                scales.load.span_v,
                scales.load.per_v.abs()
            )),
            _ => Ok(()),
        }
    }

    pub(crate) fn validate(&self, file: &Path, text: &str) -> Result<(), DefinitionError> {
        for (i, (name, spec)) in LIMIT_NAMES.iter().zip(self.specs()).enumerate() {
            if let Some(LimitSpec {
                capacity_pct: Some(p),
                ..
            }) = spec
            {
                let why = if i > 1 {
                    Some("capacity_pct is for the load_kn and stroke_mm limits only (the frame's capacities)".to_string())
                } else if !(p > 0.0 && p <= 100.0) {
                    Some(format!("capacity_pct must be in (0, 100] %, got {p}"))
                } else {
                    None
                };
                if let Some(why) = why {
                    return Err(DefinitionError::field(
                        file,
                        text,
                        &format!("limits.{name}"),
                        why,
                    ));
                }
                continue;
            }
            if let Some(LimitSpec { max: v, .. }) = spec
                && !(v > 0.0 && v.is_finite())
            {
                return Err(DefinitionError::field(
                    file,
                    text,
                    &format!("limits.{name}"),
                    format!("must be a positive number, got {v}"),
                ));
            }
        }
        if !(0.0..=60.0).contains(&self.tracking_error_persist_s) {
            return Err(DefinitionError::field(
                file,
                text,
                "limits.tracking_error_persist_s",
                format!(
                    "must be between 0 and 60 s, got {}",
                    self.tracking_error_persist_s
                ),
            ));
        }
        if !(0.0..=3600.0).contains(&self.hold_s) {
            return Err(DefinitionError::field(
                file,
                text,
                "limits.hold_s",
                format!("must be between 0 and 3600 s, got {}", self.hold_s),
            ));
        }
        if !(self.unload_rate_kn_per_s >= MIN_UNLOAD_RATE_KN_PER_S
            && self.unload_rate_kn_per_s.is_finite())
        {
            return Err(DefinitionError::field(
                file,
                text,
                "limits.unload_rate_kn_per_s",
                format!(
                    "must be a finite number of at least {MIN_UNLOAD_RATE_KN_PER_S} kN/s (a controlled unload must end), got {}",
                    self.unload_rate_kn_per_s
                ),
            ));
        }
        Ok(())
    }
}

/// End criteria besides the demand's own end.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct EndCriteria {
    /// Fracture: |load| below this fraction of the peak |load| seen, while
    /// the demand is above half its peak. Default 0.02 (ISO 6892-1 Annex A's 2 %).
    pub fracture_load_fraction: f64,
    /// ... for at least this long, s. Default 0.05.
    pub fracture_confirm_s: f64,
    /// ... once the peak |load| has passed this, kN. Default 1.
    pub fracture_min_peak_kn: f64,
    /// Fracture: |load|, loaded in the direction of the demand, collapses
    /// to below (1 - this fraction) of its previous value in one tick while
    /// the demand holds or rises, and stays below that for
    /// `fracture_confirm_s`. Default 0.8: a broken bar unloads within one
    /// control interval; the confirmation keeps ringing and a chattering loop
    /// from reading as a fracture (docs/guide/limits-modes-interruption.md,
    /// "Why the procedure defaults"). Set to 1 to disable.
    pub fracture_drop_fraction: f64,
    /// What the machine does on a detected fracture: `position-hold`
    /// (default: a load loop chasing a broken specimen drives the actuator
    /// into its stops) or `hydraulics-off`.
    pub on_fracture: FractureAction,
    /// How long the position hold after a fracture is kept and recorded
    /// before the hydraulics go off, s. Default 1.
    pub fracture_hold_s: f64,
    /// Cyclic tests: end when the per-cycle stiffness has fallen by this
    /// fraction of its reference (the largest of the first 10 cycles).
    /// Default none. The end is acted on by `on_failure`.
    pub stiffness_drop_fraction: Option<f64>,
    /// The stable cycle (`exec::stable`): the first cycle at which each of
    /// the last `stable_window_cycles` cycles lies within this band, plus
    /// or minus percent of the window's mean, in the quantity of
    /// `stable_on`. Default 2 %, twice the converged amplitude control's 1 %;
    /// with it on, the window starts once it has converged, given up or
    /// frozen. No standard fixes the band (ASTM E606 takes the half-life cycle
    /// after the test; we need it during it).
    pub stable_band_pct: f64,
    /// ... over this many consecutive cycles. Default 20 (2 s at 10 Hz),
    /// at most 10 000.
    pub stable_window_cycles: u32,
    /// ... in this quantity: `load-amplitude` (default), `stiffness` or
    /// `both`. The stable stiffness is the window's mean either way. The
    /// default is the amplitude because the cycle stiffness of al-d10 at
    /// 4 kN scatters by about +-5 % with the converters' quantisation
    /// (`procedure::AmplitudeControl`), beyond a 2 % band; a wider band
    /// for `stiffness` is the procedure's choice.
    pub stable_on: StableOn,
    /// End when a cycle's load amplitude has fallen this many percent below
    /// the stable cycle's (the usual end under strain or stroke control,
    /// where the load falls as the crack grows). Default none; acts only
    /// once the stable cycle is found, by `on_failure`.
    pub load_amplitude_drop_pct: Option<f64>,
    /// End when a cycle's stiffness has fallen this many percent below the
    /// stable cycle's. Default none; acts only once the stable cycle is
    /// found, by `on_failure`.
    pub stiffness_drop_pct: Option<f64>,
    /// What ends the test on a stiffness or load-amplitude drop: `unload`
    /// (default: the load ramped to zero under control, then hydraulics
    /// off) or `hydraulics-off`.
    pub on_failure: FailureAction,
    /// The specimen check: the test ends (`aborted`, load ramped to zero)
    /// when the stiffness measured in its first cycles (or the first half
    /// of a ramp's elastic range) is further than this from the specimen's
    /// expected stiffness, and a completed test whose stored stiffness is
    /// far from it is `suspect`, percent. Default 15; 0 turns both off. The choice is
    /// explained in `exec::check`.
    pub stiffness_check_pct: f64,
    /// Cyclic tests: a test that reaches this many cycles without failing
    /// ends as a runout (status `completed`, result `runout` = 1; ISO 1099
    /// calls it a run-out, conventionally 10^7 cycles for steels). Default
    /// none. When `cycles` is smaller the test ends at `cycles` instead (a
    /// cycle end, not a runout).
    pub runout_cycles: Option<f64>,
}

impl Default for EndCriteria {
    fn default() -> Self {
        EndCriteria {
            fracture_load_fraction: 0.02,
            fracture_confirm_s: 0.05,
            fracture_min_peak_kn: 1.0,
            fracture_drop_fraction: 0.8,
            on_fracture: FractureAction::PositionHold,
            fracture_hold_s: 1.0,
            stiffness_drop_fraction: None,
            stable_band_pct: 2.0,
            stable_window_cycles: 20,
            stable_on: StableOn::LoadAmplitude,
            load_amplitude_drop_pct: None,
            stiffness_drop_pct: None,
            on_failure: FailureAction::Unload,
            stiffness_check_pct: 15.0,
            runout_cycles: None,
        }
    }
}

impl EndCriteria {
    pub(crate) fn validate(&self, file: &Path, text: &str) -> Result<(), DefinitionError> {
        let in01 = |f: &str, v: f64| {
            if v > 0.0 && v < 1.0 {
                Ok(())
            } else {
                Err(DefinitionError::field(
                    file,
                    text,
                    f,
                    format!("must be between 0 and 1, got {v}"),
                ))
            }
        };
        in01("end.fracture_load_fraction", self.fracture_load_fraction)?;
        if let Some(v) = self.stiffness_drop_fraction {
            in01("end.stiffness_drop_fraction", v)?;
        }
        for (f, v) in [
            ("end.load_amplitude_drop_pct", self.load_amplitude_drop_pct),
            ("end.stiffness_drop_pct", self.stiffness_drop_pct),
            ("end.stable_band_pct", Some(self.stable_band_pct)),
        ] {
            if let Some(v) = v
                && !(v > 0.0 && v < 100.0)
            {
                return Err(DefinitionError::field(
                    file,
                    text,
                    f,
                    format!("must be between 0 and 100 % (exclusive), got {v}"),
                ));
            }
        }
        if !(2..=10_000).contains(&self.stable_window_cycles) {
            return Err(DefinitionError::field(
                file,
                text,
                "end.stable_window_cycles",
                format!(
                    "must be between 2 and 10000 cycles, got {}",
                    self.stable_window_cycles
                ),
            ));
        }
        if !(0.0..=100.0).contains(&self.stiffness_check_pct) {
            return Err(DefinitionError::field(
                file,
                text,
                "end.stiffness_check_pct",
                format!(
                    "must be between 0 (no specimen check) and 100 %, got {}",
                    self.stiffness_check_pct
                ),
            ));
        }
        if let Some(n) = self.runout_cycles
            && !(n >= 1.0 && n.is_finite())
        {
            return Err(DefinitionError::field(
                file,
                text,
                "end.runout_cycles",
                format!("must be a number of cycles >= 1, got {n}"),
            ));
        }
        if !(self.fracture_drop_fraction > 0.0 && self.fracture_drop_fraction <= 1.0) {
            return Err(DefinitionError::field(
                file,
                text,
                "end.fracture_drop_fraction",
                format!(
                    "must be above 0 and at most 1 (1 disables the one-tick criterion), got {}",
                    self.fracture_drop_fraction
                ),
            ));
        }
        for (f, v) in [
            ("end.fracture_confirm_s", self.fracture_confirm_s),
            ("end.fracture_hold_s", self.fracture_hold_s),
        ] {
            if !(0.0..=3600.0).contains(&v) {
                return Err(DefinitionError::field(
                    file,
                    text,
                    f,
                    format!("must be between 0 and 3600 s, got {v}"),
                ));
            }
        }
        if !(self.fracture_min_peak_kn >= 0.0 && self.fracture_min_peak_kn.is_finite()) {
            return Err(DefinitionError::field(
                file,
                text,
                "end.fracture_min_peak_kn",
                format!("must be >= 0, got {}", self.fracture_min_peak_kn),
            ));
        }
        Ok(())
    }
}

/// The magnitudes the limits compare, by [`LIMIT_NAMES`] index.
#[inline]
fn checked_values(s: &Sample, tracking_error_kn: f64) -> [f64; 5] {
    [
        s.load_kn.abs(),
        s.stroke_mm.abs(),
        s.strain.abs(),
        tracking_error_kn.abs(),
        -s.load_kn,
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn limits_trip_on_magnitude() {
        let mut l = Limits {
            strain: Some(0.05.into()),
            tracking_error_kn: Some(2.0.into()),
            ..Default::default()
        };
        l.on_capacity(&crate::frame::Scales::thesis());
        assert_eq!(l.load_kn.unwrap().max, 47.5);
        assert_eq!(l.stroke_mm.unwrap().max, 48.0);
        let mut s = Sample {
            load_kn: 47.0,
            load_v: 9.8,
            model_v: 9.8,
            stroke_mm: -10.0,
            ..Default::default()
        };
        assert_eq!(l.check(&s), None);
        s.load_kn = -50.5;
        assert_eq!(l.check(&s).unwrap().limit, "load_kn");
        s.load_kn = 0.0;
        s.stroke_mm = -48.1;
        assert_eq!(l.check(&s).unwrap().limit, "stroke_mm");
        s.stroke_mm = 0.0;
        s.strain = -0.06;
        assert_eq!(l.check(&s).unwrap().limit, "strain");
        s.strain = 0.0;
        s.model_v = 9.8 + 0.5; // 2.5 kN error
        let t = l.check(&s).unwrap();
        assert_eq!(t.limit, "tracking_error_kn");
        assert!((t.value - 2.5).abs() < 1e-9);
    }
}
