//! `servotest analyze`: tensile properties (E, Rp, Rm) of a curve in a
//! foreign CSV file, given either as stress-strain or as force-extension
//! columns. Reads with [`servotest::analysis::import`], analyses with
//! [`servotest::analysis::analyze_tensile`], prints a table or JSON.
//!
//! Exit codes: 0 analysed; 1 the data cannot be analysed (unreadable file,
//! missing column, bad cell, too few points, no offset crossing); 2 usage
//! error (bad argument combination or value).

use std::path::PathBuf;

use clap::{ArgGroup, Args};

use super::{EXIT_FAILURE, EXIT_OK, EXIT_USAGE};
use servotest::analysis::{
    CurveColumns, ForceUnit, ImportError, LengthUnit, StressUnit, read_curve,
};
use servotest::analysis::{TensileOptions, analyze_tensile};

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
    /// Unit of the stress column [default: mpa].
    #[arg(long, value_enum, requires = "stress", conflicts_with_all = FORCE_ARGS)]
    pub stress_unit: Option<StressUnit>,
    /// Force column; needs --extension, --diameter-mm and --gauge-length-mm.
    #[arg(long, value_name = "COL", requires_all = ["extension", "diameter_mm", "gauge_length_mm"])]
    pub force: Option<String>,
    /// Extension column (extensometer); needs --force.
    #[arg(long, value_name = "COL", requires = "force")]
    pub extension: Option<String>,
    /// Unit of the force column [default: kn].
    #[arg(long, value_enum, requires = "force")]
    pub force_unit: Option<ForceUnit>,
    /// Unit of the extension column [default: mm].
    #[arg(long, value_enum, requires = "force")]
    pub extension_unit: Option<LengthUnit>,
    /// Diameter of the round bar, mm; needs --force.
    #[arg(long, value_name = "D", requires = "force", value_parser = positive, allow_negative_numbers = true)]
    pub diameter_mm: Option<f64>,
    /// Extensometer gauge length, mm; needs --force.
    #[arg(long, value_name = "L", requires = "force", value_parser = positive, allow_negative_numbers = true)]
    pub gauge_length_mm: Option<f64>,
    /// Use this Young's modulus, GPa, for the offset line instead of the fitted one
    /// (the line then passes through the strain origin).
    #[arg(long, value_name = "E", value_parser = positive, allow_negative_numbers = true)]
    pub modulus_gpa: Option<f64>,
    /// Offset of the proof stress, percent strain.
    #[arg(long, value_name = "PCT", default_value_t = 0.2, value_parser = positive, allow_negative_numbers = true)]
    pub offset_pct: f64,
    /// Lines before the header (default: the header is the first line holding the columns).
    #[arg(long, value_name = "N")]
    pub skip_rows: Option<usize>,
    /// Print one JSON object instead of a table.
    #[arg(long)]
    pub json: bool,
}

const FORCE_ARGS: [&str; 6] = [
    "force",
    "extension",
    "force_unit",
    "extension_unit",
    "diameter_mm",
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

/// `analyze`: returns the exit code.
pub fn analyze(a: AnalyzeArgs) -> i32 {
    match analyze_inner(&a) {
        Ok(()) => EXIT_OK,
        Err((code, msg)) => {
            eprintln!("servotest: {msg}");
            code
        }
    }
}

fn analyze_inner(a: &AnalyzeArgs) -> Result<(), (i32, String)> {
    let cols = match (
        &a.strain,
        &a.stress,
        &a.force,
        &a.extension,
        a.diameter_mm,
        a.gauge_length_mm,
    ) {
        (Some(strain), Some(stress), None, None, None, None) => CurveColumns::StressStrain {
            strain: strain.clone(),
            stress: stress.clone(),
            stress_unit: a.stress_unit.unwrap_or_default(),
        },
        (None, None, Some(force), Some(extension), Some(d), Some(l)) => {
            CurveColumns::ForceExtension {
                force: force.clone(),
                extension: extension.clone(),
                force_unit: a.force_unit.unwrap_or_default(),
                extension_unit: a.extension_unit.unwrap_or_default(),
                diameter_mm: d,
                gauge_length_mm: l,
            }
        }
        // clap's groups and requirements rule these out; kept as a guard.
        _ => {
            return Err((
                EXIT_USAGE,
                "give either --strain and --stress, or --force, --extension, --diameter-mm and --gauge-length-mm".into(),
            ));
        }
    };
    let curve = read_curve(&a.file, &cols, a.skip_rows).map_err(|e| {
        let code = if matches!(e, ImportError::BadGeometry { .. }) {
            EXIT_USAGE
        } else {
            EXIT_FAILURE
        };
        (code, e.to_string())
    })?;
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
