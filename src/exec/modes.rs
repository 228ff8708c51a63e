//! Control modes at run time: which loop closes on which channel, and the
//! bumpless transfer between them.
//!
//! Every loop sees its channel in loop units, the frame's engineering units
//! over its `[tuning]` loop unit (`frame::Tuning`): a gain is valve volts
//! per loop unit, the same on a frame with another load cell or converter.
//! On `esh-thesis` the loop unit is 1 V of each channel (5 kN, 5 mm), so
//! the factor is exactly 1 and the loops are the thesis's, bit for bit.
//!
//! * Load: the test's controller (MCS or P+I) on load in loop units
//!   (load volts on the thesis's frame).
//! * Strain: the same controller on the extensometer in load-equivalent
//!   loop units, `c * strain_v`, c = E A s_e / (u_L L_g) (s_e the
//!   extensometer's mm/V, u_L the load unit in N), so in the elastic range
//!   the gains carry over without rescaling.
//! * Position: a fixed-gain P+I on stroke in loop units (`[position]`);
//!   the MCS gains of the load loop are kept and resume on the way back.
//! * After a limit, a fracture or Ctrl-C: a fixed-gain P+I with `[pi]`
//!   ([`ModeLoops::engage_safe`]), as the adaptive loop may have tripped it.
//!
//! A switch starts the new loop at its channel's measured value and the last
//! command (P+I: `preset`; MCS: `transfer`), so the valve does not jump. Why
//! each: see docs/guide/limits-modes-interruption.md, "How the modes run".

use crate::control::{AnyController, Controller, Pi, PiSettings, ReferenceModel};
use crate::frame::Scales;
use crate::procedure::{ControlMode, PositionLoop, TestSpec};
use crate::rig::Reading;
use crate::specimen::Specimen;

/// Load-equivalent loop units per extensometer volt for `specimen` in its
/// elastic range, on the frame of `scales`.
pub fn strain_equivalent(specimen: &Specimen, scales: &Scales) -> f64 {
    // load = E A eps / u_L; strain_v = eps L_g / s_e.
    specimen.modulus_gpa * 1e3 * specimen.area_mm2() * scales.strain.per_v
        / (scales.load_unit_kn * 1e3 * specimen.gauge_length_mm)
}

/// The loops of one run and the mode they are in.
pub struct ModeLoops<'a> {
    mode: ControlMode,
    main: &'a mut AnyController,
    position: Pi,
    safe_pi: Pi,
    safe: bool,
    strain_equiv: f64,
    /// Loop units per load volt and per stroke volt (1 on esh-thesis).
    load_units_per_v: f64,
    stroke_units_per_v: f64,
    /// The valve command's span, ± V.
    valve_span_v: f64,
    reference: ReferenceModel,
    last_u_v: f64,
    xm_v: f64,
    y_v: f64,
}

