//! `servotest run`: parses the arguments into a [`TestRequest`], runs it
//! through [`run_request`] and prints the record.

use std::io::IsTerminal;
use std::path::PathBuf;

use clap::Args;

use super::{EXIT_EARLY, EXIT_FAILURE, EXIT_OK, EXIT_SUSPECT, EXIT_USAGE, default_db, definitions};
use servotest::control::ControllerKind;
use servotest::exec::{SessionError, TestRequest, default_operator, run_request};
use servotest::live::{DEFAULT_URL, LiveConfig, check_url};
use servotest::record::Status;
use servotest::rig::RigChoice;
use servotest::store::TuningRef;

/// Arguments of `servotest run`.
#[derive(Debug, Args)]
pub struct RunArgs {
    /// Procedure name (in procedures/) or path to a .toml file.
    pub procedure: String,
    /// Specimen name (in specimens/) or path to a .toml file. Optional on
    /// the actuator rig (no specimen) and a udp front end.
    #[arg(long)]
    pub specimen: Option<String>,
    /// Controller.
    #[arg(long, value_enum)]
    pub controller: ControllerKind,
    /// Rig: esh (the physical model), nominal (the identified plant),
    /// actuator (the ch. 5 positioning rig) or udp://HOST:PORT.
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
    /// Override a procedure key by dotted path, e.g. mcs.alpha=0.1 (repeatable).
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
    /// The frame this test runs on (default: SERVOTEST_FRAME, else the host name).
    #[arg(long)]
    pub frame: Option<String>,
}

/// Runs `servotest run`; returns the exit code.
pub fn run(a: RunArgs) -> i32 {
    if a.tuning.is_some() && a.controller != ControllerKind::Pi {
        errln!("servotest: --tuning holds P+I gains: use it with --controller pi");
        return EXIT_USAGE;
    }
    let db = a.db.clone().unwrap_or_else(default_db);
    // The progress bar only on a terminal and never under --json.
    let live = LiveConfig {
        rrd: a.rrd.clone(),
        url: a.live.clone(),
        progress: !a.json && std::io::stderr().is_terminal(),
    };
    let req = TestRequest {
        procedure: a.procedure,
        specimen: a.specimen.unwrap_or_default(),
        controller: a.controller,
        rig: a.rig,
        seed: a.seed,
        sets: a.sets,
        specimen_sets: Vec::new(),
        realtime: a.realtime,
        db: db.clone(),
        definitions: definitions(),
        live: (live != LiveConfig::default()).then_some(live),
        tuning: a.tuning,
        operator: a.operator.unwrap_or_else(default_operator),
        frame: a.frame.clone(),
    };
    // Ctrl-C / SIGTERM end the test through the executive, which makes the
    // rig safe; the record is then finished as `interrupted`.
    let stop = super::stop_on_signals();
    match run_request(&req, stop) {
        Ok(run) => {
            // Warnings go to stderr with or without --json: stdout stays JSON.
            for w in &run.warnings {
                errln!("servotest: warning: {w}");
            }
            if !a.json && run.interrupted_on_open > 0 {
                errln!(
                    "servotest: {} unfinished test(s) found in {} and marked interrupted",
                    run.interrupted_on_open,
                    db.display()
                );
            }
            if a.json {
                match serde_json::to_string_pretty(&super::query::test_json_with_events(
                    &run.stored,
                    &run.events,
                )) {
                    Ok(s) => outln!("{s}"),
                    Err(e) => {
                        errln!("servotest: {e}");
                        return EXIT_FAILURE;
                    }
                }
            } else {
                super::query::print_human(&run.stored);
                super::query::print_events(&run.events);
            }
            super::sync::after_run(&db, a.sync_to.as_deref(), a.frame.as_deref());
            match run.stored.status {
                Status::Completed => EXIT_OK,
                Status::Suspect => EXIT_SUSPECT,
                _ => EXIT_EARLY,
            }
        }
        Err(e) => {
            errln!("servotest: {e}");
            match e {
                SessionError::Definition(_) | SessionError::Output(_) => EXIT_USAGE,
                _ => EXIT_FAILURE,
            }
        }
    }
}
