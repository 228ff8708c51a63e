//! Proportional plus derivative feedback (P+DFB), the fixed-gain position
//! controller of the actuator rig (thesis 5.5.1, Fig. 5.8; paper eq. (1)).

use serde::{Deserialize, Serialize};

use super::Controller;
use crate::settings::{SettingError, Settings, non_negative, positive};

/// P+DFB settings. Defaults are the thesis design on the [A] third-order
/// model (5.5.1): k_p = 1, k_d = 0.1 s (phase margin 61 deg at 18.3 rad/s,
/// docs/reference/thesis.md). The thesis's sine test used k_p = 1.2 (Fig. 5.12).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PdfbSettings {
    /// Proportional gain k_p, valve volts per loop unit of position error (per 5 mm on the actuator rig, its LVDT's volt). Default 1 (5.5.1).
    pub kp: f64,
    /// Derivative time k_d, s: the rate term is k_p k_d dy/dt (5.16). Default 0.1 (5.5.1).
    pub kd: f64,
    /// Command limit, V. Default 2.5, the actuator rig's amplifier (paper).
    pub command_limit_v: f64,
}

impl Default for PdfbSettings {
    fn default() -> Self {
        PdfbSettings {
            kp: 1.0,
            kd: 0.1,
            command_limit_v: 2.5,
        }
    }
}

impl PdfbSettings {
    /// True when every value is the default (kept out of records then).
    pub fn is_default(&self) -> bool {
        *self == PdfbSettings::default()
    }
}

impl Settings for PdfbSettings {
    const TABLE: &'static str = "pdfb";

    /// k_p positive, k_d >= 0 s, a positive limit.
    fn check(&self, _interval_s: f64) -> Result<(), SettingError> {
        positive("kp", self.kp)?;
        non_negative("kd", self.kd, " s")?;
        positive("command_limit_v", self.command_limit_v)
    }
}

/// Discrete P+DFB exactly as (5.16):
/// `u(k) = k_p e(k) - k_p k_d [y(k) - y(k-1)] / D`, `e(k) = r(k) - y(k)`
/// (the paper's eq. (1) prints "k_d k_s"; read as k_p k_d, which the
/// thesis's 61 deg margin confirms: docs/reference/thesis.md, "The actuator
/// rig"). The derivative acts on the measurement, not on the error, so a
/// step of the demand gives no derivative kick. y(-1) = 0; the command is
/// clamped to the limit (no state can wind up).
#[derive(Debug, Clone)]
pub struct Pdfb {
    settings: PdfbSettings,
    interval_s: f64,
    y_prev_v: f64,
}

impl Pdfb {
    /// A P+DFB at control interval `interval_s`, with y(-1) = 0.
    pub fn new(settings: PdfbSettings, interval_s: f64) -> Pdfb {
        Pdfb {
            settings,
            interval_s,
            y_prev_v: 0.0,
        }
    }
}

impl Controller for Pdfb {
    #[inline]
    fn step(&mut self, r_v: f64, y_v: f64) -> f64 {
        let s = &self.settings;
        let u = s.kp * (r_v - y_v) - s.kp * s.kd * (y_v - self.y_prev_v) / self.interval_s;
        self.y_prev_v = y_v;
        if u.is_nan() {
            0.0
        } else {
            u.clamp(-s.command_limit_v, s.command_limit_v)
        }
    }
    fn gains(&self) -> [f64; 3] {
        [0.0; 3]
    }
    /// P+DFB has no integral state: a transfer only resets y(k-1) to the
    /// measurement, so the rate term starts at zero. The command then
    /// follows k_p e at once (a careful engineer's choice; the rig never
    /// switched modes).
    fn transfer(&mut self, y_v: f64, _u_last_v: f64) {
        self.y_prev_v = y_v;
    }
    fn kind(&self) -> super::ControllerKind {
        super::ControllerKind::Pdfb
    }
    fn settings_json(&self) -> serde_json::Value {
        serde_json::to_value(self.settings).unwrap_or_default()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rate_term_uses_kp_times_kd() {
        let mut c = Pdfb::new(PdfbSettings::default(), 0.005);
        // y(-1) = 0, y(0) = 0.01: u = 1 (1 - 0.01) - 1 * 0.1 * 0.01 / 0.005 = 0.79.
        assert!((c.step(1.0, 0.01) - 0.79).abs() < 1e-12);
        // Clamped at 2.5 V.
        assert_eq!(c.step(10.0, 0.01), 2.5);
    }
}
