//! The thesis's discrete P+I load controller (section 6.11.1), and the
//! checks of its settings.

use serde::{Deserialize, Serialize};

use super::Controller;
use crate::settings::{SettingError, Settings, non_negative, positive};

/// P+I settings. Defaults are the thesis design on G_p (6.11.1): dominant
/// closed-loop root at -11 rad/s, controller zero at -k_i/k_p = -12 rad/s.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PiSettings {
    /// Proportional gain k_p, valve volts per loop unit of error (per 5 kN
    /// of load on `esh-thesis`, the thesis's volt of load, so its printed
    /// k_p holds there). Default 2 (6.11.1).
    pub kp: f64,
    /// Integral gain k_i, valve volts per loop unit of error per second.
    /// Default 24 (6.11.1).
    pub ki: f64,
    /// Command limit in volts (the ±10 V servo-amplifier input). Default 10.
    pub command_limit_v: f64,
}

impl Default for PiSettings {
    fn default() -> Self {
        PiSettings {
            kp: 2.0,
            ki: 24.0,
            command_limit_v: 10.0,
        }
    }
}

impl Settings for PiSettings {
    const TABLE: &'static str = "pi";

    /// k_p positive, k_i >= 0 (0: proportional only), a positive limit.
    fn check(&self, _interval_s: f64) -> Result<(), SettingError> {
        positive("kp", self.kp)?;
        non_negative("ki", self.ki, "")?;
        positive("command_limit_v", self.command_limit_v)
    }
}

/// Discrete P+I in the thesis's ZOH ("ZOHDE") velocity form:
/// `u(k) = u(k-1) + k_p e(k) - (k_p - k_i D) e(k-1)`, `e = r - y`.
///
/// The stored `u(k-1)` is the command after the limit, so the velocity form
/// cannot wind up (a careful engineer's choice; the thesis is silent).
#[derive(Debug, Clone)]
pub struct Pi {
    settings: PiSettings,
    interval_s: f64,
    u_prev_v: f64,
    e_prev_v: f64,
}

impl Pi {
    /// A P+I at control interval `interval_s`, with u(-1) = e(-1) = 0.
    pub fn new(settings: PiSettings, interval_s: f64) -> Pi {
        Pi {
            settings,
            interval_s,
            u_prev_v: 0.0,
            e_prev_v: 0.0,
        }
    }

    /// The settings in use.
    pub fn settings(&self) -> &PiSettings {
        &self.settings
    }

    /// Bumpless start: continue from command `u_v` with zero past error.
    /// The velocity form then gives u(k) = u_v + k_p e(k) on the first tick,
    /// and a demand that starts at the measured value (every mode switch and
    /// segment start does) makes e(k) zero: no bump.
    pub fn preset(&mut self, u_v: f64) {
        self.u_prev_v = u_v.clamp(
            -self.settings.command_limit_v,
            self.settings.command_limit_v,
        );
        self.e_prev_v = 0.0;
    }
}

impl Controller for Pi {
    #[inline]
    fn step(&mut self, r_v: f64, y_v: f64) -> f64 {
        let s = &self.settings;
        let e = r_v - y_v;
        let u = self.u_prev_v + s.kp * e - (s.kp - s.ki * self.interval_s) * self.e_prev_v;
        let u = u.clamp(-s.command_limit_v, s.command_limit_v);
        self.u_prev_v = u;
        self.e_prev_v = e;
        u
    }
    fn gains(&self) -> [f64; 3] {
        [0.0; 3]
    }
    /// A P+I takes over from the held command ([`Pi::preset`]); it has no
    /// use for the measurement.
    fn transfer(&mut self, _y_v: f64, u_last_v: f64) {
        self.preset(u_last_v)
    }
    fn kind(&self) -> super::ControllerKind {
        super::ControllerKind::Pi
    }
    fn settings_json(&self) -> serde_json::Value {
        serde_json::to_value(self.settings).unwrap_or_default()
    }
}
