//! Demand generators: square, sine and triangle cycles, the monotonic
//! load ramp of a tensile test with its stop criterion and unload, and
//! programs of segments in load, position or strain control, and (through
//! `blocks` and `spectrum`) block programs and load histories. A demand is
//! in the volts of the channel its mode controls ([`Demand::mode`]).

use super::{BlockProgram, ControlMode, Program, Segment, SpectrumProgram, TestSpec, Waveform};
use crate::frame::Scales;
use crate::rig::Reading;
use crate::specimen::Specimen;

/// Shape of the demand, in load volts, with the running state of a
/// program that has one.
#[derive(Debug, Clone)]
pub enum WaveShape {
    /// Periodic demand `mean + amp * w(f t)`.
    Cyclic {
        /// Square, sine or triangle.
        kind: CyclicWave,
        /// Amplitude, V.
        amp_v: f64,
        /// Mean, V.
        mean_v: f64,
        /// Frequency, Hz.
        freq_hz: f64,
    },
    /// Ramp up at `rate_v_per_s` until a stop criterion, then unload.
    Ramp {
        /// Loading rate, V/s.
        rate_v_per_s: f64,
        /// Stop at this measured strain.
        stop_strain: Option<f64>,
        /// Stop at this measured load, V.
        stop_load_v: Option<f64>,
        /// Unload after stopping.
        unload: bool,
    },
    /// A program of segments.
    Segments(SegmentProgram),
    /// A swept sine `mean + amp * sin(2 pi phase(t))` (identification, 6.9).
    Sweep {
        /// Amplitude, V.
        amp_v: f64,
        /// Mean, V.
        mean_v: f64,
        /// Band, length and law.
        sweep: super::SweepSettings,
    },
    /// A block program.
    Blocks(BlockProgram),
    /// A load history.
    Spectrum(SpectrumProgram),
}

/// One segment, converted to the volts of its channel.
#[derive(Debug, Clone, Copy, PartialEq)]
struct SegmentPlan {
    mode: ControlMode,
    rate_v_per_s: f64,
    target_v: Option<f64>,
    hold_s: f64,
    until_strain: Option<f64>,
    until_load_v: Option<f64>,
    until_stroke_v: Option<f64>,
    duration_s: Option<f64>,
}

/// The running state of a `segments` program. Each segment's demand starts
/// at the measured value of its channel at the segment's first tick.
#[derive(Debug, Clone)]
pub struct SegmentProgram {
    plans: Vec<SegmentPlan>,
    names: Vec<String>,
    index: usize,
    started: bool,
    t_in_s: f64,
    reached_at_s: Option<f64>,
    level_v: f64,
}

impl SegmentProgram {
    fn new(segments: &[Segment], specimen: &Specimen, scales: &Scales) -> SegmentProgram {
        // Extensometer volts per unit strain (gauge length over the scale).
        let strain_v = specimen.gauge_length_mm / scales.strain.per_v;
        let (load, stroke) = (scales.load, scales.stroke);
        let plans = segments
            .iter()
            .map(|s| {
                let (rate, target) = match s.mode {
                    ControlMode::Load => (
                        s.rate_kn_per_s
                            .or(s.rate_mpa_per_s.map(|r| r * specimen.area_mm2() / 1e3))
                            .map(|r| load.to_v(r)),
                        s.to_kn.map(|v| load.to_v(v)),
                    ),
                    ControlMode::Position => (
                        s.rate_mm_per_s.map(|r| stroke.to_v(r)),
                        s.to_mm.map(|v| stroke.to_v(v)),
                    ),
                    ControlMode::Strain => (
                        s.rate_per_s.map(|r| r * strain_v),
                        s.to_strain.map(|v| v * strain_v),
                    ),
                };
                SegmentPlan {
                    mode: s.mode,
                    rate_v_per_s: rate.unwrap_or(0.0),
                    target_v: target,
                    hold_s: s.hold_s,
                    until_strain: s.until_strain,
                    until_load_v: s.until_load_kn.map(|v| load.to_v(v)),
                    until_stroke_v: s.until_stroke_mm.map(|v| stroke.to_v(v)),
                    duration_s: s.duration_s,
                }
            })
            .collect();
        SegmentProgram {
            plans,
            names: segments.iter().map(|s| s.name.clone()).collect(),
            index: 0,
            started: false,
            t_in_s: 0.0,
            reached_at_s: None,
            level_v: 0.0,
        }
    }

