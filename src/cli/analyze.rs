//! `servotest analyze`: tensile properties (E, Rp, Rm) of a curve in a
//! foreign CSV file (an instrument's export with its metadata block and
//! units row, `,` or `;` separated), given either as stress-strain or as
//! force-extension columns; says which units and cross-section it used. Reads with [`servotest::analysis::import`], analyses with
//! [`servotest::analysis::analyze_tensile`], prints a table or JSON.
//!
//! Exit codes: 0 analysed; 1 the data cannot be analysed (unreadable file,
//! missing column, bad cell, too few points, no offset crossing); 2 usage
//! error (bad argument combination or value).

use std::path::PathBuf;

use clap::{ArgGroup, Args};

use super::common::{EXIT_FAILURE, EXIT_OK, EXIT_USAGE};
use servotest::analysis::{
    Export, ExportColumns, ForceUnit, ImportError, LengthUnit, StrainUnit, StressUnit, read_export,
};
use servotest::analysis::{TensileOptions, analyze_tensile};
use servotest::specimen::Section;

/// Arguments of `servotest analyze`.
#[derive(Debug, Args)]
#[command(group(ArgGroup::new("columns").required(true).args(["strain", "force"])))]
pub struct AnalyzeArgs {
    /// The CSV file.
    pub file: PathBuf,
    /// Strain column (dimensionless engineering strain); needs --stress.
    #[arg(long, value_name = "COL", requires = "stress", conflicts_with_all = FORCE_ARGS)]
    pub strain: Option<String>,
    /// Stress column; needs --strain.
    #[arg(long, value_name = "COL", requires = "strain", conflicts_with_all = FORCE_ARGS)]
    pub stress: Option<String>,
    /// Unit of the stress column [default: the file's units row or header, else mpa].
    #[arg(long, value_enum, requires = "stress", conflicts_with_all = FORCE_ARGS)]
    pub stress_unit: Option<StressUnit>,
    /// Unit of the strain column [default: the file's units row or header, else ratio].
    #[arg(long, value_enum, requires = "strain", conflicts_with_all = FORCE_ARGS)]
    pub strain_unit: Option<StrainUnit>,
    /// Force column; needs --extension, and the cross-section and gauge length
    /// unless the file's metadata block gives them.
    #[arg(long, value_name = "COL", requires = "extension")]
    pub force: Option<String>,
    /// Extension column (extensometer); needs --force.
    #[arg(long, value_name = "COL", requires = "force")]
    pub extension: Option<String>,
    /// Unit of the force column [default: the file's units row or header, else kn].
    #[arg(long, value_enum, requires = "force")]
    pub force_unit: Option<ForceUnit>,
    /// Unit of the extension column [default: the file's units row or header, else mm].
    #[arg(long, value_enum, requires = "force")]
    pub extension_unit: Option<LengthUnit>,
    /// Diameter of a round bar, mm; needs --force.
    #[arg(long, value_name = "D", requires = "force", conflicts_with_all = ["width_mm", "area_mm2"], value_parser = positive, allow_negative_numbers = true)]
    pub diameter_mm: Option<f64>,
    /// Width of a rectangular specimen, mm; needs --thickness-mm.
    #[arg(long, value_name = "B", requires_all = ["force", "thickness_mm"], conflicts_with_all = ["outer_diameter_mm", "area_mm2"], value_parser = positive, allow_negative_numbers = true)]
    pub width_mm: Option<f64>,
    /// Thickness of a rectangular specimen, mm; needs --width-mm.
    #[arg(long, value_name = "A", requires_all = ["force", "width_mm"], value_parser = positive, allow_negative_numbers = true)]
    pub thickness_mm: Option<f64>,
    /// Outer diameter of a tube, mm; needs --wall-thickness-mm.
    #[arg(long, value_name = "D", requires_all = ["force", "wall_thickness_mm"], conflicts_with_all = ["diameter_mm", "area_mm2"], value_parser = positive, allow_negative_numbers = true)]
    pub outer_diameter_mm: Option<f64>,
    /// Wall thickness of a tube, mm; needs --outer-diameter-mm.
    #[arg(long, value_name = "A", requires_all = ["force", "outer_diameter_mm"], value_parser = positive, allow_negative_numbers = true)]
    pub wall_thickness_mm: Option<f64>,
    /// Original cross-section S0 given as an area, mm^2; needs --force.
    #[arg(long, value_name = "S0", requires = "force", value_parser = positive, allow_negative_numbers = true)]
    pub area_mm2: Option<f64>,
    /// Extensometer gauge length, mm; needs --force (else the metadata's).
    #[arg(long, value_name = "L", requires = "force", value_parser = positive, allow_negative_numbers = true)]
    pub gauge_length_mm: Option<f64>,
    /// Use this Young's modulus, GPa, for the offset line instead of the fitted one
    /// (the line then passes through the strain origin).
    #[arg(long, value_name = "E", value_parser = positive, allow_negative_numbers = true)]
    pub modulus_gpa: Option<f64>,
    /// Offset of the proof stress, percent strain.
    #[arg(long, value_name = "PCT", default_value_t = 0.2, value_parser = offset_pct, allow_negative_numbers = true)]
    pub offset_pct: f64,
    /// Lines before the header (default: the header is the first line holding the columns).
    #[arg(long, value_name = "N")]
    pub skip_rows: Option<usize>,
    /// Print one JSON object instead of a table.
    #[arg(long)]
    pub json: bool,
}

