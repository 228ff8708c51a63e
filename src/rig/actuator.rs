//! `actuator`: the seed's second machine, the Bristol electrohydraulic
//! positioning rig (thesis ch. 2.6 and 5, the conference paper): a Moog E760
//! valve, a single-rod actuator and an inertial load, LVDT position control
//! at 5 ms through a ±2.5 V amplifier.
//!
//! The plant is the identified third-order G(s) = b / (s^3 + a_2 s^2 + a_1 s)
//! of thesis Table 5.1 / paper Table 1 for conditions `a`, `b`, `c`, with the
//! states (y, y', y'') so that a condition switch keeps y continuous, each
//! tick discretised exactly (`linalg::zoh`). The supply-pressure fall (paper
//! Fig. 9-11) moves the coefficients from [A] to [C] by the valve flow gain's
//! sqrt(P_s) law (5.11), every tick's ZOH computed when the rig is built.
//! 12-bit ±10 V converters (paper), LVDT noise, an optional valve deadband and
//! load bias (5.6.1). The LVDT position is the loop's `load_v` and `stroke_v`
//! (5 mm/V, assumed). The plants: docs/reference/thesis.md, "The actuator
//! rig"; the model's choices: docs/reference/esh-model.md, "`actuator`".

use nalgebra::DMatrix;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use serde::{Deserialize, Serialize};

use super::{Reading, Rig, RigError};
use crate::frame::Scales;
use crate::linalg::zoh;

/// Supply pressure of conditions [A] and [B], MPa (paper Table 1: 11.0 MPa, "1600 psi").
pub const SUPPLY_A_MPA: f64 = 11.0;
/// Supply pressure of condition [C], MPa (paper Table 1: 1.4 MPa, "200 psi").
pub const SUPPLY_C_MPA: f64 = 1.4;
/// The amplifier's command limit, V (paper, supply-pressure test).
pub const AMPLIFIER_LIMIT_V: f64 = 2.5;

/// An operating condition of paper Table 1 (thesis 5.4: [1] = A, [2] = B).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Condition {
    /// 11.0 MPa, accumulators on (the nominal case).
    #[default]
    A,
    /// 11.0 MPa, accumulators off.
    B,
    /// 1.4 MPa, accumulators on.
    C,
}

/// Third-order plant b / (s^3 + a_2 s^2 + a_1 s) (volts to LVDT volts).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Plant3 {
    /// Numerator b, V/(V s^3).
    pub b: f64,
    /// s^2 coefficient a_2, 1/s.
    pub a2: f64,
    /// s^1 coefficient a_1, 1/s^2.
    pub a1: f64,
}

impl Condition {
    /// The identified third-order model of the condition (thesis Table 5.1,
    /// paper Table 1; denominators expanded from the printed roots).
    pub fn plant(self) -> Plant3 {
        match self {
            // 0, -8.80 ± j16.0: 2 x 8.8 = 17.6, 8.8^2 + 16^2 = 333.44.
            Condition::A => Plant3 {
                b: 2830.0,
                a2: 17.6,
                a1: 333.44,
            },
            // 0, -40.9 ± j20.3: 81.8, 40.9^2 + 20.3^2 = 2084.9.
            Condition::B => Plant3 {
                b: 17900.0,
                a2: 81.8,
                a1: 2084.9,
            },
            // 0, -27.8 ± j20.4: 55.6, 27.8^2 + 20.4^2 = 1189.0.
            Condition::C => Plant3 {
                b: 4600.0,
                a2: 55.6,
                a1: 1189.0,
            },
        }
    }

    /// `a`, `b` or `c`.
    pub fn as_str(self) -> &'static str {
        match self {
            Condition::A => "a",
            Condition::B => "b",
            Condition::C => "c",
        }
    }
}

/// The supply-pressure schedule (paper Fig 9-11): 11.0 MPa until
/// `start_s`, then a linear fall to `to_mpa` over `ramp_s`, then held.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PressureDrop {
    /// When the fall starts, s from the start of the run.
    pub start_s: f64,
    /// How long the fall lasts, s ("about 6 s", paper).
    pub ramp_s: f64,
    /// The pressure it falls to, MPa, in [1.4, 11.0] (default 1.4).
    #[serde(default = "default_to_mpa")]
    pub to_mpa: f64,
}

