//! The `identifications` and `tunings` tables (migration
//! `0006_identification.sql`): writing and reading an identified model and a
//! P+I tuning designed from it. The rows are plain values; what they mean
//! (the fit, the design rule) is owned by `crate::identify` and
//! `crate::tune`.

use std::time::SystemTime;

use rusqlite::OptionalExtension;
use serde::Serialize;

use super::{Ctx, Result, Store, utc_iso8601};

/// One row of `identifications`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct IdentificationRow {
    /// Identification id (ignored on insert).
    pub id: i64,
    /// The swept-sine test whose samples were fitted.
    pub test_id: i64,
    /// When it was stored, UTC ISO-8601 (ignored on insert).
    pub created: String,
    /// Specimen name.
    pub specimen: String,
    /// Rig (`esh`, `nominal`, `udp://HOST:PORT`).
    pub rig: String,
    /// Noise seed of the test.
    pub seed: u64,
    /// Numerator b0 of b0/(s^2 + a1 s + a0), 1/s^2.
    pub b0: f64,
    /// Denominator coefficient a1, 1/s.
    pub a1: f64,
    /// Denominator coefficient a0, 1/s^2.
    pub a0: f64,
    /// b0/a0, load volts per command volt.
    pub dc_gain: f64,
    /// NRMSE fit, percent.
    pub fit_pct: f64,
    /// Everything else the fit reported (poles, whiteness, errors, settings).
    pub report: serde_json::Value,
}

/// One row of `tunings`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TuningRow {
    /// Tuning id (ignored on insert).
    pub id: i64,
    /// The identification the gains were designed from.
    pub identification_id: i64,
    /// When it was stored, UTC ISO-8601 (ignored on insert).
    pub created: String,
    /// Specimen name (that of the identification).
    pub specimen: String,
    /// Rig of the identification.
    pub rig: String,
    /// The design rule and its targets, in words.
    pub rule: String,
    /// Proportional gain k_p, command volts per load volt.
    pub kp: f64,
    /// Integral gain k_i, command volts per load volt second.
    pub ki: f64,
    /// The design's report (closed-loop poles, targets).
    pub report: serde_json::Value,
}

const IDENT_COLUMNS: &str =
    "id, test_id, created, specimen, rig, seed, b0, a1, a0, dc_gain, fit_pct, report_json";
const TUNING_COLUMNS: &str =
    "id, identification_id, created, specimen, rig, rule, kp, ki, report_json";

fn json_col(r: &rusqlite::Row<'_>, i: usize) -> rusqlite::Result<serde_json::Value> {
    let text: String = r.get(i)?;
    serde_json::from_str(&text).map_err(|e| {
        rusqlite::Error::FromSqlConversionFailure(i, rusqlite::types::Type::Text, Box::new(e))
    })
}

fn ident_row(r: &rusqlite::Row<'_>) -> rusqlite::Result<IdentificationRow> {
    Ok(IdentificationRow {
        id: r.get(0)?,
        test_id: r.get(1)?,
        created: r.get(2)?,
        specimen: r.get(3)?,
        rig: r.get(4)?,
        seed: r.get::<_, i64>(5)? as u64,
        b0: r.get(6)?,
        a1: r.get(7)?,
        a0: r.get(8)?,
        dc_gain: r.get(9)?,
        fit_pct: r.get(10)?,
        report: json_col(r, 11)?,
    })
}

fn tuning_row(r: &rusqlite::Row<'_>) -> rusqlite::Result<TuningRow> {
    Ok(TuningRow {
        id: r.get(0)?,
        identification_id: r.get(1)?,
        created: r.get(2)?,
        specimen: r.get(3)?,
        rig: r.get(4)?,
        rule: r.get(5)?,
        kp: r.get(6)?,
        ki: r.get(7)?,
        report: json_col(r, 8)?,
    })
}

