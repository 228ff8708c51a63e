//! Series files: the measured specimens of one batch, run in turn by
//! `servotest run PROCEDURE --series FILE`. A CSV file with a header row:
//! `id,specimen`, then the measured dimensions named as in the specimen
//! files (`diameter_mm`; `width_mm,thickness_mm`; `outer_diameter_mm,
//! wall_thickness_mm`), then optionally the final dimensions measured after
//! fracture (`final_diameter_mm`; `final_width_mm,final_thickness_mm`).
//! The file's name without its extension names the series.
//!
//! Each row becomes the specimen definition `specimen` with its dimensions
//! overridden (as `--set diameter_mm=...` would), so every stress of that
//! test uses the specimen's own S0. Every value is checked when the file is
//! read, before the first test starts: a bad row names the file, its line,
//! the column and what is allowed.

use std::path::{Path, PathBuf};

use crate::error::DefinitionError;

/// The columns a series file may hold after `id` and `specimen`.
pub const DIMENSION_COLUMNS: [&str; 8] = [
    "diameter_mm",
    "width_mm",
    "thickness_mm",
    "outer_diameter_mm",
    "wall_thickness_mm",
    "final_diameter_mm",
    "final_width_mm",
    "final_thickness_mm",
];

/// One specimen of a series.
#[derive(Debug, Clone, PartialEq)]
pub struct SeriesRow {
    /// 1-based row number (the first specimen is 1).
    pub row: u32,
    /// 1-based line of the file.
    pub line: usize,
    /// The specimen's own id (`17`, `2026-118-17`).
    pub id: String,
    /// The specimen definition it is an instance of.
    pub specimen: String,
    /// Its measured dimensions as `KEY=VALUE` overrides of the definition.
    pub sets: Vec<String>,
}

/// A series file, read and checked.
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    /// The series' name: the file stem.
    pub name: String,
    /// The file.
    pub path: PathBuf,
    /// Its specimens, in file order.
    pub rows: Vec<SeriesRow>,
}

/// Reads the series file at `path` and checks every row against its
/// specimen definition, found in `dirs` (nothing runs before all rows pass).
pub fn read_series(path: &Path, dirs: &crate::locate::Dirs) -> Result<Series, DefinitionError> {
    let text = std::fs::read_to_string(path).map_err(|e| DefinitionError::io(path, e))?;
    let name = path
        .file_stem()
        .and_then(|s| s.to_str())
        .filter(|s| !s.trim().is_empty())
        .ok_or_else(|| {
            DefinitionError::other(
                path,
                "a series file needs a name (its stem names the series)",
            )
        })?
        .to_string();
    let at = |line: usize, field: &str, msg: String| DefinitionError {
        file: path.to_path_buf(),
        line: Some(line),
        field: Some(field.to_string()),
        message: msg,
    };
    let mut rdr = csv::ReaderBuilder::new()
        .has_headers(true)
        .trim(csv::Trim::All)
        .from_reader(text.as_bytes());
    let header: Vec<String> = rdr
        .headers()
        .map_err(|e| DefinitionError::other(path, format!("cannot read the header row: {e}")))?
        .iter()
        .map(str::to_string)
        .collect();
    if header.first().map(String::as_str) != Some("id")
        || header.get(1).map(String::as_str) != Some("specimen")
    {
        return Err(at(
            1,
            "id",
            "the header must start with `id,specimen`, then the dimensions (diameter_mm, or width_mm,thickness_mm, ...)".into(),
        ));
    }
    for (i, h) in header.iter().enumerate().skip(2) {
        if !DIMENSION_COLUMNS.contains(&h.as_str()) {
            return Err(at(
                1,
                h,
                format!(
                    "column {} is no dimension; allowed: {}",
                    i + 1,
                    DIMENSION_COLUMNS.join(", ")
                ),
            ));
        }
        if header[..i].contains(h) {
            return Err(at(1, h, "is named twice".into()));
        }
    }
    let mut rows = Vec::new();
    for (k, rec) in rdr.records().enumerate() {
        let line = k + 2;
        let rec = rec.map_err(|e| at(line, "", format!("cannot read the row: {e}")))?;
        if rec.len() != header.len() {
            return Err(at(
                line,
                "",
                format!("has {} values, the header {}", rec.len(), header.len()),
            ));
        }
        let id = rec[0].to_string();
        if id.is_empty() {
            return Err(at(
                line,
                "id",
                "is empty: every specimen needs its id".into(),
            ));
        }
        if rows.iter().any(|r: &SeriesRow| r.id == id) {
            return Err(at(
                line,
                "id",
                format!("`{id}` is used twice in the series"),
            ));
        }
        let mut sets = Vec::new();
        for (h, v) in header.iter().zip(rec.iter()).skip(2) {
            if v.is_empty() {
                // An optional final dimension not measured (yet).
                if h.starts_with("final_") {
                    continue;
                }
                return Err(at(
                    line,
                    h,
                    "is empty: give the measured dimension in mm".into(),
                ));
            }
            let x: f64 = v
                .parse()
                .map_err(|_| at(line, h, format!("`{v}` is not a number of mm")))?;
            sets.push(format!("{h}={x:?}"));
        }
        let row = SeriesRow {
            row: (k + 1) as u32,
            line,
            id,
            specimen: rec[1].to_string(),
            sets,
        };
        // The definition with these dimensions must be valid (geometry,
        // positive, final below original).
        super::load_with_sets(&row.specimen, dirs.clone(), &row.sets).map_err(|e| {
            let field = e.field.clone().unwrap_or_else(|| "specimen".into());
            at(
                line,
                &field,
                format!(
                    "specimen `{}` with this row's dimensions: {}",
                    row.specimen, e
                ),
            )
        })?;
        rows.push(row);
    }
    if rows.is_empty() {
        return Err(DefinitionError::other(
            path,
            "the series holds no specimen (only a header)",
        ));
    }
    Ok(Series {
        name,
        path: path.to_path_buf(),
        rows,
    })
}
