//! `servotest rainflow`: rainflow cycle counting (ASTM E1049-85) of one
//! column of any CSV file, with [`servotest::analysis::rainflow`].

use std::path::PathBuf;

use clap::Args;

use servotest::analysis::{bin_cycles, rainflow, read_column};

/// Arguments of `servotest rainflow`.
#[derive(Debug, Args)]
pub struct RainflowArgs {
    /// The CSV file (a header row, then one value per row in the column).
    pub file: PathBuf,
    /// The column to count, by its header name.
    #[arg(long, value_name = "COL")]
    pub column: String,
    /// Put ranges (bin upper edge) and means (bin centre) in bins this wide.
    #[arg(long, value_name = "W", value_parser = positive)]
    pub bin_width: Option<f64>,
    /// Reversal gate: ignore excursions smaller than this (default none, as ASTM E1049).
    #[arg(long, value_name = "G", value_parser = non_negative, default_value_t = 0.0)]
    pub gate: f64,
    /// Print JSON: {"cycles": [{"range", "mean", "count"}, ...]}.
    #[arg(long)]
    pub json: bool,
}

fn positive(s: &str) -> Result<f64, String> {
    match s.parse::<f64>() {
        Ok(v) if v > 0.0 && v.is_finite() => Ok(v),
        _ => Err(format!("must be a positive number, got `{s}`")),
    }
}

fn non_negative(s: &str) -> Result<f64, String> {
    match s.parse::<f64>() {
        Ok(v) if v >= 0.0 && v.is_finite() => Ok(v),
        _ => Err(format!("must be a number >= 0, got `{s}`")),
    }
}

/// Counts and prints.
pub fn rainflow_command(a: RainflowArgs) -> anyhow::Result<()> {
    let history = read_column(&a.file, &a.column)?;
    let mut cycles = rainflow(&history, a.gate);
    if let Some(w) = a.bin_width {
        cycles = bin_cycles(&cycles, w);
    }
    if a.json {
        outln!("{}", serde_json::json!({ "cycles": cycles }));
        return Ok(());
    }
    outln!("{:>14} {:>14} {:>6}", "range", "mean", "count");
    for c in &cycles {
        outln!("{:>14.6} {:>14.6} {:>6}", c.range, c.mean, c.count);
    }
    let total: f64 = cycles.iter().map(|c| c.count).sum();
    outln!("{} values, {total} cycles", history.len());
    Ok(())
}
