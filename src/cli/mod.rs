//! The command line: parses arguments with clap, calls the library, prints,
//! and maps outcomes to exit codes (0 completed, 4 suspect, 3 ended early
//! with its record written, 2 usage or definition error, 1 anything else).

#[macro_use]
mod out;

mod analyze;
mod calibration;
mod campaign;
mod common;
mod emulator;
mod frames;
mod identify;
mod plot;
mod print;
mod query;
mod rainflow;
mod reduce;
mod run;
mod sn;
mod sync;
mod verify;

use std::path::PathBuf;

use clap::{Parser, Subcommand};

use common::{EXIT_FAILURE, EXIT_OK, EXIT_USAGE, UsageError, default_db};

/// servotest: a test executive for servohydraulic materials-testing machines.
#[derive(Debug, Parser)]
#[command(name = "servotest", version, about)]
pub struct Cli {
    /// Database file, or the central store (postgresql://...); before or
    /// after the subcommand. Default: $SERVOTEST_HOME/db/servotest.sqlite,
    /// else the per-user data folder ($XDG_DATA_HOME/servotest/, else
    /// ~/.local/share/servotest/).
    #[arg(long, global = true, value_name = "DB")]
    db: Option<PathBuf>,
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Run a test procedure on a specimen and record it.
    Run(run::RunArgs),
    /// Tensile properties (E, Rp0.2, Rm) of a curve in a foreign CSV file.
    Analyze(analyze::AnalyzeArgs),
    /// Rainflow cycle counting (ASTM E1049-85) of one column of a CSV file.
    Rainflow(rainflow::RainflowArgs),
    /// Reduce a transfer function's order by a thesis ch. 3 method (tables 3.3-3.6).
    Reduce(reduce::ReduceArgs),
    /// List the shipped specimens with their computed stiffness.
    Specimens {
        /// Print JSON.
        #[arg(long)]
        json: bool,
    },
    /// List the frames (frames/): id, load cell, converter bits, what is behind each.
    Frames {
        /// Print JSON.
        #[arg(long)]
        json: bool,
    },
    /// List the shipped procedures.
    Procedures {
        /// Print JSON.
        #[arg(long)]
        json: bool,
    },
    /// List recorded tests, oldest first.
    Results(query::ResultsArgs),
    /// Show one recorded test (same shape as `run --json`).
    Show {
        /// Test id.
        id: i64,
        /// The frame of the test (on the central store: needed when the id is on several frames; on a frame's file: checked).
        #[arg(long)]
        frame: Option<String>,
        /// Print JSON.
        #[arg(long)]
        json: bool,
    },
    /// Export a test's samples to CSV.
    Export {
        /// Test id.
        id: i64,
        /// Output CSV file.
        #[arg(long)]
        csv: PathBuf,
        /// The frame of the test (on the central store: needed when the id is on several frames; on a frame's file: checked).
        #[arg(long)]
        frame: Option<String>,
    },
    /// Run every test of a campaign and compare MCS with P+I.
    Campaign(campaign::CampaignArgs),
    /// Draw cumulative ISE over time per specimen for a campaign's newest run.
    CampaignPlot(campaign::CampaignPlotArgs),
    /// Identify the machine with a specimen: swept sine under proportional load control, output-error fit of b0/(s^2+a1 s+a0).
    Identify(identify::IdentifyArgs),
    /// Design P+I gains from an identification (the thesis 6.11.1 targets placed in the discrete loop as run) and store them as a tuning.
    Tune(identify::TuneArgs),
    /// Run the front-end emulator: the esh model in real time behind the UDP link protocol.
    RigEmulator(emulator::EmulatorArgs),
    /// Draw a test's figures (PNG and SVG).
    Plot(plot::FigureArgs),
    /// Write a self-contained HTML report of a test.
    Report(plot::FigureArgs),
    /// Recompute the seals of recorded tests and say which are intact.
    Verify(verify::VerifyArgs),
    /// Record a correction of an ended test's result (a new row; the record is never edited).
    Correct(verify::CorrectArgs),
    /// Keep the verification records (ISO 7500-1, ISO 9513) of the frame's transducers.
    Calibration(calibration::CalibrationArgs),
    /// Copy the ended tests of this frame to the lab's central PostgreSQL store.
    Sync(sync::SyncArgs),
    /// Run a read-only SQL query on the database.
    Sql {
        /// The query (SELECT, WITH, EXPLAIN, read-only PRAGMA).
        query: String,
        /// Print CSV instead of a table.
        #[arg(long)]
        csv: bool,
        /// On the central store: the query sees only this frame's rows.
        #[arg(long)]
        frame: Option<String>,
    },
}