fn default_to_mpa() -> f64 {
    SUPPLY_C_MPA
}

/// The `[actuator]` table of a procedure: the rig's operating condition,
/// its changes during the run and the optional nonlinearity.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct ActuatorSettings {
    /// The condition at the start: `a` (default), `b` or `c`.
    pub condition: Condition,
    /// Switch to condition `switch_to` at this time, s (the accumulators
    /// switched during the sine test, thesis Fig. 5.12-5.15). None: no switch.
    pub switch_at_s: Option<f64>,
    /// The condition after `switch_at_s`.
    pub switch_to: Option<Condition>,
    /// A supply-pressure fall from [A] towards [C] (accumulators on).
    pub pressure_drop: Option<PressureDrop>,
    /// Valve deadband half-width d, V (0 = off; see the module doc).
    pub valve_deadband_v: f64,
    /// Constant load force as an equivalent command offset, V (0 = off).
    pub load_bias_v: f64,
}

impl ActuatorSettings {
    /// True when nothing differs from the defaults (kept out of records then).
    pub fn is_default(&self) -> bool {
        *self == ActuatorSettings::default()
    }

    /// Checks the values; the message names the field and what is allowed.
    pub fn validate(&self) -> Result<(), String> {
        if self.switch_at_s.is_some() != self.switch_to.is_some() {
            return Err("actuator.switch_at_s and actuator.switch_to go together".into());
        }
        if let Some(t) = self.switch_at_s
            && !(t >= 0.0 && t.is_finite())
        {
            return Err(format!("actuator.switch_at_s must be >= 0 s, got {t}"));
        }
        if let Some(p) = &self.pressure_drop {
            if self.condition != Condition::A || self.switch_at_s.is_some() {
                return Err(
                    "actuator.pressure_drop runs from condition a (11.0 MPa, accumulators on) without a switch"
                        .into(),
                );
            }
            if !(p.start_s >= 0.0 && p.start_s.is_finite()) {
                return Err(format!(
                    "actuator.pressure_drop.start_s must be >= 0 s, got {}",
                    p.start_s
                ));
            }
            if !(p.ramp_s > 0.0 && p.ramp_s <= 3600.0) {
                return Err(format!(
                    "actuator.pressure_drop.ramp_s must be in (0, 3600] s, got {}",
                    p.ramp_s
                ));
            }
            if !(SUPPLY_C_MPA..=SUPPLY_A_MPA).contains(&p.to_mpa) {
                return Err(format!(
                    "actuator.pressure_drop.to_mpa must be in [1.4, 11.0] MPa (the identified range), got {}",
                    p.to_mpa
                ));
            }
        }
        for (name, v) in [
            ("valve_deadband_v", self.valve_deadband_v),
            ("load_bias_v", self.load_bias_v),
        ] {
            if !(v.is_finite() && v.abs() <= AMPLIFIER_LIMIT_V)
                || (name == "valve_deadband_v" && v < 0.0)
            {
                return Err(format!(
                    "actuator.{name} must be in {} V, got {v}",
                    if name == "valve_deadband_v" {
                        "[0, 2.5]"
                    } else {
                        "[-2.5, 2.5]"
                    }
                ));
            }
        }
        Ok(())
    }

    /// Supply pressure at time `t_s`, MPa (conditions a and b: 11.0, c: 1.4).
    pub fn supply_mpa(&self, t_s: f64) -> f64 {
        match (&self.pressure_drop, self.condition_at(t_s)) {
            (Some(p), _) => {
                let f = ((t_s - p.start_s) / p.ramp_s).clamp(0.0, 1.0);
                SUPPLY_A_MPA + f * (p.to_mpa - SUPPLY_A_MPA)
            }
            (None, Condition::C) => SUPPLY_C_MPA,
            (None, _) => SUPPLY_A_MPA,
        }
    }

    fn condition_at(&self, t_s: f64) -> Condition {
        match (self.switch_at_s, self.switch_to) {
            (Some(at), Some(to)) if t_s >= at => to,
            _ => self.condition,
        }
    }
}