    /// Index (0-based) and name of the running segment; `None` when done.
    pub fn current(&self) -> Option<(usize, &str)> {
        self.names.get(self.index).map(|n| (self.index, n.as_str()))
    }

    fn mode(&self) -> ControlMode {
        self.plans
            .get(self.index)
            .or(self.plans.last())
            .map_or(ControlMode::Load, |p| p.mode)
    }

    fn done(&self) -> bool {
        self.index >= self.plans.len()
    }

    fn value(&mut self, d: f64, reading: &Reading, strain: f64) -> f64 {
        // At most one segment boundary per tick (the next segment starts at once).
        for _ in 0..2 {
            let Some(p) = self.plans.get(self.index).copied() else {
                return self.level_v;
            };
            if !self.started {
                self.started = true;
                self.t_in_s = 0.0;
                self.reached_at_s = None;
                self.level_v = p.mode.channel_v(reading);
            } else {
                self.t_in_s += d;
            }
            let reached = |lim: Option<f64>, v: f64| lim.is_some_and(|l| v.abs() >= l);
            let ended = reached(p.until_strain, strain)
                || reached(p.until_load_v, reading.load_v)
                || reached(p.until_stroke_v, reading.stroke_v)
                || p.duration_s.is_some_and(|t| self.t_in_s >= t - 1e-9)
                || self
                    .reached_at_s
                    .is_some_and(|t| self.t_in_s - t >= p.hold_s - 1e-9);
            if ended {
                self.index += 1;
                self.started = false;
                continue;
            }
            let dv = p.rate_v_per_s * d;
            match p.target_v {
                Some(target) => {
                    let gap = target - self.level_v;
                    if gap.abs() <= dv * (1.0 + 1e-9) {
                        self.level_v = target;
                        self.reached_at_s.get_or_insert(self.t_in_s);
                    } else {
                        self.level_v += dv * gap.signum();
                    }
                }
                None => self.level_v += dv,
            }
            return self.level_v;
        }
        self.level_v
    }
}

/// The periodic shapes a cyclic demand can have (a `Waveform` that is
/// neither a ramp nor a segment program).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CyclicWave {
    /// Square wave between mean ± amplitude.
    Square,
    /// Sine, starting at the mean going up.
    Sine,
    /// Triangle.
    Triangle,
}

impl CyclicWave {
    /// The periodic shape of `w`, if it is one.
    pub fn of(w: Waveform) -> Option<CyclicWave> {
        match w {
            Waveform::Square => Some(CyclicWave::Square),
            Waveform::Sine => Some(CyclicWave::Sine),
            Waveform::Triangle => Some(CyclicWave::Triangle),
            Waveform::Ramp
            | Waveform::Segments
            | Waveform::Sweep
            | Waveform::Blocks
            | Waveform::Spectrum => None,
        }
    }
}

/// Unit-periodic waveform value at phase `ph` in cycles: square is +1 in the
/// first half-cycle and -1 in the second; sine and triangle start at 0 rising.
#[inline]
pub fn unit_wave(kind: CyclicWave, ph: f64) -> f64 {
    let f = ph - crate::fastmath::floor_nonnegative(ph);
    match kind {
        CyclicWave::Square => {
            if f < 0.5 {
                1.0
            } else {
                -1.0
            }
        }
        CyclicWave::Sine => (std::f64::consts::TAU * f).sin(),
        CyclicWave::Triangle => {
            if f < 0.25 {
                4.0 * f
            } else if f < 0.75 {
                2.0 - 4.0 * f
            } else {
                4.0 * f - 4.0
            }
        }
    }
}

/// The cyclic sine `sin(2 pi ph)` for a phase `ph` (cycles) that advances
/// by the same step every tick, by rotation: each tick turns the last
/// (sin, cos) pair by the step's (four multiplications instead of a library
/// `sin`), re-anchored to the exact `sin(2 pi frac(ph))` at every cycle
/// start and whenever the phase did not advance by the step, so rounding
/// accumulates over one cycle at most. Figures: docs/performance.md, "The
/// tick made cheaper".
#[derive(Debug, Clone, Copy, Default)]
struct SineRotation {
    /// Whether the fields describe a last call.
    valid: bool,
    /// The last phase, cycles, and its whole cycles.
    ph: f64,
    cycle: f64,
    /// The step these cos/sin are for, cycles.
    step: f64,
    cos_step: f64,
    sin_step: f64,
    /// sin and cos of the last phase.
    sin: f64,
    cos: f64,
}

