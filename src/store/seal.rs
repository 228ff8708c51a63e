//! Seals: a SHA-256 chain over each ended test, and [`Store::verify`].
//!
//! When a test ends (or is found dead), its record is sealed: one SHA-256
//! per part (`definitions`: the [`TEST_SEALED_COLUMNS`] and the
//! calibrations in force; `samples`, `results`, `events`, `cycles` with
//! `decimation` and, from `servotest-seal-v2` on, `rainflow`; from
//! `servotest-seal-v3` on, `definitions` also covers the test's frame
//! label, its frame definition and its transducers' serials), and a seal
//! over them and the previous seal. `verify` recomputes each seal by its
//! own algorithm (v1 or v2), checks the chain and the protective triggers.
//! The byte layout an auditor needs to recompute a seal, and the
//! algorithms' history: see docs/reference/record-internals.md, "Seals".

use sha2::{Digest, Sha256};

use super::*;

/// The algorithm new seals are made with (module doc).
pub const SEAL_ALGORITHM: &str = Algorithm::V3.name();

/// A seal's algorithm (module doc): what its digests cover.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Algorithm {
    /// Without the rainflow histogram.
    V1,
    /// With the rainflow histogram in the `cycles` digest.
    V2,
    /// And the frame (label, definition, transducer serials, db/0012) in
    /// the `definitions` digest.
    V3,
}

impl Algorithm {
    const ALL: [Algorithm; 3] = [Algorithm::V1, Algorithm::V2, Algorithm::V3];

    const fn name(self) -> &'static str {
        match self {
            Algorithm::V1 => "servotest-seal-v1",
            Algorithm::V2 => "servotest-seal-v2",
            Algorithm::V3 => "servotest-seal-v3",
        }
    }

    fn parse(name: &str) -> Option<Algorithm> {
        Algorithm::ALL.into_iter().find(|a| a.name() == name)
    }
}

/// The columns of `tests` a seal covers (a later migration that adds a
/// column does not change old seals).
pub const TEST_SEALED_COLUMNS: &str = "id, created, host, software_version, git_revision, \
     specimen, procedure, controller, rig, seed, procedure_json, specimen_json, controller_json, \
     rig_json, status, reason, ticks, duration_s, finished, operator, procedure_text, \
     procedure_sha256, specimen_text, specimen_sha256, overrides_json, warnings_json";

/// The protective triggers (migrations 0007, 0008, 0009, 0011 and 0012),
/// checked by [`Store::verify`].
pub const TRIGGERS: [&str; 32] = [
    "tests_frozen_update",
    "tests_frozen_delete",
    "samples_frozen_update",
    "samples_frozen_delete",
    "results_frozen_insert",
    "results_frozen_update",
    "results_frozen_delete",
    "events_frozen_update",
    "events_frozen_delete",
    "cycles_frozen_update",
    "cycles_frozen_delete",
    "decimation_frozen_update",
    "decimation_frozen_delete",
    "test_calibrations_frozen_update",
    "test_calibrations_frozen_delete",
    "calibrations_append_only_update",
    "calibrations_append_only_delete",
    "seals_append_only_update",
    "seals_append_only_delete",
    "corrections_append_only_update",
    "corrections_append_only_delete",
    "test_identity_frozen_update",
    "test_identity_frozen_delete",
    "test_identity_frozen_insert",
    "rainflow_frozen_update",
    "rainflow_frozen_delete",
    "rainflow_frozen_insert",
    "frames_append_only_update",
    "frames_append_only_delete",
    "test_frame_frozen_update",
    "test_frame_frozen_delete",
    "test_frame_frozen_insert",
];

/// The parts of a record a seal covers, in seal order.
pub const PARTS: [&str; 5] = ["definitions", "samples", "results", "events", "cycles"];

