//! `sync`: copies the ended tests of a frame's SQLite record to the central
//! store, one PostgreSQL transaction per test, keyed by its UUID
//! (`test_identity`, migration 0008): tests already there are skipped, a
//! killed sync is rolled back by the server, so a test arrives whole or not
//! at all. Every table goes by binary `COPY` ([`copy_in`]); the frame's
//! calibrations first, in a transaction of their own. Why it never loses or
//! duplicates: see docs/reference/record-internals.md, "The central store".

use postgres::types::ToSql;
use postgres::{Client, Transaction};
use rusqlite::types::ValueRef;
use serde::Serialize;

use super::CentralError;
use super::chunks::{COPY_HEADER, FLUSH_BYTES, copy_samples, field};
use super::connect::{connect, migrate, redact_url};
use crate::store::{Store, StoreError, TEST_COLUMNS};

/// How a test went in one [`sync`].
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct SyncReport {
    /// The server, its password redacted.
    pub server: String,
    /// Tests written to the central store by this sync.
    pub sent: u64,
    /// Tests already there.
    pub skipped: u64,
    /// Tests that could not be written (see `errors`); the next sync retries them.
    pub failed: u64,
    /// Samples written.
    pub samples_sent: u64,
    /// Corrections and tunings written for tests already central.
    pub late_rows_sent: u64,
    /// The frame's calibration records written (the ones the central store lacked).
    pub calibrations_sent: u64,
    /// Frame definitions written (each distinct one once, with the first
    /// test that ran on it).
    pub frames_sent: u64,
    /// Ended tests of the local record.
    pub local_ended: u64,
    /// Tests still running locally (sent by a later sync).
    pub local_running: u64,
    /// One line per failed test (the server named by its redacted URL).
    pub errors: Vec<String>,
}

/// The SQL type of a copied column.
#[derive(Debug, Clone, Copy)]
enum Kind {
    Int,
    Real,
    Text,
}

/// One local table copied per test: the SQLite query (parameter 1: the
/// local test id) and the central table with its columns after
/// `test_uuid`, in the query's order.
struct Table {
    central: &'static str,
    columns: &'static [(&'static str, Kind)],
    local_sql: &'static str,
    /// Written again for tests already central (rows added after a test
    /// ended): `INSERT ... ON CONFLICT DO NOTHING`.
    late: bool,
}

use Kind::{Int, Real, Text};

