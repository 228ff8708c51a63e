//! Model reduction of SISO transfer functions (thesis ch. 3, 3.6-3.17):
//! the identified actuator-rig and ESH models reduced to a lower order by
//! the linear methods of the thesis' tables 3.3-3.6, for `servotest reduce`.
//!
//! A model is `num(s)/den(s)`, coefficients highest power first. Free
//! integrators (`den(0) = 0`, the actuator rig's `1/s`) are factored out
//! first: every method reduces the rest `G0 = s^m G` to order `k - m` and
//! keeps the `m` integrators exactly, as the thesis asks of the rig's models
//! (3.16: "second order models with a free integrator"; Gramians do not
//! exist with one, 3.11). The methods and the table row each is checked
//! against: [`Method`] and docs/model-reduction.md.

mod balanced;
mod modal;
mod poly;
mod routh;
mod stability;

use std::fmt;

/// A reduction method (`--method`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Method {
    /// Routh approximation (3.6, eqs. 3.22-3.30; Hutton and Friedland): the
    /// alpha-beta expansion of the reciprocal model, truncated; a free
    /// integrator is the thesis' epsilon fix.
    Routh,
    /// Padé methods of Hurwitz polynomial approximation (3.7.2, Appiah),
    /// time-moment form: the reduced denominator is the low-frequency Hurwitz
    /// approximant (Routh convergent of the reciprocal), the numerator is
    /// partial Padé (3.33). Also the thesis' "Routh stability of Padé"
    /// (3.7.3), which builds the same denominator.
    PadeHurwitz,
    /// Appiah's Markov-parameter form of the same: the high-frequency Hurwitz
    /// approximant (Routh convergent of the model itself), partial Padé numerator.
    PadeHurwitzMarkov,
    /// Stability-equation method (3.8, eqs. 3.34-3.41; Chen, Chang and Han).
    StabilityEquation,
    /// Impulse-energy approximation (3.12): the Routh denominator, the Padé
    /// numerator scaled so the impulse-response energy equals the model's.
    ImpulseEnergy,
    /// Dominant mode (3.9, Davison): the slowest modes with their residues.
    DominantMode,
    /// Padé with dominant mode (3.7, generalised Padé): the slowest poles,
    /// partial Padé numerator.
    PadeDominant,
    /// Dominant eigenvalue and frequency matching (3.15): the slowest poles,
    /// numerator fitted to the frequency response.
    Defm,
    /// Balanced truncation (3.11, Moore) of the stable part, integrators added back.
    Balanced,
}

impl Method {
    /// Every method, in the order `docs/model-reduction.md` lists them.
    pub const ALL: [Method; 9] = [
        Method::PadeHurwitz,
        Method::PadeHurwitzMarkov,
        Method::Routh,
        Method::StabilityEquation,
        Method::ImpulseEnergy,
        Method::DominantMode,
        Method::PadeDominant,
        Method::Defm,
        Method::Balanced,
    ];

    /// The name on the command line and in the JSON.
    pub fn name(self) -> &'static str {
        match self {
            Method::Routh => "routh",
            Method::PadeHurwitz => "pade-hurwitz",
            Method::PadeHurwitzMarkov => "pade-hurwitz-markov",
            Method::StabilityEquation => "stability-equation",
            Method::ImpulseEnergy => "impulse-energy",
            Method::DominantMode => "dominant-mode",
            Method::PadeDominant => "pade-dominant",
            Method::Defm => "defm",
            Method::Balanced => "balanced",
        }
    }

    /// The method of `name`, or an error naming `--method` and every allowed name.
    pub fn from_name(name: &str) -> Result<Method, ReduceError> {
        Method::ALL
            .into_iter()
            .find(|m| m.name() == name)
            .ok_or_else(|| {
                let names: Vec<&str> = Method::ALL.iter().map(|m| m.name()).collect();
                ReduceError::new(
                    "--method",
                    format!("unknown method `{name}`; allowed: {}", names.join(", ")),
                )
            })
    }
}

