//! The identified plant G_p(s) = 2900 / (s^2 + 110 s + 2000), command volts to
//! load volts (thesis eq. 6.22), in the phase-canonical form of eq. 4.39,
//! discretised exactly (ZOH) at the control interval. No noise, no
//! quantisation, no saturation but the command limit: it exists to reproduce
//! the thesis's design numbers and for exact cross-checks.

use nalgebra::DMatrix;

use super::{Reading, Rig, RigError};
use crate::frame::Scales;
use crate::linalg::zoh;

/// Numerator 2900 of G_p (eq. 6.22).
pub const GP_NUM: f64 = 2900.0;
/// Denominator s^1 coefficient 110 (eq. 6.22).
pub const GP_A1: f64 = 110.0;
/// Denominator s^0 coefficient 2000 (eq. 6.22).
pub const GP_A0: f64 = 2000.0;

/// The linear identified rig.
#[derive(Debug, Clone)]
pub struct NominalRig {
    phi: [[f64; 2]; 2],
    gamma: [f64; 2],
    x: [f64; 2],
    interval_s: f64,
    /// Specimen stiffness in N/mm, used only to report stroke and strain
    /// consistent with the load (elastic bar, rigid frame).
    stiffness_n_per_mm: f64,
    length_mm: f64,
    gauge_length_mm: f64,
    /// The frame's channels: G_p's output is the load cell's volts.
    scales: Scales,
}

impl NominalRig {
    /// The plant at control interval `interval_s`. Stroke and strain are
    /// reported as load / stiffness for an elastic bar of `length_mm` with an
    /// extensometer of `gauge_length_mm`.
    pub fn new(
        interval_s: f64,
        stiffness_n_per_mm: f64,
        length_mm: f64,
        gauge_length_mm: f64,
    ) -> NominalRig {
        NominalRig::on_frame(
            interval_s,
            stiffness_n_per_mm,
            length_mm,
            gauge_length_mm,
            Scales::thesis(),
        )
    }

    /// [`NominalRig::new`] reporting through the channels `scales` (the
    /// plant is G_p, identified in the thesis frame's load volts).
    pub fn on_frame(
        interval_s: f64,
        stiffness_n_per_mm: f64,
        length_mm: f64,
        gauge_length_mm: f64,
        scales: Scales,
    ) -> NominalRig {
        let a = DMatrix::from_row_slice(2, 2, &[0.0, 1.0, -GP_A0, -GP_A1]);
        let b = DMatrix::from_row_slice(2, 1, &[0.0, 1.0]);
        let (phi, gam) = zoh(&a, &b, interval_s);
        NominalRig {
            phi: [[phi[(0, 0)], phi[(0, 1)]], [phi[(1, 0)], phi[(1, 1)]]],
            gamma: [gam[(0, 0)], gam[(1, 0)]],
            x: [0.0; 2],
            interval_s,
            stiffness_n_per_mm,
            length_mm,
            gauge_length_mm,
            scales,
        }
    }

    /// Load output y = C x, C = [2900, 0] (eq. 4.39), volts.
    #[inline]
    pub fn load_v(&self) -> f64 {
        GP_NUM * self.x[0]
    }
}

impl Rig for NominalRig {
    #[inline]
    fn read(&mut self) -> Result<Reading, RigError> {
        let load_v = self.load_v();
        let sc = &self.scales;
        let ext_mm = load_v * sc.load.per_v * 1e3 / self.stiffness_n_per_mm;
        Ok(Reading {
            load_v,
            stroke_v: ext_mm / sc.stroke.per_v,
            strain_v: ext_mm / self.length_mm * self.gauge_length_mm / sc.strain.per_v,
        })
    }

    #[inline]
    fn apply(&mut self, u_v: f64) -> Result<(), RigError> {
        let u = self.scales.valve.clamp(u_v);
        let [x0, x1] = self.x;
        self.x = [
            self.phi[0][0] * x0 + self.phi[0][1] * x1 + self.gamma[0] * u,
            self.phi[1][0] * x0 + self.phi[1][1] * x1 + self.gamma[1] * u,
        ];
        Ok(())
    }

    fn describe(&self) -> serde_json::Value {
        serde_json::json!({
            "kind": "nominal",
            "plant": "G_p(s) = 2900/(s^2+110s+2000) (thesis eq. 6.22), exact ZOH",
            "interval_s": self.interval_s,
            "phi": self.phi,
            "gamma": self.gamma,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dc_gain_is_1_45() {
        let mut r = NominalRig::new(0.02, 47124.0, 120.0, 22.0);
        for _ in 0..2000 {
            r.apply(1.0).unwrap();
        }
        assert!((r.read().unwrap().load_v - 1.45).abs() < 1e-9);
    }
}
