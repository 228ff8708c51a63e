//! The checks of a [`ProcedureFile`]'s values: each error names the file,
//! the line, the field and what is allowed. Which keys belong to which
//! program is [`super::program`]'s business.

use std::path::Path;

use super::file::{ProcedureFile, Waveform};
use super::{MAX_CYCLES, MAX_SUPPLY_PRESSURE_MPA, blocks, check_offset_pct, segments, spectrum};
use crate::error::DefinitionError;

/// The file and text a procedure is validated against, for its errors.
struct Check<'a> {
    /// The file the procedure came from.
    file: &'a Path,
    /// The file's text (for the line of a field).
    text: &'a str,
}

impl Check<'_> {
    /// An error at `field` with `msg`.
    fn err(&self, field: &str, msg: String) -> DefinitionError {
        DefinitionError::field(self.file, self.text, field, msg)
    }

    /// Checks that `v` is a positive finite number.
    fn pos(&self, field: &str, v: f64) -> Result<(), DefinitionError> {
        if v > 0.0 && v.is_finite() {
            Ok(())
        } else {
            Err(self.err(field, format!("must be a positive number, got {v}")))
        }
    }

    /// Checks that `v` is at most `max` (`why` says where the bound comes from).
    fn at_most(&self, field: &str, v: f64, max: f64, why: &str) -> Result<(), DefinitionError> {
        if v <= max {
            Ok(())
        } else {
            // 1e300 as written, not as 301 digits.
            let got = if v.abs() >= 1e9 {
                format!("{v:e}")
            } else {
                v.to_string()
            };
            Err(self.err(field, format!("must be at most {max} ({why}), got {got}")))
        }
    }
}

impl ProcedureFile {
    /// Checks every value of the file (`text` gives the lines of its errors).
    pub fn validate(&self, file: &Path, text: &str) -> Result<(), DefinitionError> {
        let c = Check { file, text };
        self.validate_timing(&c)?;
        self.validate_waveform(&c)?;
        self.validate_cycle_bounds(&c)?;
        self.validate_amplitude_per_specimen(&c)?;
        self.validate_mean(&c)?;
        self.validate_mcs(&c)?;
        self.validate_pi(&c)?;
        self.validate_pdfb(&c)?;
        self.validate_rig(&c)?;
        if let Err(m) = self.actuator.validate() {
            let field = m
                .split_whitespace()
                .next()
                .unwrap_or("actuator")
                .to_string();
            return Err(c.err(&field, m));
        }
        self.validate_analysis(&c)?;
        if let Some(class) = self.calibration_class {
            c.pos("calibration_class", class)?;
        }
        segments::validate_modes(self.setup.as_ref(), &self.position, file, text)?;
        self.limits.validate(file, text)?;
        self.end.validate(file, text)?;
        self.amplitude_control.validate(file, text)?;
        self.rainflow.validate(file, text)?;
        blocks::validate_program_keys(self, file, text)
    }

    /// Checks `frequency_hz` and `cycles` against the loop, whatever the
    /// waveform (a value that is given is never nonsense, used or not).
    fn validate_cycle_bounds(&self, c: &Check) -> Result<(), DefinitionError> {
        // Peak and valley detection needs two samples a half cycle: at
        // least 4 ticks a cycle (the Nyquist rate is 2).
        if let Some(f) = self.frequency_hz {
            c.at_most(
                "frequency_hz",
                f,
                0.25 / self.interval_s,
                "a quarter of the loop rate 1/interval_s: 4 ticks a cycle at least",
            )?;
        }
        if let Some(n) = self.cycles {
            c.at_most(
                "cycles",
                n,
                MAX_CYCLES,
                "a gigacycle test, the longest fatigue tests run",
            )?;
        }
        Ok(())
    }

    /// Checks `interval_s` (positive, 1e-5 to 1 s) and `duration_s`.
    fn validate_timing(&self, c: &Check) -> Result<(), DefinitionError> {
        c.pos("interval_s", self.interval_s)?;
        // Servohydraulic loops close at 1-10 kHz (the thesis at 50 Hz):
        // below 10 us no controller's converters keep up, and the run's
        // tick count would be astronomical.
        if self.interval_s < 1e-5 {
            return Err(c.err(
                "interval_s",
                format!("must be at least 1e-5 s (100 kHz), got {}", self.interval_s),
            ));
        }
        if self.interval_s > 1.0 {
            return Err(c.err(
                "interval_s",
                format!("must be at most 1 s, got {}", self.interval_s),
            ));
        }
        if let Some(d) = self.duration_s {
            c.pos("duration_s", d)?;
        }
        // The ring is allocated before the loop: at most 10 minutes of ticks.
        let ring_s = self.record.ring_s;
        if !(0.0..=600.0).contains(&ring_s) {
            return Err(c.err(
                "record.ring_s",
                format!("must be between 0 and 600 s, got {ring_s}"),
            ));
        }
        Ok(())
    }