const TABLES: &[Table] = &[
    Table {
        central: "results",
        columns: &[
            ("seq", Int),
            ("name", Text),
            ("value", Real),
            ("unit", Text),
        ],
        local_sql: "SELECT row_number() OVER (ORDER BY rowid) - 1, name, value, unit \
                    FROM results WHERE test_id = ?1 ORDER BY rowid",
        late: false,
    },
    Table {
        central: "events",
        columns: &[
            ("seq", Int),
            ("tick", Int),
            ("t_s", Real),
            ("kind", Text),
            ("detail", Text),
        ],
        local_sql: "SELECT seq, tick, t_s, kind, detail FROM events WHERE test_id = ?1 ORDER BY seq",
        late: false,
    },
    Table {
        central: "cycles",
        columns: &[
            ("cycle", Int),
            ("t_end_s", Real),
            ("peak_kn", Real),
            ("valley_kn", Real),
            ("demand_peak_kn", Real),
            ("demand_valley_kn", Real),
            ("peak_error_kn", Real),
            ("valley_error_kn", Real),
            ("ise_v2s", Real),
            ("stiffness_n_per_mm", Real),
        ],
        local_sql: "SELECT cycle, t_end_s, peak_kn, valley_kn, demand_peak_kn, demand_valley_kn, \
                    peak_error_kn, valley_error_kn, ise_v2s, stiffness_n_per_mm \
                    FROM cycles WHERE test_id = ?1 ORDER BY cycle",
        late: false,
    },
    Table {
        central: "rainflow",
        columns: &[("range_kn", Real), ("mean_kn", Real), ("count", Real)],
        local_sql: "SELECT range_kn, mean_kn, count FROM rainflow WHERE test_id = ?1 \
                    ORDER BY range_kn, mean_kn",
        late: false,
    },
    Table {
        central: "decimation",
        columns: &[
            ("first_tick", Int),
            ("last_tick", Int),
            ("factor", Int),
            ("rows_kept", Int),
            ("rows_skipped", Int),
        ],
        local_sql: "SELECT first_tick, last_tick, factor, rows_kept, rows_skipped \
                    FROM decimation WHERE test_id = ?1 ORDER BY first_tick",
        late: false,
    },
    Table {
        central: "campaign_tests",
        columns: &[
            ("run_id", Int),
            ("campaign", Text),
            ("created", Text),
            ("idx", Int),
            ("label", Text),
        ],
        local_sql: "SELECT run_id, campaign, created, idx, label FROM campaign_tests \
                    WHERE test_id = ?1 ORDER BY run_id, idx",
        // A campaign's rows are written after its tests end.
        late: true,
    },
    Table {
        central: "test_calibrations",
        columns: &[
            ("channel", Text),
            ("calibration_id", Int),
            ("class", Real),
            ("verified", Text),
            ("due", Text),
            ("certificate", Text),
            ("state", Text),
            ("serial", Text),
        ],
        local_sql: "SELECT channel, calibration_id, class, verified, due, certificate, state, \
                    serial FROM test_calibrations WHERE test_id = ?1 ORDER BY channel",
        late: false,
    },
    Table {
        central: "test_series",
        columns: &[("series", Text), ("specimen_id", Text), ("\"row\"", Int)],
        local_sql: "SELECT series, specimen_id, row FROM test_series WHERE test_id = ?1",
        late: false,
    },
    Table {
        central: "seals",
        columns: &[
            ("seq", Int),
            ("created", Text),
            ("algorithm", Text),
            ("definitions_sha256", Text),
            ("samples_sha256", Text),
            ("results_sha256", Text),
            ("events_sha256", Text),
            ("cycles_sha256", Text),
            ("prev_seal", Text),
            ("seal", Text),
        ],
        local_sql: "SELECT seq, created, algorithm, definitions_sha256, samples_sha256, \
                    results_sha256, events_sha256, cycles_sha256, prev_seal, seal \
                    FROM seals WHERE test_id = ?1",
        late: true,
    },
    Table {
        central: "corrections",
        columns: &[
            ("local_id", Int),
            ("created", Text),
            ("operator", Text),
            ("target", Text),
            ("old_value", Text),
            ("new_value", Text),
            ("reason", Text),
            ("prev_hash", Text),
            ("hash", Text),
        ],
        local_sql: "SELECT id, created, operator, target, old_value, new_value, reason, \
                    prev_hash, hash FROM corrections WHERE test_id = ?1 ORDER BY id",
        late: true,
    },
    Table {
        central: "identifications",
        columns: &[
            ("local_id", Int),
            ("created", Text),
            ("specimen", Text),
            ("rig", Text),
            ("seed", Int),
            ("b0", Real),
            ("a1", Real),
            ("a0", Real),
            ("dc_gain", Real),
            ("fit_pct", Real),
            ("report_json", Text),
        ],
        local_sql: "SELECT id, created, specimen, rig, seed, b0, a1, a0, dc_gain, fit_pct, \
                    report_json FROM identifications WHERE test_id = ?1",
        late: true,
    },
    // After identifications: a tuning names its identification's test.
    Table {
        central: "tunings",
        columns: &[
            ("local_id", Int),
            ("created", Text),
            ("specimen", Text),
            ("rig", Text),
            ("rule", Text),
            ("kp", Real),
            ("ki", Real),
            ("report_json", Text),
        ],
        local_sql: "SELECT t.id, t.created, t.specimen, t.rig, t.rule, t.kp, t.ki, t.report_json \
                    FROM tunings t JOIN identifications i ON i.id = t.identification_id \
                    WHERE i.test_id = ?1 ORDER BY t.id",
        late: true,
    },
];

