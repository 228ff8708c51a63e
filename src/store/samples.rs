//! The `samples` table: the multi-row insert the recorder uses, reading
//! samples back in tick order, and the CSV export.

use super::*;

/// The sample columns of the `samples` table, in [`CSV_HEADER`] order,
/// comma-separated (the one list the SQL below is built from).
fn sample_columns() -> String {
    CSV_HEADER.join(", ")
}

/// `SELECT` of a test's samples in tick order, built once.
pub(super) fn sample_select_sql() -> &'static str {
    static SQL: std::sync::OnceLock<String> = std::sync::OnceLock::new();
    SQL.get_or_init(|| {
        format!(
            "SELECT {} FROM samples WHERE test_id = ?1 ORDER BY tick",
            sample_columns()
        )
    })
}

/// The single-row `INSERT` (test_id plus [`CSV_HEADER`]), built once.
pub(super) fn sample_insert_sql() -> &'static str {
    static SQL: std::sync::OnceLock<String> = std::sync::OnceLock::new();
    SQL.get_or_init(|| {
        let params: Vec<String> = (1..=SAMPLE_COLUMNS).map(|i| format!("?{i}")).collect();
        format!(
            "INSERT INTO samples (test_id, {}) VALUES ({})",
            sample_columns(),
            params.join(", ")
        )
    })
}

/// Rows per multi-row sample `INSERT`: 64 rows are 832 bound parameters,
/// far below SQLite's limit of 32 766, and the statement text stays small
/// (about 4 kB). Not tuned: `perf` shows the time in SQLite's B-tree insert,
/// page rebalancing and commit/checkpoint rather than in per-statement
/// overhead, so other batch sizes were not measured.
pub const INSERT_BATCH_ROWS: usize = 64;

/// Columns of a `samples` row (test_id plus the 12 of [`CSV_HEADER`]).
pub(super) const SAMPLE_COLUMNS: usize = 13;

/// The multi-row insert of [`INSERT_BATCH_ROWS`] rows, built once.
pub(super) fn sample_insert_batch_sql() -> &'static str {
    static SQL: std::sync::OnceLock<String> = std::sync::OnceLock::new();
    SQL.get_or_init(|| {
        multi_row_insert_sql(
            &format!("INSERT INTO samples (test_id, {})", sample_columns()),
            SAMPLE_COLUMNS,
            INSERT_BATCH_ROWS,
        )
    })
}

/// `head VALUES (?1, ..., ?columns), (...), ...` for `rows` rows, numbered
/// row by row: the statement a batch of rows is bound to (samples, cycles).
pub(super) fn multi_row_insert_sql(head: &str, columns: usize, rows: usize) -> String {
    let mut sql = format!("{head} VALUES ");
    for row in 0..rows {
        if row > 0 {
            sql.push(',');
        }
        sql.push('(');
        for col in 0..columns {
            if col > 0 {
                sql.push(',');
            }
            let _ = write!(sql, "?{}", row * columns + col + 1);
        }
        sql.push(')');
    }
    sql
}

/// An error inside [`insert_sample_rows`]: SQLite's, or a tick out of range.
pub(super) enum InsertError {
    Sql(rusqlite::Error),
    Store(StoreError),
}

impl From<rusqlite::Error> for InsertError {
    fn from(e: rusqlite::Error) -> Self {
        InsertError::Sql(e)
    }
}

/// Binds the 13 columns of `s` (test `id`) at parameters `base + 1 ..= base + 13`.
#[inline]
pub(super) fn bind_sample(
    stmt: &mut rusqlite::CachedStatement<'_>,
    base: usize,
    id: i64,
    s: &Sample,
) -> Result<(), InsertError> {
    let tick = to_i64(s.tick, "tick").map_err(InsertError::Store)?;
    stmt.raw_bind_parameter(base + 1, id)?;
    stmt.raw_bind_parameter(base + 2, tick)?;
    for (i, v) in sample_reals(s).into_iter().enumerate() {
        stmt.raw_bind_parameter(base + 3 + i, v)?;
    }
    Ok(())
}

