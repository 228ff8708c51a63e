//! Series of tests (db/0010): the series name, specimen id and row of each
//! test run from a series file, written when the test is created, and the
//! tests of a series in row order.

use serde::Serialize;

use super::{Ctx, Result, Store};

/// What a test of a series records about its place in it.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct SeriesTag {
    /// The series: the series file's name without its extension.
    pub series: String,
    /// The specimen's own id (the `id` column of its row).
    pub specimen_id: String,
    /// The row of the series file, 1 for the first specimen.
    pub row: u32,
}

/// One test of a series.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct SeriesMember {
    /// Test id.
    pub test_id: i64,
    /// Its tag.
    pub tag: SeriesTag,
}

/// Inserts the tag of test `id` (inside the transaction that creates it).
pub(super) fn insert_tag(
    tx: &rusqlite::Transaction,
    id: i64,
    t: &SeriesTag,
) -> rusqlite::Result<()> {
    tx.execute(
        "INSERT INTO test_series (test_id, series, specimen_id, row) VALUES (?1, ?2, ?3, ?4)",
        rusqlite::params![id, t.series, t.specimen_id, t.row],
    )
    .map(|_| ())
}

impl Store {
    /// The tests of `series` in row order (a row run twice lists both).
    pub fn series_members(&self, series: &str) -> Result<Vec<SeriesMember>> {
        let mut stmt = self
            .conn
            .prepare_cached(
                "SELECT test_id, series, specimen_id, row FROM test_series \
                 WHERE series = ?1 ORDER BY row, test_id",
            )
            .ctx(self, "series")?;
        let rows = stmt
            .query_map([series], |r| {
                Ok(SeriesMember {
                    test_id: r.get(0)?,
                    tag: SeriesTag {
                        series: r.get(1)?,
                        specimen_id: r.get(2)?,
                        row: r.get(3)?,
                    },
                })
            })
            .and_then(|rows| rows.collect::<rusqlite::Result<Vec<_>>>())
            .ctx(self, "series")?;
        Ok(rows)
    }

    /// The series names recorded, sorted.
    pub fn series_names(&self) -> Result<Vec<String>> {
        let mut stmt = self
            .conn
            .prepare_cached("SELECT DISTINCT series FROM test_series ORDER BY series")
            .ctx(self, "series names")?;
        let rows = stmt
            .query_map([], |r| r.get(0))
            .and_then(|rows| rows.collect::<rusqlite::Result<Vec<String>>>())
            .ctx(self, "series names")?;
        Ok(rows)
    }

    /// The tag of test `id`, if it ran in a series.
    pub fn series_of(&self, id: i64) -> Result<Option<SeriesTag>> {
        use rusqlite::OptionalExtension;
        self.conn
            .query_row(
                "SELECT series, specimen_id, row FROM test_series WHERE test_id = ?1",
                [id],
                |r| {
                    Ok(SeriesTag {
                        series: r.get(0)?,
                        specimen_id: r.get(1)?,
                        row: r.get(2)?,
                    })
                },
            )
            .optional()
            .ctx(self, "series of test")
    }
}