impl SineRotation {
    /// sin(2 pi ph), expecting `ph` one `step` after the last call.
    #[inline]
    fn value(&mut self, ph: f64, step: f64) -> f64 {
        let cycle = crate::fastmath::floor_nonnegative(ph);
        let advanced = ph - (self.ph + step);
        if self.valid
            && step == self.step
            && cycle == self.cycle
            && advanced.abs() <= 1e-6 * step.abs()
        {
            let (s, c) = (self.sin, self.cos);
            self.sin = s * self.cos_step + c * self.sin_step;
            self.cos = c * self.cos_step - s * self.sin_step;
        } else {
            if step != self.step || !self.valid {
                let (s, c) = (std::f64::consts::TAU * step).sin_cos();
                (self.sin_step, self.cos_step) = (s, c);
            }
            let (s, c) = (std::f64::consts::TAU * (ph - cycle)).sin_cos();
            (self.sin, self.cos) = (s, c);
            self.step = step;
            self.valid = true;
        }
        self.ph = ph;
        self.cycle = cycle;
        self.sin
    }
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum RampPhase {
    Loading,
    Unloading,
    Done,
}

/// A demand generator for one run.
#[derive(Debug, Clone)]
pub struct Demand {
    /// The shape.
    pub shape: WaveShape,
    level_v: f64,
    phase: RampPhase,
    interval_s: f64,
    /// Peak demand magnitude the generator can reach, V (for fracture arming).
    pub peak_v: f64,
    /// A cyclic sine's rotation (see [`SineRotation`]).
    sine: SineRotation,
}

impl Demand {
    /// Builds the demand of `proc` for `specimen`.
    pub fn new(proc: &TestSpec, specimen: &Specimen) -> Result<Demand, String> {
        if proc.requires_continuous_yield
            && let Some(y) = &specimen.yield_point
        {
            return Err(format!(
                "procedure `{}` does not apply to specimen `{}`: it runs through yield in load or extensometer control, which cannot hold {}'s discontinuous yield (ReH {} MPa, ReL {} MPa); use `tensile`, which takes the yield on the crosshead (ISO 6892-1 10.3.3)",
                proc.name, specimen.name, specimen.name, y.upper_yield_mpa, y.lower_yield_mpa
            ));
        }
        let cell = proc.scales.load;
        let load = |a: &super::Amplitude, m: super::Mean| {
            let amp = a.kn(specimen, &proc.name)?;
            Ok::<_, String>((cell.to_v(amp), cell.to_v(m.kn(amp))))
        };
        let shape = match &proc.program {
            Program::Segments(s) => {
                WaveShape::Segments(SegmentProgram::new(s, specimen, &proc.scales))
            }
            Program::Blocks(b) => {
                WaveShape::Blocks(BlockProgram::new(b, proc.interval_s, specimen, &cell))
            }
            Program::Spectrum(s) => WaveShape::Spectrum(SpectrumProgram::new(
                &s.settings,
                &s.history,
                s.repeats(),
                proc.interval_s,
                &cell,
            )),
            Program::Sweep(s) => {
                let (amp_v, mean_v) = load(&s.amplitude, s.mean)?;
                WaveShape::Sweep {
                    amp_v,
                    mean_v,
                    sweep: s.sweep,
                }
            }
            Program::Ramp(r) => WaveShape::Ramp {
                rate_v_per_s: r.stress_rate_mpa_per_s * specimen.area_mm2() / 1e3 / cell.per_v,
                stop_strain: r.stop_strain,
                stop_load_v: r.stop_force_kn.map(|f| cell.to_v(f)),
                unload: r.unload,
            },
            Program::Cyclic(c) => {
                let (amp_v, mean_v) = load(&c.amplitude, c.mean)?;
                WaveShape::Cyclic {
                    kind: c.shape,
                    amp_v,
                    mean_v,
                    freq_hz: c.frequency_hz,
                }
            }
        };
        let peak_v = match &shape {
            WaveShape::Cyclic { amp_v, mean_v, .. } | WaveShape::Sweep { amp_v, mean_v, .. } => {
                amp_v + mean_v.abs()
            }
            WaveShape::Ramp { stop_load_v, .. } => stop_load_v.unwrap_or(0.0),
            WaveShape::Segments(_) => 0.0,
            WaveShape::Blocks(b) => b.peak_v(),
            WaveShape::Spectrum(s) => s.peak_v(),
        };
        Ok(Demand {
            shape,
            level_v: 0.0,
            phase: RampPhase::Loading,
            interval_s: proc.interval_s,
            peak_v,
            sine: SineRotation::default(),
        })
    }

