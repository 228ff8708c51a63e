//! What every subcommand shares: the exit codes, where definitions and
//! the database are, the usage error, a report's error as the CLI maps
//! it, and the process's stop flag.

use std::path::PathBuf;

/// Exit code: the test completed (or the command succeeded).
pub const EXIT_OK: i32 = 0;
/// Exit code: any other failure.
pub const EXIT_FAILURE: i32 = 1;
/// Exit code: usage or definition error.
pub const EXIT_USAGE: i32 = 2;
/// Exit code: the test ended early (fractured, limit, interrupted, aborted) but its record was written.
pub const EXIT_EARLY: i32 = 3;
/// Exit code: the test ran to its end but its own checks fail (`suspect`).
pub const EXIT_SUSPECT: i32 = 4;

/// Where definitions are looked up: the current folder, then
/// `$SERVOTEST_HOME`, then the shipped ones (`servotest::locate`).
pub fn definitions() -> servotest::locate::Roots {
    servotest::locate::Roots::from_env()
}

/// The database when no `--db` is given (`servotest::locate::default_db`):
/// never the build tree.
pub fn default_db() -> PathBuf {
    servotest::locate::default_db()
}

/// A command-line value that is not one of those allowed (exit 2); the
/// message names the allowed values.
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct UsageError(pub String);

/// A report's error as the CLI maps it: a clash of `--out` with the
/// database stays an [`servotest::output::OutputClash`] (exit 2).
pub fn report_error(e: servotest::report::ReportError) -> anyhow::Error {
    match e {
        servotest::report::ReportError::Clash(c) => c.into(),
        e => e.into(),
    }
}

/// The stop flag of this process, raised by SIGINT, SIGTERM and SIGHUP
/// (`servotest::exec::install_signal_handlers`, installed on first use).
/// Without handlers (they could not be installed) a signal ends the process
/// as it would any program, and a warning says so.
pub fn stop_on_signals() -> &'static std::sync::atomic::AtomicBool {
    static STOP: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);
    static INSTALLED: std::sync::Once = std::sync::Once::new();
    INSTALLED.call_once(|| {
        if let Err(e) = servotest::exec::install_signal_handlers(&STOP) {
            errln!("servotest: warning: cannot catch SIGINT/SIGTERM/SIGHUP ({e}); a signal kills the process without a controlled unload");
        }
    });
    &STOP
}
