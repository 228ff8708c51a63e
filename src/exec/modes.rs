//! Control modes at run time: which loop closes on which channel, and the
//! bumpless transfer between them.
//!
//! * Load: the test's controller (MCS or P+I) on load volts, as in the thesis.
//! * Strain: the same controller on the extensometer in load-equivalent
//!   volts, `c * strain_v`, c = E A s_e / (5000 N/V L_g), s_e = 0.25 mm/V,
//!   so in the elastic range the gains carry over without rescaling.
//! * Position: a fixed-gain P+I on stroke volts (`[position]`); the MCS
//!   gains of the load loop are kept and resume on the way back.
//! * After a limit, a fracture or Ctrl-C: a fixed-gain P+I with `[pi]`
//!   ([`ModeLoops::engage_safe`]), as the adaptive loop may have tripped it.
//!
//! A switch starts the new loop at its channel's measured value and the last
//! command (P+I: `preset`; MCS: `transfer`), so the valve does not jump. Why
//! each: see docs/guide/limits-modes-interruption.md, "How the modes run".

use crate::control::{AnyController, Controller, Pi, PiSettings, ReferenceModel};
use crate::procedure::{ControlMode, PositionLoop, TestSpec};
use crate::rig::{EXTENSOMETER_MM_PER_V, LOAD_KN_PER_V, Reading};
use crate::specimen::Specimen;

/// Load-equivalent volts per extensometer volt for `specimen` in its elastic range.
pub fn strain_equivalent(specimen: &Specimen) -> f64 {
    // load_v = E A eps / 5000; strain_v = eps L_g / 0.25.
    specimen.modulus_gpa * 1e3 * specimen.area_mm2() * EXTENSOMETER_MM_PER_V
        / (LOAD_KN_PER_V * 1e3 * specimen.gauge_length_mm)
}

/// The loops of one run and the mode they are in.
pub struct ModeLoops<'a> {
    mode: ControlMode,
    main: &'a mut AnyController,
    position: Pi,
    safe_pi: Pi,
    safe: bool,
    strain_equiv: f64,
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
            strain_equiv: strain_equivalent(specimen),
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

    /// The measured value the loop of `mode` closes on, in its volts.
    #[inline]
    pub fn feedback_v(&self, mode: ControlMode, reading: &Reading) -> f64 {
        match mode {
            ControlMode::Strain => self.strain_equiv * reading.strain_v,
            _ => mode.channel_v(reading),
        }
    }

    /// Converts a demand in the volts of `mode`'s channel to the loop's volts.
    #[inline]
    fn loop_demand_v(&self, mode: ControlMode, r_channel_v: f64) -> f64 {
        match mode {
            ControlMode::Strain => self.strain_equiv * r_channel_v,
            _ => r_channel_v,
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
    /// protect's load relief), clamped to ±10 V; the trimmed command is
    /// what the next bumpless transfer starts from.
    #[inline]
    pub fn step_trimmed(&mut self, r_channel_v: f64, reading: &Reading, trim_v: f64) -> f64 {
        let u = (self.step(r_channel_v, reading) + trim_v).clamp(
            -crate::rig::CONVERTER_RANGE_V,
            crate::rig::CONVERTER_RANGE_V,
        );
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
