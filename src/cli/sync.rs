//! `servotest sync --to postgresql://... [--db LOCAL] [--frame NAME] [--json]`:
//! copies the frame's ended tests to the lab's central store, and the
//! `run --sync-to` hook that does the same after a test.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use clap::Args;

use super::default_db;
use servotest::store::{Store, SyncReport, default_frame, redact_url, sync_to_central};

/// The environment variable naming the default central store.
pub const SYNC_TO_ENV: &str = "SERVOTEST_SYNC_TO";

/// Arguments of `servotest sync`.
#[derive(Debug, Args)]
pub struct SyncArgs {
    /// The central store, postgresql://user[:password]@host[:port]/database
    /// (default: SERVOTEST_SYNC_TO). The password may instead come from
    /// PGPASSWORD or ~/.pgpass.
    #[arg(long, value_name = "URL")]
    to: Option<String>,
    /// The global `--db` (given before or after the subcommand).
    #[arg(skip)]
    pub db: Option<PathBuf>,
    /// The frame of tests recorded before frames existed (default:
    /// SERVOTEST_FRAME, else the host name). Tests carry their own frame.
    #[arg(long)]
    frame: Option<String>,
    /// Print the report as JSON: {"sent", "skipped", "failed", ...}.
    #[arg(long)]
    json: bool,
}

/// Syncs `db` to `url`; the report, or an error naming the server by its
/// redacted URL.
pub fn sync_db(db: &Path, url: &str, frame: Option<&str>) -> Result<SyncReport> {
    let store = Store::open(db).with_context(|| format!("opening {}", db.display()))?;
    let frame = frame.map_or_else(default_frame, str::to_string);
    Ok(sync_to_central(&store, url, &frame)?)
}

/// Runs `servotest sync`; `Ok(false)` when some test failed.
pub fn sync(a: SyncArgs) -> Result<bool> {
    let url =
        a.to.or_else(|| std::env::var(SYNC_TO_ENV).ok())
            .context("no central store: give --to postgresql://... or set SERVOTEST_SYNC_TO")?;
    let db = a.db.unwrap_or_else(default_db);
    let report = sync_db(&db, &url, a.frame.as_deref())?;
    if a.json {
        outln!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        outln!(
            "sync to {}: {} sent ({} samples), {} already there, {} failed; {} still running",
            report.server,
            report.sent,
            report.samples_sent,
            report.skipped,
            report.failed,
            report.local_running
        );
        for e in &report.errors {
            eprintln!("servotest: sync: {e}");
        }
    }
    Ok(report.failed == 0)
}

/// After `run`: syncs `db` to `url` (from `--sync-to`, else
/// SERVOTEST_SYNC_TO). Never fails the run: a problem is one warning on
/// stderr, and the next sync catches up.
pub fn after_run(db: &Path, url: Option<&str>, frame: Option<&str>) {
    let from_env = std::env::var(SYNC_TO_ENV).ok();
    let Some(url) = url.or(from_env.as_deref()) else {
        return;
    };
    match sync_db(db, url, frame) {
        Ok(r) if r.failed == 0 => eprintln!(
            "servotest: synced to {}: {} sent, {} already there",
            r.server, r.sent, r.skipped
        ),
        Ok(r) => eprintln!(
            "servotest: warning: sync to {}: {} of {} tests failed ({}); the next sync retries them",
            r.server,
            r.failed,
            r.local_ended,
            r.errors.first().map_or("", String::as_str)
        ),
        Err(e) => eprintln!(
            "servotest: warning: the test is recorded locally, but sync to {} failed: {e:#}; run `servotest sync` later",
            redact_url(url)
        ),
    }
}
