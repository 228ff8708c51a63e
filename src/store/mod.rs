//! The SQLite test record: schema, migrations, reading and writing tests.
//!
//! This module owns the database file: the numbered migrations of `db/`
//! (`schema`), opening in WAL mode with `synchronous=NORMAL` and refusing
//! foreign or newer files (`open`), the liveness of `running` tests by an
//! OS lock (`liveness`), seals (`seal`), corrections (`provenance`),
//! calibrations (`calibration`), the [`TestHeader`]s, [`TestOutcome`]s and
//! [`Sample`]s with CSV export (`samples`, `tables`), read-only user SQL
//! ([`Store::query_readonly`]), the background writers ([`Recorder`],
//! `events`, `cycles`), and the copy to the lab's PostgreSQL store
//! (`central`). Seeds are stored as two's-complement i64 and NaN as NULL;
//! [`Store`] converts both back. Why WAL + NORMAL, and each file: see
//! docs/reference/record-internals.md, "The database file".

mod calibration;
mod central;
mod cycles;
mod error;
mod events;
mod identification;
mod liveness;
mod open;
mod provenance;
mod query;
mod recorder;
mod samples;
mod schema;
mod seal;
mod series;
mod tables;
mod warm_start;

pub use calibration::{
    CHANNELS, Calibration, InForce, NewCalibration, REQUIRED_CHANNELS, in_force, parse_date, today,
    unmet as calibration_unmet, warnings as calibration_warnings,
};
pub use central::{
    CENTRAL_SCHEMA_VERSION, Central, CentralError, SyncReport, is_central_url, redact_url,
    sync as sync_to_central,
};
pub use cycles::{CYCLE_BATCH, CYCLE_BUFFERS, CycleWriter, CyclesWritten};
pub use error::{Result, StoreError};
pub use events::{EVENT_QUEUE, EventWriter};
pub use identification::{IdentificationRow, TuningRef, TuningRow};
pub use liveness::{RunLock, lock_dir, writer_alive};
pub use open::read_only_reason;
pub use provenance::{Correction, FRAME_VAR, Provenance, SampleSpan, default_frame, station_frame};
pub use query::QueryTable;
pub use recorder::{CHUNK_ROWS, FLUSH_INTERVAL, QUEUE_CHUNKS, Recorder, RecorderStats};
pub use samples::INSERT_BATCH_ROWS;
pub use schema::SCHEMA_VERSION;
use schema::*;
pub use seal::{DigestedPart, PartDigest, SealPrefixes};
pub use seal::{PARTS, SEAL_ALGORITHM, TRIGGERS, Verdict, VerifyReport, sha256_hex};
pub use series::{SeriesMember, SeriesTag};
pub use warm_start::FinalGains;

use std::cell::RefCell;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::{Duration, SystemTime};

use rusqlite::types::{FromSql, FromSqlError, FromSqlResult, ValueRef};
use rusqlite::{Batch, Connection, OpenFlags, OptionalExtension, Row, TransactionBehavior};
use serde::Serialize;

use crate::record::{
    CycleRow, Event, RainflowBin, ResultValue, Sample, Status, TestHeader, TestOutcome,
};

/// Page size of new database files, bytes (SQLite's default is 4096): 16
/// KiB pages split the append-only `samples` B-tree less often (9 % less
/// CPU than 4 KiB; 64 KiB was worse). Existing files keep theirs. See
/// docs/reference/record-internals.md, "The database file".
pub const PAGE_SIZE: i64 = 16_384;

/// How long a connection waits for another connection's write lock, unless
/// `SERVOTEST_BUSY_TIMEOUT_MS` says otherwise ([`busy_timeout`]). Writers
/// hold the lock for one recorder chunk (tens of milliseconds) or one
/// short end-of-test transaction, so 10 s is generous on a busy machine.
pub const DEFAULT_BUSY_TIMEOUT: Duration = Duration::from_secs(10);

/// The wait for another connection's write lock: `SERVOTEST_BUSY_TIMEOUT_MS`
/// (milliseconds) when set to a number, else [`DEFAULT_BUSY_TIMEOUT`].
pub fn busy_timeout() -> Duration {
    std::env::var("SERVOTEST_BUSY_TIMEOUT_MS")
        .ok()
        .and_then(|v| v.trim().parse::<u64>().ok())
        .map_or(DEFAULT_BUSY_TIMEOUT, Duration::from_millis)
}