/// The plant at supply pressure `p_mpa` between [A] and [C] (accumulators
/// on): each coefficient c = c_C + w (c_A - c_C), w by the sqrt(P_s) law
/// (module doc).
pub fn plant_at_pressure(p_mpa: f64) -> Plant3 {
    let (a, c) = (Condition::A.plant(), Condition::C.plant());
    let w = (p_mpa.sqrt() - SUPPLY_C_MPA.sqrt()) / (SUPPLY_A_MPA.sqrt() - SUPPLY_C_MPA.sqrt());
    let mix = |xa: f64, xc: f64| xc + w * (xa - xc);
    Plant3 {
        b: mix(a.b, c.b),
        a2: mix(a.a2, c.a2),
        a1: mix(a.a1, c.a1),
    }
}

/// One tick's exact discretisation of (y, y', y'').
#[derive(Debug, Clone, Copy, PartialEq)]
struct Step3 {
    phi: [[f64; 3]; 3],
    gamma: [f64; 3],
}

impl Step3 {
    fn of(p: Plant3, d_s: f64) -> Step3 {
        #[rustfmt::skip]
        let a = DMatrix::from_row_slice(3, 3, &[
            0.0, 1.0, 0.0,
            0.0, 0.0, 1.0,
            0.0, -p.a1, -p.a2,
        ]);
        let b = DMatrix::from_row_slice(3, 1, &[0.0, 0.0, p.b]);
        let (phi, gam) = zoh(&a, &b, d_s);
        let mut s = Step3 {
            phi: [[0.0; 3]; 3],
            gamma: [0.0; 3],
        };
        for i in 0..3 {
            for j in 0..3 {
                s.phi[i][j] = phi[(i, j)];
            }
            s.gamma[i] = gam[(i, 0)];
        }
        s
    }
}

/// Sensor settings of the rig (from the procedure's `[rig]` table).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ActuatorSensors {
    /// LVDT noise standard deviation, V (`rig.position_noise_v`).
    pub position_noise_v: f64,
    /// 12-bit D/A and A/D quantisation (`rig.quantise`).
    pub quantise: bool,
}

/// The actuator rig model.
pub struct ActuatorRig {
    settings: ActuatorSettings,
    sensors: ActuatorSensors,
    /// The frame's channels: the LVDT's converter (`stroke`), the D/A
    /// (`valve`) and the amplifier's limit (`valve_limit_v`).
    scales: Scales,
    interval_s: f64,
    /// The discretisation before any change ([0]) and after the switch ([1]).
    fixed: [Step3; 2],
    /// One discretisation per tick of the pressure ramp (empty without one).
    ramp: Vec<Step3>,
    ramp_first_tick: u64,
    switch_tick: Option<u64>,
    x: [f64; 3],
    k: u64,
    rng: ChaCha8Rng,
}

impl ActuatorRig {
    /// The rig with `settings` and `sensors` at control interval
    /// `interval_s`, noise seeded by `seed`, with the seed's 12-bit ±10 V
    /// converters and its ±2.5 V amplifier (`frames/actuator-rig.toml`).
    pub fn new(
        settings: ActuatorSettings,
        sensors: ActuatorSensors,
        interval_s: f64,
        seed: u64,
    ) -> Result<ActuatorRig, String> {
        let scales = Scales {
            valve_limit_v: AMPLIFIER_LIMIT_V,
            ..Scales::thesis()
        };
        ActuatorRig::on_frame(settings, sensors, scales, interval_s, seed)
    }

