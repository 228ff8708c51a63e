//! Spectrum loading: the `[spectrum]` of a `waveform = "spectrum"`
//! procedure, a measured load history from a CSV file (time and load, or
//! turning points), read when the procedure loads, and the generator that
//! plays it at the stated rate, `repeat` times ([`SpectrumProgram`]).
//!
//! - `time-load`: the file's clock divided by `speed`, linearly
//!   interpolated; a repetition ends one last-row interval after the last
//!   row, back at the first row's value.
//! - `turning-points`: one reversal a row at `reversals_per_s`, each a
//!   haversine a + (b - a)(1 - cos(pi s))/2 from the last point.
//!
//! The history starts from 0 kN (one interval or reversal leads to the
//! first point), so the demand has no step. More:
//! docs/guide/blocks-spectrum-rainflow.md, "How the demand is generated".

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::error::DefinitionError;
use crate::frame::ChannelScale;

/// How the file gives the history.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum SpectrumFormat {
    /// Time and load columns.
    TimeLoad,
    /// Load column only, one turning point a row.
    TurningPoints,
}

/// The `[spectrum]` table.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SpectrumSettings {
    /// The CSV file, relative to the procedure's folder (or absolute).
    pub file: PathBuf,
    /// `time-load` or `turning-points`.
    pub format: SpectrumFormat,
    /// The header of the time column, s (`time-load`). Default `t_s`.
    #[serde(default = "time_column")]
    pub time_column: String,
    /// The header of the load column, kN. Default `load_kn`.
    #[serde(default = "load_column")]
    pub load_column: String,
    /// `time-load`: the playing speed over the file's clock (2 plays it in
    /// half the time). Default 1.
    #[serde(default = "one")]
    pub speed: f64,
    /// `turning-points`: reversals per second (two reversals a cycle).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reversals_per_s: Option<f64>,
    /// Factor on every load of the file. Default 1.
    #[serde(default = "one")]
    pub scale: f64,
}

fn time_column() -> String {
    "t_s".into()
}
fn load_column() -> String {
    "load_kn".into()
}
fn one() -> f64 {
    1.0
}

/// Checks the `[spectrum]` table of waveform `spectrum` and `repeat`.
pub(super) fn validate(
    p: &super::ProcedureFile,
    file: &Path,
    text: &str,
) -> Result<(), DefinitionError> {
    let Some(s) = &p.spectrum else {
        return Err(DefinitionError::field(
            file,
            text,
            "spectrum",
            "waveform = \"spectrum\" needs a [spectrum] table with file and format",
        ));
    };
    s.validate(file, text)?;
    if p.repeat == Some(0) {
        return Err(DefinitionError::field(
            file,
            text,
            "repeat",
            "must be a whole number >= 1, got 0",
        ));
    }
    Ok(())
}

/// The most rows a spectrum file may have (10^7: hours of a 1 kHz record).
pub const MAX_SPECTRUM_ROWS: usize = 10_000_000;

/// The largest spectrum file, bytes (1 GB; 10^7 rows take about 200 MB).
pub const MAX_SPECTRUM_BYTES: u64 = 1 << 30;

/// A history as read: (time s, load kN) per row; turning points get t = row index.
pub type History = Vec<(f64, f64)>;

impl SpectrumSettings {
    /// The file, resolved against the folder of `procedure_file`.
    pub fn path(&self, procedure_file: &Path) -> PathBuf {
        if self.file.is_absolute() {
            self.file.clone()
        } else {
            procedure_file
                .parent()
                .unwrap_or(Path::new("."))
                .join(&self.file)
        }
    }

    /// Checks the settings (file `file`, text `text`: the procedure's).
    pub(super) fn validate(&self, file: &Path, text: &str) -> Result<(), DefinitionError> {
        let e =
            |f: &str, m: String| DefinitionError::field(file, text, &format!("spectrum.{f}"), m);
        let pos = |f: &str, v: f64| {
            if v > 0.0 && v.is_finite() {
                Ok(())
            } else {
                Err(e(f, format!("must be a positive number, got {v}")))
            }
        };
        pos("speed", self.speed)?;
        if !self.scale.is_finite() {
            return Err(e(
                "scale",
                format!("must be a finite number, got {}", self.scale),
            ));
        }
        match (self.format, self.reversals_per_s) {
            (SpectrumFormat::TurningPoints, None) => Err(e(
                "reversals_per_s",
                "format = \"turning-points\" needs reversals_per_s (two reversals a cycle)".into(),
            )),
            (SpectrumFormat::TurningPoints, Some(r)) => pos("reversals_per_s", r),
            (SpectrumFormat::TimeLoad, Some(_)) => Err(e(
                "reversals_per_s",
                "is for format = \"turning-points\"; a time-load history plays at `speed`".into(),
            )),
            (SpectrumFormat::TimeLoad, None) => Ok(()),
        }
    }

