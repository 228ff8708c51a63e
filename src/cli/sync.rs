//! `servotest sync --to postgresql://... [--db LOCAL] [--frame NAME] [--json]`:
//! copies the frame's ended tests to the lab's central store, and the
//! `run --sync-to` hook that does the same after a test.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use clap::Args;

use super::common::default_db;
use servotest::store::{Store, SyncReport, redact_url, station_frame, sync_to_central};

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
    /// The frame definition (frames/NAME.toml or a path) whose id labels
    /// tests recorded before frames existed (default: SERVOTEST_FRAME, else
    /// esh-thesis). Tests carry their own frame.
    #[arg(long)]
    frame: Option<String>,
    /// Print the report as JSON: {"sent", "skipped", "failed", ...}.
    #[arg(long)]
    json: bool,
}

/// Syncs `db` to `url`, labelling tests recorded before frames with the
/// id of the definition `frame` names (default: the station's); the report,
/// or an error naming the server by its redacted URL.
pub fn sync_db(db: &Path, url: &str, frame: Option<&str>) -> Result<SyncReport> {
    let name = frame.map_or_else(station_frame, str::to_string);
    let (def, _) =
        servotest::frame::load(&name, servotest::locate::Roots::from_env().dirs("frames"))?;
    let store = Store::open(db).with_context(|| format!("opening {}", db.display()))?;
    Ok(sync_to_central(&store, url, &def.id)?)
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
            errln!("servotest: sync: {e}");
        }
    }
    Ok(report.failed == 0)
}

/// One sync of `db` to `url` after a test: its report, or the warning to
/// print (the server unreachable, or a test that failed). Never an error
/// of the test: it is recorded locally and the next sync catches up.
fn sync_after_test(db: &Path, url: &str, frame: Option<&str>) -> Result<SyncReport, String> {
    match sync_db(db, url, frame) {
        Ok(r) if r.failed == 0 => Ok(r),
        Ok(r) => Err(format!(
            "servotest: warning: sync to {}: {} of {} tests failed ({}); the next sync retries them",
            r.server,
            r.failed,
            r.local_ended,
            r.errors.first().map_or("", String::as_str)
        )),
        Err(e) => Err(format!(
            "servotest: warning: the test is recorded locally, but sync to {} failed: {e:#}; run `servotest sync` later",
            redact_url(url)
        )),
    }
}

/// The central store to sync to after each test: `--sync-to`, else
/// SERVOTEST_SYNC_TO, else none.
fn sync_url(url: Option<&str>) -> Option<String> {
    url.map(str::to_string).or_else(|| {
        std::env::var(SYNC_TO_ENV)
            .ok()
            .filter(|u| !u.trim().is_empty())
    })
}

/// After `run`: syncs `db` to `url` (from `--sync-to`, else
/// SERVOTEST_SYNC_TO). Never fails the run: a problem is one warning on
/// stderr, and the next sync catches up.
pub fn after_run(db: &Path, url: Option<&str>, frame: Option<&str>) {
    if let Some(url) = sync_url(url) {
        match sync_after_test(db, &url, frame) {
            Ok(r) => errln!(
                "servotest: synced to {}: {} sent, {} already there",
                r.server,
                r.sent,
                r.skipped
            ),
            Err(warning) => errln!("{warning}"),
        }
    }
}

/// `campaign --sync-to`: a thread that syncs the database each time a test
/// of the campaign ends (the workers only send it a note; several notes
/// waiting are one sync), and once more after the campaign is recorded.
/// The first failure is reported once and ends the syncing for this
/// campaign: the tests go on locally, and the next sync catches up.
pub struct CampaignSync {
    notes: Option<std::sync::mpsc::Sender<()>>,
    /// The tests it sent, or the warning that stopped it.
    worker: Option<std::thread::JoinHandle<Result<u64, String>>>,
    db: PathBuf,
    url: String,
    frame: Option<String>,
}

impl CampaignSync {
    /// Starts the thread, if a central store is named (`url`, else
    /// SERVOTEST_SYNC_TO).
    pub fn start(db: &Path, url: Option<&str>, frame: Option<&str>) -> Option<CampaignSync> {
        let url = sync_url(url)?;
        let (notes, rx) = std::sync::mpsc::channel::<()>();
        let (db_t, url_t, frame_t) = (db.to_path_buf(), url.clone(), frame.map(str::to_string));
        let worker = std::thread::spawn(move || {
            let mut sent = 0;
            while rx.recv().is_ok() {
                while rx.try_recv().is_ok() {}
                sent += sync_after_test(&db_t, &url_t, frame_t.as_deref())?.sent;
            }
            Ok(sent)
        });
        Some(CampaignSync {
            notes: Some(notes),
            worker: Some(worker),
            db: db.to_path_buf(),
            url,
            frame: frame.map(str::to_string),
        })
    }

    /// Tells the thread that a test has ended (never blocks).
    pub fn test_ended(&self) {
        if let Some(n) = &self.notes {
            let _ = n.send(());
        }
    }

    /// Waits for the thread, then (if nothing failed) syncs once more, for
    /// the campaign's own rows; prints one line on stderr.
    pub fn finish(mut self) {
        drop(self.notes.take());
        let sent = match self.worker.take().map(std::thread::JoinHandle::join) {
            Some(Ok(sent)) => sent,
            Some(Err(_)) => Err("servotest: warning: the campaign's sync thread failed; \
                                 run `servotest sync` later"
                .to_string()),
            None => Ok(0),
        };
        let last = sent.and_then(|sent| {
            sync_after_test(&self.db, &self.url, self.frame.as_deref()).map(|r| (sent + r.sent, r))
        });
        match last {
            Ok((sent, r)) => errln!(
                "servotest: synced to {}: {sent} sent as the tests ended, {} of this database's tests there",
                r.server,
                r.sent + r.skipped
            ),
            Err(warning) => errln!("{warning}"),
        }
    }
}