const FORCE_ARGS: [&str; 11] = [
    "force",
    "extension",
    "force_unit",
    "extension_unit",
    "diameter_mm",
    "width_mm",
    "thickness_mm",
    "outer_diameter_mm",
    "wall_thickness_mm",
    "area_mm2",
    "gauge_length_mm",
];

/// A positive finite number.
fn positive(s: &str) -> Result<f64, String> {
    match s.trim().parse::<f64>() {
        Ok(x) if x > 0.0 && x.is_finite() => Ok(x),
        Ok(_) => Err(format!("must be a positive number (got {s})")),
        Err(e) => Err(format!("{e}")),
    }
}

/// A proof-strength offset in percent strain, within the analysis's bounds.
fn offset_pct(s: &str) -> Result<f64, String> {
    let x = s.trim().parse::<f64>().map_err(|e| e.to_string())?;
    servotest::procedure::check_offset_pct(x)?;
    Ok(x)
}

/// `analyze`: returns the exit code.
pub fn analyze(a: AnalyzeArgs) -> i32 {
    match analyze_inner(&a) {
        Ok(()) => EXIT_OK,
        Err((code, msg)) => {
            errln!("servotest: {msg}");
            code
        }
    }
}

fn analyze_inner(a: &AnalyzeArgs) -> Result<(), (i32, String)> {
    let cols = columns(a)?;
    let export = read_export(&a.file, &cols, a.skip_rows).map_err(|e| {
        let code = if matches!(
            e,
            ImportError::BadGeometry { .. } | ImportError::MissingGeometry { .. }
        ) {
            EXIT_USAGE
        } else {
            EXIT_FAILURE
        };
        (code, e.to_string())
    })?;
    let curve = &export.curve;
    let file = a.file.display();
    servotest::analysis::check_loading_order(&curve.strain)
        .map_err(|e| (EXIT_USAGE, format!("{file}: {e}")))?;
    let opts = TensileOptions {
        modulus_mpa: a.modulus_gpa.map(|e| e * 1e3),
        offset: a.offset_pct / 100.0,
        ..TensileOptions::default()
    };
    let t = analyze_tensile(&curve.strain, &curve.stress_mpa, &opts)
        .map_err(|e| (EXIT_FAILURE, format!("{file}: {e}")))?;
    if t.rp_mpa.is_none() {
        return Err((
            EXIT_FAILURE,
            format!(
                "{file}: the curve never crosses the {} % offset line (E = {:.3} GPa{}, highest stress {:.3} MPa at strain {:.6}): no Rp; did the test stay elastic?",
                a.offset_pct,
                t.modulus_used_mpa / 1e3,
                if t.modulus_supplied {
                    ", supplied"
                } else {
                    ", fitted"
                },
                t.rm_mpa,
                t.strain_at_rm
            ),
        ));
    }
    let results = t.results();
    if a.json {
        let values: serde_json::Map<String, serde_json::Value> = results
            .iter()
            .map(|r| (r.name.clone(), serde_json::json!(r.value)))
            .collect();
        let units: serde_json::Map<String, serde_json::Value> = results
            .iter()
            .map(|r| (r.name.clone(), serde_json::json!(r.unit)))
            .collect();
        let v = serde_json::json!({
            "file": a.file.to_string_lossy(),
            "points": curve.strain.len(),
            "header_line": curve.header_line,
            "first_data_line": curve.first_data_line,
            "results": values,
            "units": units,
            "flags": t.flags,
            "read": read_json(&export),
        });
        let text = serde_json::to_string_pretty(&v).map_err(|e| (EXIT_FAILURE, e.to_string()))?;
        outln!("{text}");
        return Ok(());
    }
    outln!(
        "{file}: {} points (header on line {}, data from line {})",
        curve.strain.len(),
        curve.header_line,
        curve.first_data_line
    );
    for line in read_lines(&export) {
        outln!("  {line}");
    }
    outln!("  {:<28} {:>14} unit", "name", "value");
    for r in results.iter().filter(|r| r.unit != "flag") {
        outln!("  {:<28} {:>14.6} {}", r.name, r.value, r.unit);
    }
    if t.flags.is_empty() {
        outln!("flags: none");
    } else {
        outln!("flags:");
        for f in &t.flags {
            outln!("  {f}");
        }
    }
    Ok(())
}