/// Inserts `samples` of test `id` inside the caller's transaction.
pub(super) fn insert_sample_rows(
    tx: &rusqlite::Transaction<'_>,
    id: i64,
    samples: &[Sample],
) -> Result<(), InsertError> {
    let mut batches = samples.chunks_exact(INSERT_BATCH_ROWS);
    if batches.len() > 0 {
        let mut insert = tx.prepare_cached(sample_insert_batch_sql())?;
        for batch in batches.by_ref() {
            for (row, s) in batch.iter().enumerate() {
                bind_sample(&mut insert, row * SAMPLE_COLUMNS, id, s)?;
            }
            insert.raw_execute()?;
        }
    }
    let rest = batches.remainder();
    if !rest.is_empty() {
        let mut insert = tx.prepare_cached(sample_insert_sql())?;
        for s in rest {
            bind_sample(&mut insert, 0, id, s)?;
            insert.raw_execute()?;
        }
    }
    Ok(())
}

pub(super) fn sample_from_row(r: &Row<'_>) -> rusqlite::Result<Sample> {
    Ok(Sample {
        tick: r.get(0)?,
        t_s: real(r, 1)?,
        demand_v: real(r, 2)?,
        model_v: real(r, 3)?,
        load_v: real(r, 4)?,
        load_kn: real(r, 5)?,
        stroke_mm: real(r, 6)?,
        strain: real(r, 7)?,
        command_v: real(r, 8)?,
        gain_k1: real(r, 9)?,
        gain_k2: real(r, 10)?,
        gain_kr: real(r, 11)?,
    })
}

/// Writes `s` as one CSV row under [`CSV_HEADER`] (`fields`: reused
/// buffers): the one format of every export, local or central.
pub(super) fn write_csv_sample<W: std::io::Write>(
    w: &mut csv::Writer<W>,
    fields: &mut [String; 12],
    s: &Sample,
) -> Result<()> {
    for f in fields.iter_mut() {
        f.clear();
    }
    let _ = write!(fields[0], "{}", s.tick);
    for (field, v) in fields[1..].iter_mut().zip(sample_reals(s)) {
        let _ = write!(field, "{v}");
    }
    w.write_record(&fields[..])?;
    Ok(())
}

/// The real-valued columns of a sample, in [`CSV_HEADER`] order.
pub(super) fn sample_reals(s: &Sample) -> [f64; 11] {
    [
        s.t_s,
        s.demand_v,
        s.model_v,
        s.load_v,
        s.load_kn,
        s.stroke_mm,
        s.strain,
        s.command_v,
        s.gain_k1,
        s.gain_k2,
        s.gain_kr,
    ]
}

impl Store {
    /// All samples of test `id`, ordered by tick.
    pub fn samples(&self, id: i64) -> Result<Vec<Sample>> {
        let mut out = Vec::new();
        self.for_each_sample(id, |s| out.push(*s))?;
        Ok(out)
    }

    /// Calls `f` for every sample of test `id` in tick order, without
    /// loading them all into memory.
    pub fn for_each_sample(&self, id: i64, mut f: impl FnMut(&Sample)) -> Result<()> {
        self.try_for_each_sample(id, |s| {
            f(s);
            Ok(())
        })
    }

    pub(super) fn try_for_each_sample(
        &self,
        id: i64,
        mut f: impl FnMut(&Sample) -> Result<()>,
    ) -> Result<()> {
        self.require_test(id)?;
        let mut stmt = self
            .conn
            .prepare_cached(sample_select_sql())
            .ctx(self, "read samples")?;
        let mut rows = stmt.query([id]).ctx(self, "read samples")?;
        while let Some(row) = rows.next().ctx(self, "read samples")? {
            f(&sample_from_row(row).ctx(self, "read samples")?)?;
        }
        Ok(())
    }

    /// Appends `samples` to test `id` in one transaction. A tick already
    /// stored for this test is an error (and nothing of this call is kept).
    /// Rows go [`INSERT_BATCH_ROWS`] at a time through one cached multi-row
    /// `INSERT`, bound parameter by parameter, the rest row by row (why:
    /// docs/reference/record-internals.md, "The recorder's constants").
    pub fn insert_samples(&mut self, id: i64, samples: &[Sample]) -> Result<()> {
        if samples.is_empty() {
            return Ok(());
        }
        self.write("insert samples", |tx, sql_err| {
            insert_sample_rows(tx, id, samples).map_err(|e| match e {
                InsertError::Sql(e) => sql_err(e),
                InsertError::Store(e) => e,
            })
        })
    }