impl<'a> ModeLoops<'a> {
    /// The loops for `proc`, starting in `mode` at rest.
    pub fn new(
        main: &'a mut AnyController,
        proc: &TestSpec,
        specimen: &Specimen,
        mode: ControlMode,
    ) -> ModeLoops<'a> {
        let PositionLoop {
            kp,
            ki,
            command_limit_v,
        } = proc.position;
        ModeLoops {
            mode,
            main,
            position: Pi::new(
                PiSettings {
                    kp,
                    ki,
                    command_limit_v,
                },
                proc.interval_s,
            ),
            safe_pi: Pi::new(proc.pi, proc.interval_s),
            safe: false,
            strain_equiv: strain_equivalent(specimen, &proc.scales),
            load_units_per_v: proc.scales.load.per_v / proc.scales.load_unit_kn,
            stroke_units_per_v: proc.scales.stroke.per_v / proc.scales.stroke_unit_mm,
            valve_span_v: proc.scales.valve.span_v,
            reference: ReferenceModel::new(proc.mcs.order, proc.mcs.ts_s, proc.interval_s),
            last_u_v: 0.0,
            xm_v: 0.0,
            y_v: 0.0,
        }
    }

    /// The active mode.
    pub fn mode(&self) -> ControlMode {
        self.mode
    }

    /// The test's controller (load and strain control).
    pub fn main(&self) -> &AnyController {
        self.main
    }

    /// The measured value the loop of `mode` closes on, in loop units.
    #[inline]
    pub fn feedback_v(&self, mode: ControlMode, reading: &Reading) -> f64 {
        self.loop_demand_v(mode, mode.channel_v(reading))
    }

    /// Converts volts of `mode`'s channel to the loop's units.
    #[inline]
    fn loop_demand_v(&self, mode: ControlMode, r_channel_v: f64) -> f64 {
        match mode {
            ControlMode::Strain => self.strain_equiv * r_channel_v,
            ControlMode::Load => self.load_units_per_v * r_channel_v,
            ControlMode::Position => self.stroke_units_per_v * r_channel_v,
        }
    }

    /// Bumpless switch to `to` at the current `reading`. Returns true if the mode changed.
    pub fn switch(&mut self, to: ControlMode, reading: &Reading) -> bool {
        if to == self.mode {
            return false;
        }
        let y = self.feedback_v(to, reading);
        match to {
            ControlMode::Position => self.position.preset(self.last_u_v),
            _ if self.safe => self.safe_pi.preset(self.last_u_v),
            ControlMode::Load | ControlMode::Strain => self.main.transfer(y, self.last_u_v),
        }
        self.reference.reset_to(y);
        self.mode = to;
        true
    }

    /// From now on, load and strain control use the fixed-gain P+I
    /// (bumpless: it starts from the last command, and the reference model
    /// restarts at the measured value of the active channel).
    pub fn engage_safe(&mut self, reading: &Reading) {
        if self.safe {
            return;
        }
        self.safe = true;
        if self.mode != ControlMode::Position {
            self.safe_pi.preset(self.last_u_v);
            self.reference.reset_to(self.feedback_v(self.mode, reading));
        }
    }

    /// One tick: demand `r_channel_v` in the volts of the active mode's
    /// channel; returns the valve command, V.
    #[inline]
    pub fn step(&mut self, r_channel_v: f64, reading: &Reading) -> f64 {
        let mode = self.mode;
        let y = self.feedback_v(mode, reading);
        let r = self.loop_demand_v(mode, r_channel_v);
        let u = if mode == ControlMode::Position {
            self.position.step(r, y)
        } else if self.safe {
            self.safe_pi.step(r, y)
        } else {
            self.main.step(r, y)
        };
        // The controller's own reference model if it has one (MCS), else
        // the executive's, so both controllers are measured alike.
        self.xm_v = match (mode, self.safe, self.main.model_output_v()) {
            (ControlMode::Load | ControlMode::Strain, false, Some(xm)) => xm,
            _ => self.reference.step(r)[0],
        };
        self.y_v = y;
        self.last_u_v = u;
        u
    }

    /// [`ModeLoops::step`] plus a trim added to the command (specimen
    /// protect's load relief), clamped to the valve's span; the trimmed
    /// command is what the next bumpless transfer starts from.
    #[inline]
    pub fn step_trimmed(&mut self, r_channel_v: f64, reading: &Reading, trim_v: f64) -> f64 {
        let u =
            (self.step(r_channel_v, reading) + trim_v).clamp(-self.valve_span_v, self.valve_span_v);
        self.last_u_v = u;
        u
    }

    /// Reference-model output x_m of the last step, in the loop's volts.
    #[inline]
    pub fn model_v(&self) -> f64 {
        self.xm_v
    }

    /// Tracking error x_m - y of the last step, in the loop's volts.
    #[inline]
    pub fn error_v(&self) -> f64 {
        self.xm_v - self.y_v
    }

    /// The demand of the last step in the loop's volts, from the channel's.
    #[inline]
    pub fn demand_loop_v(&self, r_channel_v: f64) -> f64 {
        self.loop_demand_v(self.mode, r_channel_v)
    }

    /// The command the rig holds, V.
    pub fn last_command_v(&self) -> f64 {
        self.last_u_v
    }

    /// Gains of the test's controller.
    #[inline]
    pub fn gains(&self) -> [f64; 3] {
        self.main.gains()
    }
}
