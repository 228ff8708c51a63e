//! The record-reading commands: `specimens`, `procedures`, `results`,
//! `show`, `export` and `sql`.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use clap::Args;

use super::common::{default_db, definitions, report_error};
use super::print::{
    print_events, print_human, print_series, series_json, test_json, test_json_with_events,
};
use servotest::analysis::series_statistics;
use servotest::control::ControllerKind;
use servotest::record::Status;
use servotest::report::{open_series, series_tests};
use servotest::store::{Central, QueryTable, Store, StoredTest, TestFilter, is_central_url};

/// Arguments of `servotest results`.
#[derive(Debug, Args)]
pub struct ResultsArgs {
    /// Only this specimen.
    #[arg(long)]
    specimen: Option<String>,
    /// Only this procedure.
    #[arg(long)]
    procedure: Option<String>,
    /// Only this controller.
    #[arg(long, value_enum)]
    controller: Option<ControllerKind>,
    /// Only this status.
    #[arg(long, value_parser = status_names())]
    status: Option<String>,
    /// Only this frame's tests.
    #[arg(long)]
    frame: Option<String>,
    /// The tests of this series (`run --series FILE`: the file's stem),
    /// with the statistics of each result (n, mean, sd, min, max).
    #[arg(long, conflicts_with_all = ["specimen", "procedure", "controller", "status", "frame"])]
    series: Option<String>,
    /// The global `--db` (given before or after the subcommand).
    #[arg(skip)]
    pub db: Option<PathBuf>,
    /// Print JSON.
    #[arg(long)]
    json: bool,
}

/// The statuses `results --status` accepts.
fn status_names() -> clap::builder::PossibleValuesParser {
    clap::builder::PossibleValuesParser::new(Status::ALL.map(Status::as_str))
}

/// The central store's URL when `db` names one (`postgresql://...`).
fn central_url(db: &Path) -> Option<&str> {
    db.to_str().filter(|s| is_central_url(s))
}

/// `specimens`: name, material, cross-section and stiffness k = E A / L
/// (table 7.1), and where each definition was found.
pub fn specimens(json: bool) -> Result<()> {
    let list = servotest::specimen::list(definitions().dirs("specimens"))?;
    if json {
        let v: Vec<_> = list
            .iter()
            .map(|(s, origin)| {
                // Every field of the definition, and what servotest computes from it.
                let mut v = serde_json::to_value(s).unwrap_or_default();
                v["area_mm2"] = serde_json::json!(s.area_mm2());
                v["stiffness_n_per_mm"] = serde_json::json!(s.stiffness_n_per_mm());
                // The specimen model's Basquin constants under the names an
                // S-N campaign's fit reports (`campaign --json`, row `sn`).
                v["basquin_b"] = serde_json::json!(s.fatigue_strength_exponent);
                v["basquin_sf_mpa"] = serde_json::json!(s.fatigue_strength_coefficient_mpa);
                v["origin"] = serde_json::json!(origin.as_str());
                v
            })
            .collect();
        outln!("{}", serde_json::to_string_pretty(&v)?);
        return Ok(());
    }
    outln!(
        "{:<12} {:<22} {:>12} {:>9} {:>7} {:>6} {:>9} {:>14}  from",
        "name",
        "material",
        "section mm",
        "S0 mm^2",
        "L mm",
        "E GPa",
        "Rp0.2 MPa",
        "k N/mm"
    );
    for (s, origin) in &list {
        let dims: Vec<String> = s
            .section()
            .dimensions()
            .iter()
            .map(|d| d.1.to_string())
            .collect();
        let shape = match s.geometry {
            servotest::specimen::GeometryKind::Round => "d",
            servotest::specimen::GeometryKind::Rectangular => "",
            servotest::specimen::GeometryKind::Tube => "tube ",
        };
        outln!(
            "{:<12} {:<22} {:>12} {:>9.2} {:>7} {:>6} {:>9} {:>14.0}  {}",
            s.name,
            s.material,
            format!("{shape}{}", dims.join(" x ")),
            s.area_mm2(),
            s.length_mm,
            s.modulus_gpa,
            s.proof_stress_mpa,
            s.stiffness_n_per_mm(),
            origin.as_str()
        );
    }
    Ok(())
}

/// `procedures`: name, waveform, interval, where it was found and description.
pub fn procedures(json: bool) -> Result<()> {
    let list = servotest::procedure::list(definitions().dirs("procedures"))?;
    if json {
        let v: Vec<_> = list
            .iter()
            .map(|(p, origin)| {
                let mut v = serde_json::to_value(&p.procedure).unwrap_or_default();
                v["origin"] = serde_json::json!(origin.as_str());
                v["path"] = serde_json::json!(p.path.display().to_string());
                v
            })
            .collect();
        outln!("{}", serde_json::to_string_pretty(&v)?);
        return Ok(());
    }
    outln!(
        "{:<22} {:<9} {:>6}  {:<7}  description",
        "name",
        "waveform",
        "D s",
        "from"
    );
    for (p, origin) in &list {
        let p = &p.procedure;
        outln!(
            "{:<22} {:<9} {:>6}  {:<7}  {}",
            p.name,
            format!("{:?}", p.waveform()).to_lowercase(),
            p.interval_s,
            origin.as_str(),
            p.description
        );
    }
    Ok(())
}

