//! Rigs: the machine behind one interface, owned by the executive like an
//! OpenHTF plug. `nominal` is the identified linear plant (eq. 6.22),
//! `esh` the nonlinear physical model; `link` is a hardware front end over
//! UDP ([`protocol`], with [`emulator`] as a stand-in) behind the same
//! [`Rig`] trait. `actuator` is the seed's second machine, the
//! electrohydraulic positioning rig (thesis ch. 5, identified plants).
//!
//! Convention: at tick k, [`Rig::read`] reports y(k); the controller computes
//! u(k); [`Rig::apply`] holds u(k) for one control interval, which brings the
//! rig to tick k+1.

mod actuator;
mod emulator;
mod esh;
mod exponential;
#[cfg(test)]
mod frame_file_tests;
mod link;
mod nominal;
pub mod protocol;
mod settings;

pub use actuator::{
    AMPLIFIER_LIMIT_V, ActuatorRig, ActuatorSensors, ActuatorSettings, Condition, Plant3,
    PressureDrop, plant_at_pressure,
};
pub use emulator::{Emulator, EmulatorConfig, EmulatorError, EmulatorHandle, EmulatorStats};
pub use esh::{EshParams, EshRig, Integrator};
pub use link::{LOSS_BUDGET, LOSS_WINDOW_TICKS, LOST_LINK_INTERVALS, LatencyHistogram, UdpRig};
pub use nominal::NominalRig;
pub use settings::MAX_SUPPLY_PRESSURE_MPA;

use std::str::FromStr;

/// Load-cell scale: 1 V = 5 kN (thesis 6.7).
pub const LOAD_KN_PER_V: f64 = 5.0;
/// Stroke LVDT scale, mm per volt. The thesis gives no stroke range; we
/// assume a ±50 mm actuator stroke on ±10 V, typical of a 50 kN frame.
pub const STROKE_MM_PER_V: f64 = 5.0;
/// Extensometer scale, mm per volt: 5 mm range = ±10 V (thesis 7.3.2; docs/reference/thesis.md),
/// i.e. ±2.5 mm over 20 V.
pub const EXTENSOMETER_MM_PER_V: f64 = 0.25;
/// Converter range, volts (12-bit ±10 V D/A and A/D, 6.11).
pub const CONVERTER_RANGE_V: f64 = 10.0;
/// Converter resolution: 4096 counts over 20 V = 204.8 counts per volt.
pub const COUNTS_PER_V: f64 = 204.8;
/// One count, volts: 20 V / 4096 = 5/1024, exact in binary (the double
/// 204.8 is not), so `counts * VOLTS_PER_COUNT` is the converter's exact
/// voltage and a multiplication rather than a division in the loop.
pub const VOLTS_PER_COUNT: f64 = 20.0 / 4096.0;

/// Quantises a voltage to the 12-bit ±10 V converter: counts in [-2048, 2047].
#[inline]
pub fn quantise_12bit(v: f64) -> f64 {
    let counts = round_half_away(v * COUNTS_PER_V).clamp(-2048.0, 2047.0);
    counts * VOLTS_PER_COUNT
}

/// `x.round()` (half away from zero), bit for bit, without the libm call
/// the baseline x86-64 target makes for it (no SSE4.1 `roundsd`): the rig
/// quantises four signals a tick and the call was 3 % of a fatigue run's
/// profile (docs/performance.md). For |x| < 2^52 the truncation through
/// `i64` is exact, so is `a - t` (0 <= a - t < 1), and the sign (-0.0
/// included) is restored by `copysign`; anything else (large, NaN,
/// infinite) takes `f64::round`.
#[inline]
pub fn round_half_away(x: f64) -> f64 {
    let a = x.abs();
    if a < 4_503_599_627_370_496.0 {
        let t = (a as i64) as f64;
        let r = if a - t >= 0.5 { t + 1.0 } else { t };
        r.copysign(x)
    } else {
        x.round()
    }
}

/// `x.floor()`, bit for bit, without the libm call (see
/// [`round_half_away`]): exact through `i64` for 0 <= x < 2^52, which the
/// demand's cycle phase always is; anything else (-0.0 included, whose
/// floor is -0.0) takes `f64::floor`.
#[inline]
pub fn floor_nonnegative(x: f64) -> f64 {
    if x.is_sign_positive() && x < 4_503_599_627_370_496.0 {
        (x as i64) as f64
    } else {
        x.floor()
    }
}

/// One reading of the rig's channels, in converter volts.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Reading {
    /// Load cell, volts (1 V = 5 kN).
    pub load_v: f64,
    /// Stroke LVDT, volts ([`STROKE_MM_PER_V`]).
    pub stroke_v: f64,
    /// Extensometer, volts ([`EXTENSOMETER_MM_PER_V`]).
    pub strain_v: f64,
}

/// A rig fault: the test aborts, the record keeps what was measured.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RigError {
    /// The model state became non-finite (reported, never panicked on).
    #[error("rig model state became non-finite at t = {t_s} s")]
    NonFinite {
        /// Simulated time of the fault.
        t_s: f64,
    },
    /// Any other fault, with a message.
    #[error("{0}")]
    Fault(String),
}

