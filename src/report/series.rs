//! A series' report and figure (`report --series NAME`, `plot --series
//! NAME`): what ISO 6892-1's test-report clause asks for, for a batch of
//! specimens at once. The standard and the method, each specimen's
//! identification, measured geometry (S0) and status, each ISO result per
//! specimen with its flags, the series statistics (n, mean, sample SD,
//! min, max: `analysis::series_statistics`, the same numbers as `results
//! --series --json`), and every specimen's stress-strain curve in one
//! figure. Each test's own report carries its rates, events and
//! configuration. Also the one walk over a series' tests that every
//! series output starts from ([`series_tests`]).

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use super::error::ReportError;
use super::iso::{flags_of, iso_results, method};
use super::page::{esc, html_head, page_path, scratch_dir, svgs, write_page};
use crate::analysis::series_statistics;
use crate::plot::{series_stress_strain_figure, stress_strain_curve};
use crate::record::Sample;
use crate::store::{SeriesMember, Store, StoreError, StoredTest};

/// The tests of `series` on `store` in row order, each with its place in
/// the series (a member whose test is gone is left out).
pub fn series_tests(
    store: &Store,
    series: &str,
) -> Result<Vec<(SeriesMember, StoredTest)>, StoreError> {
    let mut out = Vec::new();
    for m in store.series_members(series)? {
        if let Some(t) = store.get_test(m.test_id)? {
            out.push((m, t));
        }
    }
    Ok(out)
}

/// The database `db` (read-only) holding series `name`; an error when
/// there is no database, or no such series (naming the series it holds).
pub fn open_series(db: &Path, name: &str) -> Result<Store, ReportError> {
    if !db.exists() {
        return Err(ReportError::NoDatabase(db.to_path_buf()));
    }
    let store = Store::open_readonly(db)?;
    if store.series_members(name)?.is_empty() {
        return Err(ReportError::NoSeries {
            name: name.to_string(),
            db: db.to_path_buf(),
            recorded: store.series_names()?,
        });
    }
    Ok(store)
}

/// The report's HTML file for series `name` (`out` a folder or an `.html` file).
fn series_report_path(out: &Path, name: &str) -> PathBuf {
    page_path(out, &format!("series-{name}-report.html"))
}

/// The series' tests, in row order, with their samples.
struct SeriesRecord {
    name: String,
    db: PathBuf,
    tests: Vec<(SeriesMember, StoredTest, Vec<Sample>)>,
}

fn load(db: &Path, name: &str, out: &Path) -> Result<SeriesRecord, ReportError> {
    let figure = out.join(format!("series-{name}-stress-strain.png"));
    for f in [figure, series_report_path(out, name)] {
        crate::output::refuse_clash("--out", &f, Some(db), &[])?;
    }
    let store = open_series(db, name)?;
    let mut tests = Vec::new();
    for (m, t) in series_tests(&store, name)? {
        let samples = store.samples(m.test_id)?;
        tests.push((m, t, samples));
    }
    Ok(SeriesRecord {
        name: name.to_string(),
        db: db.to_path_buf(),
        tests,
    })
}

/// The overlay figure of every specimen's stress-strain curve.
fn figure(dir: &Path, s: &SeriesRecord) -> Result<Vec<PathBuf>, ReportError> {
    let curves = s
        .tests
        .iter()
        .filter(|(_, _, samples)| samples.len() > 1)
        .map(|(m, t, samples)| {
            (
                format!("{} (test {})", m.tag.specimen_id, t.id),
                stress_strain_curve(t, samples),
            )
        })
        .collect();
    let title = format!(
        "series {}: {} specimen(s), {}",
        s.name,
        s.tests.len(),
        s.tests.first().map_or(String::new(), |(_, t, _)| format!(
            "{} with {} ({} rig)",
            t.procedure, t.controller, t.rig
        ))
    );
    Ok(series_stress_strain_figure(dir, &s.name, &title, curves)?)
}

/// `plot --series NAME --out DIR`: the series' stress-strain figure;
/// returns the files.
pub fn series_figure(db: &Path, name: &str, out: &Path) -> Result<Vec<PathBuf>, ReportError> {
    let s = load(db, name, out)?;
    figure(out, &s)
}

