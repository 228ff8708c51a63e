//! The per-test tables besides samples: cycles, the rainflow histogram,
//! events, campaigns and the recorder's decimation ranges.

use super::*;

/// One event row, written while the test runs ([`EventWriter`]): an event
/// stored already is an error (the primary key), never a second write.
const EVENT_INSERT: &str = "INSERT INTO events (test_id, seq, tick, t_s, kind, detail) \
     VALUES (?1, ?2, ?3, ?4, ?5, ?6)";

/// One event row at the end of the test, if the live writer did not store
/// it: a row stored already is kept as it is (the same event).
const EVENT_COMPLETE: &str = "INSERT OR IGNORE INTO events (test_id, seq, tick, t_s, kind, detail) \
     VALUES (?1, ?2, ?3, ?4, ?5, ?6)";

fn insert_event(
    insert: &mut rusqlite::CachedStatement<'_>,
    id: i64,
    seq: u64,
    e: &Event,
    sql_err: &dyn Fn(rusqlite::Error) -> StoreError,
) -> Result<()> {
    insert
        .execute(rusqlite::params![
            id,
            to_i64(seq, "seq")?,
            to_i64(e.tick, "tick")?,
            e.t_s,
            e.kind.as_str(),
            e.detail,
        ])
        .map_err(sql_err)?;
    Ok(())
}

impl Store {
    /// The decimated tick ranges of test `id`, in tick order (empty: none).
    pub fn decimation(&self, id: i64) -> Result<Vec<DecimationRange>> {
        self.rows_of(
            "read decimation",
            "SELECT first_tick, last_tick, factor, rows_kept, rows_skipped FROM decimation \
             WHERE test_id = ?1 ORDER BY first_tick",
            id,
            |r| {
                Ok(DecimationRange {
                    first_tick: r.get(0)?,
                    last_tick: r.get(1)?,
                    factor: r.get(2)?,
                    rows_kept: r.get(3)?,
                    rows_skipped: r.get(4)?,
                })
            },
        )
    }

    /// Records that campaign `campaign` ran `tests` (index, label, test id);
    /// returns the run id.
    pub fn record_campaign(
        &mut self,
        campaign: &str,
        tests: &[(usize, String, i64)],
    ) -> Result<i64> {
        self.write("record campaign", |tx, sql_err| {
        let run_id: i64 = tx
            .query_row(
                "SELECT coalesce(max(run_id), 0) + 1 FROM campaign_tests",
                [],
                |r| r.get(0),
            )
            .map_err(sql_err)?;
        let created = utc_iso8601(SystemTime::now());
        {
            let mut ins = tx
                .prepare_cached("INSERT INTO campaign_tests (run_id, campaign, created, idx, label, test_id) VALUES (?1, ?2, ?3, ?4, ?5, ?6)")
                .map_err(sql_err)?;
            for (idx, label, id) in tests {
                ins.execute(rusqlite::params![
                    run_id,
                    campaign,
                    created,
                    *idx as i64,
                    label,
                    id
                ])
                .map_err(sql_err)?;
            }
        }
        Ok(run_id)
        })
    }

    /// The tests of the newest run of campaign `campaign`: (index, label, test id), in campaign order.
    pub fn latest_campaign(&self, campaign: &str) -> Result<Vec<(usize, String, i64)>> {
        self.rows_of(
            "read campaign",
            "SELECT idx, label, test_id FROM campaign_tests WHERE run_id = \
             (SELECT max(run_id) FROM campaign_tests WHERE campaign = ?1) ORDER BY idx",
            campaign,
            |r| Ok((r.get::<_, i64>(0)? as usize, r.get(1)?, r.get(2)?)),
        )
    }