    /// The recorder's write: `samples` of test `id` and, if given, the
    /// decimation range they belong to, in one transaction (so the record
    /// never has rows without the note of what was skipped around them).
    /// `merge`: the first tick of the stored range to extend with `dec`
    /// (same factor, the chunk before); `None` inserts `dec` as a new range.
    pub(crate) fn insert_chunk(
        &mut self,
        id: i64,
        samples: &[Sample],
        dec: Option<&DecimationRange>,
        merge: Option<u64>,
    ) -> Result<()> {
        if samples.is_empty() && dec.is_none() {
            return Ok(());
        }
        self.write("insert samples", |tx, sql_err| {
            insert_sample_rows(tx, id, samples).map_err(|e| match e {
                InsertError::Sql(e) => sql_err(e),
                InsertError::Store(e) => e,
            })?;
            let Some(d) = dec else { return Ok(()) };
            let first = to_i64(d.first_tick, "tick")?;
            let last = to_i64(d.last_tick, "tick")?;
            let factor = to_i64(d.factor, "factor")?;
            let kept = to_i64(d.rows_kept, "rows")?;
            let skipped = to_i64(d.rows_skipped, "rows")?;
            let key = merge.map(|k| to_i64(k, "tick")).transpose()?;
            match key {
                Some(key) => tx
                    .prepare_cached(
                        "UPDATE decimation SET last_tick = ?3, rows_kept = rows_kept + ?4, \
                         rows_skipped = rows_skipped + ?5 WHERE test_id = ?1 AND first_tick = ?2",
                    )
                    .and_then(|mut u| u.execute(rusqlite::params![id, key, last, kept, skipped]))
                    .map_err(sql_err)?,
                None => tx
                    .prepare_cached(
                        "INSERT INTO decimation (test_id, first_tick, last_tick, factor, \
                         rows_kept, rows_skipped) VALUES (?1, ?2, ?3, ?4, ?5, ?6)",
                    )
                    .and_then(|mut i| {
                        i.execute(rusqlite::params![id, first, last, factor, kept, skipped])
                    })
                    .map_err(sql_err)?,
            };
            Ok(())
        })
    }

    /// Connection settings for the recorder's writer, which only appends:
    /// `cache_size = -16384` (16 MiB) keeps the B-tree's right edge cached, and
    /// `foreign_keys = OFF` on this connection only ([`Recorder::start`] checks
    /// the test once). Why: docs/reference/record-internals.md, "The
    /// recorder's constants".
    pub(super) fn tune_for_bulk_insert(&self) -> Result<()> {
        self.conn
            .pragma_update(None, "cache_size", -16_384)
            .ctx(self, "set cache_size")?;
        self.conn
            .pragma_update(None, "foreign_keys", false)
            .ctx(self, "set foreign_keys")
    }

    /// Writes the samples of test `id` as CSV (header [`CSV_HEADER`], or
    /// [`super::ACTUATOR_CSV_HEADER`] for a test on the actuator rig; floats
    /// in Rust's shortest round-trip `Display`, so equal samples give
    /// byte-identical files) and returns the number of data rows.
    pub fn export_csv(&self, id: i64, writer: impl std::io::Write) -> Result<u64> {
        let mut w = csv::Writer::from_writer(writer);
        let actuator = self.get_test(id)?.is_some_and(|t| t.rig == "actuator");
        w.write_record(if actuator {
            super::ACTUATOR_CSV_HEADER
        } else {
            CSV_HEADER
        })?;
        let mut fields: [String; 12] = Default::default();
        let mut n = 0u64;
        self.try_for_each_sample(id, |s| {
            write_csv_sample(&mut w, &mut fields, s)?;
            n += 1;
            Ok(())
        })?;
        w.flush().map_err(csv::Error::from)?;
        Ok(n)
    }
}
