//! Foreign curves: reads a stress-strain or force-extension curve from
//! someone else's CSV file (a test machine's export, a published data set)
//! into strain and stress in MPa for [`analyze_tensile`](super::analyze_tensile).
//!
//! This module owns finding the header line (after an optional preamble),
//! picking the requested columns, converting units (ksi, Pa; kN, m) and the
//! force-extension to stress-strain conversion (round bar of diameter D,
//! extensometer gauge length L), and the errors that name the file, the line,
//! the column and the offending cell. It does no analysis.
//!
//! Rules:
//! * Line numbers are 1-based physical lines of the file.
//! * Header: with `skip_rows = Some(n)` it is line n + 1. Otherwise it is the
//!   first line that, parsed as one CSV record, holds every requested column
//!   name (cells trimmed; an exact match wins, else a case-insensitive one).
//!   Preamble lines may have any number of fields, quotes or braces: each
//!   line is parsed on its own while searching.
//! * Data: every record after the header. A record whose cells are all empty
//!   (a blank line, `,,`) is skipped; otherwise each requested cell must hold
//!   a finite number. Other columns are not looked at.

use std::f64::consts::PI;
use std::path::{Path, PathBuf};

/// 1 ksi in MPa.
pub const MPA_PER_KSI: f64 = 6.894757;

/// Unit of a stress column.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, clap::ValueEnum)]
pub enum StressUnit {
    /// Megapascal (N/mm^2).
    #[default]
    Mpa,
    /// Kilo-pound per square inch (6.894757 MPa).
    Ksi,
    /// Pascal.
    Pa,
}

impl StressUnit {
    /// MPa per unit.
    pub fn to_mpa(self) -> f64 {
        match self {
            StressUnit::Mpa => 1.0,
            StressUnit::Ksi => MPA_PER_KSI,
            StressUnit::Pa => 1e-6,
        }
    }
}

/// Unit of a force column.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, clap::ValueEnum)]
pub enum ForceUnit {
    /// Newton.
    N,
    /// Kilonewton.
    #[default]
    Kn,
}

impl ForceUnit {
    /// Newton per unit.
    pub fn to_n(self) -> f64 {
        match self {
            ForceUnit::N => 1.0,
            ForceUnit::Kn => 1e3,
        }
    }
}

/// Unit of an extension column.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, clap::ValueEnum)]
pub enum LengthUnit {
    /// Millimetre.
    #[default]
    Mm,
    /// Metre.
    M,
}

impl LengthUnit {
    /// Millimetre per unit.
    pub fn to_mm(self) -> f64 {
        match self {
            LengthUnit::Mm => 1.0,
            LengthUnit::M => 1e3,
        }
    }
}

/// Which columns hold the curve, and how to turn them into strain and stress.
#[derive(Debug, Clone, PartialEq)]
pub enum CurveColumns {
    /// Engineering strain (dimensionless) and engineering stress columns.
    StressStrain {
        /// Name of the strain column.
        strain: String,
        /// Name of the stress column.
        stress: String,
        /// Unit of the stress column.
        stress_unit: StressUnit,
    },
    /// Force and extensometer extension of a round bar.
    ForceExtension {
        /// Name of the force column.
        force: String,
        /// Name of the extension column.
        extension: String,
        /// Unit of the force column.
        force_unit: ForceUnit,
        /// Unit of the extension column.
        extension_unit: LengthUnit,
        /// Bar diameter D, mm (area pi D^2 / 4).
        diameter_mm: f64,
        /// Extensometer gauge length L, mm (strain = extension / L).
        gauge_length_mm: f64,
    },
}

impl CurveColumns {
    /// The two column names, x (strain or extension) first.
    fn names(&self) -> [&str; 2] {
        match self {
            CurveColumns::StressStrain { strain, stress, .. } => [strain, stress],
            CurveColumns::ForceExtension {
                force, extension, ..
            } => [extension, force],
        }
    }
}

/// A curve read from a file: engineering strain and stress in MPa.
#[derive(Debug, Clone, PartialEq)]
pub struct Curve {
    /// Engineering strain, dimensionless.
    pub strain: Vec<f64>,
    /// Engineering stress, MPa.
    pub stress_mpa: Vec<f64>,
    /// 1-based line of the header.
    pub header_line: usize,
    /// 1-based line of the first data row.
    pub first_data_line: usize,
}