    /// [`ActuatorRig::new`] on a frame whose channels are `scales`.
    pub fn on_frame(
        settings: ActuatorSettings,
        sensors: ActuatorSensors,
        scales: Scales,
        interval_s: f64,
        seed: u64,
    ) -> Result<ActuatorRig, String> {
        settings.validate()?;
        if !(sensors.position_noise_v >= 0.0 && sensors.position_noise_v.is_finite()) {
            return Err(format!(
                "rig.position_noise_v must be >= 0 V, got {}",
                sensors.position_noise_v
            ));
        }
        let d = interval_s;
        let first = Step3::of(settings.condition.plant(), d);
        let after = Step3::of(settings.switch_to.unwrap_or(settings.condition).plant(), d);
        let (ramp, ramp_first_tick) = match &settings.pressure_drop {
            Some(p) => {
                let k0 = (p.start_s / d).round() as u64;
                let n = (p.ramp_s / d).ceil() as u64;
                // Tick k of the ramp holds the pressure at its midpoint.
                let steps = (0..=n)
                    .map(|i| {
                        let t = (k0 + i) as f64 * d + 0.5 * d;
                        Step3::of(plant_at_pressure(settings.supply_mpa(t)), d)
                    })
                    .collect();
                (steps, k0)
            }
            None => (Vec::new(), 0),
        };
        Ok(ActuatorRig {
            switch_tick: settings.switch_at_s.map(|t| (t / d).round() as u64),
            settings,
            sensors,
            scales,
            interval_s: d,
            fixed: [first, after],
            ramp,
            ramp_first_tick,
            x: [0.0; 3],
            k: 0,
            rng: ChaCha8Rng::seed_from_u64(seed),
        })
    }

    /// The exact position y = x_1, LVDT volts (no noise, no quantisation).
    pub fn position_v(&self) -> f64 {
        self.x[0]
    }

    #[inline]
    fn step_now(&self) -> &Step3 {
        if !self.ramp.is_empty() {
            return if self.k < self.ramp_first_tick {
                &self.fixed[0]
            } else {
                let i = (self.k - self.ramp_first_tick) as usize;
                &self.ramp[i.min(self.ramp.len() - 1)]
            };
        }
        match self.switch_tick {
            Some(s) if self.k >= s => &self.fixed[1],
            _ => &self.fixed[0],
        }
    }
}

impl Rig for ActuatorRig {
    #[inline]
    fn read(&mut self) -> Result<Reading, RigError> {
        let t_s = self.k as f64 * self.interval_s;
        if !self.x.iter().all(|v| v.is_finite()) {
            return Err(RigError::NonFinite { t_s });
        }
        let noise: f64 = if self.sensors.position_noise_v > 0.0 {
            let n: f64 = StandardNormal.sample(&mut self.rng);
            self.sensors.position_noise_v * n
        } else {
            0.0
        };
        let y = self.x[0] + noise;
        let y = if self.sensors.quantise {
            self.scales.stroke.quantise(y)
        } else {
            self.scales.stroke.clamp(y)
        };
        Ok(Reading {
            load_v: y,
            stroke_v: y,
            strain_v: 0.0,
        })
    }

    #[inline]
    fn apply(&mut self, u_v: f64) -> Result<(), RigError> {
        let u = if self.sensors.quantise {
            self.scales.valve.quantise(u_v)
        } else {
            u_v
        };
        let u = if u.is_nan() { 0.0 } else { u };
        let lim = self.scales.valve_limit_v;
        let u = u.clamp(-lim, lim);
        let d = self.settings.valve_deadband_v;
        let u = u.signum() * (u.abs() - d).max(0.0) + self.settings.load_bias_v;
        let s = *self.step_now();
        let x = self.x;
        for (i, xi) in self.x.iter_mut().enumerate() {
            *xi = s.phi[i][0] * x[0] + s.phi[i][1] * x[1] + s.phi[i][2] * x[2] + s.gamma[i] * u;
        }
        self.k += 1;
        if !self.x.iter().all(|v| v.is_finite()) {
            return Err(RigError::NonFinite {
                t_s: self.k as f64 * self.interval_s,
            });
        }
        Ok(())
    }