/// The kinds of [`TEST_COLUMNS`], in order.
const TEST_KINDS: [Kind; 26] = [
    Int, Text, Text, Text, Text, Text, Text, Text, Text, Int, Text, Text, Text, Text, Text, Text,
    Int, Real, Text, Text, Text, Text, Text, Text, Text, Text,
];

type Param = Box<dyn ToSql + Sync>;

/// Maps a client error of statement `op` (the server is named once, by the caller).
fn stmt_err(op: &'static str) -> impl Fn(postgres::Error) -> CentralError {
    move |source| CentralError::Statement { op, source }
}

/// A SQLite value as the parameter of a `kind` column (NULL stays NULL).
fn param(v: ValueRef<'_>, kind: Kind) -> rusqlite::Result<Param> {
    let bad = || {
        rusqlite::Error::FromSqlConversionFailure(
            0,
            v.data_type(),
            format!("unexpected {:?} for a {kind:?} column", v.data_type()).into(),
        )
    };
    Ok(match (kind, v) {
        (_, ValueRef::Null) => match kind {
            Int => Box::new(None::<i64>),
            Real => Box::new(None::<f64>),
            Text => Box::new(None::<String>),
        },
        (Int, ValueRef::Integer(i)) => Box::new(i),
        (Real, ValueRef::Real(f)) => Box::new(f),
        (Real, ValueRef::Integer(i)) => Box::new(i as f64),
        (Text, ValueRef::Text(t)) => Box::new(String::from_utf8_lossy(t).into_owned()),
        _ => return Err(bad()),
    })
}

/// The rows of `sql` (with `params`, e.g. `[id]`) as parameters of `kinds`.
fn local_rows(
    store: &Store,
    sql: &str,
    params: impl rusqlite::Params,
    kinds: &[Kind],
) -> Result<Vec<Vec<Param>>, StoreError> {
    let ctx = |source| StoreError::classify(&store.path, "read for sync", source);
    let mut stmt = store.conn.prepare_cached(sql).map_err(ctx)?;
    let mut rows = stmt.query(params).map_err(ctx)?;
    let mut out = Vec::new();
    while let Some(r) = rows.next().map_err(ctx)? {
        let mut row = Vec::with_capacity(kinds.len());
        for (i, k) in kinds.iter().enumerate() {
            row.push(param(r.get_ref(i).map_err(ctx)?, *k).map_err(ctx)?);
        }
        out.push(row);
    }
    Ok(out)
}

/// One ended local test: id, uuid, frame.
struct LocalTest {
    id: i64,
    uuid: uuid::Uuid,
    frame: String,
}

/// Pushes every ended test of `store` that the central store at `url`
/// lacks. Tests recorded before frames (frame '') go under `frame`.
/// A failure to connect or migrate is an error; a test that fails is
/// counted in `failed` with its message and retried by the next sync.
pub fn sync(store: &Store, url: &str, frame: &str) -> Result<SyncReport, CentralError> {
    let mut client = connect(url)?;
    migrate(&mut client, url)?;
    let mut report = SyncReport {
        server: redact_url(url),
        ..SyncReport::default()
    };
    let (tests, running) = local_tests(store)?;
    report.calibrations_sent =
        push_calibrations(store, &mut client, &tests, frame).map_err(|e| match e {
            CentralError::Statement { op, source } => CentralError::sql(url, op, source),
            e => e,
        })?;
    report.local_ended = tests.len() as u64;
    report.local_running = running;
    let uuids: Vec<uuid::Uuid> = tests.iter().map(|t| t.uuid).collect();
    let central: std::collections::HashSet<uuid::Uuid> = client
        .query("SELECT uuid FROM tests WHERE uuid = ANY($1)", &[&uuids])
        .map_err(|e| CentralError::sql(url, "list central tests", e))?
        .iter()
        .map(|r| r.get(0))
        .collect();
    let mut present = Vec::new();
    for t in &tests {
        if central.contains(&t.uuid) {
            report.skipped += 1;
            present.push(t);
            continue;
        }
        let frame = if t.frame.is_empty() { frame } else { &t.frame };
        match push_test(store, &mut client, t, frame) {
            Ok(Some((samples, frames))) => {
                report.sent += 1;
                report.samples_sent += samples;
                report.frames_sent += frames;
            }
            Ok(None) => {
                report.skipped += 1;
                present.push(t);
            }
            Err(e) => {
                report.failed += 1;
                report
                    .errors
                    .push(format!("test {} ({}): {e}", t.id, t.uuid));
                if client.is_closed() {
                    report.errors.push(format!(
                        "the connection to {} closed; the remaining tests wait for the next sync",
                        redact_url(url)
                    ));
                    let done = report.sent + report.skipped + report.failed;
                    report.failed += report.local_ended - done;
                    return Ok(report);
                }
            }
        }
    }
    match push_late(store, &mut client, &present) {
        Ok(n) => report.late_rows_sent = n,
        Err(e) => report.errors.push(format!("late rows: {e}")),
    }
    Ok(report)
}