/// `PRAGMA application_id` of a servotest database (`'SRVT'`).
pub const APPLICATION_ID: i64 = 0x5352_5654;

/// The reason stored for tests found `running` whose writer is gone.
pub const INTERRUPTED_REASON: &str =
    "the process recording it ended before the test did (found by its released lock)";

/// The reason shown (not stored) for such a test on a database this
/// process cannot write.
pub const JUDGED_DEAD_REASON: &str = "the process recording it ended before the test did (found by its released lock; the database is read-only here, so this is not stored)";

/// Header row of [`Store::export_csv`]; also the order of the sample columns.
pub const CSV_HEADER: [&str; 12] = [
    "tick",
    "t_s",
    "demand_v",
    "model_v",
    "load_v",
    "load_kn",
    "stroke_mm",
    "strain",
    "command_v",
    "gain_k1",
    "gain_k2",
    "gain_kr",
];

/// Header row of [`Store::export_csv`] for a test on the `actuator` rig:
/// [`CSV_HEADER`] with `load_v` named `position_v`, because that rig has no
/// load cell and its LVDT position is the channel its loop closes on
/// (`rig::ActuatorRig`). Its `load_kn` column is the executive's fixed
/// 5 kN/V times the position and has no physical meaning.
pub const ACTUATOR_CSV_HEADER: [&str; 12] = [
    "tick",
    "t_s",
    "demand_v",
    "model_v",
    "position_v",
    "load_kn",
    "stroke_mm",
    "strain",
    "command_v",
    "gain_k1",
    "gain_k2",
    "gain_kr",
];

/// Selects tests in [`Store::list_tests`]; `None` fields match everything.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct TestFilter {
    /// Exact specimen name.
    pub specimen: Option<String>,
    /// Exact procedure name.
    pub procedure: Option<String>,
    /// Exact controller kind (`mcs`, `pi`).
    pub controller: Option<String>,
    /// Status string ([`Status::as_str`]); an unknown one is an error.
    pub status: Option<String>,
}

/// One line of [`Store::list_tests`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TestSummary {
    /// Test id.
    pub id: i64,
    /// Creation time, UTC ISO-8601.
    pub created: String,
    /// Specimen name.
    pub specimen: String,
    /// Procedure name.
    pub procedure: String,
    /// Controller kind.
    pub controller: String,
    /// Rig kind.
    pub rig: String,
    /// Random seed.
    pub seed: u64,
    /// Status.
    pub status: Status,
    /// Reason (empty while running).
    pub reason: String,
    /// Ticks executed (0 while running).
    pub ticks: u64,
    /// Who ran it.
    pub operator: String,
    /// The frame it ran on ('' for tests recorded before frames).
    pub frame: String,
    /// Its globally unique id (UUID, lower-case hyphenated).
    pub uuid: String,
}

