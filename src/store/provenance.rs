//! A test's life in the `tests` table: created with its provenance and
//! the calibrations in force (and its run lock), finished once and
//! sealed, and corrected only by new rows ([`Store::add_correction`]).

use super::calibration::store_in_force;
use super::*;

/// Who, where and with what exact definitions a test ran.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Provenance {
    /// Host name.
    pub host: String,
    /// servotest version.
    pub software_version: String,
    /// Git revision of the build.
    pub git_revision: String,
    /// Who ran it.
    pub operator: String,
    /// The procedure file's exact text.
    pub procedure_text: String,
    /// The specimen file's exact text.
    pub specimen_text: String,
    /// The `--set` overrides, in order.
    pub overrides: Vec<String>,
    /// Warnings the run gave before it started.
    pub warnings: Vec<String>,
    /// The calibrations in force.
    pub calibrations: Vec<InForce>,
    /// The frame it runs on: its definition's `id` (the lab store's frame
    /// id); empty: [`default_frame`].
    pub frame: String,
    /// The frame definition's exact text (its file, as read); empty: not
    /// recorded (stored once per distinct text in `frames`, db/0012).
    pub frame_text: String,
    /// Its series, when it runs from a series file (db/0010).
    pub series: Option<super::SeriesTag>,
}

/// The environment variable naming the station's frame definition (a
/// name in the frames folders, or a path), used when `--frame` is not given.
pub const FRAME_VAR: &str = "SERVOTEST_FRAME";

/// The frame definition a command uses when none is named: `SERVOTEST_FRAME`
/// if set (and not blank), else [`crate::frame::DEFAULT_FRAME`]. A name, not
/// a label: the label recorded is the definition's `id`.
pub fn station_frame() -> String {
    std::env::var(FRAME_VAR)
        .ok()
        .map(|v| v.trim().to_string())
        .filter(|v| !v.is_empty())
        .unwrap_or_else(|| crate::frame::DEFAULT_FRAME.into())
}

/// The frame label recorded when a [`Provenance`] gives none (a record made
/// through the library, not by a session): [`crate::frame::DEFAULT_FRAME`],
/// the frame every test ran on before frames were files. A session always
/// gives the id of the definition it ran on.
pub fn default_frame() -> String {
    crate::frame::DEFAULT_FRAME.into()
}

/// The samples a test actually kept and what they cover.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct SampleSpan {
    /// Rows in `samples`.
    pub kept: u64,
    /// First and last tick kept (`None` without samples).
    pub first_tick: Option<u64>,
    /// Last tick kept.
    pub last_tick: Option<u64>,
    /// Time of the first sample kept, s.
    pub t_first_s: Option<f64>,
    /// Time of the last sample kept, s.
    pub t_last_s: Option<f64>,
}

/// A correction of an ended test's result: a new row citing what it
/// corrects, chained to the test's seal (its `prev_hash`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Correction {
    /// Row id.
    pub id: i64,
    /// When, UTC ISO-8601.
    pub created: String,
    /// Who.
    pub operator: String,
    /// What it corrects, e.g. `result rp02_mpa`.
    pub target: String,
    /// The value as stored.
    pub old_value: String,
    /// The corrected value.
    pub new_value: String,
    /// Why.
    pub reason: String,
    /// Its hash (SHA-256 over the fields and the previous hash).
    pub hash: String,
}

impl Store {
    /// Inserts a new test with status `running` and returns its id (no
    /// operator, texts or calibrations: [`Store::create_test_with`]).
    pub fn create_test(
        &self,
        header: &TestHeader,
        host: &str,
        software_version: &str,
        git_revision: &str,
    ) -> Result<i64> {
        self.create_test_with(
            header,
            &Provenance {
                host: host.into(),
                software_version: software_version.into(),
                git_revision: git_revision.into(),
                ..Provenance::default()
            },
        )
    }