/// The frame's calibration records (`calibrations`, append-only) that the
/// central store lacks, in one transaction; returns the rows written. A
/// record belongs to the frame it was entered against; one from before
/// calibrations named it (db/0012) to the frame of the newest test that has
/// one (a frame's database holds that frame's tests), else to `frame`.
fn push_calibrations(
    store: &Store,
    client: &mut Client,
    tests: &[LocalTest],
    frame: &str,
) -> Result<u64, CentralError> {
    let owner = tests
        .iter()
        .rev()
        .map(|t| t.frame.as_str())
        .find(|f| !f.is_empty())
        .unwrap_or(frame);
    let kinds = [Text, Int, Text, Real, Text, Text, Text, Text, Text, Text];
    let rows = local_rows(
        store,
        "SELECT CASE frame WHEN '' THEN ?2 ELSE frame END, id, channel, class, verified, due, \
         certificate, operator, created, serial FROM calibrations WHERE ?1 ORDER BY id",
        rusqlite::params![1, owner],
        &kinds,
    )?;
    if rows.is_empty() {
        return Ok(0);
    }
    let mut tx = client.transaction().map_err(stmt_err("begin"))?;
    let stmt = tx
        .prepare(
            "INSERT INTO calibrations (frame, local_id, channel, class, verified, due, \
             certificate, operator, created, serial) \
             VALUES ($1, $2, $3, $4, $5, $6, $7, $8, $9, $10) ON CONFLICT DO NOTHING",
        )
        .map_err(stmt_err("prepare insert of calibrations"))?;
    let mut n = 0;
    for row in &rows {
        let refs: Vec<&(dyn ToSql + Sync)> = row.iter().map(|b| b.as_ref()).collect();
        n += tx
            .execute(&stmt, &refs)
            .map_err(stmt_err("insert calibrations"))?;
    }
    tx.commit().map_err(stmt_err("commit calibrations"))?;
    Ok(n)
}

/// The ended local tests, oldest first, and the count still running.
fn local_tests(store: &Store) -> Result<(Vec<LocalTest>, u64), CentralError> {
    let ctx = |source| StoreError::classify(&store.path, "list tests for sync", source);
    let mut stmt = store
        .conn
        .prepare(
            "SELECT t.id, i.uuid, i.frame, t.status FROM tests t \
             JOIN test_identity i ON i.test_id = t.id ORDER BY t.id",
        )
        .map_err(ctx)?;
    let mut rows = stmt.query([]).map_err(ctx)?;
    let (mut out, mut running) = (Vec::new(), 0);
    while let Some(r) = rows.next().map_err(ctx)? {
        let id: i64 = r.get(0).map_err(ctx)?;
        let status: String = r.get(3).map_err(ctx)?;
        if status == "running" || store.judged_dead.contains(&id) {
            running += 1;
            continue;
        }
        let text: String = r.get(1).map_err(ctx)?;
        let uuid = uuid::Uuid::parse_str(&text)
            .map_err(|e| CentralError::Lookup(format!("test {id}: bad uuid {text:?}: {e}")))?;
        out.push(LocalTest {
            id,
            uuid,
            frame: r.get(2).map_err(ctx)?,
        });
    }
    Ok((out, running))
}