/// Why a curve could not be read. Every message names the file, and the
/// line when there is one.
#[derive(Debug, thiserror::Error)]
pub enum ImportError {
    /// The file could not be read.
    #[error("{}: cannot read: {source}", file.display())]
    Io {
        /// The file.
        file: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// No line holds all the requested columns.
    #[error("{}: no header line with the column{} {} in its {lines} lines{}", file.display(), plural(wanted.len()), quoted(wanted), candidate_hint(candidate))]
    NoHeader {
        /// The file.
        file: PathBuf,
        /// The requested column names.
        wanted: Vec<String>,
        /// Lines searched.
        lines: usize,
        /// The first line that looks like a header (several cells, none of
        /// them a number), with its cells, if there is one.
        candidate: Option<(usize, Vec<String>)>,
    },
    /// `skip_rows` skips the whole file.
    #[error("{}: skipping {skip} rows leaves no header line (the file has {lines} lines)", file.display())]
    SkipPastEnd {
        /// The file.
        file: PathBuf,
        /// Rows to skip.
        skip: usize,
        /// Lines in the file.
        lines: usize,
    },
    /// The header lacks a requested column.
    #[error("{}:{line}: no column {} in the header; its columns are {}", file.display(), quoted(missing), quoted(available))]
    MissingColumn {
        /// The file.
        file: PathBuf,
        /// 1-based line of the header.
        line: usize,
        /// The requested columns it lacks.
        missing: Vec<String>,
        /// The columns the header has, as written.
        available: Vec<String>,
    },
    /// A header but no data row.
    #[error("{}: no data rows after the header on line {header_line}", file.display())]
    EmptyData {
        /// The file.
        file: PathBuf,
        /// 1-based line of the header.
        header_line: usize,
    },
    /// A data row too short to hold a requested column.
    #[error("{}:{line}: the row has {fields} field{}, too few for column `{column}` (field {field})", file.display(), plural(*fields))]
    ShortRow {
        /// The file.
        file: PathBuf,
        /// 1-based line.
        line: usize,
        /// The column, as written in the header.
        column: String,
        /// 1-based field number of the column.
        field: usize,
        /// Fields in the row.
        fields: usize,
    },
    /// An empty cell in a requested column.
    #[error("{}:{line}: column `{column}`: empty cell", file.display())]
    EmptyCell {
        /// The file.
        file: PathBuf,
        /// 1-based line.
        line: usize,
        /// The column, as written in the header.
        column: String,
    },
    /// A cell that is not a number.
    #[error("{}:{line}: column `{column}`: `{text}` is not a number", file.display())]
    NotANumber {
        /// The file.
        file: PathBuf,
        /// 1-based line.
        line: usize,
        /// The column, as written in the header.
        column: String,
        /// The cell (trimmed, shortened if long).
        text: String,
    },
    /// A NaN or infinite cell.
    #[error("{}:{line}: column `{column}`: `{text}` is not a finite number", file.display())]
    NonFinite {
        /// The file.
        file: PathBuf,
        /// 1-based line.
        line: usize,
        /// The column, as written in the header.
        column: String,
        /// The cell (trimmed).
        text: String,
    },
    /// A finite cell that is not finite once converted to strain or MPa
    /// (a huge value times the unit's scale).
    #[error("{}:{line}: column `{column}`: `{text}` is out of range: {what} is {value} after the unit conversion", file.display())]
    OutOfRange {
        /// The file.
        file: PathBuf,
        /// 1-based line.
        line: usize,
        /// The column, as written in the header.
        column: String,
        /// The cell (trimmed, shortened if long).
        text: String,
        /// `strain` or `stress`.
        what: &'static str,
        /// The converted value.
        value: f64,
    },
    /// A non-positive (or non-finite) specimen dimension.
    #[error("{}: the {what} must be a positive number of mm (got {value})", file.display())]
    BadGeometry {
        /// The file.
        file: PathBuf,
        /// `diameter` or `gauge length`.
        what: &'static str,
        /// The value given.
        value: f64,
    },
    /// The CSV reader failed.
    #[error("{}:{line}: {message}", file.display())]
    Csv {
        /// The file.
        file: PathBuf,
        /// 1-based line.
        line: usize,
        /// What the reader said.
        message: String,
    },
}

fn plural(n: usize) -> &'static str {
    if n == 1 { "" } else { "s" }
}

