//! Demand generators: square, sine and triangle cycles, and the monotonic
//! load ramp of a tensile test with its stop criterion and unload.

use super::{Procedure, Waveform};
use crate::rig::LOAD_KN_PER_V;
use crate::specimen::Specimen;

/// Shape of the demand, in load volts.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum WaveShape {
    /// Periodic demand `mean + amp * w(f t)`.
    Cyclic {
        /// Square, sine or triangle.
        kind: Waveform,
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
}

/// Unit-periodic waveform value at phase `ph` in cycles: square is +1 in the
/// first half-cycle and -1 in the second; sine and triangle start at 0 rising.
#[inline]
pub fn unit_wave(kind: Waveform, ph: f64) -> f64 {
    let f = ph - ph.floor();
    match kind {
        Waveform::Square => {
            if f < 0.5 {
                1.0
            } else {
                -1.0
            }
        }
        Waveform::Sine => (std::f64::consts::TAU * f).sin(),
        Waveform::Triangle => {
            if f < 0.25 {
                4.0 * f
            } else if f < 0.75 {
                2.0 - 4.0 * f
            } else {
                4.0 * f - 4.0
            }
        }
        Waveform::Ramp => 0.0,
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
}

impl Demand {
    /// Builds the demand of `proc` for `specimen`.
    pub fn new(proc: &Procedure, specimen: &Specimen) -> Result<Demand, String> {
        let shape = match proc.waveform {
            Waveform::Ramp => {
                let r = proc.ramp.as_ref().ok_or("ramp waveform without [ramp]")?;
                WaveShape::Ramp {
                    rate_v_per_s: r.stress_rate_mpa_per_s * specimen.area_mm2()
                        / 1e3
                        / LOAD_KN_PER_V,
                    stop_strain: r.stop_strain,
                    stop_load_v: r.stop_force_kn.map(|f| f / LOAD_KN_PER_V),
                    unload: r.unload,
                }
            }
            kind => {
                let amp = proc.amplitude_kn(specimen)?;
                WaveShape::Cyclic {
                    kind,
                    amp_v: amp / LOAD_KN_PER_V,
                    mean_v: proc.mean_kn(amp) / LOAD_KN_PER_V,
                    freq_hz: proc.frequency_hz.unwrap_or(1.0),
                }
            }
        };
        let peak_v = match shape {
            WaveShape::Cyclic { amp_v, mean_v, .. } => amp_v + mean_v.abs(),
            WaveShape::Ramp { stop_load_v, .. } => stop_load_v.unwrap_or(0.0),
        };
        Ok(Demand {
            shape,
            level_v: 0.0,
            phase: RampPhase::Loading,
            interval_s: proc.interval_s,
            peak_v,
        })
    }

    /// Demand r(k) at time `t_s`, given the latest measured strain and load
    /// (the ramp's stop criterion looks at them).
    #[inline]
    pub fn value(&mut self, t_s: f64, strain: f64, load_v: f64) -> f64 {
        match self.shape {
            WaveShape::Cyclic {
                kind,
                amp_v,
                mean_v,
                freq_hz,
            } => mean_v + amp_v * unit_wave(kind, freq_hz * t_s),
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

    /// True once a ramp has finished (cyclic demands end by tick count).
    pub fn finished(&self) -> bool {
        self.phase == RampPhase::Done
    }

    /// True while a ramp is still loading.
    pub fn loading(&self) -> bool {
        matches!(self.shape, WaveShape::Ramp { .. }) && self.phase == RampPhase::Loading
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unit_waves() {
        assert_eq!(unit_wave(Waveform::Square, 0.0), 1.0);
        assert_eq!(unit_wave(Waveform::Square, 0.49), 1.0);
        assert_eq!(unit_wave(Waveform::Square, 0.5), -1.0);
        assert_eq!(unit_wave(Waveform::Square, 1.2), 1.0);
        assert!((unit_wave(Waveform::Sine, 0.25) - 1.0).abs() < 1e-15);
        assert!(unit_wave(Waveform::Sine, 0.0).abs() < 1e-15);
        assert!((unit_wave(Waveform::Triangle, 0.25) - 1.0).abs() < 1e-15);
        assert!((unit_wave(Waveform::Triangle, 0.5)).abs() < 1e-15);
        assert!((unit_wave(Waveform::Triangle, 0.75) + 1.0).abs() < 1e-15);
        assert!((unit_wave(Waveform::Triangle, 0.125) - 0.5).abs() < 1e-15);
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
        };
        let mut v = 0.0;
        for _ in 0..10 {
            v = d.value(0.0, 0.0, 0.0);
        }
        assert!((v - 1.0).abs() < 1e-12);
        assert!(d.loading());
        // Strain criterion reached: holds, then unloads at the same rate.
        assert!((d.value(0.0, 0.02, 0.0) - 1.0).abs() < 1e-12);
        assert!(!d.loading());
        for _ in 0..9 {
            v = d.value(0.0, 0.0, 0.0);
        }
        assert!((v - 0.1).abs() < 1e-9);
        assert!(!d.finished());
        assert_eq!(d.value(0.0, 0.0, 0.0), 0.0);
        assert!(d.finished());
    }
}