/// `report --series NAME --out DIR|FILE.html`: the series' report, its
/// figure inlined; returns the page.
pub fn series_report(db: &Path, name: &str, out: &Path) -> Result<PathBuf, ReportError> {
    let s = load(db, name, out)?;
    let scratch = scratch_dir(out)?;
    let fig_dir = scratch.as_ref().map_or(out, |d| d.path());
    let files = figure(fig_dir, &s)?;
    let mut h = html_head(&format!("servotest series {}: test report", s.name));
    let first = &s.tests[0].1;
    let _ = writeln!(
        h,
        "<table>\n<tr><th>standard</th><td>ISO 6892-1:2019, tensile testing at room temperature</td></tr>\n\
         <tr><th>method</th><td>{}</td></tr>\n<tr><th>procedure</th><td><code>{}</code></td></tr>\n\
         <tr><th>series</th><td><b>{}</b>: {} test(s) in {}</td></tr>\n</table>",
        esc(&method(first)),
        esc(&first.procedure),
        esc(&s.name),
        s.tests.len(),
        esc(&s.db.display().to_string())
    );
    // The ISO results any test of the series has (a flagged result that is
    // absent shows its flag instead).
    let keys: Vec<(&str, &str)> = iso_results()
        .filter(|(k, _)| {
            s.tests.iter().any(|(_, t, _)| {
                t.results
                    .iter()
                    .any(|r| r.name == *k || flags_of(k).any(|f| f == r.name))
            })
        })
        .collect();
    specimens_table(&mut h, &s, &keys);
    statistics_table(&mut h, &s, &keys);
    h.push_str("</table>\n<h2>Figure</h2>\n");
    for (_, svg) in svgs(&files)? {
        let _ = writeln!(h, "<figure>{svg}</figure>");
    }
    h.push_str(
        "<p>Each test's own report (its rates, events and configuration): \
         <code>servotest report ID</code>.</p>\n</body></html>\n",
    );
    let path = series_report_path(out, &s.name);
    write_page(&path, &h)?;
    Ok(path)
}

/// One row per specimen: its identification, S0, status and each result
/// of `keys` with its flags.
fn specimens_table(h: &mut String, s: &SeriesRecord, keys: &[(&str, &str)]) {
    h.push_str("<h2>Specimens and results</h2>\n<table><tr><th>row</th><th>specimen id</th><th>test</th><th>definition</th><th>S0 (mm²)</th><th>status</th>");
    for (k, sym) in keys {
        let _ = write!(h, "<th>{} <code>{}</code></th>", esc(sym), esc(k));
    }
    h.push_str("</tr>\n");
    for (m, t, _) in &s.tests {
        let get = |k: &str| t.results.iter().find(|r| r.name == k);
        let area = serde_json::from_value::<crate::specimen::Specimen>(t.specimen_json.clone())
            .map_or(f64::NAN, |sp| sp.area_mm2());
        let _ = write!(
            h,
            "<tr><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td class=\"num\">{area:.3}</td><td>{}</td>",
            m.tag.row,
            esc(&m.tag.specimen_id),
            t.id,
            esc(&t.specimen),
            esc(t.status.as_str())
        );
        for (k, _) in keys {
            let flags: Vec<&str> = flags_of(k).filter(|f| get(f).is_some()).collect();
            let cell = match get(k) {
                // A pure number (unit "1", the n-value) shows without
                // its unit: "0.222", not "0.222 1" in one cell.
                Some(r) if r.unit == "1" => format!("{:.3}", r.value),
                Some(r) => format!("{:.3} {}", r.value, esc(&r.unit)),
                None if !flags.is_empty() => "not reported".to_string(),
                None => "-".to_string(),
            };
            let flag_note = if flags.is_empty() {
                String::new()
            } else {
                format!("<br><code>{}</code>", flags.join(", "))
            };
            let _ = write!(
                h,
                "<td class=\"num{}\">{cell}{flag_note}</td>",
                if flags.is_empty() { "" } else { " flag" }
            );
        }
        h.push_str("</tr>\n");
    }
    h.push_str("</table>\n");
}

/// The series statistics of each result of `keys` (the table is left open).
fn statistics_table(h: &mut String, s: &SeriesRecord, keys: &[(&str, &str)]) {
    let all: Vec<_> = s.tests.iter().map(|(_, t, _)| t.results.clone()).collect();
    let stats = series_statistics(&all);
    h.push_str("<h2>Series statistics</h2>\n<p>Over the tests that have each result; SD is the sample standard deviation (n - 1).</p>\n<table><tr><th>symbol</th><th>result</th><th>n</th><th>mean</th><th>sd</th><th>min</th><th>max</th></tr>\n");
    for (k, sym) in keys {
        if let Some(st) = stats.get(*k) {
            let _ = writeln!(
                h,
                "<tr><td>{}</td><td>{k}</td><td class=\"num\">{}</td><td class=\"num\">{:.3}</td>\
                 <td class=\"num\">{:.3}</td><td class=\"num\">{:.3}</td><td class=\"num\">{:.3}</td></tr>",
                esc(sym),
                st.n,
                st.mean,
                st.sd,
                st.min,
                st.max
            );
        }
    }
}