fn quoted(names: &[String]) -> String {
    names
        .iter()
        .map(|n| format!("`{n}`"))
        .collect::<Vec<_>>()
        .join(", ")
}

fn candidate_hint(c: &Option<(usize, Vec<String>)>) -> String {
    match c {
        Some((line, cells)) => format!(
            "; line {line} looks like a header with columns {}",
            quoted(cells)
        ),
        None => String::new(),
    }
}

/// A cell as it goes into a message: at most 40 characters.
fn shown(cell: &str) -> String {
    if cell.chars().count() <= 40 {
        cell.to_string()
    } else {
        format!("{}...", cell.chars().take(40).collect::<String>())
    }
}

/// The cells of one line parsed as a CSV record, trimmed.
fn cells_of(line: &str) -> Vec<String> {
    let mut rdr = csv::ReaderBuilder::new()
        .has_headers(false)
        .flexible(true)
        .trim(csv::Trim::All)
        .buffer_capacity(line.len().max(16))
        .from_reader(line.as_bytes());
    let mut rec = csv::ByteRecord::new();
    match rdr.read_byte_record(&mut rec) {
        Ok(true) => rec
            .iter()
            .map(|c| String::from_utf8_lossy(c).trim().to_string())
            .collect(),
        _ => Vec::new(),
    }
}

/// Index of `name` in `cells`: an exact match, else the first case-insensitive one.
fn find_column(cells: &[String], name: &str) -> Option<usize> {
    let name = name.trim();
    cells.iter().position(|c| c == name).or_else(|| {
        let lower = name.to_lowercase();
        cells.iter().position(|c| c.to_lowercase() == lower)
    })
}

/// Reads the curve `cols` from the CSV file `path`; see the module doc for
/// how the header is found.
pub fn read_curve(
    path: &Path,
    cols: &CurveColumns,
    skip_rows: Option<usize>,
) -> Result<Curve, ImportError> {
    let file = path.to_path_buf();
    let scales = curve_scales(&file, cols)?;
    let bytes = std::fs::read(path).map_err(|source| ImportError::Io {
        file: file.clone(),
        source,
    })?;
    let text = String::from_utf8_lossy(&bytes);
    let text = text.strip_prefix('\u{feff}').unwrap_or(&text);
    let lines = physical_lines(text);
    let names = cols.names();
    let wanted: Vec<String> = names.iter().map(|n| n.trim().to_string()).collect();

    // The header: its 0-based index and its cells.
    let (h, header) = match skip_rows {
        Some(skip) => skipped_header(&file, &lines, skip)?,
        None => searched_header(&file, &lines, &wanted)?,
    };
    let header_line = h + 1;
    let (idx, col_names) = header_columns(&file, header_line, &wanted, header)?;
    read_data(&file, text, &lines, header_line, &idx, &col_names, scales)
}

/// Scale factors from the raw columns (x, y) to strain and MPa; checks the
/// specimen geometry of a force-extension curve.
fn curve_scales(file: &Path, cols: &CurveColumns) -> Result<(f64, f64), ImportError> {
    let file = file.to_path_buf();
    match cols {
        CurveColumns::StressStrain { stress_unit, .. } => Ok((1.0, stress_unit.to_mpa())),
        CurveColumns::ForceExtension {
            force_unit,
            extension_unit,
            diameter_mm,
            gauge_length_mm,
            ..
        } => {
            for (what, value) in [
                ("diameter", *diameter_mm),
                ("gauge length", *gauge_length_mm),
            ] {
                if !(value > 0.0 && value.is_finite()) {
                    return Err(ImportError::BadGeometry { file, what, value });
                }
            }
            let area_mm2 = PI * diameter_mm * diameter_mm / 4.0;
            let scales = (
                extension_unit.to_mm() / gauge_length_mm,
                force_unit.to_n() / area_mm2,
            );
            // A tiny diameter or gauge length gives a zero area or an
            // infinite scale: every stress or strain would be inf or NaN.
            if !(scales.1.is_finite() && area_mm2 > 0.0) {
                return Err(ImportError::BadGeometry {
                    file,
                    what: "diameter",
                    value: *diameter_mm,
                });
            }
            if !scales.0.is_finite() {
                return Err(ImportError::BadGeometry {
                    file,
                    what: "gauge length",
                    value: *gauge_length_mm,
                });
            }
            Ok(scales)
        }
    }
}