/// The machine seen by the executive.
pub trait Rig {
    /// The channels at the current tick, y(k).
    fn read(&mut self) -> Result<Reading, RigError>;
    /// Holds valve command `u_v` (volts) for one control interval.
    fn apply(&mut self, u_v: f64) -> Result<(), RigError>;
    /// Makes the rig safe (valve to zero). Called by the executive on any end.
    fn make_safe(&mut self) {}
    /// Simulation only: the axial displacement the closing grips impose on
    /// the specimen so far, mm (specimen protect, `[setup]`). Hardware and
    /// the load-only `nominal` plant ignore it.
    fn set_grip_misfit_mm(&mut self, _mm: f64) {}
    /// Parameters for the test record.
    fn describe(&self) -> serde_json::Value;
    /// Results the rig adds to the record when the test ends (for example a
    /// hardware link's latency and packet counts). Default: none.
    fn results(&self) -> Vec<crate::record::ResultValue> {
        Vec::new()
    }
    /// True if the rig is clocked by real hardware time: the loop must then
    /// never wait for the recorder (samples are dropped and counted instead).
    fn real_time(&self) -> bool {
        false
    }
}

/// The rigs servotest ships, as an enum for static dispatch in the loop.
pub enum AnyRig {
    /// Linear identified plant.
    Nominal(NominalRig),
    /// Nonlinear physical model.
    Esh(Box<EshRig>),
    /// A front end over the UDP link (hardware or `rig-emulator`).
    Link(Box<UdpRig>),
    /// The electrohydraulic positioning rig (identified plants, ch. 5).
    Actuator(Box<ActuatorRig>),
}

/// Calls the same method on whichever rig `self` holds (static dispatch).
macro_rules! each_rig {
    ($self:expr, $r:ident => $e:expr) => {
        match $self {
            AnyRig::Nominal($r) => $e,
            AnyRig::Esh($r) => $e,
            AnyRig::Link($r) => $e,
            AnyRig::Actuator($r) => $e,
        }
    };
}

impl Rig for AnyRig {
    #[inline]
    fn read(&mut self) -> Result<Reading, RigError> {
        each_rig!(self, r => r.read())
    }
    #[inline]
    fn apply(&mut self, u_v: f64) -> Result<(), RigError> {
        each_rig!(self, r => r.apply(u_v))
    }
    fn make_safe(&mut self) {
        each_rig!(self, r => r.make_safe())
    }
    fn set_grip_misfit_mm(&mut self, mm: f64) {
        if let AnyRig::Esh(r) = self {
            r.set_grip_misfit_mm(mm)
        }
    }
    fn describe(&self) -> serde_json::Value {
        each_rig!(self, r => r.describe())
    }
    fn results(&self) -> Vec<crate::record::ResultValue> {
        each_rig!(self, r => r.results())
    }
    fn real_time(&self) -> bool {
        each_rig!(self, r => r.real_time())
    }
}

/// Rig choice, as given on the command line.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum RigChoice {
    /// Nonlinear physical model of the ESH machine (default).
    Esh,
    /// The identified linear plant G_p (eq. 6.22).
    Nominal,
    /// A front end over the UDP link at `HOST:PORT` (`udp://HOST:PORT`).
    Udp(String),
    /// The electrohydraulic positioning rig of thesis ch. 5 (no specimen).
    Actuator,
}

impl RigChoice {
    /// True when a clock outside servotest paces the run (the UDP front
    /// end's hardware clock): only then may the recorder drop samples when
    /// the database falls behind. A simulated rig waits for the recorder
    /// instead, so the same seed always gives the same record.
    pub fn has_own_clock(&self) -> bool {
        matches!(self, RigChoice::Udp(_))
    }

    /// The name stored in the record.
    pub fn as_str(&self) -> String {
        match self {
            RigChoice::Esh => "esh".into(),
            RigChoice::Nominal => "nominal".into(),
            RigChoice::Udp(addr) => format!("udp://{addr}"),
            RigChoice::Actuator => "actuator".into(),
        }
    }
}

impl FromStr for RigChoice {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "esh" => Ok(RigChoice::Esh),
            "nominal" => Ok(RigChoice::Nominal),
            "actuator" => Ok(RigChoice::Actuator),
            _ => match s.strip_prefix("udp://") {
                Some(a)
                    if a.rsplit_once(':')
                        .is_some_and(|(h, p)| !h.is_empty() && p.parse::<u16>().is_ok()) =>
                {
                    Ok(RigChoice::Udp(a.to_string()))
                }
                _ => Err(format!(
                    "unknown rig `{s}`: use esh, nominal, actuator or udp://HOST:PORT"
                )),
            },
        }
    }
}

#[cfg(test)]
mod tests {
    use super::{floor_nonnegative, round_half_away};
    use rand::{Rng, SeedableRng};

    /// Bit for bit `f64::round` and `f64::floor` on the edge cases (halves,
    /// the largest double below 0.5, signed zeros, 2^52 and beyond, NaN,
    /// infinities) and on 10^6 seeded random values over the converter's
    /// range and far beyond it.
    #[test]
    fn fast_round_and_floor_equal_the_library_bit_for_bit() {
        let edge = [
            0.0,
            -0.0,
            0.5,
            -0.5,
            1.5,
            -1.5,
            2.5,
            0.49999999999999994,
            -0.49999999999999994,
            2047.5,
            -2048.5,
            4_503_599_627_370_495.5,
            4_503_599_627_370_496.0,
            -4_503_599_627_370_497.0,
            1e300,
            -1e300,
            f64::MIN_POSITIVE,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NAN,
        ];
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let random = (0..1_000_000).map(|i| {
            let scale = [1.0, 4096.0, 1e9, 1e17][i % 4];
            (rng.r#gen::<f64>() * 2.0 - 1.0) * scale
        });
        for x in edge.into_iter().chain(random) {
            assert_eq!(
                round_half_away(x).to_bits(),
                x.round().to_bits(),
                "round({x:e})"
            );
            assert_eq!(
                floor_nonnegative(x).to_bits(),
                x.floor().to_bits(),
                "floor({x:e})"
            );
        }
    }
}