impl fmt::Display for Method {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// Bad input to a reduction: the option it concerns and what is allowed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{option}: {message}")]
pub struct ReduceError {
    /// The command-line option (`--num`, `--den`, `--order`, `--method`).
    pub option: &'static str,
    /// What is wrong and what is allowed.
    pub message: String,
}

impl ReduceError {
    fn new(option: &'static str, message: impl Into<String>) -> ReduceError {
        ReduceError {
            option,
            message: message.into(),
        }
    }
}

/// A validated strictly proper model `num/den`, coefficients highest power
/// first, `den` monic, common factors of `s` cancelled.
#[derive(Debug, Clone, PartialEq)]
pub struct TransferFunction {
    num: Vec<f64>,
    den: Vec<f64>,
}

impl TransferFunction {
    /// Checks `num` and `den` (highest power first): non-empty, finite, a
    /// non-zero leading denominator coefficient, a non-zero numerator of
    /// lower degree than the denominator.
    pub fn new(num: &[f64], den: &[f64]) -> Result<TransferFunction, ReduceError> {
        check_finite("--num", num)?;
        check_finite("--den", den)?;
        if den[0] == 0.0 {
            return Err(ReduceError::new(
                "--den",
                format!(
                    "the leading coefficient (of s^{}) is 0; start the denominator at its highest non-zero power",
                    den.len() - 1
                ),
            ));
        }
        let first = num.iter().position(|&c| c != 0.0).ok_or_else(|| {
            ReduceError::new(
                "--num",
                "every coefficient is 0; the model must not be zero",
            )
        })?;
        let mut num = num[first..].to_vec();
        let mut den = den.to_vec();
        if num.len() >= den.len() {
            return Err(ReduceError::new(
                "--num",
                format!(
                    "degree {} is not below the denominator's degree {}; the model must be strictly proper",
                    num.len() - 1,
                    den.len() - 1
                ),
            ));
        }
        // Cancel common factors of s (trailing zeros of both).
        while num.last() == Some(&0.0) && den.last() == Some(&0.0) {
            num.pop();
            den.pop();
        }
        let lead = den[0];
        num.iter_mut().for_each(|c| *c /= lead);
        den.iter_mut().for_each(|c| *c /= lead);
        Ok(TransferFunction { num, den })
    }

    /// The numerator, highest power first.
    pub fn num(&self) -> &[f64] {
        &self.num
    }

    /// The denominator, highest power first, monic.
    pub fn den(&self) -> &[f64] {
        &self.den
    }

    /// The order (degree of the denominator).
    pub fn order(&self) -> usize {
        self.den.len() - 1
    }

    /// The number of free integrators (zero roots of the denominator).
    pub fn integrators(&self) -> usize {
        self.den.iter().rev().take_while(|&&c| c == 0.0).count()
    }