    /// Stores the rainflow histogram of test `id` (replacing any), in one
    /// transaction (db/0011).
    pub fn insert_rainflow(&mut self, id: i64, bins: &[RainflowBin]) -> Result<()> {
        self.require_test(id)?;
        self.write("insert rainflow", |tx, sql_err| {
            tx.execute("DELETE FROM rainflow WHERE test_id = ?1", [id])
                .map_err(sql_err)?;
            let mut insert = tx
                .prepare_cached(
                    "INSERT INTO rainflow (test_id, range_kn, mean_kn, count) VALUES (?1, ?2, ?3, ?4)",
                )
                .map_err(sql_err)?;
            for b in bins {
                insert
                    .execute(rusqlite::params![id, b.range_kn, b.mean_kn, b.count])
                    .map_err(sql_err)?;
            }
            Ok(())
        })
    }

    /// The rainflow histogram of test `id`, by range then mean (empty: none).
    pub fn rainflow(&self, id: i64) -> Result<Vec<RainflowBin>> {
        self.rows_of(
            "read rainflow",
            "SELECT range_kn, mean_kn, count FROM rainflow WHERE test_id = ?1 \
             ORDER BY range_kn, mean_kn",
            id,
            |r| {
                Ok(RainflowBin {
                    range_kn: r.get(0)?,
                    mean_kn: r.get(1)?,
                    count: r.get(2)?,
                })
            },
        )
    }

    /// Stores the per-cycle summary rows of test `id` (replacing any), in one transaction.
    pub fn insert_cycles(&mut self, id: i64, cycles: &[CycleRow]) -> Result<()> {
        self.require_test(id)?;
        self.write("insert cycles", |tx, sql_err| {
            tx.execute("DELETE FROM cycles WHERE test_id = ?1", [id])
                .map_err(sql_err)?;
            insert_cycle_rows(tx, id, cycles, sql_err)
        })
    }

    /// Adds per-cycle rows of test `id` after those stored, in one
    /// transaction (the live [`super::CycleWriter`] and the end of a test
    /// whose writer did not get every row). A cycle stored already is an
    /// error (the primary key), never a second row.
    pub fn append_cycles(&mut self, id: i64, cycles: &[CycleRow]) -> Result<()> {
        if cycles.is_empty() {
            return Ok(());
        }
        self.write("append cycles", |tx, sql_err| {
            insert_cycle_rows(tx, id, cycles, sql_err)
        })
    }

    /// Stores the events of test `id` that are not stored yet (`events[k]`
    /// is the one at position `k`), in one transaction: the end of a test
    /// adds what its live writer did not store (an event dropped from a
    /// full queue, a failed write), and leaves the rows it did store alone.
    pub fn complete_events(&mut self, id: i64, events: &[Event]) -> Result<()> {
        self.require_test(id)?;
        self.write("complete events", |tx, sql_err| {
            let mut insert = tx.prepare_cached(EVENT_COMPLETE).map_err(sql_err)?;
            for (seq, e) in events.iter().enumerate() {
                insert_event(&mut insert, id, seq as u64, e, sql_err)?;
            }
            Ok(())
        })
    }

    /// Appends one event of test `id` at position `seq`, in its own
    /// transaction: the executive's events reach the database while the
    /// test runs, so a killed process keeps them.
    pub fn append_event(&mut self, id: i64, seq: u64, e: &Event) -> Result<()> {
        self.write("append event", |tx, sql_err| {
            let mut insert = tx.prepare_cached(EVENT_INSERT).map_err(sql_err)?;
            insert_event(&mut insert, id, seq, e, sql_err)
        })
    }

    /// The events of test `id`, in order.
    pub fn events(&self, id: i64) -> Result<Vec<Event>> {
        self.require_test(id)?;
        self.rows_of(
            "read events",
            "SELECT tick, t_s, kind, detail FROM events WHERE test_id = ?1 ORDER BY seq",
            id,
            |r| {
                Ok(Event {
                    tick: r.get::<_, i64>(0)? as u64,
                    t_s: real(r, 1)?,
                    kind: r.get(2)?,
                    detail: r.get(3)?,
                })
            },
        )
    }

