//! The metadata block of an export: the `key,value,unit` rows before the
//! header (Bluehill writes `Specimen properties : Diameter,10,mm,,`), and
//! the specimen cross-section and gauge length they state. A value with no
//! unit is in mm (mm^2 for an area); an area beside the dimensions must
//! agree with them within 0.5 % (S0 from the measured dimensions, ISO
//! 6892-1 3.1.3). The keys it reads and its rules: see
//! docs/guide/analyze-export.md, "How the file is read".

use std::path::Path;

use super::ImportError;
use super::units::{self, Quantity};
use crate::specimen::Section;

/// One row of the metadata block, as written.
#[derive(Debug, Clone, PartialEq)]
pub struct MetaEntry {
    /// 1-based line.
    pub line: usize,
    /// The key (first cell), trimmed.
    pub key: String,
    /// The value (second cell), trimmed.
    pub value: String,
    /// The unit (third cell), trimmed; may be empty.
    pub unit: String,
}

/// What the metadata says about the specimen.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Metadata {
    /// Every `key,value` row before the header.
    pub entries: Vec<MetaEntry>,
    /// The cross-section and the lines it comes from.
    pub section: Option<(Section, Vec<usize>)>,
    /// The extensometer gauge length, mm, and its line.
    pub gauge_length_mm: Option<(f64, usize)>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Field {
    Diameter,
    OuterDiameter,
    Wall,
    Width,
    Thickness,
    Area,
    GaugeLength,
}

impl Field {
    fn of(key: &str) -> Option<Field> {
        let k = key
            .to_lowercase()
            .split_whitespace()
            .collect::<Vec<_>>()
            .join(" ");
        Some(match k.as_str() {
            "diameter" | "specimen diameter" | "original diameter" | "d0" => Field::Diameter,
            "outer diameter" | "outside diameter" | "tube outer diameter" => Field::OuterDiameter,
            "wall thickness" | "tube wall thickness" | "wall" => Field::Wall,
            "width" | "specimen width" | "original width" | "b0" => Field::Width,
            "thickness" | "specimen thickness" | "original thickness" | "a0" => Field::Thickness,
            "area"
            | "specimen area"
            | "cross-sectional area"
            | "cross sectional area"
            | "cross-section"
            | "original cross-section"
            | "original cross-sectional area"
            | "s0" => Field::Area,
            "gauge length"
            | "extensometer gauge length"
            | "extensometer length"
            | "initial gauge length"
            | "le" => Field::GaugeLength,
            _ => return None,
        })
    }
}

/// Splits `Width (mm)` into `Width` and `mm`; a key without a bracketed
/// unit comes back whole.
fn key_and_unit(raw: &str) -> (&str, Option<&str>) {
    let k = raw.rsplit(':').next().unwrap_or(raw).trim();
    if let Some(close) = k.chars().last().filter(|c| *c == ')' || *c == ']') {
        let open = if close == ')' { '(' } else { '[' };
        if let Some(at) = k.rfind(open) {
            return (k[..at].trim(), Some(&k[at..]));
        }
    }
    (k, None)
}

