//! The strain of a tensile test beyond the extensometer's range, from the
//! crosshead (ISO 6892-1 lets the extensometer be removed once the
//! properties that need it are determined, and A be measured otherwise).
//!
//! The LVDT extensometer spans ±2.5 mm (thesis 7.3.2), 11.4 % on the 22 mm
//! gauge. It is read up to its first sample at the rail ([`rail_strain`]);
//! from there on the crosshead, stroke / L_c (the e_Lc of ISO 6892-1
//! 10.3.1), joined to it by their mean difference over the last
//! [`JOIN_STRAIN`] before the rail. It assumes a rigid frame (the `esh`
//! default, thesis 6.9; no Annex F compliance removal). The elongations
//! from the joined part are flagged (`flag_ag_on_crosshead`,
//! `flag_a_on_crosshead`, `extensometer_end_strain`). Why: see
//! docs/guide/tensile.md, "How Rm, Ag, the fracture, the rates and the
//! crosshead strain are read".

use crate::frame::ChannelScale;
use crate::record::Sample;

/// Strain before the rail over which the crosshead is joined to the extensometer.
pub const JOIN_STRAIN: f64 = 0.0025;

/// The extensometer `ext`'s reading at its rail (99.9 % of its converter's
/// span) on a gauge of `gauge_mm`: on esh-thesis (±10 V at 0.25 mm/V)
/// 11.35 % on 22 mm, 24.98 % on 10 mm.
pub fn rail_strain(ext: &ChannelScale, gauge_mm: f64) -> f64 {
    0.999 * ext.span_v * ext.per_v / gauge_mm
}

/// A test's strain: the extensometer's, continued on the crosshead.
#[derive(Debug, Clone, PartialEq)]
pub struct TensileStrain {
    /// One strain per sample.
    pub strain: Vec<f64>,
    /// The first sample on the crosshead, and the joined strain there;
    /// `None` when the extensometer stayed in range.
    pub crosshead_from: Option<(usize, f64)>,
}

/// The strain of `samples` (module doc): the extensometer's up to its
/// rail `rail` (tension), then stroke / `lc_mm` plus the offset that joins
/// the two.
pub fn tensile_strain(samples: &[Sample], rail: f64, lc_mm: f64) -> TensileStrain {
    let mut strain: Vec<f64> = samples.iter().map(|s| s.strain).collect();
    let Some(at) = strain.iter().position(|&e| e >= rail).filter(|&i| i > 0) else {
        return TensileStrain {
            strain,
            crosshead_from: None,
        };
    };
    let head = &samples[..at];
    let n = head
        .iter()
        .rev()
        .take_while(|s| s.strain >= rail - JOIN_STRAIN)
        .count()
        .max(1);
    let offset = head[at - n..]
        .iter()
        .map(|s| s.strain - s.stroke_mm / lc_mm)
        .sum::<f64>()
        / n as f64;
    for (e, s) in strain[at..].iter_mut().zip(&samples[at..]) {
        *e = s.stroke_mm / lc_mm + offset;
    }
    TensileStrain {
        crosshead_from: Some((at, strain[at])),
        strain,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample(strain: f64, stroke_mm: f64) -> Sample {
        Sample {
            strain,
            stroke_mm,
            ..Sample::default()
        }
    }

    /// A bar straining to 13 % with an extensometer that stops at 11.35 %
    /// and a crosshead 0.2 mm ahead (grip seating): the joined strain is
    /// the bar's to the end, and the samples in range are untouched.
    #[test]
    fn the_crosshead_continues_the_extensometer_past_its_rail() {
        let rail = rail_strain(&crate::frame::Scales::thesis().strain, 22.0);
        let samples: Vec<Sample> = (0..=1300)
            .map(|i| {
                let e = i as f64 * 1e-4;
                sample(e.min(0.11358), 0.2 + 120.0 * e)
            })
            .collect();
        let t = tensile_strain(&samples, rail, 120.0);
        let (at, e_at) = t.crosshead_from.expect("past the rail");
        assert_eq!(at, 1136);
        assert!((e_at - 0.1136).abs() < 1e-12, "{e_at}");
        for (i, e) in t.strain.iter().enumerate() {
            assert!((e - i as f64 * 1e-4).abs() < 1e-12, "{i}: {e}");
        }
        let short = &samples[..1000];
        let t = tensile_strain(short, rail, 120.0);
        assert_eq!(t.crosshead_from, None);
        assert_eq!(t.strain, short.iter().map(|s| s.strain).collect::<Vec<_>>());
    }
}