    /// Inserts a new test with status `running`, its provenance and the
    /// calibrations in force, and takes its run lock (held by this store
    /// until [`Store::finish_test`] or drop), all in one transaction, so no
    /// reader sees the test before its lock is held.
    pub fn create_test_with(&self, header: &TestHeader, p: &Provenance) -> Result<i64> {
        let json = |v: &serde_json::Value| v.to_string();
        let list = |v: &[String]| serde_json::Value::from(v.to_vec()).to_string();
        let tx = rusqlite::Transaction::new_unchecked(&self.conn, TransactionBehavior::Immediate)
            .ctx(self, "create test")?;
        tx.execute(
            "INSERT INTO tests (created, host, software_version, git_revision, specimen, \
             procedure, controller, rig, seed, procedure_json, specimen_json, \
             controller_json, rig_json, status, reason, ticks, duration_s, finished, operator, \
             procedure_text, procedure_sha256, specimen_text, specimen_sha256, overrides_json, \
             warnings_json) \
             VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11, ?12, ?13, 'running', '', 0, 0, \
             NULL, ?14, ?15, ?16, ?17, ?18, ?19, ?20)",
            rusqlite::params![
                utc_iso8601(SystemTime::now()),
                p.host,
                p.software_version,
                p.git_revision,
                header.specimen,
                header.procedure,
                header.controller,
                header.rig,
                header.seed as i64, // two's complement, see module doc
                json(&header.procedure_json),
                json(&header.specimen_json),
                json(&header.controller_json),
                json(&header.rig_json),
                p.operator,
                p.procedure_text,
                sha256_hex(&p.procedure_text),
                p.specimen_text,
                sha256_hex(&p.specimen_text),
                list(&p.overrides),
                list(&p.warnings),
            ],
        )
        .ctx(self, "create test")?;
        let id = tx.last_insert_rowid();
        let frame = if p.frame.trim().is_empty() {
            default_frame()
        } else {
            p.frame.trim().to_string()
        };
        tx.execute(
            "INSERT INTO test_identity (test_id, uuid, frame) VALUES (?1, ?2, ?3)",
            rusqlite::params![id, uuid::Uuid::new_v4().to_string(), frame],
        )
        .ctx(self, "create test identity")?;
        if !p.frame_text.is_empty() {
            let sha = sha256_hex(&p.frame_text);
            tx.execute(
                "INSERT OR IGNORE INTO frames (sha256, frame, text) VALUES (?1, ?2, ?3)",
                rusqlite::params![sha, frame, p.frame_text],
            )
            .ctx(self, "store frame definition")?;
            tx.execute(
                "INSERT INTO test_frame (test_id, frame_sha256) VALUES (?1, ?2)",
                rusqlite::params![id, sha],
            )
            .ctx(self, "store frame definition")?;
        }
        store_in_force(&tx, id, &p.calibrations).ctx(self, "store calibrations in force")?;
        if let Some(tag) = &p.series {
            super::series::insert_tag(&tx, id, tag).ctx(self, "store series")?;
        }
        let lock = RunLock::acquire(&self.path, id, &p.host)?;
        tx.commit().ctx(self, "create test")?;
        self.locks.borrow_mut().push(lock);
        Ok(id)
    }

    /// Records how test `id` ended: its results, then status, reason,
    /// ticks, duration and the finish time, in one transaction; then seals
    /// it ([`Store::seal_test`]) and releases its run lock. A test that has
    /// already ended is refused ([`StoreError::Sealed`]): corrections are
    /// new rows ([`Store::add_correction`]).
    pub fn finish_test(&self, id: i64, outcome: &TestOutcome) -> Result<()> {
        self.finish_test_with(id, outcome, super::SealPrefixes::default())
    }

    /// [`Store::finish_test`], sealing with the rows the writer threads
    /// read back already ([`Store::seal_test_with`]).
    pub fn finish_test_with(
        &self,
        id: i64,
        outcome: &TestOutcome,
        prefixes: super::SealPrefixes<'_>,
    ) -> Result<()> {
        let ticks = to_i64(outcome.ticks, "ticks")?;
        let tx = rusqlite::Transaction::new_unchecked(&self.conn, TransactionBehavior::Immediate)
            .ctx(self, "begin")?;
        let status: Option<String> = tx
            .query_row("SELECT status FROM tests WHERE id = ?1", [id], |r| r.get(0))
            .optional()
            .ctx(self, "finish test")?;
        match status.as_deref() {
            None => return Err(StoreError::NoSuchTest(id)),
            Some("running") => {}
            Some(s) => {
                return Err(StoreError::Sealed {
                    id,
                    status: s.to_string(),
                });
            }
        }
        tx.execute("DELETE FROM results WHERE test_id = ?1", [id])
            .ctx(self, "replace results")?;
        {
            let mut insert = tx
                .prepare_cached(
                    "INSERT INTO results (test_id, name, value, unit) VALUES (?1, ?2, ?3, ?4)",
                )
                .ctx(self, "insert results")?;
            for (i, r) in outcome.results.iter().enumerate() {
                if outcome.results[..i].iter().any(|p| p.name == r.name) {
                    return Err(StoreError::DuplicateResult {
                        id,
                        name: r.name.clone(),
                    });
                }
                insert
                    .execute(rusqlite::params![id, r.name, r.value, r.unit])
                    .ctx(self, "insert results")?;
            }
        }
        tx.execute(
            "UPDATE tests SET status = ?2, reason = ?3, ticks = ?4, duration_s = ?5, \
             finished = ?6 WHERE id = ?1",
            rusqlite::params![
                id,
                outcome.status.as_str(),
                outcome.reason,
                ticks,
                outcome.duration_s,
                utc_iso8601(SystemTime::now()),
            ],
        )
        .ctx(self, "finish test")?;
        tx.commit().ctx(self, "commit finished test")?;
        let sealed = self.seal_test_with(id, prefixes);
        self.release(id);
        sealed.map(drop)
    }