/// The queries of each part under `alg` (parameter 1: the test id).
fn part_queries(alg: Algorithm) -> [Vec<String>; 5] {
    let mut cycles = vec![
        DigestedPart::Cycles.query(false),
        "SELECT first_tick, last_tick, factor, rows_kept, rows_skipped FROM decimation \
         WHERE test_id = ?1 ORDER BY first_tick"
            .into(),
    ];
    if alg != Algorithm::V1 {
        cycles.push(
            "SELECT range_kn, mean_kn, count FROM rainflow WHERE test_id = ?1 \
             ORDER BY range_kn, mean_kn"
                .into(),
        );
    }
    let serial = if alg == Algorithm::V3 { ", serial" } else { "" };
    let mut definitions = vec![
        format!("SELECT {TEST_SEALED_COLUMNS} FROM tests WHERE id = ?1"),
        format!(
            "SELECT channel, calibration_id, class, verified, due, certificate, state{serial} \
             FROM test_calibrations WHERE test_id = ?1 ORDER BY channel"
        ),
    ];
    if alg == Algorithm::V3 {
        // One row: the label, then the definition's hash and text (NULL
        // when not recorded).
        definitions.push(
            "SELECT i.frame, f.sha256, f.text FROM test_identity i \
             LEFT JOIN test_frame tf ON tf.test_id = i.test_id \
             LEFT JOIN frames f ON f.sha256 = tf.frame_sha256 WHERE i.test_id = ?1"
                .into(),
        );
    }
    [
        definitions,
        vec![DigestedPart::Samples.query(false)],
        vec!["SELECT name, value, unit FROM results WHERE test_id = ?1 ORDER BY rowid".into()],
        vec![
            "SELECT seq, tick, t_s, kind, detail FROM events WHERE test_id = ?1 ORDER BY seq"
                .into(),
        ],
        cycles,
    ]
}

fn hash_value(h: &mut Sha256, v: ValueRef<'_>) {
    match v {
        ValueRef::Null => h.update([0u8]),
        ValueRef::Integer(i) => {
            h.update([1u8]);
            h.update(i.to_le_bytes());
        }
        ValueRef::Real(r) => {
            h.update([2u8]);
            h.update(r.to_bits().to_le_bytes());
        }
        ValueRef::Text(t) => {
            h.update([3u8]);
            h.update((t.len() as u64).to_le_bytes());
            h.update(t);
        }
        ValueRef::Blob(b) => {
            h.update([4u8]);
            h.update((b.len() as u64).to_le_bytes());
            h.update(b);
        }
    }
}

/// A part of the record whose rows a writer thread reads back while the
/// test runs ([`PartDigest`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DigestedPart {
    /// `samples`, by tick (the recorder's writer).
    Samples,
    /// `cycles`, by cycle (the live cycle writer).
    Cycles,
}

impl DigestedPart {
    /// The part's table, its sealed columns in the digest's order, and its key.
    fn layout(self) -> (&'static str, String, &'static str) {
        match self {
            DigestedPart::Samples => ("samples", CSV_HEADER.join(", "), "tick"),
            DigestedPart::Cycles => (
                "cycles",
                "cycle, t_end_s, peak_kn, valley_kn, demand_peak_kn, demand_valley_kn, \
                 peak_error_kn, valley_error_kn, ise_v2s, stiffness_n_per_mm"
                    .into(),
                "cycle",
            ),
        }
    }

    /// The part's query (the module doc's): all rows of test ?1, or with
    /// `after` only those with key in (?2, ?3]; one column list for both,
    /// so a digest read back in pieces is the digest read at once.
    fn query(self, after: bool) -> String {
        let (table, columns, key) = self.layout();
        let range = if after {
            format!(" AND {key} > ?2 AND {key} <= ?3")
        } else {
            String::new()
        };
        format!("SELECT {columns} FROM {table} WHERE test_id = ?1{range} ORDER BY {key}")
    }
}