/// Physical lines of `text` (line ends stripped) with the byte offset where
/// each starts.
fn physical_lines(text: &str) -> Vec<(usize, &str)> {
    let mut lines: Vec<(usize, &str)> = Vec::new();
    let mut offset = 0;
    for l in text.split_inclusive('\n') {
        lines.push((offset, l.trim_end_matches(['\n', '\r'])));
        offset += l.len();
    }
    lines
}

/// The header given by `skip_rows = Some(skip)`: line `skip` (0-based) and
/// its cells.
fn skipped_header(
    file: &Path,
    lines: &[(usize, &str)],
    skip: usize,
) -> Result<(usize, Vec<String>), ImportError> {
    let Some(&(_, l)) = lines.get(skip) else {
        return Err(ImportError::SkipPastEnd {
            file: file.to_path_buf(),
            skip,
            lines: lines.len(),
        });
    };
    Ok((skip, cells_of(l)))
}

/// The header found by searching: the first line holding every `wanted`
/// column, else the first holding some; its 0-based index and its cells.
fn searched_header(
    file: &Path,
    lines: &[(usize, &str)],
    wanted: &[String],
) -> Result<(usize, Vec<String>), ImportError> {
    let lower: Vec<String> = wanted.iter().map(|w| w.to_lowercase()).collect();
    let mut partial = None;
    let mut found = None;
    for (i, &(_, l)) in lines.iter().enumerate() {
        // Cheap substring filter before parsing the line.
        let ll = l.to_lowercase();
        if !lower.iter().any(|w| ll.contains(w.as_str())) {
            continue;
        }
        let cells = cells_of(l);
        let hits = wanted
            .iter()
            .filter(|w| find_column(&cells, w).is_some())
            .count();
        if hits == wanted.len() {
            found = Some((i, cells));
            break;
        }
        if hits > 0 && partial.is_none() {
            partial = Some((i, cells));
        }
    }
    match (found, partial) {
        (Some(f), _) | (None, Some(f)) => Ok(f),
        (None, None) => Err(ImportError::NoHeader {
            file: file.to_path_buf(),
            wanted: wanted.to_vec(),
            lines: lines.len(),
            candidate: header_candidate(lines),
        }),
    }
}

/// The first line that looks like a header (two or more cells, none empty
/// or a number): its 1-based line and its cells.
fn header_candidate(lines: &[(usize, &str)]) -> Option<(usize, Vec<String>)> {
    lines.iter().enumerate().find_map(|(i, &(_, l))| {
        let cells = cells_of(l);
        let looks = cells.len() >= 2
            && cells
                .iter()
                .all(|c| !c.is_empty() && c.parse::<f64>().is_err());
        looks.then_some((i + 1, cells))
    })
}

/// The header fields of the `wanted` columns and their names as written in
/// the header; an error naming every missing column.
fn header_columns(
    file: &Path,
    header_line: usize,
    wanted: &[String],
    header: Vec<String>,
) -> Result<([usize; 2], [String; 2]), ImportError> {
    let mut idx = [0usize; 2];
    let mut missing = Vec::new();
    for (k, w) in wanted.iter().enumerate() {
        match find_column(&header, w) {
            Some(j) => idx[k] = j,
            None => missing.push(w.clone()),
        }
    }
    if !missing.is_empty() {
        return Err(ImportError::MissingColumn {
            file: file.to_path_buf(),
            line: header_line,
            missing,
            available: header,
        });
    }
    let col_names = [header[idx[0]].clone(), header[idx[1]].clone()];
    Ok((idx, col_names))
}

/// The 1-based physical line holding byte `byte` of `text`, skipping the
/// blank lines that start there (the csv crate counts no blank lines, and a
/// record's position is where the blank lines before it start).
fn line_at(text: &str, lines: &[(usize, &str)], byte: usize) -> usize {
    let rest = text.as_bytes().get(byte..).unwrap_or_default();
    let byte = byte
        + rest
            .iter()
            .take_while(|b| matches!(b, b'\r' | b'\n'))
            .count();
    lines.partition_point(|&(o, _)| o <= byte)
}

