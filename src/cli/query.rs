//! The record-reading commands: `specimens`, `procedures`, `results`,
//! `show`, `export` and `sql`.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use clap::Args;

use super::{default_db, definitions};
use servotest::control::ControllerKind;
use servotest::record::{Event, Status};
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
        return super::series::results_series(&db, name, a.json);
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
            return Err(super::UsageError(format!(
                "--{what} {}: no test of that {what} is recorded; recorded {what}s: {known}",
                w.escape_debug()
            ))
            .into());
        }
    }
    Ok(())
}

/// The JSON shape shared by `run --json` and `show --json`.
pub fn test_json(t: &StoredTest) -> serde_json::Value {
    let results: serde_json::Map<String, serde_json::Value> = t
        .results
        .iter()
        .map(|r| (r.name.clone(), serde_json::json!(r.value)))
        .collect();
    let units: serde_json::Map<String, serde_json::Value> = t
        .results
        .iter()
        .map(|r| (r.name.clone(), serde_json::json!(r.unit)))
        .collect();
    serde_json::json!({
        "id": t.id,
        "status": t.status.as_str(),
        "reason": t.reason,
        "specimen": t.specimen,
        "procedure": t.procedure,
        "controller": t.controller_json,
        "rig": t.rig,
        "seed": t.seed,
        "ticks": t.ticks,
        "duration_s": t.duration_s,
        "results": results,
        "units": units,
        "created": t.created,
        "finished": t.finished,
        "host": t.host,
        "software_version": t.software_version,
        "git_revision": t.git_revision,
        "procedure_definition": t.procedure_json,
        "specimen_definition": t.specimen_json,
        "rig_definition": t.rig_json,
        "decimation": t.decimation,
        "samples": t.samples,
        "operator": t.operator,
        "frame": t.frame,
        "uuid": t.uuid,
        "procedure_sha256": t.procedure_sha256,
        "specimen_sha256": t.specimen_sha256,
        "overrides": t.overrides,
        "warnings": t.warnings,
        "calibrations": t.calibrations,
        "seal": t.seal,
        "corrections": t.corrections,
    })
}

/// `test_json` with the test's events added under `events`.
pub fn test_json_with_events(t: &StoredTest, events: &[Event]) -> serde_json::Value {
    let mut v = test_json(t);
    if let Some(o) = v.as_object_mut() {
        o.insert("events".into(), serde_json::json!(events));
    }
    v
}

/// The events of a test, one per line.
pub fn print_events(events: &[Event]) {
    if events.is_empty() {
        return;
    }
    outln!("events:");
    outln!("  {:>12}  {:>9}  {:<9} detail", "t s", "tick", "kind");
    for e in events {
        outln!(
            "  {:>12.3}  {:>9}  {:<9} {}",
            e.t_s,
            e.tick,
            e.kind,
            e.detail
        );
    }
}

/// The MCS settings of a record in one line: order, t_s, alpha, beta, the
/// adaptation scale (recorded as `adaptation_scale_per_v`, or as
/// `scale_counts_per_v` by servotest before the 50/V default), the law,
/// the leakage if any, the anti-windup and where the gains started. Records
/// written before the law and anti-windup were selectable ran the thesis
/// law with the lock.
fn mcs_settings_line(c: &serde_json::Value) -> Option<String> {
    if c["kind"] != ControllerKind::Mcs.as_str() {
        return None;
    }
    let num = |k: &str| c[k].as_f64().map_or("?".into(), |v| v.to_string());
    let scale = c
        .get("adaptation_scale_per_v")
        .or_else(|| c.get("scale_counts_per_v"))
        .and_then(|v| v.as_f64())
        .map_or("?".into(), |v| v.to_string());
    let law = c["adaptation"].as_str().unwrap_or("thesis");
    let law = if law == "normalised" {
        format!(
            "normalised (rho {} V, a {} V)",
            num("norm_rho_v"),
            num("norm_ref_v")
        )
    } else {
        law.to_string()
    };
    // Recorded only when set (absent: none, the thesis law).
    let law = match c["leakage_per_s"].as_f64() {
        Some(l) if l > 0.0 => format!("{law}, leakage {l} /s"),
        _ => law,
    };
    // Absent in records made before the rule existed (they carried the gains).
    let law = match c["transfer"].as_str() {
        Some("rescale") | None => law,
        Some(t) => format!("{law}, transfer {t}"),
    };
    let start = match c["start_from_test"].as_i64() {
        Some(id) => format!("final gains of test {id}"),
        None if c["k0"]
            .as_array()
            .is_none_or(|k| k.iter().all(|v| v == 0.0))
            && c["kr0"].as_f64().unwrap_or(0.0) == 0.0 =>
        {
            "zero gains".into()
        }
        None => format!("K {} K_r {}", c["k0"], num("kr0")),
    };
    Some(format!(
        "mcs: order {}, t_s {} s, alpha {}, beta {}, adaptation scale {} /V, {} law, anti-windup {}, start {}",
        num("order"),
        num("ts_s"),
        num("alpha"),
        num("beta"),
        scale,
        law,
        c["anti_windup"].as_str().unwrap_or("lock"),
        start
    ))
}

