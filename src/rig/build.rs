//! The rigs servotest ships ([`AnyRig`]), which one runs behind a frame,
//! and building it: the one registration a new rig adds besides its own
//! module and its frame `[model]` kind (`frame::Model`). The frame says
//! what is behind it (a model or a link); `--rig` may swap in the
//! identified plant or a front end.

use super::{
    ActuatorRig, ActuatorSensors, ActuatorSettings, EshParams, EshRig, NominalRig, Reading, Rig,
    RigChoice, RigError, UdpRig,
};
use crate::frame::{ACTUATOR_FRAME, Frame, Model, Scales};
use crate::specimen::Specimen;

/// The rigs servotest ships, as an enum for static dispatch in the loop.
pub enum AnyRig {
    /// Linear identified plant.
    Nominal(Box<NominalRig>),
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

/// What a rig is built from: the frame, its channels, the procedure's
/// rig settings and the specimen.
pub struct RigInputs<'a> {
    /// The frame it runs on.
    pub frame: &'a Frame,
    /// The frame's channels.
    pub scales: Scales,
    /// The rig's parameters on this frame ([`EshParams::on_frame`]: the
    /// frame's physical values and noise, the procedure's numerics and
    /// overrides).
    pub sim: &'a EshParams,
    /// The procedure's `[actuator]` condition.
    pub actuator: &'a ActuatorSettings,
    /// The specimen in the machine (the no-specimen stand-in without one).
    pub specimen: &'a Specimen,
    /// Control interval, s.
    pub interval_s: f64,
    /// Noise seed.
    pub seed: u64,
}

/// Why a rig could not be built, by whose definition is wrong.
#[derive(Debug)]
pub enum BuildError {
    /// The specimen (its material law).
    Specimen(String),
    /// The procedure's rig or actuator settings.
    Settings(String),
    /// The frame (what is behind it).
    Frame(String),
    /// The front end's link.
    Link(super::link::LinkError),
}

impl RigChoice {
    /// What runs behind `frame` for this `--rig`: the frame's own model
    /// (`esh`, the default, or `actuator`, which must meet an `actuator`
    /// model), the identified plant G_p (`nominal`, on a frame with a load
    /// cell), or the front end a `udp://` link names (`--rig udp://...`, or
    /// the frame's `[link]`).
    pub fn on_frame(&self, frame: &Frame) -> Result<RigChoice, String> {
        let own = match (&frame.model, &frame.link) {
            (Some(Model::Esh(_)), _) => RigChoice::Esh,
            (Some(Model::Nominal(_)), _) => RigChoice::Nominal,
            (Some(Model::Actuator(_)), _) => RigChoice::Actuator,
            (None, Some(l)) => l.url.parse::<RigChoice>()?,
            (None, None) => {
                return Err(format!(
                    "frame `{}` has neither a model nor a link",
                    frame.id
                ));
            }
        };
        match self {
            RigChoice::Esh => Ok(own),
            RigChoice::Actuator if own == RigChoice::Actuator => Ok(own),
            RigChoice::Actuator => Err(format!(
                "frame `{}` is not the actuator rig (behind it: {}); use --frame {ACTUATOR_FRAME}",
                frame.id,
                frame.behind()
            )),
            RigChoice::Nominal if frame.channel("load").is_some() => Ok(RigChoice::Nominal),
            RigChoice::Nominal => Err(format!("frame `{}` has no load cell", frame.id)),
            RigChoice::Udp(a) => Ok(RigChoice::Udp(a.clone())),
        }
    }

    /// Whether this rig loads a specimen (the actuator rig and a front end
    /// need none).
    pub fn needs_specimen(&self) -> bool {
        matches!(self, RigChoice::Esh | RigChoice::Nominal)
    }
}

impl AnyRig {
    /// The rig `kind` (resolved by [`RigChoice::on_frame`]) from `inp`.
    pub fn build(kind: &RigChoice, inp: &RigInputs) -> Result<AnyRig, BuildError> {
        let (d, scales, spec) = (inp.interval_s, inp.scales, inp.specimen);
        Ok(match kind {
            RigChoice::Nominal => AnyRig::Nominal(Box::new(NominalRig::on_frame(
                d,
                spec.stiffness_n_per_mm(),
                spec.length_mm,
                spec.gauge_length_mm,
                scales,
            ))),
            RigChoice::Esh => {
                let Some(Model::Esh(_)) = &inp.frame.model else {
                    return Err(BuildError::Frame(format!(
                        "the esh rig needs an esh [model]; behind frame `{}`: {}",
                        inp.frame.id,
                        inp.frame.behind()
                    )));
                };
                AnyRig::Esh(Box::new(
                    EshRig::on_frame(inp.sim.clone(), scales, spec, d, inp.seed)
                        .map_err(BuildError::Specimen)?,
                ))
            }
            RigChoice::Actuator => {
                let sensors = ActuatorSensors {
                    position_noise_v: inp.sim.position_noise_v,
                    quantise: inp.sim.quantise,
                };
                AnyRig::Actuator(Box::new(
                    ActuatorRig::on_frame(inp.actuator.clone(), sensors, scales, d, inp.seed)
                        .map_err(BuildError::Settings)?,
                ))
            }
            RigChoice::Udp(addr) => AnyRig::Link(Box::new(
                UdpRig::connect(addr, d, inp.frame, scales).map_err(BuildError::Link)?,
            )),
        })
    }
}