    /// Checks the keys the chosen `waveform` needs (segments, `[ramp]` or cyclic).
    fn validate_waveform(&self, c: &Check) -> Result<(), DefinitionError> {
        match self.waveform {
            Waveform::Segments => segments::validate_segments(&self.segment, c.file, c.text),
            Waveform::Ramp => self.validate_ramp(c),
            Waveform::Sweep => self.validate_sweep(c),
            Waveform::Blocks => blocks::validate(self, c.file, c.text),
            Waveform::Spectrum => spectrum::validate(self, c.file, c.text),
            _ => self.validate_cyclic(c),
        }
    }

    /// Checks `waveform = "sweep"`: the `[sweep]` table (positive band below
    /// Nyquist, rising, positive length) and one amplitude key.
    fn validate_sweep(&self, c: &Check) -> Result<(), DefinitionError> {
        let Some(s) = &self.sweep else {
            return Err(c.err(
                "sweep",
                "waveform = \"sweep\" needs a [sweep] table with start_hz, end_hz and sweep_s"
                    .into(),
            ));
        };
        s.check(self.interval_s).map_err(|(f, m)| c.err(f, m))?;
        self.validate_amplitude(c)
    }

    /// Checks the `[ramp]` table of waveform `ramp`.
    fn validate_ramp(&self, c: &Check) -> Result<(), DefinitionError> {
        let Some(r) = &self.ramp else {
            return Err(c.err(
                "ramp",
                "waveform = \"ramp\" needs a [ramp] table with stress_rate_mpa_per_s".into(),
            ));
        };
        c.pos("ramp.stress_rate_mpa_per_s", r.stress_rate_mpa_per_s)?;
        if r.stop_strain.is_none() && r.stop_force_kn.is_none() {
            return Err(c.err("ramp", "needs stop_strain or stop_force_kn".into()));
        }
        if let Some(v) = r.stop_strain {
            c.pos("ramp.stop_strain", v)?;
        }
        if let Some(v) = r.stop_force_kn {
            c.pos("ramp.stop_force_kn", v)?;
        }
        Ok(())
    }

    /// Checks the frequency, cycles and amplitude keys of the cyclic waveforms.
    fn validate_cyclic(&self, c: &Check) -> Result<(), DefinitionError> {
        c.pos("frequency_hz", self.frequency_hz.unwrap_or(f64::NAN))
            .map_err(|e| DefinitionError {
                message: format!("{} (cyclic waveforms need it)", e.message),
                ..e
            })?;
        c.pos("cycles", self.cycles.unwrap_or(f64::NAN))
            .map_err(|e| DefinitionError {
                message: format!("{} (cyclic waveforms need it)", e.message),
                ..e
            })?;

        self.validate_amplitude(c)
    }

    /// Checks that exactly one amplitude key (or a per-specimen table) is given and positive.
    fn validate_amplitude(&self, c: &Check) -> Result<(), DefinitionError> {
        let given = [
            self.amplitude_v.is_some(),
            self.amplitude_kn.is_some(),
            self.amplitude_mpa.is_some(),
        ]
        .iter()
        .filter(|b| **b)
        .count();
        if given > 1 {
            return Err(c.err(
                "amplitude_v",
                "give only one of amplitude_v, amplitude_kn, amplitude_mpa".into(),
            ));
        }
        if given == 0 && self.amplitude_per_specimen_kn.is_empty() {
            return Err(c.err(
                "amplitude_v",
                "cyclic waveforms need amplitude_v, amplitude_kn, amplitude_mpa or [amplitude_per_specimen_kn]".into(),
            ));
        }
        for (f, v) in [
            ("amplitude_v", self.amplitude_v),
            ("amplitude_kn", self.amplitude_kn),
            ("amplitude_mpa", self.amplitude_mpa),
        ] {
            if let Some(v) = v {
                c.pos(f, v)?;
            }
        }
        Ok(())
    }