/// The columns and options of `a` as the import wants them.
fn columns(a: &AnalyzeArgs) -> Result<ExportColumns, (i32, String)> {
    match (&a.strain, &a.stress, &a.force, &a.extension) {
        (Some(strain), Some(stress), None, None) => Ok(ExportColumns::StressStrain {
            strain: strain.clone(),
            stress: stress.clone(),
            strain_unit: a.strain_unit,
            stress_unit: a.stress_unit,
        }),
        (None, None, Some(force), Some(extension)) => Ok(ExportColumns::ForceExtension {
            force: force.clone(),
            extension: extension.clone(),
            force_unit: a.force_unit,
            extension_unit: a.extension_unit,
            section: section(a),
            gauge_length_mm: a.gauge_length_mm,
        }),
        // clap's groups and requirements rule these out; kept as a guard.
        _ => Err((
            EXIT_USAGE,
            "give either --strain and --stress, or --force and --extension".into(),
        )),
    }
}

/// The cross-section the options give, if any (clap keeps them to one shape).
fn section(a: &AnalyzeArgs) -> Option<Section> {
    if let Some(d) = a.diameter_mm {
        return Some(Section::Round { diameter_mm: d });
    }
    if let (Some(w), Some(t)) = (a.width_mm, a.thickness_mm) {
        return Some(Section::Rectangular {
            width_mm: w,
            thickness_mm: t,
        });
    }
    if let (Some(d), Some(w)) = (a.outer_diameter_mm, a.wall_thickness_mm) {
        return Some(Section::Tube {
            outer_diameter_mm: d,
            wall_thickness_mm: w,
        });
    }
    a.area_mm2.map(|s| Section::Area { area_mm2: s })
}

/// How the file was read, one line each: the units and where they came
/// from, the separator, the cross-section and the gauge length.
fn read_lines(e: &Export) -> Vec<String> {
    let mut out: Vec<String> = e
        .units
        .iter()
        .map(|u| format!("{} `{}` in {} ({})", u.quantity, u.column, u.unit, u.source))
        .collect();
    if e.delimiter != ',' || e.decimal_comma {
        out.push(format!(
            "separator `{}`{}",
            e.delimiter.escape_default(),
            if e.decimal_comma {
                ", decimal comma"
            } else {
                ""
            }
        ));
    }
    if let Some((s, src)) = &e.section {
        out.push(format!("cross-section: {} ({src})", s.describe()));
    } else if let Some(s) = &e.metadata_section {
        out.push(format!(
            "metadata cross-section (not needed): {}",
            s.describe()
        ));
    }
    if let Some((g, src)) = &e.gauge_length_mm {
        out.push(format!("gauge length: {g} mm ({src})"));
    }
    out.extend(e.warnings.iter().map(|w| format!("warning: {w}")));
    out
}

/// [`read_lines`] as JSON.
fn read_json(e: &Export) -> serde_json::Value {
    let units: Vec<serde_json::Value> = e
        .units
        .iter()
        .map(|u| {
            serde_json::json!({
                "column": u.column, "quantity": u.quantity, "unit": u.unit,
                "source": u.source.to_string(),
            })
        })
        .collect();
    let section = |s: &Section| {
        let mut m: serde_json::Map<String, serde_json::Value> = s
            .dimensions()
            .into_iter()
            .map(|(k, v)| (k.to_string(), serde_json::json!(v)))
            .collect();
        m.insert("geometry".into(), serde_json::json!(s.name()));
        m.insert("area_mm2".into(), serde_json::json!(s.area_mm2()));
        serde_json::Value::Object(m)
    };
    let metadata: Vec<serde_json::Value> = e
        .metadata
        .iter()
        .map(
            |m| serde_json::json!({"line": m.line, "key": m.key, "value": m.value, "unit": m.unit}),
        )
        .collect();
    serde_json::json!({
        "columns": units,
        "delimiter": e.delimiter.to_string(),
        "decimal_comma": e.decimal_comma,
        "units_line": e.units_line,
        "section": e.section.as_ref().map(|(s, src)| {
            let mut v = section(s);
            v["source"] = serde_json::json!(src.to_string());
            v
        }),
        "metadata_section": e.metadata_section.as_ref().map(section),
        "gauge_length_mm": e.gauge_length_mm.as_ref().map(|g| g.0),
        "gauge_length_source": e.gauge_length_mm.as_ref().map(|g| g.1.to_string()),
        "metadata": metadata,
        "warnings": e.warnings,
    })
}