    fn describe(&self) -> serde_json::Value {
        serde_json::json!({
            "kind": "actuator",
            "plant": "identified 3rd-order b/(s^3+a2 s^2+a1 s), thesis Table 5.1 / paper Table 1, exact ZOH per tick",
            "settings": self.settings,
            "plant_start": self.settings.condition.plant(),
            "plant_after_switch": self.settings.switch_to.map(Condition::plant),
            "plant_end_of_pressure_drop": self.settings.pressure_drop.as_ref().map(|p| plant_at_pressure(p.to_mpa)),
            "position_noise_v": self.sensors.position_noise_v,
            "quantise": self.sensors.quantise,
            "amplifier_limit_v": self.scales.valve_limit_v,
            "interval_s": self.interval_s,
            "channels": "load_v and stroke_v carry the LVDT position (no load cell)",
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn exact() -> ActuatorSensors {
        ActuatorSensors {
            position_noise_v: 0.0,
            quantise: false,
        }
    }

    #[test]
    fn pressure_law_hits_both_identified_ends() {
        let a = plant_at_pressure(SUPPLY_A_MPA);
        assert!((a.b - 2830.0).abs() < 1e-9 && (a.a2 - 17.6).abs() < 1e-12);
        let c = plant_at_pressure(SUPPLY_C_MPA);
        assert!((c.b - 4600.0).abs() < 1e-9 && (c.a1 - 1189.0).abs() < 1e-9);
        let mid = plant_at_pressure(5.0);
        assert!(mid.b > 2830.0 && mid.b < 4600.0);
    }

    #[test]
    fn velocity_ramp_under_constant_command_matches_kv() {
        // Type-1 plant: under constant u the velocity settles to K_v u,
        // K_v = b / a_1 = 8.487 1/s for [A] (docs/reference/thesis.md, computed).
        let mut r = ActuatorRig::new(ActuatorSettings::default(), exact(), 0.005, 1).unwrap();
        for _ in 0..400 {
            r.apply(0.1).unwrap();
        }
        let y0 = r.position_v();
        r.apply(0.1).unwrap();
        let v = (r.position_v() - y0) / 0.005;
        assert!((v - 0.1 * 2830.0 / 333.44).abs() < 1e-4, "{v}");
    }

    #[test]
    fn deadband_stops_small_commands_and_limit_clamps() {
        let s = ActuatorSettings {
            valve_deadband_v: 0.05,
            ..Default::default()
        };
        let mut r = ActuatorRig::new(s, exact(), 0.005, 1).unwrap();
        for _ in 0..100 {
            r.apply(0.04).unwrap();
        }
        assert_eq!(r.position_v(), 0.0);
        let mut a = ActuatorRig::new(ActuatorSettings::default(), exact(), 0.005, 1).unwrap();
        let mut b = ActuatorRig::new(ActuatorSettings::default(), exact(), 0.005, 1).unwrap();
        for _ in 0..100 {
            a.apply(2.5).unwrap();
            b.apply(9.0).unwrap();
        }
        assert_eq!(a.position_v(), b.position_v());
    }

    #[test]
    fn bad_settings_are_refused_with_the_field() {
        let s = ActuatorSettings {
            switch_at_s: Some(1.0),
            ..Default::default()
        };
        assert!(s.validate().unwrap_err().contains("switch_to"));
        let s = ActuatorSettings {
            pressure_drop: Some(PressureDrop {
                start_s: 1.0,
                ramp_s: 6.0,
                to_mpa: 0.5,
            }),
            ..Default::default()
        };
        assert!(s.validate().unwrap_err().contains("to_mpa"));
    }

    #[test]
    fn pressure_drop_reaches_condition_c() {
        let s = ActuatorSettings {
            pressure_drop: Some(PressureDrop {
                start_s: 0.5,
                ramp_s: 1.0,
                to_mpa: SUPPLY_C_MPA,
            }),
            ..Default::default()
        };
        let d = 0.005;
        let mut r = ActuatorRig::new(s, exact(), d, 1).unwrap();
        let mut c = ActuatorRig::new(
            ActuatorSettings {
                condition: Condition::C,
                ..Default::default()
            },
            exact(),
            d,
            1,
        )
        .unwrap();
        for _ in 0..800 {
            r.apply(0.0).unwrap();
            c.apply(0.0).unwrap();
        }
        let (p, q) = (r.step_now(), c.step_now());
        for i in 0..3 {
            assert!((p.gamma[i] - q.gamma[i]).abs() < 1e-12 * q.gamma[i].abs().max(1e-9));
            for j in 0..3 {
                assert!((p.phi[i][j] - q.phi[i][j]).abs() < 1e-12);
            }
        }
        assert!(r.step_now() != &r.fixed[0], "the plant moved from [A]");
    }
}