    /// Checks that every `[amplitude_per_specimen_kn]` entry is a positive load.
    fn validate_amplitude_per_specimen(&self, c: &Check) -> Result<(), DefinitionError> {
        // A per-specimen amplitude is a load like the others: positive.
        for (name, v) in &self.amplitude_per_specimen_kn {
            let f = format!("amplitude_per_specimen_kn.{name}");
            if !(*v > 0.0 && v.is_finite()) {
                let mut e = c.err(&f, format!("must be a positive number of kN, got {v}"));
                // `line_of_key` looks for `[amplitude_per_specimen_kn]` then `name =`;
                // a quoted name (`"al-d10" = 4.5`) is found the same way.
                e.line = e
                    .line
                    .or_else(|| crate::error::line_of_key(c.text, "amplitude_per_specimen_kn"));
                return Err(e);
            }
        }
        Ok(())
    }

    /// Checks `mean_kn` and `r_ratio` (finite, below 1, not both).
    fn validate_mean(&self, c: &Check) -> Result<(), DefinitionError> {
        if let Some(m) = self.mean_kn
            && !m.is_finite()
        {
            return Err(c.err("mean_kn", format!("must be a finite number of kN, got {m}")));
        }
        if self.mean_kn.is_some() && self.r_ratio.is_some() {
            return Err(c.err("r_ratio", "give mean_kn or r_ratio, not both".into()));
        }
        if let Some(r) = self.r_ratio
            && !(r < 1.0 && r.is_finite())
        {
            return Err(c.err("r_ratio", format!("must be below 1, got {r}")));
        }
        Ok(())
    }

    /// Checks the `[mcs]` keys, ending with the derivation of the law at `interval_s`.
    fn validate_mcs(&self, c: &Check) -> Result<(), DefinitionError> {
        let m = &self.mcs;
        if !(m.order == 1 || m.order == 2) {
            return Err(c.err("mcs.order", format!("must be 1 or 2, got {}", m.order)));
        }
        c.pos("mcs.ts_s", m.ts_s)?;
        // The reference model (5.3) settles in ts_s: faster than two loop
        // ticks, its discrete pole leaves the unit circle's useful range and
        // the error model is meaningless (ts_s = 1e-300 gave ISE = inf).
        if m.ts_s < 2.0 * self.interval_s {
            return Err(c.err(
                "mcs.ts_s",
                format!(
                    "must be at least two loop intervals, 2 x interval_s = {} s, got {}",
                    2.0 * self.interval_s,
                    m.ts_s
                ),
            ));
        }
        c.pos("mcs.alpha", m.alpha)?;
        if !(m.beta >= 0.0 && m.beta.is_finite()) {
            return Err(c.err("mcs.beta", format!("must be >= 0, got {}", m.beta)));
        }
        c.pos("mcs.adaptation_scale_per_v", m.adaptation_scale_per_v)?;
        c.pos("mcs.norm_rho_v", m.norm_rho_v)?;
        c.pos("mcs.norm_ref_v", m.norm_ref_v)?;
        c.pos("mcs.norm_ref_order2_v", m.norm_ref_order2_v)?;
        c.pos("mcs.norm_release_s", m.norm_release_s)?;
        if !(m.k0.is_empty() || m.k0.len() == usize::from(m.order)) {
            return Err(c.err(
                "mcs.k0",
                format!(
                    "must list {} gain(s), one per state of the order-{} law, or be empty (zero), got {}",
                    m.order,
                    m.order,
                    m.k0.len()
                ),
            ));
        }
        if let Some(v) = m.k0.iter().find(|v| !v.is_finite()) {
            return Err(c.err("mcs.k0", format!("must be finite numbers, got {v}")));
        }
        if !m.kr0.is_finite() {
            return Err(c.err("mcs.kr0", format!("must be a finite number, got {}", m.kr0)));
        }
        // EMCS (3.4): N is a gain that may be 0 (off), xi divides |y_e|.
        if !(m.emcs_n_v >= 0.0 && m.emcs_n_v.is_finite()) {
            return Err(c.err(
                "mcs.emcs_n_v",
                format!("must be >= 0 V, got {}", m.emcs_n_v),
            ));
        }
        // Leakage lambda (sigma-modification): 0 is off; lambda D must stay
        // below 1 for the decay factor 1 - lambda D to be a decay.
        if !(m.leakage_per_s >= 0.0 && m.leakage_per_s * self.interval_s < 1.0) {
            return Err(c.err(
                "mcs.leakage_per_s",
                format!(
                    "must be >= 0 per second and below 1/interval_s = {} per second, got {}",
                    1.0 / self.interval_s,
                    m.leakage_per_s
                ),
            ));
        }
        c.pos("mcs.emcs_xi", m.emcs_xi)?;
        c.pos("mcs.command_limit_v", m.command_limit_v)?;
        c.pos("mcs.velocity_filter_hz", m.velocity_filter_hz)?;
        if m.output_weight == crate::control::OutputWeight::Rig && m.order != 2 {
            return Err(c.err(
                "mcs.output_weight",
                "\"rig\" ([16/t_s^2, 4/t_s], thesis 5.20) needs mcs.order = 2; use \"lyapunov\" at order 1".into(),
            ));
        }
        if m.derive(self.interval_s).is_err() {
            return Err(c.err(
                "mcs.q",
                format!("must list {} positive diagonal entries", m.order),
            ));
        }
        Ok(())
    }