    /// The control mode the demand is for (load, except in segment programs).
    #[inline]
    pub fn mode(&self) -> ControlMode {
        match &self.shape {
            WaveShape::Segments(p) => p.mode(),
            _ => ControlMode::Load,
        }
    }

    /// The running segment program, if the demand is one.
    pub fn segments(&self) -> Option<&SegmentProgram> {
        match &self.shape {
            WaveShape::Segments(p) => Some(p),
            _ => None,
        }
    }

    /// The running block program, if the demand is one.
    pub fn blocks(&self) -> Option<&BlockProgram> {
        match &self.shape {
            WaveShape::Blocks(b) => Some(b),
            _ => None,
        }
    }

    /// The running load history, if the demand is one.
    pub fn spectrum(&self) -> Option<&SpectrumProgram> {
        match &self.shape {
            WaveShape::Spectrum(s) => Some(s),
            _ => None,
        }
    }

    /// Demand r(k) at time `t_s`, in the volts of [`Demand::mode`]'s
    /// channel, given the latest reading and measured strain (stop criteria
    /// and segment starts look at them). Call [`Demand::mode`] afterwards:
    /// a segment boundary may have changed it.
    #[inline]
    pub fn value(&mut self, t_s: f64, reading: &Reading, strain: f64) -> f64 {
        let load_v = reading.load_v;
        match self.shape {
            WaveShape::Segments(ref mut p) => p.value(self.interval_s, reading, strain),
            WaveShape::Blocks(ref mut b) => b.value(),
            WaveShape::Spectrum(ref mut s) => s.value(),
            WaveShape::Cyclic {
                kind,
                amp_v,
                mean_v,
                freq_hz,
            } => {
                let ph = freq_hz * t_s;
                let unit = if kind == CyclicWave::Sine {
                    self.sine.value(ph, freq_hz * self.interval_s)
                } else {
                    unit_wave(kind, ph)
                };
                mean_v + amp_v * unit
            }
            WaveShape::Sweep {
                amp_v,
                mean_v,
                sweep,
            } => {
                // Done at the end of the sweep: the executive stops before
                // applying this tick's command.
                if t_s >= sweep.sweep_s - 1e-9 {
                    self.phase = RampPhase::Done;
                    mean_v
                } else {
                    mean_v + amp_v * sweep.unit_value(t_s)
                }
            }
            WaveShape::Ramp {
                rate_v_per_s,
                stop_strain,
                stop_load_v,
                unload,
            } => {
                let dv = rate_v_per_s * self.interval_s;
                match self.phase {
                    RampPhase::Loading => {
                        let stop = stop_strain.is_some_and(|s| strain >= s)
                            || stop_load_v.is_some_and(|l| load_v >= l);
                        if stop {
                            self.phase = if unload {
                                RampPhase::Unloading
                            } else {
                                RampPhase::Done
                            };
                            self.peak_v = self.peak_v.max(self.level_v);
                        } else {
                            self.level_v += dv;
                            self.peak_v = self.peak_v.max(self.level_v);
                        }
                    }
                    RampPhase::Unloading => {
                        // Snap the last step to exactly zero (no rounding residue).
                        self.level_v = if self.level_v <= dv * (1.0 + 1e-9) {
                            0.0
                        } else {
                            self.level_v - dv
                        };
                        if self.level_v == 0.0 {
                            self.phase = RampPhase::Done;
                        }
                    }
                    RampPhase::Done => {}
                }
                self.level_v
            }
        }
    }

    /// True once a ramp, a sweep or a segment program has finished (cyclic
    /// demands end by tick count).
    pub fn finished(&self) -> bool {
        match &self.shape {
            WaveShape::Blocks(b) => b.done(),
            WaveShape::Spectrum(s) => s.done(),
            WaveShape::Segments(p) => p.done(),
            _ => self.phase == RampPhase::Done,
        }
    }