/// Hashes the rows of `stmt` run with `params` into `h`, in the layout of
/// the module doc.
fn hash_rows(
    h: &mut Sha256,
    stmt: &mut rusqlite::CachedStatement<'_>,
    params: impl rusqlite::Params,
) -> rusqlite::Result<()> {
    let n = stmt.column_count();
    let mut rows = stmt.query(params)?;
    while let Some(row) = rows.next()? {
        for i in 0..n {
            hash_value(h, row.get_ref(i)?);
        }
        h.update([0xffu8]);
    }
    Ok(())
}

/// A part's digest read so far: the hash state after the rows with key
/// (tick or cycle) up to `through`, as read back from the database. The
/// writer threads keep one (the recorder for `samples`,
/// [`super::CycleWriter`] for `cycles`), so sealing reads back only the rows
/// after it (docs/reference/record-internals.md, "Seals").
#[derive(Debug, Clone)]
pub struct PartDigest {
    h: Sha256,
    /// The largest key hashed; -1 before any (ticks start at 0).
    through: i64,
}

impl Default for PartDigest {
    fn default() -> Self {
        PartDigest {
            h: Sha256::new(),
            through: -1,
        }
    }
}

impl PartDigest {
    /// The largest key hashed so far, if any.
    pub fn through(&self) -> Option<u64> {
        u64::try_from(self.through).ok()
    }
}

/// Digests read back while the test ran, for [`Store::seal_test_with`].
#[derive(Debug, Clone, Copy, Default)]
pub struct SealPrefixes<'a> {
    /// `samples` through some tick.
    pub samples: Option<&'a PartDigest>,
    /// `cycles` through some cycle.
    pub cycles: Option<&'a PartDigest>,
}

impl Store {
    /// Reads back the stored rows of `part` of test `id` with key after
    /// `d.through` up to `to` and adds them to `d` (a writer thread, after
    /// each batch it stored; keys only grow).
    pub(super) fn extend_digest(
        &self,
        part: DigestedPart,
        id: i64,
        d: &mut PartDigest,
        to: u64,
    ) -> Result<()> {
        let from = d.through;
        let to_i = to_i64(to, "key")?;
        let mut stmt = self
            .conn
            .prepare_cached(&part.query(true))
            .ctx(self, "seal: read back")?;
        hash_rows(&mut d.h, &mut stmt, rusqlite::params![id, from, to_i])
            .ctx(self, "seal: hash")?;
        d.through = to_i;
        Ok(())
    }
}

/// The five digests of test `id`, read in one read transaction; the
/// `samples` and `cycles` parts continue the digests in `prefixes` (rows
/// read back already) when given.
fn digests(
    conn: &Connection,
    alg: Algorithm,
    id: i64,
    prefixes: SealPrefixes<'_>,
) -> rusqlite::Result<[[u8; 32]; 5]> {
    let mut out = [[0u8; 32]; 5];
    for (part, (slot, queries)) in out.iter_mut().zip(part_queries(alg)).enumerate() {
        let mut h = Sha256::new();
        for (q, sql) in queries.iter().enumerate() {
            // A prefix continues its part's first query (the hash state
            // is the one after that query's rows up to `through`).
            let prefix = match (PARTS[part], q) {
                ("samples", 0) => prefixes.samples.map(|d| (DigestedPart::Samples, d)),
                ("cycles", 0) => prefixes.cycles.map(|d| (DigestedPart::Cycles, d)),
                _ => None,
            };
            if let Some((p, d)) = prefix {
                h = d.h.clone();
                let from = d.through;
                let mut stmt = conn.prepare_cached(&p.query(true))?;
                hash_rows(&mut h, &mut stmt, rusqlite::params![id, from, i64::MAX])?;
                continue;
            }
            let mut stmt = conn.prepare_cached(sql)?;
            hash_rows(&mut h, &mut stmt, [id])?;
        }
        *slot = h.finalize().into();
    }
    Ok(out)
}

