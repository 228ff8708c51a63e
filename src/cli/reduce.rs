//! `servotest reduce`: a transfer function reduced to a lower order by one
//! of the thesis ch. 3 methods ([`servotest::reduce`]). Bad input is exit 2
//! with the option named.

use clap::Args;

use servotest::reduce::{Method, TransferFunction, reduce as reduce_model};

/// Arguments of `servotest reduce`.
#[derive(Debug, Args)]
pub struct ReduceArgs {
    /// Numerator coefficients, highest power first (spaces or commas): --num 2830.
    #[arg(long, value_name = "C", num_args = 1.., value_delimiter = ',', allow_negative_numbers = true, required = true)]
    pub num: Vec<f64>,
    /// Denominator coefficients, highest power first: --den 1 17.6 333.44 0.
    #[arg(long, value_name = "C", num_args = 1.., value_delimiter = ',', allow_negative_numbers = true, required = true)]
    pub den: Vec<f64>,
    /// The order of the reduced model (at least the number of free integrators, below the model's order).
    #[arg(long, value_name = "K")]
    pub order: usize,
    /// The method: pade-hurwitz, pade-hurwitz-markov, routh, stability-equation,
    /// impulse-energy, dominant-mode, pade-dominant, defm, balanced.
    #[arg(long, value_name = "M")]
    pub method: String,
    /// Print JSON: {"num", "den", "method", "order", "integrators", "dc_gain" or "kv" or "static_gain", ...}.
    #[arg(long)]
    pub json: bool,
}

/// Reduces and prints; returns the exit code.
pub fn reduce(a: ReduceArgs) -> i32 {
    let result = Method::from_name(&a.method).and_then(|method| {
        let g = TransferFunction::new(&a.num, &a.den)?;
        reduce_model(&g, a.order, method).map(|r| (g, r))
    });
    let (g, r) = match result {
        Ok(x) => x,
        Err(e) => {
            errln!("servotest: reduce: {e}");
            return super::common::EXIT_USAGE;
        }
    };
    let m = r.model.integrators();
    let gain_name = match m {
        0 => "dc_gain",
        1 => "kv",
        _ => "static_gain",
    };
    if a.json {
        let mut j = serde_json::json!({
            "num": r.model.num(),
            "den": r.model.den(),
            "method": r.method.name(),
            "order": r.model.order(),
            "integrators": m,
            (gain_name): r.model.static_gain(),
            (format!("model_{gain_name}")): g.static_gain(),
        });
        if let Some(h) = &r.hankel_singular_values {
            j["hankel_singular_values"] = serde_json::json!(h);
        }
        outln!("{j}");
        return super::common::EXIT_OK;
    }
    outln!("{} to order {}:", r.method.name(), r.model.order());
    outln!(
        "  model:   ({}) / ({})",
        poly_text(g.num()),
        poly_text(g.den())
    );
    outln!(
        "  reduced: ({}) / ({})",
        poly_text(r.model.num()),
        poly_text(r.model.den())
    );
    outln!(
        "  {gain_name}: {} (model {})",
        sig(r.model.static_gain()),
        sig(g.static_gain())
    );
    if let Some(h) = &r.hankel_singular_values {
        let h: Vec<String> = h.iter().map(|v| sig(*v)).collect();
        outln!(
            "  Hankel singular values of the stable part: {}",
            h.join(", ")
        );
    }
    super::common::EXIT_OK
}

/// `v` with six significant digits.
fn sig(v: f64) -> String {
    if v == 0.0 || !v.is_finite() {
        return format!("{v}");
    }
    let decimals = (5 - v.abs().log10().floor() as i32).clamp(0, 12) as usize;
    format!("{v:.decimals$}")
}

/// A polynomial (highest power first) as text: `s^2 + 18.9455 s`.
fn poly_text(c: &[f64]) -> String {
    let n = c.len() - 1;
    let mut out = String::new();
    for (i, &v) in c.iter().enumerate() {
        if v == 0.0 {
            continue;
        }
        let p = n - i;
        let sign = if v < 0.0 { "-" } else { "+" };
        if out.is_empty() {
            if v < 0.0 {
                out.push('-');
            }
        } else {
            out.push_str(&format!(" {sign} "));
        }
        let mag = v.abs();
        let coef = if mag == 1.0 && p > 0 {
            String::new()
        } else {
            sig(mag)
        };
        let var = match p {
            0 => String::new(),
            1 => "s".into(),
            _ => format!("s^{p}"),
        };
        let sep = if coef.is_empty() || var.is_empty() {
            ""
        } else {
            " "
        };
        out.push_str(&format!("{coef}{sep}{var}"));
    }
    if out.is_empty() { "0".into() } else { out }
}