    /// Reads the history from `path`, the `[spectrum] file` of the
    /// procedure `procedure_file`. Every error names the file, the line and
    /// the column, and the procedure.
    pub fn read(&self, path: &Path, procedure_file: &Path) -> Result<History, DefinitionError> {
        let err = |line: Option<usize>, m: String| DefinitionError {
            file: path.to_path_buf(),
            line,
            field: None,
            message: format!(
                "{m} (the [spectrum] file of {}, relative to its folder)",
                procedure_file.display()
            ),
        };
        // A regular file of at most 1 GB: not a device or a FIFO that never ends.
        match std::fs::metadata(path) {
            Ok(m) if !m.is_file() => {
                return Err(err(
                    None,
                    "cannot read the spectrum file: not a regular file".into(),
                ));
            }
            Ok(m) if m.len() > MAX_SPECTRUM_BYTES => {
                return Err(err(
                    None,
                    format!(
                        "the spectrum file has {} bytes, more than {MAX_SPECTRUM_BYTES}",
                        m.len()
                    ),
                ));
            }
            _ => {}
        }
        let f = std::fs::File::open(path)
            .map_err(|e| err(None, format!("cannot read the spectrum file: {e}")))?;
        let mut rd = csv::ReaderBuilder::new()
            .flexible(true)
            .comment(Some(b'#'))
            .from_reader(f);
        let header = rd
            .headers()
            .map_err(|e| err(Some(1), format!("cannot read the header row: {e}")))?
            .clone();
        let col = |name: &str| {
            header.iter().position(|h| h.trim() == name).ok_or_else(|| {
                err(
                    Some(1),
                    format!(
                        "no column `{name}` in the header (columns: {}); name it with [spectrum] {}",
                        header.iter().collect::<Vec<_>>().join(", "),
                        if name == self.load_column { "load_column" } else { "time_column" }
                    ),
                )
            })
        };
        let load_i = col(&self.load_column)?;
        let time_i = match self.format {
            SpectrumFormat::TimeLoad => Some(col(&self.time_column)?),
            SpectrumFormat::TurningPoints => None,
        };
        let mut out: History = Vec::new();
        for rec in rd.records() {
            let rec = rec.map_err(|e| {
                let line = e.position().map(|p| p.line() as usize);
                err(line, format!("malformed CSV row: {e}"))
            })?;
            let line = rec.position().map(|p| p.line() as usize);
            if rec.iter().all(|c| c.trim().is_empty()) {
                continue;
            }
            let cell = |i: usize, name: &str| -> Result<f64, DefinitionError> {
                let c = rec.get(i).unwrap_or("").trim();
                match c.parse::<f64>() {
                    Ok(v) if v.is_finite() => Ok(v),
                    _ => Err(err(
                        line,
                        format!("column `{name}`: `{c}` is not a finite number"),
                    )),
                }
            };
            let load = cell(load_i, &self.load_column)? * self.scale;
            let t = match time_i {
                Some(i) => cell(i, &self.time_column)?,
                None => out.len() as f64,
            };
            if let Some(&(t0, _)) = out.last()
                && t <= t0
            {
                return Err(err(
                    line,
                    format!(
                        "column `{}`: time {t} s is not after the row before ({t0} s); times must increase",
                        self.time_column
                    ),
                ));
            }
            if out.len() >= MAX_SPECTRUM_ROWS {
                return Err(err(line, format!("more than {MAX_SPECTRUM_ROWS} rows")));
            }
            out.push((t, load));
        }
        if out.len() < 2 {
            return Err(err(
                None,
                format!("needs at least 2 rows of data, got {}", out.len()),
            ));
        }
        Ok(out)
    }
}

/// The running state of a spectrum (allocates nothing per tick): points in
/// (program time s, load V), one repetition, with the lead-in from zero.
#[derive(Debug, Clone)]
pub struct SpectrumProgram {
    points: Vec<(f64, f64)>,
    haversine: bool,
    /// One repetition, s.
    pub period_s: f64,
    /// Repetitions.
    pub repeat: u64,
    lead_s: f64,
    interval_s: f64,
    tick: u64,
    seg: usize,
    rep: u64,
    done: bool,
    last_v: f64,
}

impl SpectrumProgram {
    /// The history `h` of `s`, played `repeat` times at loop interval `interval_s`.
    pub fn new(
        s: &SpectrumSettings,
        h: &[(f64, f64)],
        repeat: u64,
        interval_s: f64,
        load: &ChannelScale,
    ) -> Self {
        let (haversine, points): (bool, Vec<(f64, f64)>) = match s.format {
            SpectrumFormat::TimeLoad => {
                let t0 = h.first().map_or(0.0, |p| p.0);
                (
                    false,
                    h.iter()
                        .map(|&(t, l)| ((t - t0) / s.speed, load.to_v(l)))
                        .collect(),
                )
            }
            SpectrumFormat::TurningPoints => {
                let r = s.reversals_per_s.unwrap_or(1.0);
                (
                    true,
                    h.iter()
                        .enumerate()
                        .map(|(i, &(_, l))| (i as f64 / r, load.to_v(l)))
                        .collect(),
                )
            }
        };
        let n = points.len();
        // The closing interval back to the first point (and the lead-in).
        let last_dt = if n >= 2 {
            points[n - 1].0 - points[n - 2].0
        } else {
            1.0
        };
        let period_s = points.last().map_or(0.0, |p| p.0) + last_dt;
        SpectrumProgram {
            points,
            haversine,
            period_s,
            repeat,
            lead_s: last_dt,
            interval_s,
            tick: 0,
            seg: 0,
            rep: 0,
            done: false,
            last_v: 0.0,
        }
    }

