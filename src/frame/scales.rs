//! The one place that converts: a frame's channels as the run uses them,
//! engineering units per volt and converter counts per volt, computed once
//! from the frame file ([`Frame::scales`]). The executive, the rigs, the
//! analysis, the live view and the plots take a [`Scales`] and never a
//! transducer constant of their own.
//!
//! Bit for bit: every conversion is the one expression the code used with
//! the thesis's constants (`v * per_v`, `u / per_v`), and on the thesis's
//! frame `per_v` is the same double (5.0, 0.25), `counts_per_v` is
//! 2^12 / 20 = 204.8 (the correctly rounded double of the literal 204.8)
//! and `volts_per_count` is 20 / 2^12 = 5/1024 (exact). So a run on
//! `esh-thesis` gives the samples it gave before frames were files.

use super::{Channel, Frame, Valve};

/// One channel: its transducer's sensitivity and its converter.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ChannelScale {
    /// False when the frame has no such channel: an absent stroke or
    /// strain channel reads 0 V and converts to 0; an absent load cell is
    /// stood in for by the LVDT ([`Scales::load`]).
    pub present: bool,
    /// Engineering units per volt, sign included (`sign * sensitivity`;
    /// kN/V, mm/V). 0 on an absent stroke or strain channel.
    pub per_v: f64,
    /// Converter counts per volt: 2^bits / (2 span_v).
    pub counts_per_v: f64,
    /// Volts per count: 2 span_v / 2^bits.
    pub volts_per_count: f64,
    /// The converter's span, ± V.
    pub span_v: f64,
    /// The lowest count, -2^(bits-1).
    pub min_count: f64,
    /// The highest count, 2^(bits-1) - 1.
    pub max_count: f64,
    /// Simulated noise, standard deviation, V.
    pub noise_v: f64,
}

impl ChannelScale {
    /// A converter of `bits` on ± `span_v` with `per_v` units per volt.
    pub fn converter(per_v: f64, bits: i64, span_v: f64, noise_v: f64) -> ChannelScale {
        let full = 2f64.powi(bits as i32);
        ChannelScale {
            present: true,
            per_v,
            counts_per_v: full / (2.0 * span_v),
            volts_per_count: (2.0 * span_v) / full,
            span_v,
            min_count: -full / 2.0,
            max_count: full / 2.0 - 1.0,
            noise_v,
        }
    }

    fn of(c: &Channel) -> ChannelScale {
        ChannelScale::converter(c.sign as f64 * c.sensitivity, c.bits, c.span_v, c.noise_v)
    }

    /// An absent channel: 12 bits on ±10 V so that quantising a 0 V
    /// reading stays 0, and `per_v` 0 so that nothing converts to a value.
    fn absent() -> ChannelScale {
        ChannelScale {
            present: false,
            per_v: 0.0,
            noise_v: 0.0,
            ..ChannelScale::converter(0.0, 12, 10.0, 0.0)
        }
    }

    /// Engineering units of a reading of `v` volts.
    #[inline]
    pub fn to_unit(&self, v: f64) -> f64 {
        v * self.per_v
    }

    /// Volts of `u` engineering units.
    #[inline]
    pub fn to_v(&self, u: f64) -> f64 {
        u / self.per_v
    }

    /// One count in engineering units.
    pub fn unit_per_count(&self) -> f64 {
        (self.per_v * self.volts_per_count).abs()
    }

    /// The engineering range the converter carries, ± units.
    pub fn range(&self) -> f64 {
        (self.per_v * self.span_v).abs()
    }

    /// `v` on this converter: rounded to a count (half away from zero)
    /// within [min_count, max_count], in volts.
    #[inline]
    pub fn quantise(&self, v: f64) -> f64 {
        let counts = crate::fastmath::round_half_away(v * self.counts_per_v)
            .clamp(self.min_count, self.max_count);
        counts * self.volts_per_count
    }

    /// `v` limited to the converter's span.
    #[inline]
    pub fn clamp(&self, v: f64) -> f64 {
        v.clamp(-self.span_v, self.span_v)
    }
}

/// A frame's channels as one run uses them.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Scales {
    /// The load cell, kN/V; on a frame without one, the stroke LVDT
    /// (marked absent), which the test's loop then closes on.
    pub load: ChannelScale,
    /// The stroke LVDT, mm/V.
    pub stroke: ChannelScale,
    /// The extensometer, mm of extension per volt.
    pub strain: ChannelScale,
    /// The valve command's D/A converter (`per_v` 1: volts are its unit).
    pub valve: ChannelScale,
    /// The valve command limit, ± V (the amplifier's when below the span).
    pub valve_limit_v: f64,
    /// The frame's force capacity, ± kN; without a load cell, the LVDT's
    /// stroke capacity (it stands in for the load channel, see `load`).
    pub force_capacity_kn: f64,
    /// The frame's stroke capacity, ± mm.
    pub stroke_capacity_mm: f64,
    /// Load per unit of the load and strain loops' signal, kN
    /// ([`super::Tuning::load_unit_kn`]; the stroke's unit without a load
    /// channel, whose loop closes on the LVDT).
    pub load_unit_kn: f64,
    /// Stroke per unit of the position loop's signal, mm.
    pub stroke_unit_mm: f64,
}

