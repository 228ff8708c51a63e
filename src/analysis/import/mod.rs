//! Foreign curves: reads a stress-strain or force-extension curve from
//! someone else's CSV file (a test machine's export, a published data set)
//! into strain and stress in MPa for [`analyze_tensile`](super::analyze_tensile).
//!
//! This module owns finding the header line (after an optional metadata
//! block), the delimiter and decimal mark, picking the requested columns,
//! the units (from an option, a units row, the header or the default), the
//! specimen cross-section and gauge length (from options or the metadata,
//! `metadata`), the force-extension to stress-strain conversion, and the
//! errors that name the file, the line, the column and the offending cell.
//! It does no analysis. The layout it reads (an Instron Bluehill export)
//! and its rules for the header, decimal comma, units row and data: see
//! docs/guide/analyze-export.md, "How the file is read".

mod error;
mod metadata;
mod reader;
mod units;

use std::path::Path;

pub use error::ImportError;
pub use metadata::MetaEntry;
use reader::{Header, Layout};
use units::{Quantity, Unit};

use crate::specimen::Section;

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

/// Unit of a strain column.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, clap::ValueEnum)]
pub enum StrainUnit {
    /// Dimensionless (mm/mm).
    #[default]
    Ratio,
    /// Percent.
    Pct,
}

impl StressUnit {
    fn unit(self) -> Unit {
        let name = match self {
            StressUnit::Mpa => "MPa",
            StressUnit::Ksi => "ksi",
            StressUnit::Pa => "Pa",
        };
        Unit {
            name,
            factor: self.to_mpa(),
        }
    }
}

impl ForceUnit {
    fn unit(self) -> Unit {
        let name = match self {
            ForceUnit::N => "N",
            ForceUnit::Kn => "kN",
        };
        Unit {
            name,
            factor: self.to_n(),
        }
    }
}

impl LengthUnit {
    fn unit(self) -> Unit {
        let name = match self {
            LengthUnit::Mm => "mm",
            LengthUnit::M => "m",
        };
        Unit {
            name,
            factor: self.to_mm(),
        }
    }
}

impl StrainUnit {
    fn unit(self) -> Unit {
        match self {
            StrainUnit::Ratio => Unit {
                name: "1",
                factor: 1.0,
            },
            StrainUnit::Pct => Unit {
                name: "%",
                factor: 0.01,
            },
        }
    }
}

/// What to read from an export: the columns, the unit options (`None`:
/// from the file, else the default) and, for force-extension, the
/// cross-section and gauge length options (`None`: from the metadata).
#[derive(Debug, Clone, PartialEq)]
pub enum ExportColumns {
    /// Engineering strain and engineering stress columns.
    StressStrain {
        /// Name of the strain column.
        strain: String,
        /// Name of the stress column.
        stress: String,
        /// Unit of the strain column, if given.
        strain_unit: Option<StrainUnit>,
        /// Unit of the stress column, if given.
        stress_unit: Option<StressUnit>,
    },
    /// Force and extensometer extension.
    ForceExtension {
        /// Name of the force column.
        force: String,
        /// Name of the extension column.
        extension: String,
        /// Unit of the force column, if given.
        force_unit: Option<ForceUnit>,
        /// Unit of the extension column, if given.
        extension_unit: Option<LengthUnit>,
        /// The original cross-section S0, if given.
        section: Option<Section>,
        /// Extensometer gauge length Le, mm, if given.
        gauge_length_mm: Option<f64>,
    },
}

impl From<&CurveColumns> for ExportColumns {
    fn from(c: &CurveColumns) -> Self {
        match c.clone() {
            CurveColumns::StressStrain {
                strain,
                stress,
                stress_unit,
            } => ExportColumns::StressStrain {
                strain,
                stress,
                strain_unit: Some(StrainUnit::Ratio),
                stress_unit: Some(stress_unit),
            },
            CurveColumns::ForceExtension {
                force,
                extension,
                force_unit,
                extension_unit,
                diameter_mm,
                gauge_length_mm,
            } => ExportColumns::ForceExtension {
                force,
                extension,
                force_unit: Some(force_unit),
                extension_unit: Some(extension_unit),
                section: Some(Section::Round { diameter_mm }),
                gauge_length_mm: Some(gauge_length_mm),
            },
        }
    }
}

impl ExportColumns {
    /// The two column names, x (strain or extension) first.
    fn names(&self) -> [&str; 2] {
        match self {
            ExportColumns::StressStrain { strain, stress, .. } => [strain, stress],
            ExportColumns::ForceExtension {
                force, extension, ..
            } => [extension, force],
        }
    }