fn open_existing(db: &Path) -> Result<Store> {
    if !db.exists() {
        bail!(
            "no database at {} (run a test first, or give --db)",
            db.display()
        );
    }
    Store::open_for_reading(db).with_context(|| format!("opening {}", db.display()))
}

/// `results`: tests in creation order.
pub fn results(a: ResultsArgs) -> Result<()> {
    let db = a.db.unwrap_or_else(default_db);
    if let Some(name) = &a.series {
        return results_series(&db, name, a.json);
    }
    let filter = TestFilter {
        specimen: a.specimen,
        procedure: a.procedure,
        controller: a.controller.map(|c| c.as_str().to_string()),
        status: a.status,
    };
    let list_of = |f: &TestFilter| -> Result<Vec<servotest::store::TestSummary>> {
        Ok(match central_url(&db) {
            Some(url) => Central::open(url)?.list_tests(f, a.frame.as_deref())?,
            None => {
                let mut list = open_existing(&db)?.list_tests(f)?;
                if let Some(frame) = &a.frame {
                    list.retain(|t| &t.frame == frame);
                }
                list
            }
        })
    };
    let list = list_of(&filter)?;
    if list.is_empty() && (filter.specimen.is_some() || filter.procedure.is_some()) {
        check_names(&filter, &list_of(&TestFilter::default())?)?;
    }
    if a.json {
        outln!("{}", serde_json::to_string_pretty(&list)?);
        return Ok(());
    }
    outln!(
        "{:>5}  {:<20}  {:<11}  {:<18}  {:<4}  {:<8}  {:<11}  reason",
        "id",
        "created",
        "specimen",
        "procedure",
        "ctrl",
        "rig",
        "status"
    );
    for t in list {
        outln!(
            "{:>5}  {:<20}  {:<11}  {:<18}  {:<4}  {:<8}  {:<11}  {}",
            t.id,
            t.created,
            t.specimen,
            t.procedure,
            t.controller,
            t.rig,
            t.status.as_str(),
            t.reason
        );
    }
    Ok(())
}

/// `results --series NAME [--json]`: the series' tests and the
/// statistics of each result.
fn results_series(db: &Path, name: &str, json: bool) -> Result<()> {
    let store = open_series(db, name).map_err(report_error)?;
    let tests = series_tests(&store, name)?;
    let results: Vec<_> = tests.iter().map(|(_, t)| t.results.clone()).collect();
    let stats = series_statistics(&results);
    if !json {
        print_series(name, db, &tests, &stats);
        return Ok(());
    }
    let rows: Vec<_> = tests
        .iter()
        .map(|(m, t)| {
            let mut v = test_json(t);
            v["series"] = serde_json::json!(name);
            v["specimen_id"] = serde_json::json!(m.tag.specimen_id);
            v["row"] = serde_json::json!(m.tag.row);
            v
        })
        .collect();
    outln!(
        "{}",
        serde_json::to_string_pretty(&series_json(name, &rows, &stats))?
    );
    Ok(())
}

/// A name filter: the option, its value, the recorded field it matches.
type Check<'a> = (
    &'a str,
    &'a Option<String>,
    fn(&servotest::store::TestSummary) -> &str,
);

/// A `--specimen` or `--procedure` filter that names nothing recorded is
/// a usage error naming the recorded values (a typo, not an empty table).
fn check_names(filter: &TestFilter, all: &[servotest::store::TestSummary]) -> Result<()> {
    let checks: [Check; 2] = [
        ("specimen", &filter.specimen, |t| &t.specimen),
        ("procedure", &filter.procedure, |t| &t.procedure),
    ];
    for (what, wanted, field) in checks {
        let Some(w) = wanted else { continue };
        let mut known: Vec<&str> = all.iter().map(field).collect();
        known.sort_unstable();
        known.dedup();
        if !known.contains(&w.as_str()) {
            let known = if known.is_empty() {
                "none (no tests recorded)".to_string()
            } else {
                known.join(", ")
            };
            return Err(super::common::UsageError(format!(
                "--{what} {}: no test of that {what} is recorded; recorded {what}s: {known}",
                w.escape_debug()
            ))
            .into());
        }
    }
    Ok(())
}

/// On a frame's own file, `--frame F` names the frame test `t` must be of.
fn check_frame(t: &StoredTest, frame: Option<&str>, db: &Path) -> Result<()> {
    match frame {
        Some(f) if t.frame != f => bail!(
            "test {} of {} is of frame {:?}, not {f:?}",
            t.id,
            db.display(),
            t.frame
        ),
        _ => Ok(()),
    }
}