/// Reads the metadata rows `rows` (1-based line, cells) of `file`;
/// `number` parses a cell (decimal commas as the data).
pub fn read(
    file: &Path,
    rows: &[(usize, Vec<String>)],
    number: impl Fn(&str) -> Option<f64>,
) -> Result<Metadata, ImportError> {
    let bad = |line: usize, key: &str, message: String| ImportError::BadMetadata {
        file: file.to_path_buf(),
        line,
        key: key.to_string(),
        message,
    };
    let mut md = Metadata::default();
    let mut found: Vec<(Field, f64, usize)> = Vec::new();
    for (line, cells) in rows {
        let (Some(raw_key), Some(value)) = (cells.first(), cells.get(1)) else {
            continue;
        };
        if raw_key.is_empty() || value.is_empty() {
            continue;
        }
        let unit_cell = cells.get(2).cloned().unwrap_or_default();
        md.entries.push(MetaEntry {
            line: *line,
            key: raw_key.clone(),
            value: value.clone(),
            unit: unit_cell.clone(),
        });
        let (key, key_unit) = key_and_unit(raw_key);
        let Some(field) = Field::of(key) else {
            continue;
        };
        let v = number(value)
            .ok_or_else(|| bad(*line, raw_key, format!("`{value}` is not a number")))?;
        let q = if field == Field::Area {
            Quantity::Area
        } else {
            Quantity::Length
        };
        let unit_text = if unit_cell.is_empty() {
            key_unit.unwrap_or("")
        } else {
            unit_cell.as_str()
        };
        let factor = if unit_text.is_empty() {
            1.0
        } else {
            units::parse(q, unit_text)
                .ok_or_else(|| {
                    bad(
                        *line,
                        raw_key,
                        format!(
                            "unit `{unit_text}` is not a unit of {}; allowed: {}",
                            q.name(),
                            q.allowed()
                        ),
                    )
                })?
                .factor
        };
        if let Some((_, _, first)) = found.iter().find(|(f, _, _)| *f == field) {
            return Err(bad(
                *line,
                raw_key,
                format!("given twice (first on line {first})"),
            ));
        }
        found.push((field, v * factor, *line));
    }
    md.gauge_length_mm = lookup(&found, Field::GaugeLength);
    md.section = section_of(&found, &bad)?;
    if let Some((s, lines)) = &md.section
        && let Err((key, why)) = s.check()
    {
        return Err(bad(lines[0], key, why));
    }
    if let Some((g, line)) = md.gauge_length_mm
        && !(g > 0.0 && g.is_finite())
    {
        return Err(bad(
            line,
            "gauge length",
            format!("must be a positive number of mm, got {g}"),
        ));
    }
    Ok(md)
}

type Bad<'a> = dyn Fn(usize, &str, String) -> ImportError + 'a;

/// The value and line of `field` among the `found` fields.
fn lookup(found: &[(Field, f64, usize)], field: Field) -> Option<(f64, usize)> {
    found
        .iter()
        .find(|(g, _, _)| *g == field)
        .map(|&(_, v, l)| (v, l))
}

/// The section the found fields describe (see the module doc).
fn section_of(
    found: &[(Field, f64, usize)],
    bad: &Bad<'_>,
) -> Result<Option<(Section, Vec<usize>)>, ImportError> {
    let get = |f: Field| lookup(found, f);
    let diameter = get(Field::OuterDiameter).or(get(Field::Diameter));
    let dims = match (
        get(Field::Width),
        get(Field::Thickness),
        diameter,
        get(Field::Wall),
    ) {
        (Some(_), None, _, _) | (None, Some(_), _, _) => {
            let (line, key) = match get(Field::Width) {
                Some((_, l)) => (l, "width"),
                None => (get(Field::Thickness).map_or(0, |t| t.1), "thickness"),
            };
            return Err(bad(
                line,
                key,
                "a rectangular section needs both width and thickness".into(),
            ));
        }
        (Some(w), Some(t), Some(d), _) => {
            return Err(bad(
                d.1,
                "diameter",
                format!(
                    "the metadata gives both a width and thickness (lines {} and {}) and a diameter: which shape is it?",
                    w.1, t.1
                ),
            ));
        }
        (Some(w), Some(t), None, _) => Some((
            Section::Rectangular {
                width_mm: w.0,
                thickness_mm: t.0,
            },
            vec![w.1, t.1],
        )),
        (None, None, Some(d), Some(a)) => Some((
            Section::Tube {
                outer_diameter_mm: d.0,
                wall_thickness_mm: a.0,
            },
            vec![d.1, a.1],
        )),
        (None, None, None, Some(a)) => {
            return Err(bad(
                a.1,
                "wall thickness",
                "a tube needs its outer diameter too".into(),
            ));
        }
        (None, None, Some(d), None) => Some((Section::Round { diameter_mm: d.0 }, vec![d.1])),
        (None, None, None, None) => None,
    };
    match (dims, get(Field::Area)) {
        (Some((s, lines)), Some((a, line))) => {
            let from_dims = s.area_mm2();
            if (a - from_dims).abs() > 0.005 * from_dims.abs() {
                return Err(bad(
                    line,
                    "area",
                    format!(
                        "{a} mm^2 disagrees with the {} dimensions (S0 = {from_dims:.4} mm^2) by more than 0.5 %",
                        s.name()
                    ),
                ));
            }
            Ok(Some((s, lines)))
        }
        (Some(d), None) => Ok(Some(d)),
        (None, Some((a, line))) => Ok(Some((Section::Area { area_mm2: a }, vec![line]))),
        (None, None) => Ok(None),
    }
}
