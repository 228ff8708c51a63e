//! The text of an export: physical lines, cells under a delimiter, the
//! header (and which delimiter it is written with), numbers with a decimal
//! point or, in `;`- and tab-separated files, a decimal comma, and the data
//! records with their 1-based physical lines.

use std::path::Path;

use super::ImportError;
use super::error::shown;
use super::units;

/// The delimiters tried, in this order, when searching the header.
pub const DELIMITERS: [u8; 3] = [b',', b';', b'\t'];

/// The largest |strain| read (1000 %): metals break below 100 %
/// engineering strain and elastomers below about 800 %; beyond it the
/// column is in the wrong unit or not a strain, and sums of squares of
/// such values overflow the modulus fit into NaN.
pub const MAX_ABS_STRAIN: f64 = 10.0;
/// The largest |stress| read, MPa (100 GPa): above the ideal strength of
/// any engineering material (about E/10; 21 GPa for steel), so a larger
/// value is a unit error (Pa read as MPa) or garbage.
pub const MAX_ABS_STRESS_MPA: f64 = 1e5;

/// The longest physical line read, bytes. A row of an instrument export
/// is well under 1 KiB (Bluehill's widest, 12 columns, is about 150 bytes);
/// a longer line is not a CSV row, and splitting it into cells would take
/// memory many times its size.
pub const MAX_LINE_BYTES: usize = 1 << 20;

/// Reads `path` whole, in fixed chunks, checking each physical line's
/// length as it comes: it fails at the first line longer than
/// [`MAX_LINE_BYTES`] (its 1-based number) without reading further, so a
/// 200 MB single line costs at most 1 MiB and one 64 KiB buffer.
pub fn read_checked(path: &Path) -> Result<Vec<u8>, ImportError> {
    use std::io::Read;
    let io = |source| ImportError::Io {
        file: path.to_path_buf(),
        source,
    };
    let mut f = std::fs::File::open(path).map_err(io)?;
    let mut out = Vec::new();
    let mut buf = [0u8; 1 << 16];
    let (mut line, mut len, mut after_cr) = (1usize, 0usize, false);
    loop {
        let n = f.read(&mut buf).map_err(io)?;
        if n == 0 {
            return Ok(out);
        }
        for &b in &buf[..n] {
            match b {
                b'\n' if after_cr => after_cr = false,
                b'\n' | b'\r' => {
                    line += 1;
                    len = 0;
                    after_cr = b == b'\r';
                }
                _ => {
                    after_cr = false;
                    len += 1;
                    if len > MAX_LINE_BYTES {
                        return Err(ImportError::LongLine {
                            file: path.to_path_buf(),
                            line,
                            max: MAX_LINE_BYTES,
                        });
                    }
                }
            }
        }
        out.extend_from_slice(&buf[..n]);
    }
}

/// Physical lines of `text` (line ends stripped) with the byte offset where
/// each starts. A line ends at `\n`, `\r\n` or a lone `\r` (classic Mac
/// exports), as the csv crate's records do.
pub fn physical_lines(text: &str) -> Vec<(usize, &str)> {
    let mut lines: Vec<(usize, &str)> = Vec::new();
    let bytes = text.as_bytes();
    let (mut start, mut i) = (0, 0);
    while i < bytes.len() {
        match bytes[i] {
            b'\n' => {
                lines.push((start, &text[start..i]));
                i += 1;
                start = i;
            }
            b'\r' => {
                lines.push((start, &text[start..i]));
                i += if bytes.get(i + 1) == Some(&b'\n') {
                    2
                } else {
                    1
                };
                start = i;
            }
            _ => i += 1,
        }
    }
    if start < bytes.len() {
        lines.push((start, &text[start..]));
    }
    lines
}