impl Scales {
    fn build(frame: &Frame) -> Scales {
        let ch = |name: &str| {
            frame
                .channel(name)
                .map(ChannelScale::of)
                .unwrap_or_else(ChannelScale::absent)
        };
        let stroke = ch("stroke");
        // Without a load cell (the actuator rig) the test's loop closes on
        // the LVDT, which the rig reports in the load reading too: the load
        // scale is then the stroke's, marked absent.
        let load = match frame.channel("load") {
            Some(c) => ChannelScale::of(c),
            None if stroke.present => ChannelScale {
                present: false,
                ..stroke
            },
            None => ChannelScale::absent(),
        };
        let Valve {
            span_v,
            bits,
            limit_v,
        } = frame.valve;
        Scales {
            load,
            stroke,
            strain: ch("strain"),
            valve: ChannelScale::converter(1.0, bits, span_v, 0.0),
            valve_limit_v: limit_v.unwrap_or(span_v),
            // The LVDT standing in for the load cell keeps the load limit
            // on the LVDT's capacity, as the loop it closes.
            force_capacity_kn: frame.capacity.force_kn.unwrap_or(if load.present {
                0.0
            } else {
                frame.capacity.stroke_mm
            }),
            stroke_capacity_mm: frame.capacity.stroke_mm,
            load_unit_kn: frame
                .tuning
                .load_unit_kn
                .unwrap_or(frame.tuning.stroke_unit_mm),
            stroke_unit_mm: frame.tuning.stroke_unit_mm,
        }
    }

    /// The scales of the thesis's frame (`frames/esh-thesis.toml`, compiled
    /// in): for a stored record made before tests recorded their frame,
    /// and for unit tests. A session always reads its frame's file.
    pub fn thesis() -> Scales {
        static THESIS: std::sync::LazyLock<Scales> =
            std::sync::LazyLock::new(|| super::thesis_ref().scales());
        *THESIS
    }

    /// The scales of a stored test's frame from the definition text it
    /// recorded; the thesis's frame for a record that has none (made
    /// before tests recorded their frame) or whose text no longer parses.
    pub fn of_record(frame_text: Option<&str>) -> Scales {
        frame_text
            .filter(|t| !t.trim().is_empty())
            .and_then(|t| Frame::from_toml(t, std::path::Path::new("(recorded frame)")).ok())
            .map_or_else(Scales::thesis, |f| f.scales())
    }
}

impl Frame {
    /// The channels as a run uses them. Channels are found by name:
    /// `load`, `stroke`, `strain`; a missing one is absent (0 V, 0 units).
    pub fn scales(&self) -> Scales {
        Scales::build(self)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The thesis's converter: 204.8 counts/V exactly as the literal, and
    /// one count 5/1024 V.
    #[test]
    fn the_thesis_converter_is_the_literal_one() {
        let s = Scales::thesis();
        assert_eq!(s.load.counts_per_v, 204.8);
        assert_eq!(s.load.volts_per_count, 20.0 / 4096.0);
        assert_eq!(s.load.per_v, 5.0);
        assert_eq!(s.stroke.per_v, 5.0);
        assert_eq!(s.strain.per_v, 0.25);
        assert_eq!((s.load.min_count, s.load.max_count), (-2048.0, 2047.0));
        assert_eq!(s.valve_limit_v, 10.0);
        assert_eq!(s.force_capacity_kn, 50.0);
        // Rounding half away from zero, clamped to the counts.
        assert_eq!(s.load.quantise(0.5 * 5.0 / 1024.0), 5.0 / 1024.0);
        assert_eq!(s.load.quantise(-11.0), -10.0);
        assert_eq!(s.load.quantise(11.0), 2047.0 * 5.0 / 1024.0);
    }

    /// A 16-bit converter on ±10 V: 3276.8 counts/V.
    #[test]
    fn a_16_bit_converter() {
        let c = ChannelScale::converter(10.0, 16, 10.0, 0.0);
        assert_eq!(c.counts_per_v, 3276.8);
        assert_eq!(c.max_count, 32767.0);
        assert!((c.unit_per_count() - 10.0 * 20.0 / 65536.0).abs() < 1e-15);
    }
}
