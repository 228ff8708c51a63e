//! `servotest run`: parses the arguments into a [`TestRequest`], runs it
//! through [`run_request`] and prints the record; `run --series FILE`
//! runs each measured specimen of a series file in turn
//! ([`servotest::exec::run_series`]), the technician able to stop between
//! specimens, and prints the series.

use std::io::{BufRead, IsTerminal};
use std::path::{Path, PathBuf};

use clap::Args;

use super::common::{
    EXIT_EARLY, EXIT_FAILURE, EXIT_OK, EXIT_SUSPECT, EXIT_USAGE, default_db, definitions,
};
use super::print::{
    print_events, print_human, print_series, series_json, test_json, test_json_with_events,
};
use servotest::analysis::series_statistics;
use servotest::control::ControllerKind;
use servotest::live::{DEFAULT_URL, LiveConfig, check_url};
use servotest::record::Status;
use servotest::report::series_tests;
use servotest::rig::RigChoice;
use servotest::session::{
    SeriesStop, SessionError, TestRequest, default_operator, run_request, run_series,
};
use servotest::store::{Store, TuningRef};

/// Arguments of `servotest run`.
#[derive(Debug, Args)]
pub struct RunArgs {
    /// Procedure name (in procedures/) or path to a .toml file.
    pub procedure: String,
    /// Specimen name (in specimens/) or path to a .toml file. Optional on
    /// the actuator rig (no specimen) and a udp front end.
    #[arg(long, conflicts_with = "series")]
    pub specimen: Option<String>,
    /// Run a series: a CSV file `id,specimen,diameter_mm` (or
    /// `width_mm,thickness_mm`, ...; optional final dimensions), one test
    /// per row with that specimen's measured dimensions; the file's name
    /// names the series.
    #[arg(long, value_name = "FILE")]
    pub series: Option<PathBuf>,
    /// Controller.
    #[arg(long, value_enum)]
    pub controller: ControllerKind,
    /// Rig: esh (the model behind the frame, default), nominal (the
    /// identified plant G_p), actuator (names the actuator-rig frame) or
    /// udp://HOST:PORT (a front end).
    #[arg(long, default_value = "esh")]
    pub rig: RigChoice,
    /// Seed of the sensor noise.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// The global `--db` (given before or after the subcommand).
    #[arg(skip)]
    pub db: Option<PathBuf>,
    /// Print one JSON object instead of a summary.
    #[arg(long)]
    pub json: bool,
    /// Override a procedure key by dotted path, e.g. mcs.alpha=0.1; an array's entries by number from 1, e.g. blocks.2.cycles=50 (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub sets: Vec<String>,
    /// Pace the loop to the wall clock.
    #[arg(long)]
    pub realtime: bool,
    /// Save a Rerun recording of the test to PATH (open it with `rerun PATH`).
    #[arg(long, value_name = "PATH")]
    pub rrd: Option<PathBuf>,
    /// P+I gains from a stored tuning: its id, or `latest` (the specimen's
    /// newest; see `servotest tune`). Needs --controller pi.
    #[arg(long, value_name = "ID|latest")]
    pub tuning: Option<TuningRef>,
    /// Stream the test to a running Rerun viewer (default rerun+http://127.0.0.1:9876/proxy).
    #[arg(long, value_name = "URL", num_args = 0..=1, default_missing_value = DEFAULT_URL, value_parser = check_url)]
    pub live: Option<String>,
    /// Who runs the test, recorded with it (default: SERVOTEST_OPERATOR, else the login name).
    #[arg(long)]
    pub operator: Option<String>,
    /// After the test, copy this frame's ended tests to the central store
    /// at URL (postgresql://...; default: SERVOTEST_SYNC_TO). If the server
    /// is unreachable the test is unaffected: one warning, and the next sync
    /// catches up.
    #[arg(long, value_name = "URL")]
    pub sync_to: Option<String>,
    /// The frame definition this test runs on: frames/NAME.toml or a path (default: SERVOTEST_FRAME, else esh-thesis); the record is labelled with its id.
    #[arg(long)]
    pub frame: Option<String>,
}

/// Runs `servotest run`; returns the exit code.
pub fn run(a: RunArgs) -> i32 {
    if a.tuning.is_some() && a.controller != ControllerKind::Pi {
        errln!("servotest: --tuning holds P+I gains: use it with --controller pi");
        return EXIT_USAGE;
    }
    if let Some(file) = a.series.clone() {
        return series(&a, &file);
    }
    let req = request(&a, a.specimen.clone().unwrap_or_default(), Vec::new(), None);
    match run_one(&a, &req) {
        Ok(run) => {
            if a.json {
                match serde_json::to_string_pretty(&test_json_with_events(&run.stored, &run.events))
                {
                    Ok(s) => outln!("{s}"),
                    Err(e) => {
                        errln!("servotest: {e}");
                        return EXIT_FAILURE;
                    }
                }
            } else {
                print_human(&run.stored);
                print_events(&run.events);
            }
            super::sync::after_run(&req.db, a.sync_to.as_deref(), a.frame.as_deref());
            exit_of(run.stored.status)
        }
        Err(code) => code,
    }
}

/// The exit code of a test that ended with `status`.
fn exit_of(status: Status) -> i32 {
    match status {
        // A fractured test is stored `fractured` only when its procedure
        // tests to fracture and the verdict passed it (`analysis::verdict`).
        Status::Completed | Status::Fractured => EXIT_OK,
        Status::Suspect => EXIT_SUSPECT,
        _ => EXIT_EARLY,
    }
}