/// Reads the data records after the header on line `header_line` into the
/// curve, scaling columns `idx` (x, y) by `scales`.
fn read_data(
    file: &Path,
    text: &str,
    lines: &[(usize, &str)],
    header_line: usize,
    idx: &[usize; 2],
    col_names: &[String; 2],
    scales: (f64, f64),
) -> Result<Curve, ImportError> {
    // The data, from the line after the header.
    let start = lines.get(header_line).map_or(text.len(), |&(o, _)| o);
    let mut rdr = csv::ReaderBuilder::new()
        .has_headers(false)
        .flexible(true)
        .trim(csv::Trim::All)
        .from_reader(&text.as_bytes()[start..]);
    let mut rec = csv::ByteRecord::new();
    let (mut strain, mut stress) = (Vec::new(), Vec::new());
    let mut first_data_line = None;
    loop {
        let more = rdr
            .read_byte_record(&mut rec)
            .map_err(|e| ImportError::Csv {
                file: file.to_path_buf(),
                line: e.position().map_or(header_line + 1, |p| {
                    line_at(text, lines, start + p.byte() as usize)
                }),
                message: e.to_string(),
            })?;
        if !more {
            break;
        }
        let line = rec.position().map_or(header_line + 1, |p| {
            line_at(text, lines, start + p.byte() as usize)
        });
        if rec
            .iter()
            .all(|c| c.iter().all(|b| b.is_ascii_whitespace()))
        {
            continue;
        }
        let (x, y) = row_point(file, line, &rec, idx, col_names, scales)?;
        first_data_line.get_or_insert(line);
        strain.push(x);
        stress.push(y);
    }
    let Some(first_data_line) = first_data_line else {
        return Err(ImportError::EmptyData {
            file: file.to_path_buf(),
            header_line,
        });
    };
    Ok(Curve {
        strain,
        stress_mpa: stress,
        header_line,
        first_data_line,
    })
}

/// The strain and stress (MPa) of the data record `rec` on line `line`:
/// its cells in fields `idx` times `scales`, each checked to be finite.
fn row_point(
    file: &Path,
    line: usize,
    rec: &csv::ByteRecord,
    idx: &[usize; 2],
    col_names: &[String; 2],
    scales: (f64, f64),
) -> Result<(f64, f64), ImportError> {
    let mut v = [0.0; 2];
    for k in 0..2 {
        v[k] = cell_value(file, line, rec, idx[k], &col_names[k])?;
    }
    let (x, y) = (v[0] * scales.0, v[1] * scales.1);
    for (k, what, value) in [(0, "strain", x), (1, "stress", y)] {
        if !value.is_finite() {
            let cell = String::from_utf8_lossy(rec.get(idx[k]).unwrap_or_default());
            return Err(ImportError::OutOfRange {
                file: file.to_path_buf(),
                line,
                column: col_names[k].clone(),
                text: shown(cell.trim()),
                what,
                value,
            });
        }
    }
    Ok((x, y))
}

/// The finite number in field `field` (0-based) of the record `rec` on line
/// `line`, the column `column`; an error if it is missing, empty or not one.
fn cell_value(
    file: &Path,
    line: usize,
    rec: &csv::ByteRecord,
    field: usize,
    column: &str,
) -> Result<f64, ImportError> {
    let file = file.to_path_buf();
    let Some(cell) = rec.get(field) else {
        return Err(ImportError::ShortRow {
            file,
            line,
            column: column.to_string(),
            field: field + 1,
            fields: rec.len(),
        });
    };
    let cell = String::from_utf8_lossy(cell);
    let cell = cell.trim();
    if cell.is_empty() {
        return Err(ImportError::EmptyCell {
            file,
            line,
            column: column.to_string(),
        });
    }
    match cell.parse::<f64>() {
        Ok(x) if x.is_finite() => Ok(x),
        Ok(_) => Err(ImportError::NonFinite {
            file,
            line,
            column: column.to_string(),
            text: shown(cell),
        }),
        Err(_) => Err(ImportError::NotANumber {
            file,
            line,
            column: column.to_string(),
            text: shown(cell),
        }),
    }
}

#[cfg(test)]
mod tests;