/// A short human summary of one test.
pub fn print_human(t: &StoredTest) {
    outln!(
        "test {}: {} on {} with {} ({} rig, seed {})",
        t.id,
        t.procedure,
        t.specimen,
        t.controller,
        t.rig,
        t.seed
    );
    outln!("status: {} ({})", t.status.as_str(), t.reason);
    if t.status != servotest::record::Status::Running {
        outln!("ran {} ticks, {:.3} s", t.ticks, t.duration_s);
    }
    print_provenance(t);
    if let Some(line) = mcs_settings_line(&t.controller_json) {
        outln!("{line}");
    }
    print_results(&t.results);
    if !t.decimation.is_empty() {
        let skipped: u64 = t.decimation.iter().map(|d| d.rows_skipped).sum();
        outln!("decimated: {skipped} samples skipped (the recorder fell behind):");
        outln!(
            "  {:>10}  {:>10}  {:>7}  {:>9}  skipped",
            "first tick",
            "last tick",
            "every",
            "kept"
        );
        for d in &t.decimation {
            outln!(
                "  {:>10}  {:>10}  {:>7}  {:>9}  {}",
                d.first_tick,
                d.last_tick,
                d.factor,
                d.rows_kept,
                d.rows_skipped
            );
        }
    }
}

/// The results, grouped with the test's purpose first, in the units of
/// the trade, inputs last (`analysis::present_results`).
fn print_results(results: &[servotest::record::ResultValue]) {
    let groups = servotest::analysis::present_results(results);
    if !groups.is_empty() {
        outln!("  {:<36} {:>14} unit", "result", "value");
    }
    for g in groups {
        outln!("{}:", g.title);
        for r in &g.rows {
            outln!("  {:<36} {:>14} {}", r.name, r.value, r.unit);
        }
    }
}

/// The samples kept, who ran it, the calibrations in force, the seal and
/// corrections, in a few lines.
fn print_provenance(t: &StoredTest) {
    let sp = &t.samples;
    match (sp.first_tick, sp.last_tick) {
        (Some(a), Some(b)) => outln!(
            "samples kept: {} (ticks {a}..={b}, t = {:.3}..{:.3} s)",
            sp.kept,
            sp.t_first_s.unwrap_or(f64::NAN),
            sp.t_last_s.unwrap_or(f64::NAN)
        ),
        _ => outln!("samples kept: 0"),
    }
    outln!(
        "operator: {}  host: {}  servotest {} ({})",
        t.operator,
        t.host,
        t.software_version,
        t.git_revision
    );
    for c in &t.calibrations {
        match &c.calibration {
            Some(k) => outln!(
                "calibration {}: class {}, verified {}, due {} ({}){}",
                c.channel,
                k.class,
                k.verified,
                k.due,
                c.state,
                if k.certificate.is_empty() {
                    String::new()
                } else {
                    format!(", certificate {}", k.certificate)
                }
            ),
            None => outln!("calibration {}: missing", c.channel),
        }
    }
    for w in &t.warnings {
        outln!("warning: {w}");
    }
    match &t.seal {
        Some(s) => outln!("sealed: {s}"),
        None => outln!("sealed: not yet"),
    }
    for c in &t.corrections {
        outln!(
            "correction {} by {} on {}: {} {} -> {} ({})",
            c.id,
            c.operator,
            c.created,
            c.target,
            c.old_value,
            c.new_value,
            c.reason
        );
    }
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
            return Err(super::UsageError(format!(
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
