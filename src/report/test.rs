//! The report and the figures of one recorded test: one self-contained
//! HTML page (status, provenance, the ISO 6892-1 section of a tensile
//! test, every result, the figures inlined as SVG, the configuration).

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use super::error::ReportError;
use super::page::{esc, html_head, page_path, scratch_dir, svgs, write_page};
use super::series::series_tests;
use crate::analysis::{SeriesStats, series_statistics};
use crate::plot::{FigureRecord, test_figure_paths, test_figures};
use crate::record::{CycleRow, Event, Sample};
use crate::store::{SeriesTag, Store, StoredTest};

/// A stored test with its samples, events and cycles.
struct Loaded {
    t: StoredTest,
    samples: Vec<Sample>,
    events: Vec<Event>,
    cycles: Vec<CycleRow>,
    /// The test's series and that series' statistics, if it ran in one.
    series: Option<(SeriesTag, BTreeMap<String, SeriesStats>)>,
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

/// The report's HTML file for test `id` (`out` a folder or an `.html` file).
fn report_path(out: &Path, id: i64) -> PathBuf {
    page_path(out, &format!("test-{id}-report.html"))
}

fn load(db: &Path, id: i64, out: &Path) -> Result<Loaded, ReportError> {
    // Nothing written may be the database: every file plot or report may write.
    let mut outs = test_figure_paths(out, id);
    outs.push(report_path(out, id));
    for f in &outs {
        crate::output::refuse_clash("--out", f, Some(db), &[])?;
    }
    let store = Store::open_readonly(db).map_err(|source| ReportError::Open {
        path: db.to_path_buf(),
        source: Box::new(source),
    })?;
    let t = store.get_test(id)?.ok_or_else(|| ReportError::NoTest {
        id,
        db: db.to_path_buf(),
    })?;
    let samples = store.samples(id)?;
    if samples.len() < 2 {
        return Err(ReportError::FewSamples {
            id,
            n: samples.len(),
        });
    }
    let events = store.events(id)?;
    let cycles = store.cycles(id)?;
    let series = match store.series_of(id)? {
        Some(tag) => {
            let all: Vec<_> = series_tests(&store, &tag.series)?
                .into_iter()
                .map(|(_, x)| x.results)
                .collect();
            Some((tag, series_statistics(&all)))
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

/// `plot ID --out DIR`: the PNG and SVG figures of test `id` on `db`;
/// returns the files.
pub fn test_figures_of(db: &Path, id: i64, out: &Path) -> Result<Vec<PathBuf>, ReportError> {
    let l = load(db, id, out)?;
    Ok(test_figures(out, &l.record())?)
}

/// `report ID --out DIR|FILE.html`: one self-contained HTML file (figures
/// inlined as SVG) of test `id` on `db`; returns the page.
pub fn test_report(db: &Path, id: i64, out: &Path) -> Result<PathBuf, ReportError> {
    let l = load(db, id, out)?;
    let scratch = scratch_dir(out)?;
    let fig_dir = scratch.as_ref().map_or(out, |d| d.path());
    let files = test_figures(fig_dir, &l.record())?;
    let t = &l.t;
    let mut h = String::new();
    let title = format!(
        "servotest test {}: {} on {} with {}",
        t.id, t.procedure, t.specimen, t.controller
    );
    h.push_str(&html_head(&title));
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
    if super::iso::is_tensile(t) {
        h.push_str(&super::iso::iso_section(t, l.series.as_ref()));
    }
    results_table(&mut h, t);
    h.push_str("</table>\n<h2>Figures</h2>\n");
    for (f, svg) in svgs(&files)? {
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
    let path = report_path(out, t.id);
    write_page(&path, &h)?;
    Ok(path)
}

/// Every result of `t`, flags marked (the table is left open).
fn results_table(h: &mut String, t: &StoredTest) {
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
}

fn file_name(p: &Path) -> String {
    p.file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default()
}