/// The request of `a` for one specimen (`specimen_sets`: its measured
/// dimensions; `series`: its place in a series).
fn request(
    a: &RunArgs,
    specimen: String,
    specimen_sets: Vec<String>,
    series: Option<servotest::store::SeriesTag>,
) -> TestRequest {
    let db = a.db.clone().unwrap_or_else(default_db);
    // The progress bar only on a terminal and never under --json.
    let live = LiveConfig {
        rrd: a.rrd.clone(),
        url: a.live.clone(),
        progress: !a.json && std::io::stderr().is_terminal(),
    };
    TestRequest {
        procedure: a.procedure.clone(),
        specimen,
        controller: a.controller,
        rig: a.rig.clone(),
        seed: a.seed,
        sets: a.sets.clone(),
        specimen_sets,
        realtime: a.realtime,
        db,
        definitions: definitions(),
        live: (live != LiveConfig::default()).then_some(live),
        tuning: a.tuning,
        operator: a.operator.clone().unwrap_or_else(default_operator),
        frame: a.frame.clone(),
        series,
    }
}

/// Runs `req` and prints its warnings; the exit code on an error (said).
fn run_one(a: &RunArgs, req: &TestRequest) -> Result<servotest::session::TestRun, i32> {
    // Ctrl-C / SIGTERM end the test through the executive, which makes the
    // rig safe; the record is then finished as `interrupted`.
    let stop = super::common::stop_on_signals();
    match run_request(req, stop) {
        Ok(run) => {
            // Warnings go to stderr with or without --json: stdout stays JSON.
            for w in &run.warnings {
                errln!("servotest: warning: {w}");
            }
            if !a.json && run.interrupted_on_open > 0 {
                errln!(
                    "servotest: {} unfinished test(s) found in {} and marked interrupted",
                    run.interrupted_on_open,
                    req.db.display()
                );
            }
            Ok(run)
        }
        Err(e) => {
            errln!("servotest: {e}");
            Err(match e {
                SessionError::Definition(_) | SessionError::Output(_) => EXIT_USAGE,
                _ => EXIT_FAILURE,
            })
        }
    }
}

/// `run --series FILE`: every row of the series file `file`; returns the
/// exit code (that of the worst test, or early when the technician
/// stopped the series).
fn series(a: &RunArgs, file: &Path) -> i32 {
    let series = match servotest::specimen::read_series(file, &definitions().dirs("specimens")) {
        Ok(s) => s,
        Err(e) => {
            errln!("servotest: {e}");
            return EXIT_USAGE;
        }
    };
    // Asked between specimens only when a technician is at a terminal.
    let ask = std::io::stdin().is_terminal() && !a.json;
    let total = series.rows.len();
    let mut code = EXIT_OK;
    let mut tests = Vec::new();
    let base = request(a, String::new(), Vec::new(), None);
    let run = |k: usize, row: &servotest::specimen::SeriesRow, req: &TestRequest| {
        if !a.json {
            errln!(
                "servotest: series {} specimen {} ({} of {total}): {} {}",
                series.name,
                row.id,
                k + 1,
                row.specimen,
                row.sets.join(" ")
            );
        }
        let run = run_one(a, req)?;
        if a.json {
            let mut v = test_json(&run.stored);
            v["series"] = serde_json::json!(series.name);
            v["specimen_id"] = serde_json::json!(row.id);
            tests.push(v);
        } else {
            print_human(&run.stored);
        }
        code = code.max(exit_of(run.stored.status));
        Ok(run.stored.status)
    };
    let next = |row: &servotest::specimen::SeriesRow| !ask || next_or_stop(&row.id);
    let end = match run_series(&series, &base, run, next) {
        Ok(end) => end,
        Err(c) => return c,
    };
    if let Some((why, after)) = &end.stopped {
        let why = match why {
            SeriesStop::Interrupted => format!("after specimen {after} (the test was interrupted)"),
            SeriesStop::ByTechnician => format!("by the technician after specimen {after}"),
        };
        errln!("servotest: series {} stopped {why}", series.name);
        code = code.max(EXIT_EARLY);
    }
    if end.ran == 0 {
        return code;
    }
    let db = &base.db;
    super::sync::after_run(db, a.sync_to.as_deref(), a.frame.as_deref());
    let stored = Store::open_readonly(db).and_then(|s| series_tests(&s, &series.name));
    if a.json {
        let all = stored.unwrap_or_default();
        let results: Vec<_> = all.into_iter().map(|(_, t)| t.results).collect();
        let v = series_json(&series.name, &tests, &series_statistics(&results));
        match serde_json::to_string_pretty(&v) {
            Ok(s) => outln!("{s}"),
            Err(e) => {
                errln!("servotest: {e}");
                return EXIT_FAILURE;
            }
        }
        return code;
    }
    match stored {
        Ok(all) => {
            let results: Vec<_> = all.iter().map(|(_, t)| t.results.clone()).collect();
            print_series(&series.name, db, &all, &series_statistics(&results));
        }
        Err(e) => {
            errln!("servotest: {e}");
            return EXIT_FAILURE;
        }
    }
    code
}

/// Asks the technician at the terminal: Enter runs specimen `next`, `q` stops.
fn next_or_stop(next: &str) -> bool {
    errln!("servotest: mount specimen {next} and press Enter (q and Enter stops the series)");
    let mut line = String::new();
    match std::io::stdin().lock().read_line(&mut line) {
        Ok(0) | Err(_) => false,
        Ok(_) => !line.trim().eq_ignore_ascii_case("q"),
    }
}