fn hex(bytes: &[u8]) -> String {
    let mut s = String::with_capacity(2 * bytes.len());
    for b in bytes {
        let _ = write!(s, "{b:02x}");
    }
    s
}

fn seal_hex(alg: Algorithm, id: i64, d: &[[u8; 32]; 5], prev: &str) -> String {
    let mut h = Sha256::new();
    h.update(alg.name().as_bytes());
    h.update(id.to_le_bytes());
    for x in d {
        h.update(x);
    }
    h.update(prev.as_bytes());
    hex(&h.finalize())
}

/// SHA-256 of `text`, as lower-case hex (the definition-text hashes).
pub fn sha256_hex(text: &str) -> String {
    hex(&Sha256::digest(text.as_bytes()))
}

/// A correction's hash: SHA-256 over its fields and the previous hash.
pub(super) fn correction_hash(fields: &[&str], prev: &str) -> String {
    let mut h = Sha256::new();
    for f in fields {
        h.update((f.len() as u64).to_le_bytes());
        h.update(f.as_bytes());
    }
    h.update(prev.as_bytes());
    hex(&h.finalize())
}

/// What [`Store::verify`] found for one test.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct Verdict {
    /// Test id.
    pub id: i64,
    /// `intact`, `altered`, `not sealed`, `running`.
    pub state: String,
    /// The parts that differ from the seal (`samples`, `results`,
    /// `definitions`, `events`, `cycles`, `seal`, `corrections`).
    pub altered: Vec<String>,
    /// One line for a person.
    pub detail: String,
}

/// What [`Store::verify`] found for the whole database.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct VerifyReport {
    /// One verdict per test asked for.
    pub tests: Vec<Verdict>,
    /// Protective triggers missing from the schema.
    pub missing_triggers: Vec<String>,
    /// Breaks in the chain of seals (a seal removed or edited).
    pub chain_breaks: Vec<String>,
}

impl VerifyReport {
    /// True when every test asked for is intact (or still running), the
    /// chain is whole and every trigger is in place.
    pub fn ok(&self) -> bool {
        self.missing_triggers.is_empty()
            && self.chain_breaks.is_empty()
            && self
                .tests
                .iter()
                .all(|v| v.state == "intact" || v.state == "running")
    }
}

struct SealRow {
    seq: i64,
    test_id: i64,
    algorithm: String,
    digests: [String; 5],
    prev: String,
    seal: String,
}

impl Store {
    /// Seals ended test `id` if it is not sealed yet; returns whether it
    /// sealed it. The digests are computed in a read transaction (the
    /// rows of an ended test are frozen by the triggers), the seal is
    /// written in a short immediate transaction that reads the chain's end.
    pub fn seal_test(&self, id: i64) -> Result<bool> {
        self.seal_test_with(id, SealPrefixes::default())
    }