impl Store {
    /// Stores an identification of test `row.test_id`; returns its id.
    pub fn insert_identification(&self, row: &IdentificationRow) -> Result<i64> {
        self.conn
            .execute(
                "INSERT INTO identifications (test_id, created, specimen, rig, seed, b0, a1, a0, \
                 dc_gain, fit_pct, report_json) VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11)",
                rusqlite::params![
                    row.test_id,
                    utc_iso8601(SystemTime::now()),
                    row.specimen,
                    row.rig,
                    row.seed as i64, // two's complement, as `tests.seed`
                    row.b0,
                    row.a1,
                    row.a0,
                    row.dc_gain,
                    row.fit_pct,
                    row.report.to_string(),
                ],
            )
            .ctx(self, "store identification")?;
        Ok(self.conn.last_insert_rowid())
    }

    /// Identification `id`, if there is one.
    pub fn identification(&self, id: i64) -> Result<Option<IdentificationRow>> {
        let sql = format!("SELECT {IDENT_COLUMNS} FROM identifications WHERE id = ?1");
        self.conn
            .query_row(&sql, [id], ident_row)
            .optional()
            .ctx(self, "read identification")
    }

    /// The newest identification of `specimen`, if there is one.
    pub fn latest_identification(&self, specimen: &str) -> Result<Option<IdentificationRow>> {
        let sql = format!(
            "SELECT {IDENT_COLUMNS} FROM identifications WHERE specimen = ?1 ORDER BY id DESC LIMIT 1"
        );
        self.conn
            .query_row(&sql, [specimen], ident_row)
            .optional()
            .ctx(self, "read latest identification")
    }

    /// Stores a tuning; returns its id.
    pub fn insert_tuning(&self, row: &TuningRow) -> Result<i64> {
        self.conn
            .execute(
                "INSERT INTO tunings (identification_id, created, specimen, rig, rule, kp, ki, \
                 report_json) VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8)",
                rusqlite::params![
                    row.identification_id,
                    utc_iso8601(SystemTime::now()),
                    row.specimen,
                    row.rig,
                    row.rule,
                    row.kp,
                    row.ki,
                    row.report.to_string(),
                ],
            )
            .ctx(self, "store tuning")?;
        Ok(self.conn.last_insert_rowid())
    }

    /// Tuning `id`, if there is one.
    pub fn tuning(&self, id: i64) -> Result<Option<TuningRow>> {
        let sql = format!("SELECT {TUNING_COLUMNS} FROM tunings WHERE id = ?1");
        self.conn
            .query_row(&sql, [id], tuning_row)
            .optional()
            .ctx(self, "read tuning")
    }

    /// The newest tuning of `specimen`, if there is one.
    pub fn latest_tuning(&self, specimen: &str) -> Result<Option<TuningRow>> {
        let sql = format!(
            "SELECT {TUNING_COLUMNS} FROM tunings WHERE specimen = ?1 ORDER BY id DESC LIMIT 1"
        );
        self.conn
            .query_row(&sql, [specimen], tuning_row)
            .optional()
            .ctx(self, "read latest tuning")
    }
}

/// Which tuning a test takes its P+I gains from (`run --tuning ID|latest`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TuningRef {
    /// Tuning `id`.
    Id(i64),
    /// The newest tuning of the test's specimen.
    Latest,
}

impl std::str::FromStr for TuningRef {
    type Err = String;
    fn from_str(s: &str) -> std::result::Result<Self, Self::Err> {
        if s == "latest" {
            return Ok(TuningRef::Latest);
        }
        match s.parse::<i64>() {
            Ok(id) if id > 0 => Ok(TuningRef::Id(id)),
            _ => Err(format!(
                "`{s}` is not a tuning: give a tuning id (a positive integer) or `latest`"
            )),
        }
    }
}

impl Store {
    /// The tuning `r` names for a test of `specimen`, if it exists.
    pub fn resolve_tuning(&self, r: TuningRef, specimen: &str) -> Result<Option<TuningRow>> {
        match r {
            TuningRef::Id(id) => self.tuning(id),
            TuningRef::Latest => self.latest_tuning(specimen),
        }
    }
}
