//! The emulator's settings: the frame it serves, the protocol version it
//! speaks, the model behind it and the faults it injects.

use crate::frame::Frame;
use crate::rig::protocol::describe::Description;
use crate::rig::protocol::v2::Wire;
use crate::rig::{ActuatorSettings, AnyRig, BuildError, EshParams, RigChoice, RigInputs};
use crate::specimen::Specimen;

/// What the emulator runs and which faults it injects.
#[derive(Debug, Clone)]
pub struct EmulatorConfig {
    /// The frame it serves: its channels (what it describes in version 2
    /// and how it converts) and its `[model]` (what it runs).
    pub frame: Frame,
    /// The protocol version it speaks ([`Wire::V1`] only for a frame
    /// version 1 can describe).
    pub wire: Wire,
    /// The specimen in the machine (an `esh` or `nominal` model).
    pub specimen: Specimen,
    /// The simulation's numerics (integrator, substeps, quantisation) over
    /// the frame's model, whose physical values and noise are the frame's
    /// ([`EshParams::on_frame`] with nothing given: what a procedure
    /// without a `[rig]` table runs with in-process).
    pub params: EshParams,
    /// The `actuator` model's settings, on a frame whose model is
    /// `actuator` (default: [`ActuatorSettings::default`]; its sensors
    /// from `params.quantise` and the frame's stroke noise).
    pub actuator: Option<ActuatorSettings>,
    /// Noise seed of the model (each session restarts from it).
    pub seed: u64,
    /// Sample interval D, s.
    pub interval_s: f64,
    /// Probability that a sample packet is not sent (seeded, independent
    /// of the model's noise).
    pub drop_rate: f64,
    /// One-way delay added to every sample packet, s.
    pub delay_s: f64,
    /// The front end dies (stops sending and answering, the socket closes)
    /// this long after the first `START`, s.
    pub die_after_s: Option<f64>,
    /// After every n-th sample, send one malformed datagram from the front
    /// end's socket (0: never). For tests of the host's packet validation.
    pub malformed_every: u32,
    /// A session ends (valve to zero) when its host is silent this long, s.
    pub session_timeout_s: f64,
}

impl EmulatorConfig {
    /// [`EmulatorConfig::on_frame`] on the thesis's frame (`esh-thesis`,
    /// D = 0.02 s).
    pub fn new(specimen: Specimen) -> EmulatorConfig {
        EmulatorConfig::on_frame(crate::frame::thesis(), specimen)
    }

    /// Defaults on `frame`: its model with no `[rig]` settings, protocol
    /// version 2, seed 1, the frame's interval, no faults, sessions time
    /// out after 2 s of silence.
    pub fn on_frame(frame: Frame, specimen: Specimen) -> EmulatorConfig {
        EmulatorConfig {
            interval_s: frame.interval_s,
            frame,
            wire: Wire::V2,
            specimen,
            params: EshParams::default(),
            actuator: None,
            seed: 1,
            drop_rate: 0.0,
            delay_s: 0.0,
            die_after_s: None,
            malformed_every: 0,
            session_timeout_s: 2.0,
        }
    }

    /// Checks the settings (and that the model can be built).
    pub fn validate(&self) -> Result<(), String> {
        let d = self.interval_s;
        if !(5e-5..=1.0).contains(&d) {
            return Err(format!("interval_s must be in [5e-5, 1] s, got {d}"));
        }
        if !(0.0..=1.0).contains(&self.drop_rate) {
            return Err(format!(
                "drop rate must be in [0, 1], got {}",
                self.drop_rate
            ));
        }
        if !(0.0..=10.0).contains(&self.delay_s) {
            return Err(format!("delay must be in [0, 10] s, got {}", self.delay_s));
        }
        if let Some(s) = self.die_after_s
            && !(0.0..=MAX_DIE_AFTER_S).contains(&s)
        {
            return Err(format!(
                "die-after must be in [0, {MAX_DIE_AFTER_S}] s (about 11.6 days), got {s}"
            ));
        }
        if !(self.session_timeout_s > 0.0) {
            return Err("session timeout must be > 0 s".into());
        }
        if self.wire == Wire::V1
            && let Some(m) = Description::v1(0, 0).mismatch(&self.frame)
        {
            return Err(format!(
                "protocol version 1 fixes the channels of the frame esh-thesis (12-bit ±10 V, load 5 kN/V, stroke 5 mm/V, strain 0.25 mm/V), and frame `{}` differs: {m}; serve it with --protocol 2",
                self.frame.id
            ));
        }
        self.model().map(|_| ())
    }

    /// A fresh model as configured (each session starts one): the frame's
    /// model built as the session builds it in-process ([`AnyRig::build`]),
    /// so that a clean link run is the in-process run.
    pub(super) fn model(&self) -> Result<AnyRig, String> {
        use crate::frame::Model;
        let f = &self.frame;
        if self.actuator.is_some() && !matches!(f.model, Some(Model::Actuator(_))) {
            return Err(format!(
                "actuator settings need a frame whose model is actuator; frame `{}` has {}",
                f.id,
                f.behind()
            ));
        }
        let kind = match RigChoice::Esh.on_frame(f)? {
            RigChoice::Udp(_) => {
                return Err(format!(
                    "frame `{}` has no [model] to emulate ({})",
                    f.id,
                    f.behind()
                ));
            }
            k => k,
        };
        let actuator = self.actuator.clone().unwrap_or_default();
        let inputs = RigInputs {
            frame: f,
            scales: f.scales(),
            sim: &EshParams::on_frame(f, &f.scales(), &self.params, &|_| false),
            actuator: &actuator,
            specimen: &self.specimen,
            interval_s: self.interval_s,
            seed: self.seed,
        };
        AnyRig::build(&kind, &inputs).map_err(|e| match e {
            BuildError::Specimen(m) | BuildError::Settings(m) | BuildError::Frame(m) => m,
            BuildError::Link(e) => e.to_string(),
        })
    }
}

/// The longest `die_after_s` accepted, s (about 11.6 days: longer than
/// any test, and far inside what a clock instant can hold).
pub const MAX_DIE_AFTER_S: f64 = 1e6;