/// Writes test `t` and all its rows in one transaction, with its frame
/// definition if the central store lacks it. `Ok(None)`: it was already
/// there (another sync sent it meanwhile). Returns the samples sent and the
/// frame definitions written (0 or 1).
fn push_test(
    store: &Store,
    client: &mut Client,
    t: &LocalTest,
    frame: &str,
) -> Result<Option<(u64, u64)>, CentralError> {
    let mut head = local_rows(
        store,
        &format!("SELECT {TEST_COLUMNS} FROM tests WHERE id = ?1"),
        [t.id],
        &TEST_KINDS,
    )?;
    let Some(mut head) = head.pop() else {
        return Err(CentralError::Lookup(format!("test {} vanished", t.id)));
    };
    let definition = store.frame_definition(t.id)?;
    let mut tx = client.transaction().map_err(stmt_err("begin"))?;
    let mut frames_sent = 0;
    if let Some(d) = &definition {
        frames_sent = tx
            .execute(
                "INSERT INTO frames (sha256, frame, text) VALUES ($1, $2, $3) \
                 ON CONFLICT (sha256) DO NOTHING",
                &[&d.sha256, &d.id, &d.text],
            )
            .map_err(stmt_err("insert frame definition"))?;
    }
    let columns = TEST_COLUMNS.replacen("id,", "local_id,", 1);
    let placeholders: Vec<String> = (1..=TEST_KINDS.len() + 3)
        .map(|i| format!("${i}"))
        .collect();
    let sql = format!(
        "INSERT INTO tests (uuid, frame, frame_sha256, {columns}) VALUES ({}) \
         ON CONFLICT (uuid) DO NOTHING",
        placeholders.join(", ")
    );
    head.insert(0, Box::new(definition.map(|d| d.sha256)));
    head.insert(0, Box::new(frame.to_string()));
    head.insert(0, Box::new(t.uuid));
    let refs: Vec<&(dyn ToSql + Sync)> = head.iter().map(|b| b.as_ref()).collect();
    if tx
        .execute(sql.as_str(), &refs)
        .map_err(stmt_err("insert test"))?
        == 0
    {
        return Ok(None);
    }
    let samples = copy_samples(store, &mut tx, t.id, &t.uuid)?;
    for table in TABLES {
        copy_in(store, &mut tx, t, table)?;
    }
    tx.commit().map_err(stmt_err("commit test"))?;
    Ok(Some((samples, frames_sent)))
}