/// The cells of one line parsed as a record with delimiter `delim`, trimmed.
pub fn cells_of(line: &str, delim: u8) -> Vec<String> {
    let mut rdr = csv::ReaderBuilder::new()
        .has_headers(false)
        .flexible(true)
        .delimiter(delim)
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
pub fn find_column(cells: &[String], name: &str) -> Option<usize> {
    let name = name.trim();
    cells.iter().position(|c| c == name).or_else(|| {
        let lower = name.to_lowercase();
        cells.iter().position(|c| c.to_lowercase() == lower)
    })
}

/// A number in `cell`: as Rust parses it, or, when `decimal_comma`, with
/// one comma as the decimal point (`12,5`, `-1,2e-3`) and no point.
/// Returns the value and whether the comma was used.
pub fn number(cell: &str, decimal_comma: bool) -> Option<(f64, bool)> {
    if let Ok(x) = cell.parse::<f64>() {
        return Some((x, false));
    }
    if decimal_comma && !cell.contains('.') && cell.matches(',').count() == 1 {
        return cell
            .replace(',', ".")
            .parse::<f64>()
            .ok()
            .map(|x| (x, true));
    }
    None
}

/// The header: its 0-based line, its cells, and the delimiter that splits it.
pub struct Header {
    /// 0-based line index.
    pub index: usize,
    /// Its cells.
    pub cells: Vec<String>,
    /// The delimiter.
    pub delim: u8,
}

/// The header given by `skip_rows = Some(skip)`: line `skip` (0-based),
/// split by the first delimiter under which it holds every `wanted` column
/// (`,` if none does).
pub fn skipped_header(
    file: &Path,
    lines: &[(usize, &str)],
    skip: usize,
    wanted: &[String],
) -> Result<Header, ImportError> {
    let Some(&(_, l)) = lines.get(skip) else {
        return Err(ImportError::SkipPastEnd {
            file: file.to_path_buf(),
            skip,
            lines: lines.len(),
        });
    };
    let delim = DELIMITERS
        .into_iter()
        .find(|&d| {
            let cells = cells_of(l, d);
            wanted.iter().all(|w| find_column(&cells, w).is_some())
        })
        .unwrap_or(b',');
    Ok(Header {
        index: skip,
        cells: cells_of(l, delim),
        delim,
    })
}

/// The header found by searching: for each delimiter in turn, the first
/// line holding every `wanted` column; else the first line holding some
/// under `,` (so that the error lists what it has).
pub fn searched_header(
    file: &Path,
    lines: &[(usize, &str)],
    wanted: &[String],
) -> Result<Header, ImportError> {
    let lower: Vec<String> = wanted.iter().map(|w| w.to_lowercase()).collect();
    let mut partial = None;
    for delim in DELIMITERS {
        for (i, &(_, l)) in lines.iter().enumerate() {
            // Cheap substring filter before parsing the line.
            let ll = l.to_lowercase();
            if !lower.iter().any(|w| ll.contains(w.as_str())) {
                continue;
            }
            let cells = cells_of(l, delim);
            let hits = wanted
                .iter()
                .filter(|w| find_column(&cells, w).is_some())
                .count();
            if hits == wanted.len() {
                return Ok(Header {
                    index: i,
                    cells,
                    delim,
                });
            }
            if hits > 0 && partial.is_none() {
                partial = Some(Header {
                    index: i,
                    cells,
                    delim,
                });
            }
        }
    }
    partial.ok_or_else(|| ImportError::NoHeader {
        file: file.to_path_buf(),
        wanted: wanted.to_vec(),
        lines: lines.len(),
        candidate: header_candidate(lines),
    })
}

/// The first line that looks like a header (two or more cells, none empty
/// or a number): its 1-based line and its cells.
fn header_candidate(lines: &[(usize, &str)]) -> Option<(usize, Vec<String>)> {
    lines.iter().enumerate().find_map(|(i, &(_, l))| {
        DELIMITERS.into_iter().find_map(|d| {
            let cells = cells_of(l, d);
            let looks = cells.len() >= 2
                && cells
                    .iter()
                    .all(|c| !c.is_empty() && c.parse::<f64>().is_err());
            looks.then(|| (i + 1, cells))
        })
    })
}

/// The header fields of the `wanted` columns and their names as written in
/// the header; an error naming every missing column.
pub fn header_columns(
    file: &Path,
    header_line: usize,
    wanted: &[String],
    header: &[String],
) -> Result<([usize; 2], [String; 2]), ImportError> {
    let mut idx = [0usize; 2];
    let mut missing = Vec::new();
    for (k, w) in wanted.iter().enumerate() {
        match find_column(header, w) {
            Some(j) => idx[k] = j,
            None => missing.push(w.clone()),
        }
    }
    if !missing.is_empty() {
        return Err(ImportError::MissingColumn {
            file: file.to_path_buf(),
            line: header_line,
            missing,
            available: header.to_vec(),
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

/// Where the data are and how they are written.
pub struct Layout<'a> {
    /// The file, for messages.
    pub file: &'a Path,
    /// The whole text.
    pub text: &'a str,
    /// Its physical lines.
    pub lines: &'a [(usize, &'a str)],
    /// 1-based line of the header.
    pub header_line: usize,
    /// Fields (0-based) of the x and y columns.
    pub idx: [usize; 2],
    /// Their names as written in the header.
    pub col_names: [String; 2],
    /// The delimiter.
    pub delim: u8,
}

/// Raw data read after the header.
pub struct RawData {
    /// x and y cells, as numbers, times the scales.
    pub xy: (Vec<f64>, Vec<f64>),
    /// 1-based line of the first data row.
    pub first_data_line: usize,
    /// True if some cell was read with a decimal comma.
    pub decimal_comma: bool,
}

/// True if the requested cells of `rec` make a units row: each empty or a
/// unit ([`units::looks_like_unit`]), not all empty.
fn is_units_row(rec: &csv::ByteRecord, idx: &[usize; 2]) -> bool {
    let cells: Vec<String> = idx
        .iter()
        .map(|&i| {
            String::from_utf8_lossy(rec.get(i).unwrap_or_default())
                .trim()
                .to_string()
        })
        .collect();
    cells.iter().any(|c| !c.is_empty())
        && cells
            .iter()
            .all(|c| c.is_empty() || (c.parse::<f64>().is_err() && units::looks_like_unit(c)))
}

/// Reads the records after the header. At the first non-blank record,
/// `scales` is called with the units row (its line and its two cells) if
/// that record is one, else `None`, and gives the factors from the raw x
/// and y cells to strain and MPa.
pub fn read_data(
    l: &Layout<'_>,
    scales: impl FnOnce(Option<(usize, [String; 2])>) -> Result<(f64, f64), ImportError>,
) -> Result<RawData, ImportError> {
    let start = l.lines.get(l.header_line).map_or(l.text.len(), |&(o, _)| o);
    let mut rdr = csv::ReaderBuilder::new()
        .has_headers(false)
        .flexible(true)
        .delimiter(l.delim)
        .trim(csv::Trim::All)
        .from_reader(&l.text.as_bytes()[start..]);
    let comma = l.delim != b',';
    let mut rec = csv::ByteRecord::new();
    let (mut xs, mut ys) = (Vec::new(), Vec::new());
    let mut first_data_line = None;
    let mut decimal_comma = false;
    let mut scales = Some(scales);
    let mut factors = (1.0, 1.0);
    loop {
        let more = rdr
            .read_byte_record(&mut rec)
            .map_err(|e| ImportError::Csv {
                file: l.file.to_path_buf(),
                line: e.position().map_or(l.header_line + 1, |p| {
                    line_at(l.text, l.lines, start + p.byte() as usize)
                }),
                message: e.to_string(),
            })?;
        if !more {
            break;
        }
        let line = rec.position().map_or(l.header_line + 1, |p| {
            line_at(l.text, l.lines, start + p.byte() as usize)
        });
        if rec
            .iter()
            .all(|c| c.iter().all(|b| b.is_ascii_whitespace()))
        {
            continue;
        }
        if let Some(f) = scales.take() {
            if is_units_row(&rec, &l.idx) {
                let cell = |k: usize| {
                    String::from_utf8_lossy(rec.get(l.idx[k]).unwrap_or_default())
                        .trim()
                        .to_string()
                };
                factors = f(Some((line, [cell(0), cell(1)])))?;
                continue;
            }
            factors = f(None)?;
        }
        let mut v = [0.0; 2];
        for (k, slot) in v.iter_mut().enumerate() {
            let (x, c) = cell_value(l, line, &rec, k, comma)?;
            decimal_comma |= c;
            *slot = x;
        }
        let (x, y) = (v[0] * factors.0, v[1] * factors.1);
        for (k, what, value, max) in [
            (0, "strain", x, MAX_ABS_STRAIN),
            (1, "stress", y, MAX_ABS_STRESS_MPA),
        ] {
            if !(value.abs() <= max) {
                let cell = String::from_utf8_lossy(rec.get(l.idx[k]).unwrap_or_default());
                return Err(ImportError::OutOfRange {
                    file: l.file.to_path_buf(),
                    line,
                    column: l.col_names[k].clone(),
                    text: shown(cell.trim()),
                    what,
                    value,
                    max,
                });
            }
        }
        first_data_line.get_or_insert(line);
        xs.push(x);
        ys.push(y);
    }
    let Some(first_data_line) = first_data_line else {
        return Err(ImportError::EmptyData {
            file: l.file.to_path_buf(),
            header_line: l.header_line,
        });
    };
    Ok(RawData {
        xy: (xs, ys),
        first_data_line,
        decimal_comma,
    })
}

/// The finite number in column `k` of the record `rec` on line `line`;
/// an error if it is missing, empty or not one. Also says whether a
/// decimal comma was read.
fn cell_value(
    l: &Layout<'_>,
    line: usize,
    rec: &csv::ByteRecord,
    k: usize,
    comma: bool,
) -> Result<(f64, bool), ImportError> {
    let file = l.file.to_path_buf();
    let column = l.col_names[k].clone();
    let field = l.idx[k];
    let Some(cell) = rec.get(field) else {
        return Err(ImportError::ShortRow {
            file,
            line,
            column,
            field: field + 1,
            fields: rec.len(),
        });
    };
    let cell = String::from_utf8_lossy(cell);
    let cell = cell.trim();
    if cell.is_empty() {
        return Err(ImportError::EmptyCell { file, line, column });
    }
    match number(cell, comma) {
        Some((x, c)) if x.is_finite() => Ok((x, c)),
        Some(_) => Err(ImportError::NonFinite {
            file,
            line,
            column,
            text: shown(cell),
        }),
        None => Err(ImportError::NotANumber {
            file,
            line,
            column,
            text: shown(cell),
        }),
    }
}