    /// Checks the `[pi]` keys.
    fn validate_pi(&self, c: &Check) -> Result<(), DefinitionError> {
        c.pos("pi.kp", self.pi.kp)?;
        if !(self.pi.ki >= 0.0 && self.pi.ki.is_finite()) {
            return Err(c.err("pi.ki", format!("must be >= 0, got {}", self.pi.ki)));
        }
        c.pos("pi.command_limit_v", self.pi.command_limit_v)?;
        Ok(())
    }

    /// Checks the `[pdfb]` keys.
    fn validate_pdfb(&self, c: &Check) -> Result<(), DefinitionError> {
        c.pos("pdfb.kp", self.pdfb.kp)?;
        if !(self.pdfb.kd >= 0.0 && self.pdfb.kd.is_finite()) {
            return Err(c.err("pdfb.kd", format!("must be >= 0 s, got {}", self.pdfb.kd)));
        }
        c.pos("pdfb.command_limit_v", self.pdfb.command_limit_v)
    }

    /// Checks the `[rig]` overrides of the `esh` model's parameters.
    fn validate_rig(&self, c: &Check) -> Result<(), DefinitionError> {
        c.pos("rig.supply_pressure_mpa", self.rig.supply_pressure_mpa)?;
        for (f, v) in [
            ("rig.supply_pressure_mpa", self.rig.supply_pressure_mpa),
            (
                "rig.rated_supply_pressure_mpa",
                self.rig.rated_supply_pressure_mpa,
            ),
        ] {
            c.at_most(
                f,
                v,
                MAX_SUPPLY_PRESSURE_MPA,
                "700 bar, the top rating of industrial hydraulics",
            )?;
        }
        c.pos("rig.max_substep_s", self.rig.max_substep_s)?;
        // The model takes ceil(interval_s / max_substep_s) substeps a tick:
        // below 1 us a 1-s interval would need more than a million.
        if self.rig.max_substep_s < 1e-6 {
            return Err(c.err(
                "rig.max_substep_s",
                format!("must be at least 1e-6 s, got {}", self.rig.max_substep_s),
            ));
        }
        // The physical model's parameters (rig::esh): the pressures, the
        // piston area, the oil's bulk modulus and volume, the mass, the valve
        // bandwidth and the stroke are physically positive (the calibration
        // divides by the volume and the area); damping, frame stiffness
        // (0 = rigid) and noise may be zero, never negative.
        let r = &self.rig;
        for (f, v) in [
            ("rig.rated_supply_pressure_mpa", r.rated_supply_pressure_mpa),
            ("rig.piston_area_mm2", r.piston_area_mm2),
            ("rig.oil_bulk_modulus_mpa", r.oil_bulk_modulus_mpa),
            ("rig.oil_volume_mm3", r.oil_volume_mm3),
            ("rig.moving_mass_kg", r.moving_mass_kg),
            ("rig.valve_bandwidth_rad_s", r.valve_bandwidth_rad_s),
            ("rig.stroke_limit_mm", r.stroke_limit_mm),
        ] {
            c.pos(f, v)?;
        }
        for (f, v) in [
            ("rig.damping_n_s_per_m", r.damping_n_s_per_m),
            ("rig.frame_stiffness_n_per_mm", r.frame_stiffness_n_per_mm),
            ("rig.load_noise_v", r.load_noise_v),
            ("rig.stroke_noise_v", r.stroke_noise_v),
            ("rig.strain_noise_v", r.strain_noise_v),
            ("rig.position_noise_v", r.position_noise_v),
        ] {
            if !(v >= 0.0 && v.is_finite()) {
                return Err(c.err(f, format!("must be a number >= 0, got {v}")));
            }
        }
        Ok(())
    }

    /// Checks the `[analysis]` keys.
    fn validate_analysis(&self, c: &Check) -> Result<(), DefinitionError> {
        check_offset_pct(self.analysis.offset_pct).map_err(|m| c.err("analysis.offset_pct", m))?;
        if let Some(e) = self.analysis.modulus_gpa {
            c.pos("analysis.modulus_gpa", e)?;
        }
        Ok(())
    }
}