/// The rows of `table` for `t` by binary COPY in `tx`, streamed from the
/// SQLite cursor and encoded into one reused buffer sent every
/// [`FLUSH_BYTES`]; nothing is allocated or formatted per row. NULL stays
/// NULL. Returns the rows copied. The encoding, and why not
/// `BinaryCopyInWriter`: docs/reference/record-internals.md, "The central
/// store".
fn copy_in(
    store: &Store,
    tx: &mut Transaction<'_>,
    t: &LocalTest,
    table: &Table,
) -> Result<u64, CentralError> {
    use std::io::Write;
    let cols = table.columns;
    let names: Vec<&str> = cols.iter().map(|c| c.0).collect();
    let mut w = tx
        .copy_in(&format!(
            "COPY {} (test_uuid, {}) FROM STDIN BINARY",
            table.central,
            names.join(", ")
        ))
        .map_err(stmt_err("copy rows"))?;
    let ctx = |source| StoreError::classify(&store.path, "read for sync", source);
    let mut stmt = store.conn.prepare_cached(table.local_sql).map_err(ctx)?;
    let mut rows = stmt.query([t.id]).map_err(ctx)?;
    let mut buf = Vec::with_capacity(FLUSH_BYTES + 4096);
    buf.extend_from_slice(COPY_HEADER);
    let count = ((cols.len() + 1) as i16).to_be_bytes();
    let mut n = 0u64;
    while let Some(r) = rows.next().map_err(ctx)? {
        buf.extend_from_slice(&count);
        field(&mut buf, t.uuid.as_bytes());
        for (i, (name, kind)) in cols.iter().enumerate() {
            let v = r.get_ref(i).map_err(ctx)?;
            match (kind, v) {
                (_, ValueRef::Null) => buf.extend_from_slice(&(-1i32).to_be_bytes()),
                (Int, ValueRef::Integer(x)) => field(&mut buf, &x.to_be_bytes()),
                (Real, ValueRef::Real(x)) => field(&mut buf, &x.to_be_bytes()),
                (Real, ValueRef::Integer(x)) => field(&mut buf, &(x as f64).to_be_bytes()),
                (Text, ValueRef::Text(b))
                    if std::str::from_utf8(b).is_ok() && b.len() <= i32::MAX as usize =>
                {
                    field(&mut buf, b)
                }
                _ => {
                    return Err(CentralError::Lookup(format!(
                        "test {}: {}.{name} holds {:?}, not {kind:?} (or not UTF-8)",
                        t.id,
                        table.central,
                        v.data_type()
                    )));
                }
            }
        }
        n += 1;
        if buf.len() >= FLUSH_BYTES {
            w.write_all(&buf).map_err(CentralError::Copy)?;
            buf.clear();
        }
    }
    buf.extend_from_slice(&(-1i16).to_be_bytes());
    w.write_all(&buf).map_err(CentralError::Copy)?;
    let copied = w.finish().map_err(stmt_err("finish copy"))?;
    if copied != n {
        return Err(CentralError::Lookup(format!(
            "test {}: the server took {copied} of {n} rows of {}",
            t.id, table.central
        )));
    }
    Ok(n)
}

/// The rows of late `table` for `t` (already central), inserted in `tx`
/// skipping rows already there. Few rows: one `INSERT` each.
fn insert_late(
    store: &Store,
    tx: &mut Transaction<'_>,
    t: &LocalTest,
    table: &Table,
) -> Result<u64, CentralError> {
    let kinds: Vec<Kind> = table.columns.iter().map(|c| c.1).collect();
    let rows = local_rows(store, table.local_sql, [t.id], &kinds)?;
    if rows.is_empty() {
        return Ok(0);
    }
    let names: Vec<&str> = table.columns.iter().map(|c| c.0).collect();
    let placeholders: Vec<String> = (1..=names.len() + 1).map(|i| format!("${i}")).collect();
    let sql = format!(
        "INSERT INTO {} (test_uuid, {}) VALUES ({}) ON CONFLICT DO NOTHING",
        table.central,
        names.join(", "),
        placeholders.join(", "),
    );
    let stmt = tx.prepare(&sql).map_err(stmt_err("prepare insert"))?;
    let mut n = 0;
    for row in &rows {
        let mut refs: Vec<&(dyn ToSql + Sync)> = Vec::with_capacity(row.len() + 1);
        refs.push(&t.uuid);
        refs.extend(row.iter().map(|b| b.as_ref()));
        n += tx.execute(&stmt, &refs).map_err(stmt_err("insert rows"))?;
    }
    Ok(n)
}

/// Rows added locally after a test ended (campaign rows, corrections,
/// tunings, ...) for tests already central, in one transaction.
fn push_late(
    store: &Store,
    client: &mut Client,
    present: &[&LocalTest],
) -> Result<u64, CentralError> {
    let mut tx = client.transaction().map_err(stmt_err("begin"))?;
    let mut n = 0;
    for t in present {
        for table in TABLES.iter().filter(|t| t.late) {
            n += insert_late(store, &mut tx, t, table)?;
        }
    }
    tx.commit().map_err(stmt_err("commit late rows"))?;
    Ok(n)
}

#[cfg(test)]
mod tests {
    #[test]
    fn samples_are_copied_under_the_export_header() {
        let names = crate::store::CSV_HEADER.join(", ");
        assert!(super::super::chunks::LOCAL_SAMPLES_SQL.contains(&names));
    }
}
