//! `servotest calibration add|list`: the verification records of the
//! frame's transducers (ISO 7500-1 load cell, ISO 9513 extensometer,
//! stroke), kept in the database and recorded with every test.

use std::path::PathBuf;

use anyhow::{Result, bail};
use clap::{Args, Subcommand};

use super::common::default_db;
use servotest::session::default_operator;
use servotest::store::{NewCalibration, Store};

/// Arguments of `servotest calibration`.
#[derive(Debug, Args)]
pub struct CalibrationArgs {
    #[command(subcommand)]
    command: CalibrationCommand,
}

impl CalibrationArgs {
    /// Where the global `--db` goes.
    pub fn db_slot(&mut self) -> &mut Option<PathBuf> {
        match &mut self.command {
            CalibrationCommand::Add { db, .. } | CalibrationCommand::List { db, .. } => db,
        }
    }
}

#[derive(Debug, Subcommand)]
enum CalibrationCommand {
    /// Record a verification of a transducer.
    Add {
        /// load (ISO 7500-1), strain (ISO 9513) or stroke.
        #[arg(long)]
        channel: String,
        /// The class verified (e.g. 0.5, 1, 2).
        #[arg(long)]
        class: f64,
        /// Date of the verification, YYYY-MM-DD.
        #[arg(long)]
        verified: String,
        /// Date the next verification is due, YYYY-MM-DD.
        #[arg(long)]
        due: String,
        /// Certificate number and laboratory.
        #[arg(long, default_value = "")]
        certificate: String,
        /// Who enters it (default: SERVOTEST_OPERATOR, else the login name).
        #[arg(long)]
        operator: Option<String>,
        /// The global `--db` (given before or after the subcommand).
        #[arg(skip)]
        db: Option<PathBuf>,
    },
    /// List the verification records and what is in force today.
    List {
        /// The global `--db` (given before or after the subcommand).
        #[arg(skip)]
        db: Option<PathBuf>,
        /// Print JSON.
        #[arg(long)]
        json: bool,
    },
}

/// Runs `servotest calibration`; errors in the values are usage errors.
pub fn calibration(a: CalibrationArgs) -> Result<()> {
    match a.command {
        CalibrationCommand::Add {
            channel,
            class,
            verified,
            due,
            certificate,
            operator,
            db,
        } => {
            let db = db.unwrap_or_else(default_db);
            let c = NewCalibration {
                channel,
                class,
                verified,
                due,
                certificate,
                operator: operator.unwrap_or_else(default_operator),
            };
            if let Err(m) = c.check() {
                return Err(servotest::error::DefinitionError::other(
                    &db,
                    format!("calibration add: {m}"),
                )
                .into());
            }
            let mut store = Store::open(&db)?;
            let id = store.add_calibration(&c)?;
            outln!(
                "calibration {id}: {} class {}, verified {}, due {} recorded in {}",
                c.channel,
                c.class,
                c.verified,
                c.due,
                db.display()
            );
            Ok(())
        }
        CalibrationCommand::List { db, json } => {
            let db = db.unwrap_or_else(default_db);
            if !db.exists() {
                bail!("no database at {} (give --db)", db.display());
            }
            let store = Store::open_for_reading(&db)?;
            let all = store.calibrations()?;
            let now = store.calibrations_in_force(servotest::store::today())?;
            if json {
                outln!(
                    "{}",
                    serde_json::to_string_pretty(&serde_json::json!({
                        "calibrations": all, "in_force": now
                    }))?
                );
                return Ok(());
            }
            outln!(
                "{:>4}  {:<7} {:>5}  {:<10}  {:<10}  {:<12} certificate",
                "id",
                "channel",
                "class",
                "verified",
                "due",
                "operator"
            );
            for c in &all {
                outln!(
                    "{:>4}  {:<7} {:>5}  {:<10}  {:<10}  {:<12} {}",
                    c.id,
                    c.channel,
                    c.class,
                    c.verified,
                    c.due,
                    c.operator,
                    c.certificate
                );
            }
            outln!("in force today:");
            outln!(
                "  {:<7} {:<9} {:>4}  {:>5}  due",
                "channel",
                "state",
                "id",
                "class"
            );
            for f in &now {
                match &f.calibration {
                    Some(c) => outln!(
                        "  {:<7} {:<9} {:>4}  {:>5}  {}",
                        f.channel,
                        f.state,
                        c.id,
                        c.class,
                        c.due
                    ),
                    None => outln!(
                        "  {:<7} {:<9} {:>4}  {:>5}  -",
                        f.channel,
                        "missing",
                        "-",
                        "-"
                    ),
                }
            }
            Ok(())
        }
    }
}
