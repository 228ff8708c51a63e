//! `servotest plot ID --out DIR` and `servotest report ID --out DIR|FILE.html`.

use std::fmt::Write as _;
use std::io::Write as _;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use clap::Args;

use super::default_db;
use servotest::plot::{FigureRecord, test_figure_paths, test_figures};
use servotest::store::Store;

/// Arguments of `plot` and `report`.
#[derive(Debug, Args)]
pub struct FigureArgs {
    /// Test id.
    pub id: i64,
    /// Output folder (`plot`: the figures; `report`: test-ID-report.html
    /// and its figures). `report --out FILE.html` writes that one file,
    /// its figures inlined.
    #[arg(long)]
    pub out: PathBuf,
    /// The global `--db` (given before or after the subcommand).
    #[arg(skip)]
    pub db: Option<PathBuf>,
}

/// The report's HTML file for test `id`: `out` itself when it names an
/// `.html` (or `.htm`) file, else `test-ID-report.html` in the folder `out`.
fn report_path(out: &Path, id: i64) -> PathBuf {
    if is_html_file(out) {
        return out.to_path_buf();
    }
    out.join(format!("test-{id}-report.html"))
}

/// Whether `--out` names an HTML file rather than a folder.
fn is_html_file(out: &Path) -> bool {
    out.extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("html") || e.eq_ignore_ascii_case("htm"))
        && !out.is_dir()
}

/// A stored test with its samples, events and cycles.
struct Loaded {
    t: servotest::store::StoredTest,
    samples: Vec<servotest::record::Sample>,
    events: Vec<servotest::record::Event>,
    cycles: Vec<servotest::record::CycleRow>,
    /// The test's series and that series' statistics, if it ran in one.
    series: Option<(
        servotest::store::SeriesTag,
        std::collections::BTreeMap<String, servotest::analysis::SeriesStats>,
    )>,
}

impl Loaded {
    fn record(&self) -> FigureRecord<'_> {
        FigureRecord {
            test: &self.t,
            samples: &self.samples,
            events: &self.events,
            cycles: &self.cycles,
        }
    }
}

fn load(a: &FigureArgs) -> Result<Loaded> {
    let db = a.db.clone().unwrap_or_else(default_db);
    // Nothing written may be the database: every file plot or report may write.
    let mut outs = test_figure_paths(&a.out, a.id);
    outs.push(report_path(&a.out, a.id));
    for f in &outs {
        servotest::output::refuse_clash("--out", f, Some(&db), &[])?;
    }
    let store = Store::open_readonly(&db).with_context(|| format!("opening {}", db.display()))?;
    let t = store
        .get_test(a.id)?
        .with_context(|| format!("no test with id {} in {}", a.id, db.display()))?;
    let samples = store.samples(a.id)?;
    if samples.len() < 2 {
        anyhow::bail!(
            "test {} has {} samples: nothing to draw",
            a.id,
            samples.len()
        );
    }
    let events = store.events(a.id)?;
    let cycles = store.cycles(a.id)?;
    let series = match store.series_of(a.id)? {
        Some(tag) => {
            let mut all = Vec::new();
            for m in store.series_members(&tag.series)? {
                if let Some(x) = store.get_test(m.test_id)? {
                    all.push(x.results);
                }
            }
            Some((tag, servotest::analysis::series_statistics(&all)))
        }
        None => None,
    };
    Ok(Loaded {
        t,
        samples,
        events,
        cycles,
        series,
    })
}

/// `plot`: PNG and SVG figures of one test.
pub fn plot(a: FigureArgs) -> Result<()> {
    let l = load(&a)?;
    for f in test_figures(&a.out, &l.record())? {
        outln!("{}", f.display());
    }
    Ok(())
}

fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