/// An error and its causes, each said once: a cause whose text the
/// message already contains (SQLite's message inside the store's) is left
/// out, so "no such table: x" is not repeated.
pub fn said_once(e: &anyhow::Error) -> String {
    let mut out = String::new();
    for cause in e.chain() {
        let s = cause.to_string();
        if s.is_empty() || out.contains(&s) {
            continue;
        }
        if !out.is_empty() {
            out.push_str(": ");
        }
        out.push_str(&s);
    }
    out
}

impl Command {
    /// Gives the global `--db` to the subcommands that keep it in their
    /// own arguments (`#[arg(skip)]` fields).
    fn take_db(&mut self, db: &Option<PathBuf>) {
        let slot = match self {
            Command::Run(a) => &mut a.db,
            Command::Identify(a) => &mut a.db,
            Command::Tune(a) => &mut a.db,
            Command::Campaign(a) => &mut a.db,
            Command::CampaignPlot(a) => &mut a.db,
            Command::Plot(a) | Command::Report(a) => &mut a.db,
            Command::Verify(a) => &mut a.db,
            Command::Correct(a) => &mut a.db,
            Command::Calibration(a) => a.db_slot(),
            Command::Results(a) => &mut a.db,
            Command::Sync(a) => &mut a.db,
            _ => return,
        };
        slot.clone_from(db);
    }
}

/// Parses `args` and runs the command; returns the exit code.
pub fn main_with_args<I, T>(args: I) -> i32
where
    I: IntoIterator<Item = T>,
    T: Into<std::ffi::OsString> + Clone,
{
    let code = dispatch(args);
    out::finish(code)
}

/// Parses `args` and runs the command; the exit code before stdout's own
/// write errors are accounted for ([`out::finish`]).
fn dispatch<I, T>(args: I) -> i32
where
    I: IntoIterator<Item = T>,
    T: Into<std::ffi::OsString> + Clone,
{
    let cli = match Cli::try_parse_from(args) {
        Ok(c) => c,
        Err(e) => {
            let code = if e.use_stderr() { EXIT_USAGE } else { EXIT_OK };
            let _ = e.print();
            return code;
        }
    };
    let global_db = cli.db;
    let db = || global_db.clone().unwrap_or_else(default_db);
    let mut command = cli.command;
    command.take_db(&global_db);
    let res = match command {
        Command::Run(a) => return run::run(a),
        Command::Identify(a) => return identify::identify(a),
        Command::Tune(a) => return identify::tune(a),
        Command::CampaignPlot(a) => campaign::campaign_plot(a),
        Command::Plot(a) => plot::plot(a),
        Command::Report(a) => plot::report(a),
        Command::Campaign(a) => match campaign::campaign(a) {
            Ok(true) => Ok(()),
            Ok(false) => Err(anyhow::anyhow!("some campaign tests could not run")),
            Err(e) => Err(e),
        },
        Command::Verify(a) => match verify::verify(a) {
            Ok(true) => Ok(()),
            Ok(false) => return EXIT_FAILURE,
            Err(e) => Err(e),
        },
        Command::Correct(a) => verify::correct(a),
        Command::Calibration(a) => calibration::calibration(a),
        Command::Analyze(a) => return analyze::analyze(a),
        Command::RigEmulator(a) => return emulator::rig_emulator(a),
        Command::Rainflow(a) => rainflow::rainflow_command(a),
        Command::Reduce(a) => return reduce::reduce(a),
        Command::Specimens { json } => query::specimens(json),
        Command::Frames { json } => frames::frames(json),
        Command::Procedures { json } => query::procedures(json),
        Command::Results(a) => query::results(a),
        Command::Sync(a) => match sync::sync(a) {
            Ok(true) => Ok(()),
            Ok(false) => return EXIT_FAILURE,
            Err(e) => Err(e),
        },
        Command::Show { id, frame, json } => query::show(id, &db(), frame.as_deref(), json),
        Command::Export { id, csv, frame } => query::export(id, &db(), frame.as_deref(), &csv),
        Command::Sql { query, csv, frame } => query::sql(&query, &db(), frame.as_deref(), csv),
    };
    match res {
        Ok(()) => EXIT_OK,
        Err(e) => {
            errln!("servotest: {}", said_once(&e));
            if e.downcast_ref::<servotest::error::DefinitionError>()
                .is_some()
                || e.downcast_ref::<servotest::output::OutputClash>().is_some()
                || e.downcast_ref::<UsageError>().is_some()
            {
                EXIT_USAGE
            } else {
                EXIT_FAILURE
            }
        }
    }
}