    /// [`Store::seal_test`], the `samples` and `cycles` parts continuing
    /// `prefixes` (the rows the writers read back while the test ran).
    pub fn seal_test_with(&self, id: i64, prefixes: SealPrefixes<'_>) -> Result<bool> {
        let status: Option<String> = self
            .conn
            .query_row("SELECT status FROM tests WHERE id = ?1", [id], |r| r.get(0))
            .optional()
            .ctx(self, "seal: read status")?;
        match status.as_deref() {
            None => return Err(StoreError::NoSuchTest(id)),
            Some("running") => return Ok(false),
            _ => {}
        }
        let d = {
            let tx = self.conn.unchecked_transaction().ctx(self, "seal: begin")?;
            let d = digests(&tx, Algorithm::V3, id, prefixes).ctx(self, "seal: hash the record")?;
            tx.finish().ctx(self, "seal: end read")?;
            d
        };
        let tx = rusqlite::Transaction::new_unchecked(&self.conn, TransactionBehavior::Immediate)
            .ctx(self, "seal: begin write")?;
        let sealed: bool = tx
            .query_row("SELECT count(*) FROM seals WHERE test_id = ?1", [id], |r| {
                r.get::<_, i64>(0).map(|n| n > 0)
            })
            .ctx(self, "seal: check")?;
        if sealed {
            return Ok(false);
        }
        let prev: String = tx
            .query_row(
                "SELECT seal FROM seals ORDER BY seq DESC LIMIT 1",
                [],
                |r| r.get(0),
            )
            .optional()
            .ctx(self, "seal: chain")?
            .unwrap_or_default();
        let seal = seal_hex(Algorithm::V3, id, &d, &prev);
        tx.execute(
            "INSERT INTO seals (test_id, created, algorithm, definitions_sha256, samples_sha256, \
             results_sha256, events_sha256, cycles_sha256, prev_seal, seal) \
             VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10)",
            rusqlite::params![
                id,
                utc_iso8601(SystemTime::now()),
                SEAL_ALGORITHM,
                hex(&d[0]),
                hex(&d[1]),
                hex(&d[2]),
                hex(&d[3]),
                hex(&d[4]),
                prev,
                seal
            ],
        )
        .ctx(self, "seal: write")?;
        tx.commit().ctx(self, "seal: commit")?;
        Ok(true)
    }

    /// Ended tests without a seal (sealed by a writable open).
    pub(super) fn unsealed_ended(&self) -> Result<Vec<i64>> {
        self.rows_of(
            "find unsealed tests",
            "SELECT id FROM tests WHERE status <> ?1 AND id NOT IN (SELECT test_id FROM seals) ORDER BY id",
            "running",
            |r| r.get(0),
        )
    }

    fn seal_rows(&self) -> Result<Vec<SealRow>> {
        self.rows_of(
            "read seals",
            "SELECT seq, test_id, definitions_sha256, samples_sha256, results_sha256, \
             events_sha256, cycles_sha256, prev_seal, seal, algorithm FROM seals WHERE ?1 ORDER BY seq",
            1,
            |r| {
                Ok(SealRow {
                    seq: r.get(0)?,
                    test_id: r.get(1)?,
                    digests: [r.get(2)?, r.get(3)?, r.get(4)?, r.get(5)?, r.get(6)?],
                    prev: r.get(7)?,
                    seal: r.get(8)?,
                    algorithm: r.get(9)?,
                })
            },
        )
    }

    /// Recomputes the seals of `ids` (every test when `None`) and checks the
    /// chain of seals and the protective triggers.
    pub fn verify(&self, ids: Option<&[i64]>) -> Result<VerifyReport> {
        let present: Vec<String> = self.rows_of(
            "read triggers",
            "SELECT name FROM sqlite_master WHERE type = ?1",
            "trigger",
            |r| r.get(0),
        )?;
        let missing_triggers: Vec<String> = TRIGGERS
            .iter()
            .filter(|t| !present.iter().any(|p| p == *t))
            .map(|t| t.to_string())
            .collect();
        let seals = self.seal_rows()?;
        let mut chain_breaks = Vec::new();
        let mut prev = String::new();
        for s in &seals {
            if s.prev != prev {
                chain_breaks.push(format!(
                    "seal {} (test {}) does not follow the seal before it: a seal was removed or changed",
                    s.seq, s.test_id
                ));
            }
            prev = s.seal.clone();
        }
        let all: Vec<(i64, Status)> = self.rows_of(
            "verify: list tests",
            "SELECT id, status FROM tests WHERE ?1 ORDER BY id",
            1,
            |r| Ok((r.get(0)?, r.get(1)?)),
        )?;
        let wanted: Vec<(i64, Status)> = match ids {
            None => all,
            Some(ids) => {
                let mut v = Vec::new();
                for id in ids {
                    match all.iter().find(|(t, _)| t == id) {
                        Some(x) => v.push(*x),
                        None => return Err(StoreError::NoSuchTest(*id)),
                    }
                }
                v
            }
        };
        let mut tests = Vec::new();
        for (id, status) in wanted {
            let seal = seals.iter().find(|s| s.test_id == id);
            tests.push(self.verdict(id, status, seal)?);
        }
        Ok(VerifyReport {
            tests,
            missing_triggers,
            chain_breaks,
        })
    }