    /// Per column (x, y): its quantity, the option's unit and the option's flag.
    fn unit_options(&self) -> [(Quantity, Option<Unit>, &'static str); 2] {
        match self {
            ExportColumns::StressStrain {
                strain_unit,
                stress_unit,
                ..
            } => [
                (
                    Quantity::Strain,
                    strain_unit.map(StrainUnit::unit),
                    "--strain-unit",
                ),
                (
                    Quantity::Stress,
                    stress_unit.map(StressUnit::unit),
                    "--stress-unit",
                ),
            ],
            ExportColumns::ForceExtension {
                force_unit,
                extension_unit,
                ..
            } => [
                (
                    Quantity::Length,
                    extension_unit.map(LengthUnit::unit),
                    "--extension-unit",
                ),
                (
                    Quantity::Force,
                    force_unit.map(ForceUnit::unit),
                    "--force-unit",
                ),
            ],
        }
    }
}

/// Where a column's unit came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum UnitSource {
    /// The unit option.
    Option,
    /// The units row on this line.
    UnitsRow(usize),
    /// The header cell (`Force (kN)`) on this line.
    Header(usize),
    /// No unit given anywhere: the default.
    Default,
}

impl std::fmt::Display for UnitSource {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            UnitSource::Option => write!(f, "option"),
            UnitSource::UnitsRow(l) => write!(f, "units row, line {l}"),
            UnitSource::Header(l) => write!(f, "header, line {l}"),
            UnitSource::Default => write!(f, "default"),
        }
    }
}

/// The unit used for one column.
#[derive(Debug, Clone, PartialEq)]
pub struct ColumnUnit {
    /// The column, as written in the header.
    pub column: String,
    /// `strain`, `stress`, `force` or `length`.
    pub quantity: &'static str,
    /// The unit's name (`MPa`, `mm/mm`, `%`, `kN`, ...).
    pub unit: &'static str,
    /// Where it came from.
    pub source: UnitSource,
}

/// Where a specimen value came from.
#[derive(Debug, Clone, PartialEq)]
pub enum ValueSource {
    /// An option.
    Option,
    /// The metadata block, these lines.
    Metadata(Vec<usize>),
}

impl std::fmt::Display for ValueSource {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ValueSource::Option => write!(f, "option"),
            ValueSource::Metadata(lines) => {
                let l: Vec<String> = lines.iter().map(|l| l.to_string()).collect();
                write!(
                    f,
                    "metadata, line{} {}",
                    if l.len() == 1 { "" } else { "s" },
                    l.join(", ")
                )
            }
        }
    }
}

/// An export read: the curve and how it was read.
#[derive(Debug, Clone, PartialEq)]
pub struct Export {
    /// The curve, in strain and MPa.
    pub curve: Curve,
    /// The units of the x and y columns.
    pub units: [ColumnUnit; 2],
    /// The delimiter (`,`, `;` or tab).
    pub delimiter: char,
    /// True if some data cell had a decimal comma.
    pub decimal_comma: bool,
    /// 1-based line of the units row, if there is one.
    pub units_line: Option<usize>,
    /// The rows of the metadata block.
    pub metadata: Vec<MetaEntry>,
    /// The cross-section the metadata states, if any (also for a
    /// stress-strain curve, which does not need it).
    pub metadata_section: Option<Section>,
    /// Force-extension: the S0 used and its source.
    pub section: Option<(Section, ValueSource)>,
    /// Force-extension: the gauge length used, mm, and its source.
    pub gauge_length_mm: Option<(f64, ValueSource)>,
    /// What the reader noticed but did not refuse (a metadata row it could
    /// not read in a file whose curve did not need it).
    pub warnings: Vec<String>,
}

/// Reads the curve `cols` from the CSV file `path` with the units and
/// geometry of `cols` (a units row must agree with them); see the module
/// doc for how the header is found. [`read_export`] reads units and
/// geometry from the file.
pub fn read_curve(
    path: &Path,
    cols: &CurveColumns,
    skip_rows: Option<usize>,
) -> Result<Curve, ImportError> {
    read_export(path, &ExportColumns::from(cols), skip_rows).map(|e| e.curve)
}