/// `report`: one self-contained HTML file (figures inlined as SVG).
pub fn report(a: FigureArgs) -> Result<()> {
    let l = load(&a)?;
    // A report file alone: its figures are drawn in a temporary folder
    // beside it, inlined, and removed with the folder.
    let scratch = if is_html_file(&a.out) {
        let parent = a
            .out
            .parent()
            .filter(|p| !p.as_os_str().is_empty())
            .unwrap_or(Path::new("."));
        Some(
            tempfile::Builder::new()
                .prefix(".servotest-report-")
                .tempdir_in(parent)
                .with_context(|| format!("creating a temporary folder in {}", parent.display()))?,
        )
    } else {
        None
    };
    let fig_dir = scratch.as_ref().map_or(a.out.as_path(), |d| d.path());
    let files = test_figures(fig_dir, &l.record())?;
    let t = &l.t;
    let mut h = String::new();
    let title = format!(
        "servotest test {}: {} on {} with {}",
        t.id, t.procedure, t.specimen, t.controller
    );
    let _ = write!(
        h,
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>{}</title>\n<style>\
         body{{font-family:sans-serif;max-width:1450px;margin:2em auto;color:#222}}\
         table{{border-collapse:collapse}}td,th{{border:1px solid #bbb;padding:3px 8px;text-align:left}}\
         td.num{{text-align:right;font-variant-numeric:tabular-nums}}tr.flag td{{background:#fde2e0}}\
         pre{{background:#f5f5f5;padding:8px;overflow-x:auto}}</style></head><body>\n<h1>{}</h1>\n",
        esc(&title),
        esc(&title)
    );
    let _ = writeln!(
        h,
        "<p>Status <b>{}</b>: {}. {} ticks, {:.3} s. Rig <code>{}</code> (a simulated rig is a model, not a machine), seed {}. \
         Created {}, servotest {} ({}) on {}.</p>",
        t.status.as_str(),
        esc(&t.reason),
        t.ticks,
        t.duration_s,
        esc(&t.rig),
        t.seed,
        esc(&t.created),
        esc(&t.software_version),
        esc(&t.git_revision),
        esc(&t.host)
    );
    if super::iso_report::is_tensile(t) {
        h.push_str(&super::iso_report::iso_section(t, l.series.as_ref()));
    }
    h.push_str("<h2>Results</h2>\n<table><tr><th>name</th><th>value</th><th>unit</th></tr>\n");
    for r in &t.results {
        let flag = r.unit == "flag";
        let _ = writeln!(
            h,
            "<tr{}><td>{}</td><td class=\"num\">{}</td><td>{}</td></tr>",
            if flag { " class=\"flag\"" } else { "" },
            esc(&r.name),
            if r.value.is_finite() {
                format!("{:.6}", r.value)
            } else {
                "-".into()
            },
            esc(&r.unit)
        );
    }
    h.push_str("</table>\n<h2>Figures</h2>\n");
    for f in files
        .iter()
        .filter(|f| f.extension().is_some_and(|e| e == "svg"))
    {
        let svg = std::fs::read_to_string(f).with_context(|| format!("reading {}", f.display()))?;
        let _ = writeln!(
            h,
            "<figure>{svg}<figcaption>{}</figcaption></figure>",
            esc(&file_name(f))
        );
    }
    h.push_str("<h2>Configuration</h2>\n");
    for (name, v) in [
        ("controller", &t.controller_json),
        ("procedure", &t.procedure_json),
        ("specimen", &t.specimen_json),
        ("rig", &t.rig_json),
    ] {
        let _ = writeln!(
            h,
            "<h3>{name}</h3><pre>{}</pre>",
            esc(&serde_json::to_string_pretty(v)?)
        );
    }
    h.push_str("</body></html>\n");
    let path = report_path(&a.out, t.id);
    servotest::output::write_atomic(&path, |f| f.write_all(h.as_bytes()))
        .with_context(|| format!("writing {}", path.display()))?;
    outln!("{}", path.display());
    Ok(())
}

fn file_name(p: &Path) -> String {
    p.file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default()
}