/// A test as stored: every column of `tests` plus its results.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct StoredTest {
    /// Test id.
    pub id: i64,
    /// Creation time, UTC ISO-8601.
    pub created: String,
    /// Host name given to [`Store::create_test`].
    pub host: String,
    /// Software version given to [`Store::create_test`].
    pub software_version: String,
    /// Git revision given to [`Store::create_test`].
    pub git_revision: String,
    /// Specimen name.
    pub specimen: String,
    /// Procedure name.
    pub procedure: String,
    /// Controller kind.
    pub controller: String,
    /// Rig kind.
    pub rig: String,
    /// Random seed.
    pub seed: u64,
    /// Procedure snapshot.
    pub procedure_json: serde_json::Value,
    /// Specimen snapshot.
    pub specimen_json: serde_json::Value,
    /// Controller snapshot.
    pub controller_json: serde_json::Value,
    /// Rig snapshot.
    pub rig_json: serde_json::Value,
    /// Status.
    pub status: Status,
    /// Reason (empty while running).
    pub reason: String,
    /// Ticks executed. For an interrupted test: last recorded tick + 1.
    pub ticks: u64,
    /// Test duration in seconds. For an interrupted test: last recorded `t_s`.
    pub duration_s: f64,
    /// When the test finished, UTC ISO-8601; `None` while running and for
    /// interrupted tests (nobody saw them end).
    pub finished: Option<String>,
    /// Named results, in the order they were given to [`Store::finish_test`].
    pub results: Vec<ResultValue>,
    /// What the recorder decimated, in tick order; empty: every sample
    /// offered was stored.
    pub decimation: Vec<DecimationRange>,
    /// Who ran it (`--operator`, `SERVOTEST_OPERATOR` or the login name).
    pub operator: String,
    /// The procedure file's exact text and its SHA-256.
    pub procedure_text: String,
    /// SHA-256 of `procedure_text`, hex.
    pub procedure_sha256: String,
    /// The specimen file's exact text.
    pub specimen_text: String,
    /// SHA-256 of `specimen_text`, hex.
    pub specimen_sha256: String,
    /// The `--set` overrides, in order.
    pub overrides: Vec<String>,
    /// What the run warned about (calibration overdue or missing, ...).
    pub warnings: Vec<String>,
    /// The samples actually kept, and the ticks and time they cover.
    pub samples: SampleSpan,
    /// The calibrations in force when it ran.
    pub calibrations: Vec<InForce>,
    /// Its seal (hex), once sealed.
    pub seal: Option<String>,
    /// Corrections recorded after it ended, oldest first.
    pub corrections: Vec<Correction>,
    /// The frame it ran on ('' for tests recorded before frames).
    pub frame: String,
    /// The frame definition it ran on (db/0012); `None`: not recorded (a
    /// test recorded before tests recorded their frame definition).
    pub frame_definition: Option<FrameDefinition>,
    /// Its globally unique id (UUID, lower-case hyphenated).
    pub uuid: String,
}

/// A frame definition as recorded with a test: its `id`, the SHA-256 of
/// its exact text, and the text (a row of `frames`, db/0012).
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct FrameDefinition {
    /// The definition's `id` (the lab store's frame id).
    pub id: String,
    /// SHA-256 of `text`, lower-case hex.
    pub sha256: String,
    /// The file's exact text.
    pub text: String,
}

impl StoredTest {
    /// The channels of the frame it ran on, from the definition it
    /// recorded; the thesis's frame for a test recorded before tests
    /// recorded theirs ([`crate::frame::Scales::of_record`]).
    pub fn scales(&self) -> crate::frame::Scales {
        crate::frame::Scales::of_record(self.frame_definition.as_ref().map(|d| d.text.as_str()))
    }
}

/// One tick range that the [`Recorder`] decimated (a row of `decimation`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct DecimationRange {
    /// First tick offered to the recorder in the range.
    pub first_tick: u64,
    /// Last tick offered in the range.
    pub last_tick: u64,
    /// Every `factor`-th sample offered was kept (counted from the start
    /// of each recorder chunk in the range).
    pub factor: u64,
    /// Rows of the range that are in `samples`.
    pub rows_kept: u64,
    /// Samples offered in the range that were not stored.
    pub rows_skipped: u64,
}

/// A connection to one servotest database.
#[derive(Debug)]
pub struct Store {
    conn: Connection,
    path: PathBuf,
    interrupted: usize,
    /// The run locks of the tests this store created and has not finished.
    locks: RefCell<Vec<RunLock>>,
    /// Tests stored `running` whose writer is gone, found by a reader that
    /// could not mark them (a read-only database): read as interrupted.
    judged_dead: Vec<i64>,
}

