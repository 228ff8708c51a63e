//! The checks of a [`ProcedureFile`]'s values: each error names the file,
//! the line, the field and what is allowed. Which keys belong to which
//! program is [`super::program`]'s business.

use std::path::Path;

use super::file::{ProcedureFile, Waveform};
use super::{MAX_CYCLES, blocks, check_offset_pct, segments, spectrum};
use crate::error::DefinitionError;
use crate::settings::{SettingError, Settings};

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

    /// Checks the table `s` at loop interval `interval_s`; a bad value is
    /// placed at its key as the file writes it (an old alias included).
    fn settings<T: Settings>(&self, s: &T, interval_s: f64) -> Result<(), DefinitionError> {
        s.check(interval_s)
            .map_err(|e| setting_error::<T>(self.file, self.text, e))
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

/// `e` of a `T` table in `text` of `file`: the field is the dotted key as
/// written (today's, or an old alias the file uses), at its line.
pub(crate) fn setting_error<T: Settings>(
    file: &Path,
    text: &str,
    e: SettingError,
) -> DefinitionError {
    let dotted = |k: &str| {
        if k.is_empty() {
            T::TABLE.to_string()
        } else {
            format!("{}.{k}", T::TABLE)
        }
    };
    let written = T::KEY_ALIASES
        .iter()
        .filter(|(new, _)| *new == e.key)
        .flat_map(|(_, old)| old.iter())
        .map(|old| dotted(old))
        .find(|k| crate::error::line_of_key(text, k).is_some());
    let field = written.unwrap_or_else(|| dotted(&e.key));
    DefinitionError::field(file, text, &field, e.message)
}

impl ProcedureFile {
    /// Checks every value of the file (`text` gives the lines of its errors).
    pub fn validate(&self, file: &Path, text: &str) -> Result<(), DefinitionError> {
        let c = Check { file, text };
        self.validate_timing(&c)?;
        self.validate_waveform(&c)?;
        self.validate_cycle_bounds(&c)?;
        self.validate_amplitude_per_specimen(&c)?;
        if let Some(frame) = &self.volts_frame {
            if self.amplitude_v.is_none() {
                return Err(c.err(
                    "volts_frame",
                    format!("names the frame whose volts amplitude_v is in, but there is no amplitude_v (got volts_frame = {frame:?}); an amplitude in kN or MPa needs none"),
                ));
            }
            if frame.trim().is_empty() || frame.chars().any(char::is_whitespace) {
                return Err(c.err(
                    "volts_frame",
                    format!("must be a frame id (`esh-thesis`), got {frame:?}"),
                ));
            }
        }
        self.validate_mean(&c)?;
        self.validate_settings(&c)?;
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

    /// Checks each component's settings table with its own
    /// [`Settings::check`]: the one registration a new controller or rig
    /// adds its table to.
    fn validate_settings(&self, c: &Check) -> Result<(), DefinitionError> {
        let d = self.interval_s;
        c.settings(&self.mcs, d)?;
        c.settings(&self.pi, d)?;
        c.settings(&self.pdfb, d)?;
        c.settings(&self.rig, d)?;
        c.settings(&self.actuator, d)
    }

    /// The settings checks of [`ProcedureFile::validate`] alone, of a file
    /// from `file` whose settings a frame has filled in (no text: the
    /// errors have no line).
    pub(super) fn validate_settings_at(&self, file: &Path) -> Result<(), DefinitionError> {
        let c = Check { file, text: "" };
        self.validate_settings(&c)?;
        segments::validate_modes(self.setup.as_ref(), &self.position, file, "")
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
