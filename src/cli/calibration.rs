//! `servotest calibration add|list`: the verification records of
//! transducers (ISO 7500-1 load cell, ISO 9513 extensometer, stroke), each
//! naming the transducer's serial and the frame it was entered against,
//! kept in the database and recorded with every test that runs with that
//! transducer.

use std::path::PathBuf;

use anyhow::{Result, bail};
use clap::{Args, Subcommand};

use super::common::default_db;
use servotest::frame::Frame;
use servotest::session::default_operator;
use servotest::store::{NewCalibration, Store, station_frame};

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
        /// The frame definition the transducer is on: frames/NAME.toml or a
        /// path (default: SERVOTEST_FRAME, else esh-thesis).
        #[arg(long)]
        frame: Option<String>,
        /// The transducer's serial (default: the `serial` of the channel
        /// on the frame).
        #[arg(long)]
        serial: Option<String>,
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
    /// List the verification records and what is in force today on a frame.
    List {
        /// The frame definition whose transducers are shown in force:
        /// frames/NAME.toml or a path (default: SERVOTEST_FRAME, else esh-thesis).
        #[arg(long)]
        frame: Option<String>,
        /// The global `--db` (given before or after the subcommand).
        #[arg(skip)]
        db: Option<PathBuf>,
        /// Print JSON.
        #[arg(long)]
        json: bool,
    },
}

/// The frame definition `name` names (default: the station's).
fn frame_named(name: Option<String>) -> Result<Frame> {
    let name = name.unwrap_or_else(station_frame);
    let dirs = servotest::locate::Roots::from_env().dirs("frames");
    Ok(servotest::frame::load(&name, dirs)?.0)
}

/// Runs `servotest calibration`; errors in the values are usage errors.
pub fn calibration(a: CalibrationArgs) -> Result<()> {
    match a.command {
        CalibrationCommand::Add {
            channel,
            frame,
            serial,
            class,
            verified,
            due,
            certificate,
            operator,
            db,
        } => {
            let db = db.unwrap_or_else(default_db);
            let frame = frame_named(frame)?;
            let on_frame = frame.channel(&channel).map(|c| c.serial.clone());
            let Some(serial) = serial.or(on_frame) else {
                let mut names: Vec<&str> = frame.channels.keys().map(String::as_str).collect();
                names.sort_unstable();
                return Err(servotest::error::DefinitionError::other(
                    &db,
                    format!(
                        "calibration add: --channel: frame {:?} has no {channel:?} channel (it has {}); give --serial",
                        frame.id,
                        names.join(", ")
                    ),
                )
                .into());
            };
            let c = NewCalibration {
                channel,
                frame: frame.id.clone(),
                serial,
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
                "calibration {id}: {} (transducer {} on frame {}) class {}, verified {}, due {} recorded in {}",
                c.channel,
                c.serial,
                c.frame,
                c.class,
                c.verified,
                c.due,
                db.display()
            );
            Ok(())
        }
        CalibrationCommand::List { frame, db, json } => list(frame, db, json),
    }
}

/// `servotest calibration list`: every record, then what is in force today
/// for the transducers of the frame `frame` names.
fn list(frame: Option<String>, db: Option<PathBuf>, json: bool) -> Result<()> {
    let db = db.unwrap_or_else(default_db);
    let frame = frame_named(frame)?;
    if !db.exists() {
        bail!("no database at {} (give --db)", db.display());
    }
    let store = Store::open_for_reading(&db)?;
    let all = store.calibrations()?;
    let now = store.calibrations_in_force(servotest::store::today(), &frame)?;
    if json {
        outln!(
            "{}",
            serde_json::to_string_pretty(&serde_json::json!({
                "calibrations": all, "frame": frame.id, "in_force": now
            }))?
        );
        return Ok(());
    }
    let thesis = servotest::frame::thesis();
    outln!(
        "{:>4}  {:<7} {:<28} {:>5}  {:<10}  {:<10}  {:<12} certificate",
        "id",
        "channel",
        "transducer",
        "class",
        "verified",
        "due",
        "operator"
    );
    for c in &all {
        let serial = if c.serial.is_empty() {
            format!("{} (before serials)", c.transducer(&thesis))
        } else {
            c.serial.clone()
        };
        outln!(
            "{:>4}  {:<7} {:<28} {:>5}  {:<10}  {:<10}  {:<12} {}",
            c.id,
            c.channel,
            serial,
            c.class,
            c.verified,
            c.due,
            c.operator,
            c.certificate
        );
    }
    outln!("in force today on frame {}:", frame.id);
    outln!(
        "  {:<7} {:<28} {:<9} {:>4}  {:>5}  due",
        "channel",
        "transducer",
        "state",
        "id",
        "class"
    );
    for f in &now {
        match &f.calibration {
            Some(c) => outln!(
                "  {:<7} {:<28} {:<9} {:>4}  {:>5}  {}",
                f.channel,
                f.serial,
                f.state,
                c.id,
                c.class,
                c.due
            ),
            None => outln!(
                "  {:<7} {:<28} {:<9} {:>4}  {:>5}  -",
                f.channel,
                f.serial,
                "missing",
                "-",
                "-"
            ),
        }
    }
    Ok(())
}