    /// The static gain with the free integrators removed: `(s^m G)(0)`, the
    /// DC gain when `m = 0`, the velocity constant K_v when `m = 1`.
    pub fn static_gain(&self) -> f64 {
        let m = self.integrators();
        let d0 = self.den[self.den.len() - 1 - m];
        self.num[self.num.len() - 1] / d0
    }
}

fn check_finite(option: &'static str, c: &[f64]) -> Result<(), ReduceError> {
    if c.is_empty() {
        return Err(ReduceError::new(
            option,
            "no coefficients given; list them highest power first, e.g. --den 1 17.6 333.44 0",
        ));
    }
    if let Some((i, v)) = c.iter().enumerate().find(|(_, v)| !v.is_finite()) {
        return Err(ReduceError::new(
            option,
            format!(
                "coefficient {} is `{v}`; every coefficient must be a finite number",
                i + 1
            ),
        ));
    }
    Ok(())
}

/// A reduced model and what it keeps.
#[derive(Debug, Clone, PartialEq)]
pub struct Reduced {
    /// The method that made it.
    pub method: Method,
    /// The model itself (monic denominator).
    pub model: TransferFunction,
    /// The Hankel singular values of the stable part (balanced truncation only).
    pub hankel_singular_values: Option<Vec<f64>>,
}

/// The stable part of a model, `G0 = s^m G`, in ascending coefficients
/// (index = power), as the methods work on it.
#[derive(Debug, Clone)]
pub(crate) struct Part {
    /// Numerator of G0, ascending.
    num: Vec<f64>,
    /// Denominator of G0, ascending, `den[0] != 0`.
    den: Vec<f64>,
}

/// Reduces `g` to `order` by `method`.
///
/// Errors name `--order` when the order is not between the number of free
/// integrators (at least 1) and the model's order minus one, and
/// `--method` when the method cannot make that order of this model (a
/// dominant set that would split a complex pair, a denominator that is not
/// Hurwitz once the integrators are out).
pub fn reduce(g: &TransferFunction, order: usize, method: Method) -> Result<Reduced, ReduceError> {
    let n = g.order();
    let m = g.integrators();
    let low = m.max(1);
    if order < low || order >= n {
        let allowed = if low <= n.saturating_sub(1) {
            format!("{low} to {}", n - 1)
        } else {
            "none (the model has nothing to reduce)".into()
        };
        return Err(ReduceError::new(
            "--order",
            format!(
                "{order} is not allowed for this model of order {n} with {m} free integrator(s); allowed: {allowed}"
            ),
        ));
    }
    let mut num = g.num.clone();
    num.reverse();
    let mut den = g.den[..g.den.len() - m].to_vec();
    den.reverse();
    let part = Part { num, den };
    let k0 = order - m;
    let mut hsv = None;
    let (rnum, rden) = if k0 == 0 && method != Method::Balanced {
        (vec![part.num[0] / part.den[0]], vec![1.0])
    } else {
        match method {
            Method::Routh => routh::routh(&part, k0)?,
            Method::PadeHurwitz => routh::pade_hurwitz(&part, k0)?,
            Method::PadeHurwitzMarkov => routh::pade_hurwitz_markov(&part, k0)?,
            Method::ImpulseEnergy => routh::impulse_energy(&part, k0)?,
            Method::StabilityEquation => stability::stability_equation(&part, k0)?,
            Method::DominantMode => modal::dominant_mode(&part, k0, m)?,
            Method::PadeDominant => modal::pade_dominant(&part, k0, m)?,
            Method::Defm => modal::defm(&part, k0, m)?,
            Method::Balanced => {
                let b = balanced::balanced(&part, k0, m)?;
                hsv = Some(b.hankel_singular_values);
                return finish(method, b.num, b.den, 0, hsv);
            }
        }
    };
    finish(method, rnum, rden, m, hsv)
}

/// Appends `m` integrators to `num/den` (ascending) and packs the result.
fn finish(
    method: Method,
    mut num: Vec<f64>,
    mut den: Vec<f64>,
    m: usize,
    hsv: Option<Vec<f64>>,
) -> Result<Reduced, ReduceError> {
    for _ in 0..m {
        den.insert(0, 0.0);
    }
    // Rounding leaves terms like 1e-14 s where a numerator coefficient is
    // exactly zero in exact arithmetic (Padé on an integrating model).
    let big = num.iter().fold(0.0_f64, |a, c| a.max(c.abs()));
    num.iter_mut()
        .filter(|c| c.abs() <= 1e-12 * big)
        .for_each(|c| *c = 0.0);
    poly::trim(&mut num);
    num.reverse();
    den.reverse();
    let model = TransferFunction::new(&num, &den).map_err(|e| {
        ReduceError::new(
            "--method",
            format!("{method} gave no usable model of this plant ({e})"),
        )
    })?;
    Ok(Reduced {
        method,
        model,
        hankel_singular_values: hsv,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn validation_names_the_option() {
        assert_eq!(
            TransferFunction::new(&[], &[1.0, 2.0]).unwrap_err().option,
            "--num"
        );
        assert_eq!(
            TransferFunction::new(&[1.0], &[0.0, 2.0])
                .unwrap_err()
                .option,
            "--den"
        );
        assert_eq!(
            TransferFunction::new(&[f64::NAN], &[1.0, 2.0])
                .unwrap_err()
                .option,
            "--num"
        );
        assert_eq!(
            TransferFunction::new(&[1.0, 0.0], &[1.0, 2.0])
                .unwrap_err()
                .option,
            "--num"
        );
        let g = TransferFunction::new(&[2830.0], &[1.0, 17.6, 333.44, 0.0]).unwrap();
        assert_eq!(g.integrators(), 1);
        assert!((g.static_gain() - 8.487284).abs() < 1e-5);
        for k in [0, 3, 4] {
            assert_eq!(reduce(&g, k, Method::Routh).unwrap_err().option, "--order");
        }
        assert_eq!(Method::from_name("moore").unwrap_err().option, "--method");
    }

    #[test]
    fn common_integrators_cancel() {
        let g = TransferFunction::new(&[2.0, 0.0], &[1.0, 3.0, 0.0]).unwrap();
        assert_eq!(g.den(), &[1.0, 3.0]);
        assert_eq!(g.integrators(), 0);
    }
}