    /// Releases the run lock of test `id` if this store holds it.
    pub fn release(&self, id: i64) {
        self.locks.borrow_mut().retain(|l| l.id() != id);
    }

    /// Records a correction of result `name` of ended test `id` to `value`
    /// (the stored row is not changed), chained to the test's seal or its
    /// previous correction. Returns the correction's id.
    pub fn add_correction(
        &mut self,
        id: i64,
        name: &str,
        value: f64,
        reason: &str,
        operator: &str,
    ) -> Result<i64> {
        if reason.trim().is_empty() {
            return Err(StoreError::BadCorrection(
                "--reason: a correction must say why".into(),
            ));
        }
        if !value.is_finite() {
            return Err(StoreError::BadCorrection(format!(
                "--value: {value} is not a finite number"
            )));
        }
        let t = self.get_test(id)?.ok_or(StoreError::NoSuchTest(id))?;
        let Some(seal) = t.seal.clone() else {
            return Err(StoreError::BadCorrection(format!(
                "test {id} is {} and not sealed: only an ended, sealed test can be corrected",
                t.status.as_str()
            )));
        };
        let Some(old) = t.results.iter().find(|r| r.name == name) else {
            let names: Vec<&str> = t.results.iter().map(|r| r.name.as_str()).collect();
            return Err(StoreError::BadCorrection(format!(
                "--result: test {id} has no result {name:?} (it has {})",
                names.join(", ")
            )));
        };
        let created = utc_iso8601(SystemTime::now());
        let target = format!("result {name}");
        let old_value = format!("{} {}", old.value, old.unit);
        let new_value = format!("{value} {}", old.unit);
        self.write("add correction", |tx, sql_err| {
            let prev: String = tx
                .query_row(
                    "SELECT hash FROM corrections WHERE test_id = ?1 ORDER BY id DESC LIMIT 1",
                    [id],
                    |r| r.get(0),
                )
                .optional()
                .map_err(sql_err)?
                .unwrap_or(seal);
            let fields = [
                created.as_str(),
                operator,
                target.as_str(),
                old_value.as_str(),
                new_value.as_str(),
                reason,
            ];
            let hash = seal::correction_hash(&fields, &prev);
            tx.execute(
                "INSERT INTO corrections (test_id, created, operator, target, old_value, \
                 new_value, reason, prev_hash, hash) VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9)",
                rusqlite::params![
                    id, created, operator, target, old_value, new_value, reason, prev, hash
                ],
            )
            .map_err(sql_err)?;
            Ok(tx.last_insert_rowid())
        })
    }

    /// The corrections of test `id`, oldest first.
    pub fn corrections(&self, id: i64) -> Result<Vec<Correction>> {
        self.rows_of(
            "read corrections",
            "SELECT id, created, operator, target, old_value, new_value, reason, hash \
             FROM corrections WHERE test_id = ?1 ORDER BY id",
            id,
            |r| {
                Ok(Correction {
                    id: r.get(0)?,
                    created: r.get(1)?,
                    operator: r.get(2)?,
                    target: r.get(3)?,
                    old_value: r.get(4)?,
                    new_value: r.get(5)?,
                    reason: r.get(6)?,
                    hash: r.get(7)?,
                })
            },
        )
    }

    /// The samples test `id` kept: count, first and last tick and time.
    pub fn sample_span(&self, id: i64) -> Result<SampleSpan> {
        let (kept, first, last): (u64, Option<u64>, Option<u64>) = self
            .conn
            .query_row(
                "SELECT count(*), min(tick), max(tick) FROM samples WHERE test_id = ?1",
                [id],
                |r| Ok((r.get(0)?, r.get(1)?, r.get(2)?)),
            )
            .ctx(self, "count samples")?;
        let t_at = |tick: Option<u64>| -> Result<Option<f64>> {
            let Some(tick) = tick else { return Ok(None) };
            self.conn
                .query_row(
                    "SELECT t_s FROM samples WHERE test_id = ?1 AND tick = ?2",
                    rusqlite::params![id, to_i64(tick, "tick")?],
                    |r| r.get::<_, Option<f64>>(0),
                )
                .ctx(self, "read sample time")
        };
        Ok(SampleSpan {
            kept,
            first_tick: first,
            last_tick: last,
            t_first_s: t_at(first)?,
            t_last_s: t_at(last)?,
        })
    }

    /// The seal of test `id`, if sealed.
    pub fn seal_of(&self, id: i64) -> Result<Option<String>> {
        self.conn
            .query_row("SELECT seal FROM seals WHERE test_id = ?1", [id], |r| {
                r.get(0)
            })
            .optional()
            .ctx(self, "read seal")
    }
}