/// Attaches the database path and an operation name to SQLite errors.
trait Ctx<T> {
    fn ctx(self, store: &Store, op: &'static str) -> Result<T>;
}

impl<T> Ctx<T> for rusqlite::Result<T> {
    fn ctx(self, store: &Store, op: &'static str) -> Result<T> {
        self.map_err(|source| StoreError::classify(&store.path, op, source))
    }
}

impl Store {
    /// Runs the cached query `sql` with one parameter and maps every row
    /// with `f`; SQL errors carry the path and `op`.
    fn rows_of<T, P: rusqlite::ToSql>(
        &self,
        op: &'static str,
        sql: &str,
        param: P,
        f: impl FnMut(&rusqlite::Row<'_>) -> rusqlite::Result<T>,
    ) -> Result<Vec<T>> {
        let mut stmt = self.conn.prepare_cached(sql).ctx(self, op)?;
        let rows = stmt.query_map([param], f).ctx(self, op)?;
        rows.collect::<rusqlite::Result<Vec<_>>>().ctx(self, op)
    }

    /// Runs `f` in one write transaction; SQL errors carry the path and `op`.
    fn write<T>(
        &mut self,
        op: &'static str,
        f: impl FnOnce(&rusqlite::Transaction<'_>, &dyn Fn(rusqlite::Error) -> StoreError) -> Result<T>,
    ) -> Result<T> {
        let path = self.path.clone();
        let sql_err = move |source| StoreError::classify(&path, op, source);
        // Immediate: take the write lock (waiting up to the busy timeout)
        // before reading, so a concurrent commit cannot make SQLite refuse
        // the upgrade from read to write (SQLITE_BUSY_SNAPSHOT).
        let tx = self
            .conn
            .transaction_with_behavior(TransactionBehavior::Immediate)
            .map_err(&sql_err)?;
        let out = f(&tx, &sql_err)?;
        tx.commit().map_err(&sql_err)?;
        Ok(out)
    }
}

const SUMMARY_COLUMNS: &str = "id, created, specimen, procedure, controller, rig, seed, status, \
     reason, ticks, operator, coalesce(uuid, ''), coalesce(frame, '')";

const TEST_COLUMNS: &str = "id, created, host, software_version, git_revision, specimen, \
     procedure, controller, rig, seed, procedure_json, specimen_json, controller_json, \
     rig_json, status, reason, ticks, duration_s, finished, operator, procedure_text, \
     procedure_sha256, specimen_text, specimen_sha256, overrides_json, warnings_json";

impl Store {
    /// The tests matching `filter`, oldest first.
    pub fn list_tests(&self, filter: &TestFilter) -> Result<Vec<TestSummary>> {
        if let Some(s) = &filter.status
            && Status::parse(s).is_none()
        {
            return Err(StoreError::UnknownStatus(s.clone()));
        }
        let mut sql = format!(
            "SELECT {SUMMARY_COLUMNS} FROM tests LEFT JOIN test_identity ON test_id = id WHERE 1"
        );
        let mut args: Vec<&str> = Vec::new();
        for (column, value) in [
            ("specimen", &filter.specimen),
            ("procedure", &filter.procedure),
            ("controller", &filter.controller),
        ] {
            if let Some(v) = value {
                args.push(v);
                let _ = write!(sql, " AND {column} = ?{}", args.len());
            }
        }
        sql.push_str(" ORDER BY id");
        let mut stmt = self.conn.prepare(&sql).ctx(self, "list tests")?;
        let mut rows = stmt
            .query(rusqlite::params_from_iter(args))
            .ctx(self, "list tests")?;
        let mut out = Vec::new();
        while let Some(row) = rows.next().ctx(self, "list tests")? {
            out.push(summary_from_row(row).ctx(self, "list tests")?);
        }
        drop(rows);
        for t in &mut out {
            if self.judged_dead.contains(&t.id) {
                let span = self.sample_span(t.id)?;
                t.status = Status::Interrupted;
                t.reason = JUDGED_DEAD_REASON.into();
                t.ticks = span.last_tick.map_or(0, |k| k + 1);
            }
        }
        // A status filter applies to the status as read.
        if let Some(s) = &filter.status {
            out.retain(|t| t.status.as_str() == s);
        }
        Ok(out)
    }

    /// Test `id` with all its columns and results, or `None` if there is none.
    pub fn get_test(&self, id: i64) -> Result<Option<StoredTest>> {
        let sql = format!("SELECT {TEST_COLUMNS} FROM tests WHERE id = ?1");
        let raw = self
            .conn
            .query_row(&sql, [id], RawTest::from_row)
            .optional()
            .ctx(self, "get test")?;
        let Some(raw) = raw else { return Ok(None) };
        let mut stmt = self
            .conn
            .prepare_cached(
                "SELECT name, value, unit FROM results WHERE test_id = ?1 ORDER BY rowid",
            )
            .ctx(self, "get results")?;
        let results = stmt
            .query_map([id], |r| {
                Ok(ResultValue {
                    name: r.get(0)?,
                    value: real(r, 1)?,
                    unit: r.get(2)?,
                })
            })
            .and_then(|rows| rows.collect::<rusqlite::Result<Vec<_>>>())
            .ctx(self, "get results")?;
        let decimation = self.decimation(id)?;
        let mut t = raw.into_stored(results, decimation)?;
        t.samples = self.sample_span(id)?;
        t.calibrations = self.test_calibrations(id)?;
        t.seal = self.seal_of(id)?;
        t.corrections = self.corrections(id)?;
        (t.uuid, t.frame) = self.identity(id)?;
        t.frame_definition = self.frame_definition(id)?;
        if self.judged_dead.contains(&id) {
            t.status = Status::Interrupted;
            t.reason = JUDGED_DEAD_REASON.into();
            t.ticks = t.samples.last_tick.map_or(0, |k| k + 1);
            t.duration_s = t.samples.t_last_s.unwrap_or(0.0);
        }
        Ok(Some(t))
    }

    /// The uuid and frame of test `id` (empty strings if it has none).
    pub fn identity(&self, id: i64) -> Result<(String, String)> {
        let row = self
            .conn
            .query_row(
                "SELECT uuid, frame FROM test_identity WHERE test_id = ?1",
                [id],
                |r| Ok((r.get(0)?, r.get(1)?)),
            )
            .optional()
            .ctx(self, "get test identity")?;
        Ok(row.unwrap_or_default())
    }

    /// The frame definition test `id` ran on, if recorded (db/0012).
    pub fn frame_definition(&self, id: i64) -> Result<Option<FrameDefinition>> {
        self.conn
            .query_row(
                "SELECT f.frame, f.sha256, f.text FROM test_frame tf \
                 JOIN frames f ON f.sha256 = tf.frame_sha256 WHERE tf.test_id = ?1",
                [id],
                |r| {
                    Ok(FrameDefinition {
                        id: r.get(0)?,
                        sha256: r.get(1)?,
                        text: r.get(2)?,
                    })
                },
            )
            .optional()
            .ctx(self, "get frame definition")
    }

    fn require_test(&self, id: i64) -> Result<()> {
        let found = self
            .conn
            .query_row("SELECT 1 FROM tests WHERE id = ?1", [id], |_| Ok(()))
            .optional()
            .ctx(self, "find test")?;
        found.ok_or(StoreError::NoSuchTest(id))
    }
}

/// `tests` row as read, before JSON and status parsing.
struct RawTest {
    id: i64,
    created: String,
    host: String,
    software_version: String,
    git_revision: String,
    specimen: String,
    procedure: String,
    controller: String,
    rig: String,
    seed: i64,
    json: [String; 4],
    status: Status,
    reason: String,
    ticks: u64,
    duration_s: f64,
    finished: Option<String>,
    operator: String,
    /// procedure_text, procedure_sha256, specimen_text, specimen_sha256,
    /// overrides_json, warnings_json.
    provenance: [String; 6],
}

impl RawTest {
    fn from_row(r: &Row<'_>) -> rusqlite::Result<RawTest> {
        Ok(RawTest {
            id: r.get(0)?,
            created: r.get(1)?,
            host: r.get(2)?,
            software_version: r.get(3)?,
            git_revision: r.get(4)?,
            specimen: r.get(5)?,
            procedure: r.get(6)?,
            controller: r.get(7)?,
            rig: r.get(8)?,
            seed: r.get(9)?,
            json: [r.get(10)?, r.get(11)?, r.get(12)?, r.get(13)?],
            status: r.get(14)?,
            reason: r.get(15)?,
            ticks: r.get(16)?,
            duration_s: real(r, 17)?,
            finished: r.get(18)?,
            operator: r.get(19)?,
            provenance: [
                r.get(20)?,
                r.get(21)?,
                r.get(22)?,
                r.get(23)?,
                r.get(24)?,
                r.get(25)?,
            ],
        })
    }

    fn into_stored(
        self,
        results: Vec<ResultValue>,
        decimation: Vec<DecimationRange>,
    ) -> Result<StoredTest> {
        let id = self.id;
        let [procedure, specimen, controller, rig] = self.json;
        let parse = |column: &'static str, text: String| {
            serde_json::from_str(&text).map_err(|source| StoreError::Json { id, column, source })
        };
        let [
            procedure_text,
            procedure_sha256,
            specimen_text,
            specimen_sha256,
            overrides,
            warnings,
        ] = self.provenance;
        let list = |column: &'static str, text: String| -> Result<Vec<String>> {
            serde_json::from_str(&text).map_err(|source| StoreError::Json { id, column, source })
        };
        Ok(StoredTest {
            id,
            created: self.created,
            host: self.host,
            software_version: self.software_version,
            git_revision: self.git_revision,
            specimen: self.specimen,
            procedure: self.procedure,
            controller: self.controller,
            rig: self.rig,
            seed: self.seed as u64,
            procedure_json: parse("procedure_json", procedure)?,
            specimen_json: parse("specimen_json", specimen)?,
            controller_json: parse("controller_json", controller)?,
            rig_json: parse("rig_json", rig)?,
            status: self.status,
            reason: self.reason,
            ticks: self.ticks,
            duration_s: self.duration_s,
            finished: self.finished,
            results,
            decimation,
            operator: self.operator,
            procedure_text,
            procedure_sha256,
            specimen_text,
            specimen_sha256,
            overrides: list("overrides_json", overrides)?,
            warnings: list("warnings_json", warnings)?,
            samples: SampleSpan::default(),
            calibrations: Vec::new(),
            seal: None,
            corrections: Vec::new(),
            frame: String::new(),
            frame_definition: None,
            uuid: String::new(),
        })
    }
}

impl FromSql for crate::record::EventKind {
    fn column_result(value: ValueRef<'_>) -> FromSqlResult<Self> {
        let s = value.as_str()?;
        crate::record::EventKind::parse(s)
            .ok_or_else(|| FromSqlError::Other(format!("unknown event kind {s:?}").into()))
    }
}

impl FromSql for Status {
    fn column_result(value: ValueRef<'_>) -> FromSqlResult<Status> {
        let text = value.as_str()?;
        Status::parse(text)
            .ok_or_else(|| FromSqlError::Other(Box::new(StoreError::BadStatus(text.to_string()))))
    }
}

fn summary_from_row(r: &Row<'_>) -> rusqlite::Result<TestSummary> {
    Ok(TestSummary {
        id: r.get(0)?,
        created: r.get(1)?,
        specimen: r.get(2)?,
        procedure: r.get(3)?,
        controller: r.get(4)?,
        rig: r.get(5)?,
        seed: r.get::<_, i64>(6)? as u64,
        status: r.get(7)?,
        reason: r.get(8)?,
        ticks: r.get(9)?,
        operator: r.get(10)?,
        uuid: r.get(11)?,
        frame: r.get(12)?,
    })
}

/// A REAL column; NULL (how SQLite stores NaN) reads as NaN.
fn real(r: &Row<'_>, i: usize) -> rusqlite::Result<f64> {
    Ok(r.get::<_, Option<f64>>(i)?.unwrap_or(f64::NAN))
}

fn to_i64(value: u64, what: &'static str) -> Result<i64> {
    i64::try_from(value).map_err(|_| StoreError::OutOfRange { what, value })
}

/// `t` as UTC ISO-8601 with whole seconds, e.g. `2026-12-13T02:40:00Z`.
fn utc_iso8601(t: SystemTime) -> String {
    chrono::DateTime::<chrono::Utc>::from(t)
        .format("%Y-%m-%dT%H:%M:%SZ")
        .to_string()
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::UNIX_EPOCH;

    #[test]
    fn iso8601_known_instants() {
        let at = |s| utc_iso8601(UNIX_EPOCH + Duration::from_secs(s));
        assert_eq!(at(0), "1970-01-01T00:00:00Z");
        assert_eq!(at(951_868_799), "2000-02-29T23:59:59Z");
        assert_eq!(at(1_797_129_600), "2026-12-13T02:40:00Z");
    }
}