/// `show` (`frame`: which frame's test `id`; on a local file, a check).
pub fn show(id: i64, db: &Path, frame: Option<&str>, json: bool) -> Result<()> {
    let (t, events) = if let Some(url) = central_url(db) {
        let mut c = Central::open(url)?;
        let uuid = c.find(id, frame)?;
        (c.get_test(uuid)?, c.events(uuid)?)
    } else {
        let store = open_existing(db)?;
        let t = store
            .get_test(id)?
            .with_context(|| format!("no test with id {id} in {}", db.display()))?;
        check_frame(&t, frame, db)?;
        let events = store.events(id)?;
        (t, events)
    };
    if json {
        outln!(
            "{}",
            serde_json::to_string_pretty(&test_json_with_events(&t, &events))?
        );
    } else {
        print_human(&t);
        print_events(&events);
    }
    Ok(())
}

/// `export` (`frame`: which frame's test `id`; on a local file, a check).
pub fn export(id: i64, db: &Path, frame: Option<&str>, csv: &Path) -> Result<()> {
    if let Some(url) = central_url(db) {
        let mut c = Central::open(url)?;
        let uuid = c.find(id, frame)?;
        let mut out = servotest::output::AtomicFile::create(csv)
            .with_context(|| format!("creating a temporary file beside {}", csv.display()))?;
        let n = c.export_csv(uuid, std::io::BufWriter::new(out.file()))?;
        out.commit()
            .with_context(|| format!("writing {}", csv.display()))?;
        errln!(
            "servotest: wrote {n} samples of test {id} ({uuid}) to {}",
            csv.display()
        );
        return Ok(());
    }
    servotest::output::refuse_clash("--csv", csv, Some(db), &[])?;
    let store = open_existing(db)?;
    match store.get_test(id)? {
        None => bail!("no test with id {id} in {}", db.display()),
        Some(t) => check_frame(&t, frame, db)?,
    }
    let mut out = servotest::output::AtomicFile::create(csv)
        .with_context(|| format!("creating a temporary file beside {}", csv.display()))?;
    let n = store.export_csv(id, std::io::BufWriter::new(out.file()))?;
    out.commit()
        .with_context(|| format!("writing {}", csv.display()))?;
    errln!(
        "servotest: wrote {n} samples of test {id} to {}",
        csv.display()
    );
    Ok(())
}

/// A read-only query on a local database file.
fn local_sql(query: &str, db: &Path) -> Result<QueryTable> {
    let store = Store::open_for_reading(db)
        .with_context(|| format!("opening {} read-only", db.display()))?;
    for id in store.judged_dead() {
        errln!(
            "servotest: note: test {id} is stored `running` but the process recording it is gone: it is interrupted (the database is read-only here, so the stored status is not updated)"
        );
    }
    Ok(store.query_readonly(query)?)
}

/// `sql`: read-only query, as an aligned table or CSV (`frame`: on the
/// central store, only that frame's rows are seen).
pub fn sql(query: &str, db: &Path, frame: Option<&str>, as_csv: bool) -> Result<()> {
    let t = match (central_url(db), frame) {
        (Some(url), _) => Central::open(url)?.query_readonly(query, frame)?,
        (None, Some(_)) => {
            return Err(super::common::UsageError(format!(
                "--frame filters `sql` on the central store (--db postgresql://...); on the \
                 frame's file {} select the frame in the query (the frame of a test is \
                 test_identity.frame)",
                db.display()
            ))
            .into());
        }
        (None, None) => local_sql(query, db)?,
    };
    if as_csv {
        let mut w = csv::Writer::from_writer(std::io::stdout());
        w.write_record(&t.columns)?;
        for r in &t.rows {
            w.write_record(r)?;
        }
        w.flush()?;
        return Ok(());
    }
    let mut widths: Vec<usize> = t.columns.iter().map(|c| c.chars().count()).collect();
    for r in &t.rows {
        for (i, v) in r.iter().enumerate() {
            widths[i] = widths[i].max(v.chars().count());
        }
    }
    let line = |cells: &[String]| {
        cells
            .iter()
            .enumerate()
            .map(|(i, c)| {
                // Padded by hand: `{:<w$}` panics for widths over 65 535
                // (a `group_concat` cell).
                let pad = widths[i].saturating_sub(c.chars().count());
                format!("{c}{}", " ".repeat(pad))
            })
            .collect::<Vec<_>>()
            .join("  ")
    };
    outln!("{}", line(&t.columns));
    outln!(
        "{}",
        widths
            .iter()
            .map(|w| "-".repeat(*w))
            .collect::<Vec<_>>()
            .join("  ")
    );
    for r in &t.rows {
        outln!("{}", line(r));
    }
    Ok(())
}