    fn verdict(&self, id: i64, status: Status, seal: Option<&SealRow>) -> Result<Verdict> {
        let mk = |state: &str, altered: Vec<String>, detail: String| Verdict {
            id,
            state: state.into(),
            altered,
            detail,
        };
        let Some(seal) = seal else {
            return Ok(if status == Status::Running {
                mk(
                    "running",
                    vec![],
                    "still running: sealed when it ends".into(),
                )
            } else {
                mk(
                    "not sealed",
                    vec![],
                    format!("{} but not sealed", status.as_str()),
                )
            });
        };
        let Some(alg) = Algorithm::parse(&seal.algorithm) else {
            let known: Vec<&str> = Algorithm::ALL.iter().map(|a| a.name()).collect();
            return Ok(mk(
                "altered",
                vec!["seal".into()],
                format!(
                    "seal altered: its algorithm `{}` is none of {}",
                    seal.algorithm,
                    known.join(", ")
                ),
            ));
        };
        let d = digests(&self.conn, alg, id, SealPrefixes::default())
            .ctx(self, "verify: hash the record")?;
        let mut altered: Vec<String> = PARTS
            .iter()
            .zip(d.iter().zip(&seal.digests))
            .filter(|(_, (now, stored))| hex(*now) != **stored)
            .map(|(part, _)| part.to_string())
            .collect();
        let stored: [[u8; 32]; 5] = std::array::from_fn(|i| unhex(&seal.digests[i]));
        if seal_hex(alg, id, &stored, &seal.prev) != seal.seal {
            altered.push("seal".into());
        }
        if let Some(bad) = self.correction_break(id, &seal.seal)? {
            altered.push(bad);
        }
        Ok(if altered.is_empty() {
            mk(
                "intact",
                vec![],
                format!("{}, seal {}", status.as_str(), &seal.seal[..16]),
            )
        } else {
            let detail = altered
                .iter()
                .map(|p| format!("{p} altered"))
                .collect::<Vec<_>>()
                .join(", ");
            mk("altered", altered, detail)
        })
    }

    /// `Some("corrections")` if the chain of test `id`'s corrections, which
    /// starts at its seal, does not hold.
    fn correction_break(&self, id: i64, seal: &str) -> Result<Option<String>> {
        let rows: Vec<[String; 8]> = self.rows_of(
            "verify: corrections",
            "SELECT created, operator, target, old_value, new_value, reason, prev_hash, hash \
             FROM corrections WHERE test_id = ?1 ORDER BY id",
            id,
            |r| {
                Ok([
                    r.get(0)?,
                    r.get(1)?,
                    r.get(2)?,
                    r.get(3)?,
                    r.get(4)?,
                    r.get(5)?,
                    r.get(6)?,
                    r.get(7)?,
                ])
            },
        )?;
        let mut prev = seal.to_string();
        for r in &rows {
            let fields: Vec<&str> = r[..6].iter().map(String::as_str).collect();
            if r[6] != prev || correction_hash(&fields, &prev) != r[7] {
                return Ok(Some("corrections".into()));
            }
            prev = r[7].clone();
        }
        Ok(None)
    }
}

fn unhex(s: &str) -> [u8; 32] {
    let mut out = [0u8; 32];
    for (i, b) in out.iter_mut().enumerate() {
        *b = s
            .get(2 * i..2 * i + 2)
            .and_then(|x| u8::from_str_radix(x, 16).ok())
            .unwrap_or(0);
    }
    out
}
