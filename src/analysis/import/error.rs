//! Why an export could not be read: [`ImportError`], whose every message
//! names the file, and the line and column when there are ones.

use std::path::PathBuf;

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
    /// A physical line too long to be a row of an export.
    #[error("{}:{line}: the line is longer than {max} bytes: not a row of a CSV export (a line end missing, or a binary file?)", file.display())]
    LongLine {
        /// The file.
        file: PathBuf,
        /// 1-based line.
        line: usize,
        /// The limit, bytes.
        max: usize,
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
    #[error("{}:{line}: column `{column}`: `{text}` is out of range: {what} is {value:e} after the unit conversion, outside |{what}| <= {max:e}{} (check the column's unit)", file.display(), if *what == "stress" { " MPa" } else { "" })]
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
        /// The largest magnitude allowed (MPa for stress).
        max: f64,
    },
    /// A non-positive (or non-finite) specimen dimension.
    #[error("{}: the {what} must be a positive number of mm (got {value})", file.display())]
    BadGeometry {
        /// The file.
        file: PathBuf,
        /// The dimension (`diameter`, `width`, ..., `gauge length`).
        what: &'static str,
        /// The value given.
        value: f64,
    },
    /// A units-row (or header) cell that names no unit of the column's quantity.
    #[error("{}:{line}: column `{column}`: `{text}` is not a unit of {quantity}; allowed: {} (or give {option})", file.display(), super::units::allowed(quantity))]
    UnknownUnit {
        /// The file.
        file: PathBuf,
        /// 1-based line of the units row.
        line: usize,
        /// The column, as written in the header.
        column: String,
        /// The cell, trimmed.
        text: String,
        /// `strain`, `stress`, `force` or `length`.
        quantity: &'static str,
        /// The option that would set the unit (`--stress-unit`).
        option: &'static str,
    },
    /// The file's unit for a column contradicts the unit option given.
    #[error("{}:{line}: column `{column}`: the {place} says {file_unit} but {option}; drop the option or correct the file", file.display())]
    UnitConflict {
        /// The file.
        file: PathBuf,
        /// 1-based line of the units row or header.
        line: usize,
        /// The column, as written in the header.
        column: String,
        /// `units row` or `header`.
        place: &'static str,
        /// The file's unit.
        file_unit: &'static str,
        /// The option as given (`--stress-unit ksi`).
        option: String,
    },
    /// A force-extension curve without its cross-section or gauge length.
    #[error("{}: no {what}: give {options}, or put it in the metadata block before the header ({keys})", file.display())]
    MissingGeometry {
        /// The file.
        file: PathBuf,
        /// `cross-section` or `gauge length`.
        what: &'static str,
        /// The options that give it.
        options: &'static str,
        /// The metadata keys that give it.
        keys: &'static str,
    },
    /// A metadata row that says something servotest reads, wrongly.
    #[error("{}:{line}: metadata `{key}`: {message}", file.display())]
    BadMetadata {
        /// The file.
        file: PathBuf,
        /// 1-based line.
        line: usize,
        /// The key, as written.
        key: String,
        /// What is wrong and what is allowed.
        message: String,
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

pub(super) fn plural(n: usize) -> &'static str {
    if n == 1 { "" } else { "s" }
}

pub(super) fn quoted(names: &[String]) -> String {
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
pub(super) fn shown(cell: &str) -> String {
    if cell.chars().count() <= 40 {
        cell.to_string()
    } else {
        format!("{}...", cell.chars().take(40).collect::<String>())
    }
}
