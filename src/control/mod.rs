//! Controllers: Minimal Control Synthesis (orders 1 and 2), the thesis's
//! discrete P+I and the actuator rig's P+DFB, behind one sample-by-sample
//! interface.
//!
//! Units: a controller's signals are loop units (`frame::Tuning`), its
//! command valve volts; its settings say so (docs/reference/mcs.md,
//! "Units") and check themselves (`crate::settings::Settings`).
//!
//! Convention (shared with `rig`): at tick k the rig reports y(k), the
//! controller computes u(k) from the demand r(k) and y(k), and u(k) is held
//! by the rig until tick k+1. Controllers allocate nothing in [`Controller::step`].

/// The Lyapunov solution and the ZOH, kept here under their old path.
pub use crate::linalg as lyapunov;
mod mcs;
mod pdfb;
mod pi;

pub use mcs::{
    AdaptationLaw, AntiWindup, DEFAULT_ADAPTATION_SCALE_PER_UNIT, GainStart, Mcs, McsDerived,
    McsSettings, OutputWeight, RateScale, ReferenceModel, TransferRule, VelocityEstimate,
};
pub use pdfb::{Pdfb, PdfbSettings};
pub use pi::{Pi, PiSettings};

/// A sample-by-sample load controller.
pub trait Controller {
    /// One tick: demand `r_v` and measurement `y_v` in, both in the loop's
    /// units (the channel's engineering value over the frame's loop unit,
    /// `frame::Tuning`: load volts on `esh-thesis`), valve command in volts
    /// out, already limited to the command limit.
    fn step(&mut self, r_v: f64, y_v: f64) -> f64;
    /// Current gains `[K1, K2, K_r]` (zeros where a controller has none).
    fn gains(&self) -> [f64; 3];
    /// Bumpless transfer into this loop (a mode switch, or the start after
    /// specimen protect) at measurement `y_v`, continuing from the command
    /// the rig holds, `u_last_v`.
    fn transfer(&mut self, y_v: f64, u_last_v: f64);
    /// The output of the controller's own reference model at the last
    /// step, load volts; `None` if it has none (the executive then
    /// measures it against the first-order model of `[mcs]`).
    fn model_output_v(&self) -> Option<f64> {
        None
    }
    /// Which controller this is.
    fn kind(&self) -> ControllerKind;
    /// The gains of [`Controller::gains`] that adapt during a run, as
    /// `(index, name, unit)`: the record keeps their initial and final
    /// values as `initial_gain_{name}` and `final_gain_{name}`. Empty for a
    /// fixed-gain controller.
    fn adaptive_gains(&self) -> &'static [GainSlot] {
        &[]
    }
    /// The settings actually used, with any values derived from them, for
    /// the record's `controller_json`.
    fn settings_json(&self) -> serde_json::Value;
}

/// One adapting gain of a controller: its index in [`Controller::gains`],
/// its name in results (`k1`, `k2`, `kr`) and its unit.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct GainSlot {
    /// Index in `[K1, K2, K_r]`.
    pub index: usize,
    /// Name used in `initial_gain_{name}` and `final_gain_{name}`.
    pub name: &'static str,
    /// Unit of the gain.
    pub unit: &'static str,
}

/// The controllers servotest ships, as an enum so the loop dispatches
/// statically (no virtual call per tick).
/// One controller lives per run, so the size difference of the variants costs nothing.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone)]
pub enum AnyController {
    /// Minimal Control Synthesis.
    Mcs(Mcs),
    /// Proportional plus integral.
    Pi(Pi),
    /// Proportional plus derivative feedback (the actuator rig, 5.16).
    Pdfb(Pdfb),
}

impl Controller for AnyController {
    #[inline]
    fn step(&mut self, r_v: f64, y_v: f64) -> f64 {
        match self {
            AnyController::Mcs(c) => c.step(r_v, y_v),
            AnyController::Pi(c) => c.step(r_v, y_v),
            AnyController::Pdfb(c) => c.step(r_v, y_v),
        }
    }
    #[inline]
    fn gains(&self) -> [f64; 3] {
        match self {
            AnyController::Mcs(c) => c.gains(),
            AnyController::Pi(c) => c.gains(),
            AnyController::Pdfb(c) => c.gains(),
        }
    }
    fn transfer(&mut self, y_v: f64, u_last_v: f64) {
        match self {
            AnyController::Mcs(c) => Controller::transfer(c, y_v, u_last_v),
            AnyController::Pi(c) => Controller::transfer(c, y_v, u_last_v),
            AnyController::Pdfb(c) => Controller::transfer(c, y_v, u_last_v),
        }
    }
    #[inline]
    fn model_output_v(&self) -> Option<f64> {
        match self {
            AnyController::Mcs(c) => Controller::model_output_v(c),
            AnyController::Pi(c) => Controller::model_output_v(c),
            AnyController::Pdfb(c) => Controller::model_output_v(c),
        }
    }
    fn kind(&self) -> ControllerKind {
        match self {
            AnyController::Mcs(c) => c.kind(),
            AnyController::Pi(c) => c.kind(),
            AnyController::Pdfb(c) => c.kind(),
        }
    }
    fn adaptive_gains(&self) -> &'static [GainSlot] {
        match self {
            AnyController::Mcs(c) => c.adaptive_gains(),
            AnyController::Pi(c) => c.adaptive_gains(),
            AnyController::Pdfb(c) => c.adaptive_gains(),
        }
    }
    fn settings_json(&self) -> serde_json::Value {
        match self {
            AnyController::Mcs(c) => c.settings_json(),
            AnyController::Pi(c) => c.settings_json(),
            AnyController::Pdfb(c) => c.settings_json(),
        }
    }
}

/// Controller choice.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum, serde::Serialize, serde::Deserialize,
)]
#[serde(rename_all = "lowercase")]
pub enum ControllerKind {
    /// Minimal Control Synthesis.
    Mcs,
    /// Proportional plus integral.
    Pi,
    /// Proportional plus derivative feedback (the actuator rig, 5.16).
    Pdfb,
}

impl ControllerKind {
    /// Every controller servotest ships, in the order campaigns run them.
    pub const ALL: [ControllerKind; 3] = [
        ControllerKind::Mcs,
        ControllerKind::Pi,
        ControllerKind::Pdfb,
    ];

    /// The name written in definitions, records and on the command line.
    pub fn as_str(self) -> &'static str {
        match self {
            ControllerKind::Mcs => "mcs",
            ControllerKind::Pi => "pi",
            ControllerKind::Pdfb => "pdfb",
        }
    }

    /// The name a figure or a table shows.
    pub fn label(self) -> &'static str {
        match self {
            ControllerKind::Mcs => "MCS",
            ControllerKind::Pi => "P+I",
            ControllerKind::Pdfb => "P+DFB",
        }
    }

    /// The controller a record names (`tests.controller`), if servotest knows it.
    pub fn parse(name: &str) -> Option<ControllerKind> {
        Self::ALL.into_iter().find(|k| k.as_str() == name)
    }

    /// True if its gains change during a run (figures then draw them).
    pub fn adapts(self) -> bool {
        match self {
            ControllerKind::Mcs => true,
            ControllerKind::Pi | ControllerKind::Pdfb => false,
        }
    }
}