/// Reads the curve `cols` from the export `path`, taking the units, the
/// cross-section and the gauge length not given in `cols` from the file.
pub fn read_export(
    path: &Path,
    cols: &ExportColumns,
    skip_rows: Option<usize>,
) -> Result<Export, ImportError> {
    let file = path.to_path_buf();
    if let ExportColumns::ForceExtension {
        section,
        gauge_length_mm,
        ..
    } = cols
    {
        check_geometry(&file, section.as_ref(), *gauge_length_mm)?;
    }
    let bytes = reader::read_checked(path)?;
    let text = String::from_utf8_lossy(&bytes);
    let text = text.strip_prefix('\u{feff}').unwrap_or(&text);
    let lines = reader::physical_lines(text);
    let wanted: Vec<String> = cols.names().iter().map(|n| n.trim().to_string()).collect();

    let header: Header = match skip_rows {
        Some(skip) => reader::skipped_header(&file, &lines, skip, &wanted)?,
        None => reader::searched_header(&file, &lines, &wanted)?,
    };
    let header_line = header.index + 1;
    let (idx, col_names) = reader::header_columns(&file, header_line, &wanted, &header.cells)?;
    let comma = header.delim != b',';
    let rows: Vec<(usize, Vec<String>)> = lines[..header.index]
        .iter()
        .enumerate()
        .map(|(i, &(_, l))| (i + 1, reader::cells_of(l, header.delim)))
        .collect();
    let md = metadata::read(&file, &rows, |c| reader::number(c, comma).map(|n| n.0));
    let mut warnings = Vec::new();
    let (section, gauge, md) = geometry(&file, cols, md, &mut warnings)?;

    let layout = Layout {
        file: &file,
        text,
        lines: &lines,
        header_line,
        idx,
        col_names: col_names.clone(),
        delim: header.delim,
    };
    let options = cols.unit_options();
    let header_units = [0, 1].map(|k| units::in_header(options[k].0, &col_names[k]));
    let mut used: Option<([ColumnUnit; 2], Option<usize>)> = None;
    let raw = reader::read_data(&layout, |row| {
        let mut out = Vec::with_capacity(2);
        for k in 0..2 {
            let (q, opt, flag) = options[k];
            let row_cell = row
                .as_ref()
                .map(|(l, c)| (*l, c[k].as_str()))
                .filter(|(_, c)| !c.is_empty());
            let file_unit = match row_cell {
                Some((line, cell)) => Some((
                    "units row",
                    line,
                    units::parse(q, cell).ok_or_else(|| ImportError::UnknownUnit {
                        file: file.clone(),
                        line,
                        column: col_names[k].clone(),
                        text: cell.to_string(),
                        quantity: q.name(),
                        option: flag,
                    }),
                )),
                None => header_units[k].map(|u| ("header", header_line, Ok(u))),
            };
            out.push(resolve_unit(&file, &col_names[k], q, opt, flag, file_unit)?);
        }
        let [x, y] = [out[0].clone(), out[1].clone()];
        let factors = scale_factors(cols, x.1, y.1, section.as_ref(), gauge.as_ref());
        used = Some(([x.0, y.0], row.map(|r| r.0)));
        Ok(factors)
    })?;
    let (units, units_line) = used.ok_or_else(|| ImportError::EmptyData {
        file: file.clone(),
        header_line,
    })?;
    Ok(Export {
        curve: Curve {
            strain: raw.xy.0,
            stress_mpa: raw.xy.1,
            header_line,
            first_data_line: raw.first_data_line,
        },
        units,
        delimiter: header.delim as char,
        decimal_comma: raw.decimal_comma,
        units_line,
        metadata_section: md.section.as_ref().map(|s| s.0),
        metadata: md.entries,
        section,
        gauge_length_mm: gauge,
        warnings,
    })
}

