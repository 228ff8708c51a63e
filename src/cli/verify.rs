//! `servotest verify [ID...|--all]` recomputes the seals of recorded tests
//! and says which are intact and what changed in the others;
//! `servotest correct ID --result NAME --value V --reason TEXT` records a
//! correction as a new row.

use std::path::PathBuf;

use anyhow::{Result, bail};
use clap::Args;

use super::common::default_db;
use servotest::session::default_operator;
use servotest::store::Store;

/// Arguments of `servotest verify`.
#[derive(Debug, Args)]
pub struct VerifyArgs {
    /// Test ids (default with --all: every test).
    pub ids: Vec<i64>,
    /// Verify every test.
    #[arg(long)]
    pub all: bool,
    /// The global `--db` (given before or after the subcommand).
    #[arg(skip)]
    pub db: Option<PathBuf>,
    /// Print JSON.
    #[arg(long)]
    pub json: bool,
}

/// Arguments of `servotest correct`.
#[derive(Debug, Args)]
pub struct CorrectArgs {
    /// The test to correct.
    pub id: i64,
    /// The result to correct.
    #[arg(long)]
    pub result: String,
    /// The corrected value (in the result's unit).
    #[arg(long, allow_negative_numbers = true)]
    pub value: f64,
    /// Why (required).
    #[arg(long)]
    pub reason: String,
    /// Who corrects it (default: SERVOTEST_OPERATOR, else the login name).
    #[arg(long)]
    pub operator: Option<String>,
    /// The global `--db` (given before or after the subcommand).
    #[arg(skip)]
    pub db: Option<PathBuf>,
}

/// Runs `verify`; `Ok(false)` when something is altered (exit 1).
pub fn verify(a: VerifyArgs) -> Result<bool> {
    let db = a.db.unwrap_or_else(default_db);
    if !db.exists() {
        bail!("no database at {} (give --db)", db.display());
    }
    if a.ids.is_empty() && !a.all {
        bail!("verify: give test ids or --all");
    }
    let store = Store::open_for_reading(&db)?;
    let ids = (!a.all).then_some(a.ids.as_slice());
    let report = store.verify(ids)?;
    if a.json {
        outln!(
            "{}",
            serde_json::to_string_pretty(&serde_json::json!({
                "ok": report.ok(),
                "tests": report.tests,
                "missing_triggers": report.missing_triggers,
                "chain_breaks": report.chain_breaks,
            }))?
        );
        return Ok(report.ok());
    }
    if !report.tests.is_empty() {
        outln!("{:>5}  {:<10}  detail", "test", "state");
    }
    for v in &report.tests {
        outln!("{:>5}  {:<10}  {}", v.id, v.state, v.detail);
    }
    if !report.missing_triggers.is_empty() {
        outln!(
            "protection triggers missing (someone dropped them): {}",
            report.missing_triggers.join(", ")
        );
    }
    for b in &report.chain_breaks {
        outln!("seal chain: {b}");
    }
    let intact = report.tests.iter().filter(|v| v.state == "intact").count();
    outln!(
        "{intact} of {} tests intact{}",
        report.tests.len(),
        if report.ok() {
            ""
        } else {
            "; the record was altered"
        }
    );
    Ok(report.ok())
}

/// Runs `correct`.
pub fn correct(a: CorrectArgs) -> Result<()> {
    let db = a.db.unwrap_or_else(default_db);
    if !db.exists() {
        bail!("no database at {} (give --db)", db.display());
    }
    let mut store = Store::open(&db)?;
    let operator = a.operator.unwrap_or_else(default_operator);
    let n = store.add_correction(a.id, &a.result, a.value, &a.reason, &operator)?;
    outln!(
        "correction {n} of test {}: result {} is {} ({}), by {operator}; the original stays in the record",
        a.id,
        a.result,
        a.value,
        a.reason
    );
    Ok(())
}
