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
mod build;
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
pub use build::{AnyRig, BuildError, RigInputs};
pub use emulator::{Emulator, EmulatorConfig, EmulatorError, EmulatorHandle, EmulatorStats};
pub use esh::{EshParams, EshRig, Integrator};
pub use link::{LOSS_BUDGET, LOSS_WINDOW_TICKS, LOST_LINK_INTERVALS, LatencyHistogram, UdpRig};
pub use nominal::NominalRig;
pub use settings::MAX_SUPPLY_PRESSURE_MPA;

use std::str::FromStr;

/// One reading of the rig's channels, in converter volts: the frame's
/// channels ([`crate::frame::Scales`]) give their engineering units.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Reading {
    /// Load cell, volts.
    pub load_v: f64,
    /// Stroke LVDT, volts.
    pub stroke_v: f64,
    /// Extensometer, volts.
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