/// The unit of one column: the option, checked against the file's unit
/// (`(place, line, parsed)`), else the file's, else the default.
fn resolve_unit(
    file: &Path,
    column: &str,
    q: Quantity,
    option: Option<Unit>,
    flag: &'static str,
    file_unit: Option<(&'static str, usize, Result<Unit, ImportError>)>,
) -> Result<(ColumnUnit, Unit), ImportError> {
    let col = |u: Unit, source| {
        (
            ColumnUnit {
                column: column.to_string(),
                quantity: q.name(),
                unit: u.name,
                source,
            },
            u,
        )
    };
    match (option, file_unit) {
        (Some(o), Some((place, line, Ok(f)))) => {
            if (o.factor - f.factor).abs() > 1e-12 * o.factor.abs() {
                return Err(ImportError::UnitConflict {
                    file: file.to_path_buf(),
                    line,
                    column: column.to_string(),
                    place,
                    file_unit: f.name,
                    option: format!("{flag} {}", o.name),
                });
            }
            Ok(col(o, UnitSource::Option))
        }
        // An unrecognised units-row cell does not stop an explicit option.
        (Some(o), _) => Ok(col(o, UnitSource::Option)),
        (None, Some((place, line, parsed))) => {
            let u = parsed?;
            let source = if place == "header" {
                UnitSource::Header(line)
            } else {
                UnitSource::UnitsRow(line)
            };
            Ok(col(u, source))
        }
        (None, None) => {
            let u = match q {
                Quantity::Stress => StressUnit::default().unit(),
                Quantity::Force => ForceUnit::default().unit(),
                Quantity::Length => LengthUnit::default().unit(),
                Quantity::Strain | Quantity::Area => StrainUnit::default().unit(),
            };
            Ok(col(u, UnitSource::Default))
        }
    }
}

/// Factors from the raw x and y cells to strain and MPa.
fn scale_factors(
    cols: &ExportColumns,
    x: Unit,
    y: Unit,
    section: Option<&(Section, ValueSource)>,
    gauge: Option<&(f64, ValueSource)>,
) -> (f64, f64) {
    match cols {
        ExportColumns::StressStrain { .. } => (x.factor, y.factor),
        ExportColumns::ForceExtension { .. } => {
            let area = section.map_or(f64::NAN, |s| s.0.area_mm2());
            let l = gauge.map_or(f64::NAN, |g| g.0);
            (x.factor / l, y.factor / area)
        }
    }
}

/// Checks the cross-section and gauge length options of a force-extension
/// curve: positive, finite, and giving finite scales.
fn check_geometry(
    file: &Path,
    section: Option<&Section>,
    gauge_length_mm: Option<f64>,
) -> Result<(), ImportError> {
    let bad = |what: &'static str, value: f64| ImportError::BadGeometry {
        file: file.to_path_buf(),
        what,
        value,
    };
    if let Some(s) = section {
        if let Err((key, _)) = s.check() {
            let value = s
                .dimensions()
                .iter()
                .find(|(k, _)| *k == key)
                .map_or(f64::NAN, |d| d.1);
            return Err(bad(dimension_name(key), value));
        }
        // A tiny section gives an infinite stress scale.
        if !(1.0 / s.area_mm2()).is_finite() {
            return Err(bad(
                dimension_name(s.dimensions()[0].0),
                s.dimensions()[0].1,
            ));
        }
    }
    if let Some(l) = gauge_length_mm
        && !(l > 0.0 && l.is_finite() && (1.0 / l).is_finite())
    {
        return Err(bad("gauge length", l));
    }
    Ok(())
}

/// `diameter_mm` -> `diameter`, as the messages name dimensions.
fn dimension_name(key: &str) -> &'static str {
    match key {
        "diameter_mm" => "diameter",
        "width_mm" => "width",
        "thickness_mm" => "thickness",
        "outer_diameter_mm" => "outer diameter",
        "wall_thickness_mm" => "wall thickness",
        _ => "area",
    }
}

type Geometry = (
    Option<(Section, ValueSource)>,
    Option<(f64, ValueSource)>,
    metadata::Metadata,
);

/// The S0 and gauge length a force-extension curve uses (an option wins
/// over the metadata); a metadata error is fatal only when the curve needs
/// the metadata, else it becomes a warning.
fn geometry(
    file: &Path,
    cols: &ExportColumns,
    md: Result<metadata::Metadata, ImportError>,
    warnings: &mut Vec<String>,
) -> Result<Geometry, ImportError> {
    let ExportColumns::ForceExtension {
        section,
        gauge_length_mm,
        ..
    } = cols
    else {
        let md = md.unwrap_or_else(|e| {
            warnings.push(e.to_string());
            metadata::Metadata::default()
        });
        return Ok((None, None, md));
    };
    let needs_md = section.is_none() || gauge_length_mm.is_none();
    let md = match md {
        Ok(m) => m,
        Err(e) if needs_md => return Err(e),
        Err(e) => {
            warnings.push(e.to_string());
            metadata::Metadata::default()
        }
    };
    let s = match (section, &md.section) {
        (Some(s), _) => (*s, ValueSource::Option),
        (None, Some((s, lines))) => (*s, ValueSource::Metadata(lines.clone())),
        (None, None) => {
            return Err(ImportError::MissingGeometry {
                file: file.to_path_buf(),
                what: "cross-section",
                options: "--diameter-mm, --width-mm and --thickness-mm, --outer-diameter-mm and --wall-thickness-mm, or --area-mm2",
                keys: "Diameter; Width and Thickness; Outer diameter and Wall thickness; or Area",
            });
        }
    };
    let g = match (gauge_length_mm, md.gauge_length_mm) {
        (Some(g), _) => (*g, ValueSource::Option),
        (None, Some((g, line))) => (g, ValueSource::Metadata(vec![line])),
        (None, None) => {
            return Err(ImportError::MissingGeometry {
                file: file.to_path_buf(),
                what: "gauge length",
                options: "--gauge-length-mm",
                keys: "Gauge length or Extensometer gauge length",
            });
        }
    };
    Ok((Some(s), Some(g), md))
}

#[cfg(test)]
mod tests;