    /// Whether program tick `kp` (whose value was just taken) closes a
    /// cycle: the demand's clock passes a cycle boundary before the next
    /// tick (a cyclic demand), or the block program closed one.
    #[inline]
    pub fn closes_cycle(&self, kp: u64) -> bool {
        match &self.shape {
            &WaveShape::Cyclic { freq_hz, .. } => {
                let cycle_of = |k: u64| {
                    crate::fastmath::floor_nonnegative(freq_hz * k as f64 * self.interval_s + 1e-9)
                };
                cycle_of(kp + 1) > cycle_of(kp)
            }
            WaveShape::Blocks(b) => b.closed.is_some(),
            _ => false,
        }
    }

    /// True while a ramp is still loading (for tests; the executive follows
    /// the phase through `finished`).
    #[cfg(test)]
    pub fn loading(&self) -> bool {
        matches!(self.shape, WaveShape::Ramp { .. }) && self.phase == RampPhase::Loading
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The rotation adds no error of its own: over 10^6 ticks of a 10 Hz
    /// and a 7.3 Hz demand at 1 kHz (no whole number of ticks a cycle), its
    /// worst difference from the sine of the exact phase (taken in integers:
    /// f d = 1/100 and 73/10000 cycles a tick) is within 1e-13 of what the
    /// library form `sin(2 pi frac(f t))` itself shows (the rounding of the
    /// phase `f t`, which both share); and it re-anchors after a jump.
    #[test]
    fn sine_rotation_follows_the_exact_sine() {
        for (freq_hz, num, den) in [(10.0, 1u64, 100u64), (7.3, 73, 10_000)] {
            let mut rot = SineRotation::default();
            let d = 1e-3;
            let (mut worst_rot, mut worst_lib) = (0.0f64, 0.0f64);
            for k in 0..1_000_000u64 {
                let ph = freq_hz * (k as f64 * d);
                let exact = (std::f64::consts::TAU * ((num * k) % den) as f64 / den as f64).sin();
                worst_rot = worst_rot.max((rot.value(ph, freq_hz * d) - exact).abs());
                worst_lib = worst_lib.max((unit_wave(CyclicWave::Sine, ph) - exact).abs());
            }
            assert!(
                worst_rot <= worst_lib + 1e-13,
                "{freq_hz} Hz: rotation {worst_rot:e}, library {worst_lib:e}"
            );
            let ph = 0.3 + 12.0;
            assert_eq!(rot.value(ph, freq_hz * d), unit_wave(CyclicWave::Sine, ph));
        }
    }

    #[test]
    fn unit_waves() {
        assert_eq!(unit_wave(CyclicWave::Square, 0.0), 1.0);
        assert_eq!(unit_wave(CyclicWave::Square, 0.49), 1.0);
        assert_eq!(unit_wave(CyclicWave::Square, 0.5), -1.0);
        assert_eq!(unit_wave(CyclicWave::Square, 1.2), 1.0);
        assert!((unit_wave(CyclicWave::Sine, 0.25) - 1.0).abs() < 1e-15);
        assert!(unit_wave(CyclicWave::Sine, 0.0).abs() < 1e-15);
        assert!((unit_wave(CyclicWave::Triangle, 0.25) - 1.0).abs() < 1e-15);
        assert!((unit_wave(CyclicWave::Triangle, 0.5)).abs() < 1e-15);
        assert!((unit_wave(CyclicWave::Triangle, 0.75) + 1.0).abs() < 1e-15);
        assert!((unit_wave(CyclicWave::Triangle, 0.125) - 0.5).abs() < 1e-15);
    }

    #[test]
    fn ramp_rises_stops_and_unloads() {
        let mut d = Demand {
            shape: WaveShape::Ramp {
                rate_v_per_s: 1.0,
                stop_strain: Some(0.01),
                stop_load_v: None,
                unload: true,
            },
            level_v: 0.0,
            phase: RampPhase::Loading,
            interval_s: 0.1,
            peak_v: 0.0,
            sine: SineRotation::default(),
        };
        let mut v = 0.0;
        for _ in 0..10 {
            v = d.value(0.0, &Reading::default(), 0.0);
        }
        assert!((v - 1.0).abs() < 1e-12);
        assert!(d.loading());
        // Strain criterion reached: holds, then unloads at the same rate.
        assert!((d.value(0.0, &Reading::default(), 0.02) - 1.0).abs() < 1e-12);
        assert!(!d.loading());
        for _ in 0..9 {
            v = d.value(0.0, &Reading::default(), 0.0);
        }
        assert!((v - 0.1).abs() < 1e-9);
        assert!(!d.finished());
        assert_eq!(d.value(0.0, &Reading::default(), 0.0), 0.0);
        assert!(d.finished());
    }
}