    /// The whole program's length, s (lead-in and every repetition).
    pub fn total_s(&self) -> f64 {
        self.lead_s + self.period_s * self.repeat as f64
    }

    /// The largest |load| of the history, V.
    pub fn peak_v(&self) -> f64 {
        self.points.iter().map(|p| p.1.abs()).fold(0.0, f64::max)
    }

    /// True once every repetition has been played.
    pub fn done(&self) -> bool {
        self.done
    }

    fn shape(&self, a: f64, b: f64, s: f64) -> f64 {
        let s = s.clamp(0.0, 1.0);
        if self.haversine {
            a + (b - a) * 0.5 * (1.0 - (std::f64::consts::PI * s).cos())
        } else {
            a + (b - a) * s
        }
    }

    /// The demand of the next tick, V.
    pub fn value(&mut self) -> f64 {
        if self.done {
            return self.last_v;
        }
        let t = self.tick as f64 * self.interval_s;
        self.tick += 1;
        let first = self.points[0];
        if t < self.lead_s {
            self.last_v = self.shape(0.0, first.1, t / self.lead_s);
            return self.last_v;
        }
        let mut tr = t - self.lead_s - self.rep as f64 * self.period_s;
        if tr >= self.period_s - 1e-12 {
            self.rep += 1;
            self.seg = 0;
            tr -= self.period_s;
            if self.rep >= self.repeat {
                self.done = true;
                self.last_v = first.1;
                return self.last_v;
            }
        }
        let n = self.points.len();
        // Advance to the segment holding tr (monotonic: no search per tick).
        while self.seg + 1 < n && self.points[self.seg + 1].0 <= tr {
            self.seg += 1;
        }
        let (t0, a) = self.points[self.seg];
        let (t1, b) = if self.seg + 1 < n {
            self.points[self.seg + 1]
        } else {
            (self.period_s, first.1)
        };
        self.last_v = self.shape(a, b, (tr - t0) / (t1 - t0));
        self.last_v
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn thesis_cell() -> ChannelScale {
        crate::frame::Scales::thesis().load
    }

    fn settings(format: SpectrumFormat, rate: Option<f64>) -> SpectrumSettings {
        SpectrumSettings {
            file: "x.csv".into(),
            format,
            time_column: time_column(),
            load_column: load_column(),
            speed: 1.0,
            reversals_per_s: rate,
            scale: 1.0,
        }
    }

    #[test]
    fn turning_points_play_their_reversals_at_the_rate() {
        let s = settings(SpectrumFormat::TurningPoints, Some(10.0));
        let h = [(0.0, 5.0), (1.0, -5.0), (2.0, 10.0)];
        let mut p = SpectrumProgram::new(&s, &h, 2, 0.001, &thesis_cell());
        // Lead-in 0.1 s, period 0.3 s, twice.
        assert!((p.total_s() - 0.7).abs() < 1e-12);
        let v: Vec<f64> = (0..700).map(|_| p.value() * thesis_cell().per_v).collect();
        assert!(v[0].abs() < 1e-9);
        assert!((v[100] - 5.0).abs() < 1e-9);
        assert!((v[200] + 5.0).abs() < 1e-9);
        assert!((v[300] - 10.0).abs() < 1e-9);
        assert!((v[400] - 5.0).abs() < 1e-9, "second repetition: {}", v[400]);
        assert!((v[650] - 7.5).abs() < 1e-9, "closing reversal mid-way");
        assert!(!p.done());
        p.value();
        assert!(p.done());
    }

    #[test]
    fn time_load_interpolates_on_the_scaled_clock() {
        let mut s = settings(SpectrumFormat::TimeLoad, None);
        s.speed = 2.0;
        let h = [(10.0, 0.0), (10.2, 4.0), (10.4, -4.0)];
        let mut p = SpectrumProgram::new(&s, &h, 1, 0.01, &thesis_cell());
        // Played at twice the speed: 0.1 s intervals, lead-in 0.1 s.
        let v: Vec<f64> = (0..40).map(|_| p.value() * thesis_cell().per_v).collect();
        assert!((v[15] - 2.0).abs() < 1e-9, "{}", v[15]);
        assert!((v[25] - 0.0).abs() < 1e-9, "{}", v[25]);
        assert!((v[35] + 2.0).abs() < 1e-9, "{}", v[35]);
        assert!(!p.done());
        p.value();
        assert!(p.done());
    }
}