    /// The per-cycle rows of test `id`, in cycle order.
    pub fn cycles(&self, id: i64) -> Result<Vec<CycleRow>> {
        self.require_test(id)?;
        self.rows_of(
            "read cycles",
            "SELECT cycle, t_end_s, peak_kn, valley_kn, demand_peak_kn, demand_valley_kn, ise_v2s, \
             stiffness_n_per_mm FROM cycles WHERE test_id = ?1 ORDER BY cycle",
            id,
            |r| {
                Ok(CycleRow {
                    cycle: r.get::<_, i64>(0)? as u64,
                    t_end_s: real(r, 1)?,
                    peak_kn: real(r, 2)?,
                    valley_kn: real(r, 3)?,
                    demand_peak_kn: real(r, 4)?,
                    demand_valley_kn: real(r, 5)?,
                    ise_v2s: real(r, 6)?,
                    stiffness_n_per_mm: real(r, 7)?,
                })
            },
        )
    }
}

/// Columns of a `cycles` row.
const CYCLE_COLUMNS: usize = 11;

/// The insert of `rows` (1 or [`INSERT_BATCH_ROWS`]) `cycles` rows, built once each.
fn cycle_insert_sql(rows: usize) -> &'static str {
    static ONE: std::sync::OnceLock<String> = std::sync::OnceLock::new();
    static BATCH: std::sync::OnceLock<String> = std::sync::OnceLock::new();
    let cell = if rows == 1 { &ONE } else { &BATCH };
    cell.get_or_init(|| {
        super::samples::multi_row_insert_sql(
            "INSERT INTO cycles (test_id, cycle, t_end_s, peak_kn, valley_kn, demand_peak_kn, \
             demand_valley_kn, peak_error_kn, valley_error_kn, ise_v2s, stiffness_n_per_mm)",
            CYCLE_COLUMNS,
            rows,
        )
    })
}

/// Binds the 11 columns of cycle row `c` (test `id`) at parameters `base + 1 ..= base + 11`.
fn bind_cycle(
    stmt: &mut rusqlite::CachedStatement<'_>,
    base: usize,
    id: i64,
    c: &CycleRow,
    sql_err: &dyn Fn(rusqlite::Error) -> StoreError,
) -> Result<()> {
    stmt.raw_bind_parameter(base + 1, id).map_err(sql_err)?;
    stmt.raw_bind_parameter(base + 2, to_i64(c.cycle, "cycle")?)
        .map_err(sql_err)?;
    let reals = [
        c.t_end_s,
        c.peak_kn,
        c.valley_kn,
        c.demand_peak_kn,
        c.demand_valley_kn,
        c.peak_error_kn(),
        c.valley_error_kn(),
        c.ise_v2s,
        c.stiffness_n_per_mm,
    ];
    for (i, v) in reals.into_iter().enumerate() {
        stmt.raw_bind_parameter(base + 3 + i, v).map_err(sql_err)?;
    }
    Ok(())
}

/// Inserts `cycles` of test `id` inside the caller's transaction,
/// [`INSERT_BATCH_ROWS`] rows a statement as the samples are.
fn insert_cycle_rows(
    tx: &rusqlite::Transaction<'_>,
    id: i64,
    cycles: &[CycleRow],
    sql_err: &dyn Fn(rusqlite::Error) -> StoreError,
) -> Result<()> {
    let mut batches = cycles.chunks_exact(INSERT_BATCH_ROWS);
    if batches.len() > 0 {
        let mut insert = tx
            .prepare_cached(cycle_insert_sql(INSERT_BATCH_ROWS))
            .map_err(sql_err)?;
        for batch in batches.by_ref() {
            for (row, c) in batch.iter().enumerate() {
                bind_cycle(&mut insert, row * CYCLE_COLUMNS, id, c, sql_err)?;
            }
            insert.raw_execute().map_err(sql_err)?;
        }
    }
    let rest = batches.remainder();
    if !rest.is_empty() {
        let mut insert = tx.prepare_cached(cycle_insert_sql(1)).map_err(sql_err)?;
        for c in rest {
            bind_cycle(&mut insert, 0, id, c, sql_err)?;
            insert.raw_execute().map_err(sql_err)?;
        }
    }
    Ok(())
}
