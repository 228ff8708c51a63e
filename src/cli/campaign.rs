//! `servotest campaign FILE [--db PATH] [--json] [--jobs N] [--sync-to URL] [--figures DIR]`:
//! runs every test of a campaign into the database (copying each to the
//! central store as it ends, with `--sync-to`) and prints the per-test
//! table and the MCS/P+I comparison (`--markdown`: the comparison as the
//! Markdown tables `docs/reproduction.md` quotes).

use servotest::results as res;
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;

use anyhow::Result;
use clap::Args;

use super::common::{default_db, definitions};
use servotest::analysis::{
    CampaignEntry, CampaignSummary, PairRow, campaign_markdown, compare_campaign,
};
use servotest::control::ControllerKind;
use servotest::session::{CampaignTest, SessionError, TestRun, run_campaign};
use servotest::store::StoredTest;

/// Arguments of `servotest campaign`.
#[derive(Debug, Args)]
pub struct CampaignArgs {
    /// Campaign name (in procedures/, e.g. campaign-ch7) or path to a .toml file.
    pub file: String,
    /// The global `--db` (given before or after the subcommand).
    #[arg(skip)]
    pub db: Option<PathBuf>,
    /// Print JSON: one object per test, then the pair rows and the summary.
    #[arg(long)]
    pub json: bool,
    /// Print the comparison as Markdown tables (the pairs, the tests
    /// without a pair, the summary line), as docs/reproduction.md quotes them.
    #[arg(long, conflicts_with = "json")]
    pub markdown: bool,
    /// Tests run in parallel (default: the available cores).
    #[arg(long)]
    pub jobs: Option<usize>,
    /// Who runs the campaign (default: SERVOTEST_OPERATOR, else the login name).
    #[arg(long)]
    pub operator: Option<String>,
    /// The frame definition the campaign runs on: frames/NAME.toml or a path (default: SERVOTEST_FRAME, else esh-thesis); its tests are labelled with its id.
    #[arg(long)]
    pub frame: Option<String>,
    /// Copy each test to the central store at URL (postgresql://...;
    /// default: SERVOTEST_SYNC_TO) as it ends, and the campaign's record at
    /// the end. If the server is unreachable the campaign is unaffected:
    /// one warning, and the next sync catches up.
    #[arg(long, value_name = "URL")]
    pub sync_to: Option<String>,
    /// An S-N campaign: draw its S-N diagram into DIR (NAME-sn.png, .svg).
    #[arg(long, value_name = "DIR")]
    pub figures: Option<PathBuf>,
}

fn fmt(v: f64, prec: usize) -> String {
    if v.is_finite() {
        format!("{v:.prec$}")
    } else {
        "-".into()
    }
}

/// Runs `servotest campaign`.
pub fn campaign(a: CampaignArgs) -> Result<bool> {
    let home = definitions();
    let (c, path) = servotest::procedure::load_campaign(&a.file, home.dirs("procedures"))?;
    let db = a.db.unwrap_or_else(default_db);
    let mut tests = servotest::session::expand_campaign(&c, &db, &home);
    if let Some(op) = &a.operator {
        for t in &mut tests {
            t.request.operator = op.clone();
        }
    }
    for t in &mut tests {
        t.request.frame.clone_from(&a.frame);
    }
    // Every definition loads before the first test runs (exit 2 otherwise).
    servotest::session::check_campaign(&path, &tests)?;
    // Create and migrate the database once, before the workers race to.
    servotest::store::Store::open(&db)?;
    // Runs with `tuning = "identify"`: identify and tune each specimen first.
    for note in servotest::tune::prepare_campaign(&mut tests, &db, &AtomicBool::new(false))? {
        errln!("servotest: campaign {}: {note}", c.name);
    }
    if let (Some(dir), Some(_)) = (&a.figures, &c.sn) {
        for e in ["png", "svg"] {
            let f = dir.join(format!("{}-sn.{e}", c.name));
            servotest::output::refuse_clash("--figures", &f, Some(&db), &[path.as_ref()])?;
        }
    }
    let jobs = a
        .jobs
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    let quiet = a.json || a.markdown || !std::io::IsTerminal::is_terminal(&std::io::stderr());
    let syncer = super::sync::CampaignSync::start(&db, a.sync_to.as_deref(), a.frame.as_deref());
    let runs = run_tests(&c.name, &tests, jobs, quiet, syncer.as_ref());
    let (entries, failed, mut json_rows) = collect_results(&tests, &runs);
    let recorded = record_campaign(&db, &c.name, &tests, &runs);
    if let Some(s) = syncer {
        s.finish();
    }
    recorded?;
    if c.sn.is_some() {
        super::sn::print_sn(
            &c.name,
            &tests,
            &runs,
            json_rows,
            a.json,
            a.figures.as_deref(),
        )?;
        return Ok(failed == 0);
    }
    let (pairs, summary) = compare_campaign(&entries);
    if a.json {
        print_json(&mut json_rows, &pairs, &summary, &c.name)?;
        return Ok(failed == 0);
    }
    if a.markdown {
        super::out::write(format_args!(
            "{}",
            campaign_markdown(&entries, &pairs, &summary)
        ));
        return Ok(failed == 0);
    }
    print_test_table(&c.name, tests.len(), jobs, &db, &entries);
    print_comparison_table(&pairs, &summary);
    Ok(failed == 0)
}

/// Runs the tests on `jobs` workers (Ctrl-C stops them), showing progress
/// on stderr unless `quiet`, and telling `syncer` as each test ends.
fn run_tests(
    name: &str,
    tests: &[CampaignTest],
    jobs: usize,
    quiet: bool,
    syncer: Option<&super::sync::CampaignSync>,
) -> Vec<Result<TestRun, SessionError>> {
    let stop = super::common::stop_on_signals();
    let runs = run_campaign(tests, jobs, stop, &|done, total| {
        if let Some(s) = syncer {
            s.test_ended();
        }
        if !quiet {
            errp!("\rservotest: campaign {name}: {done}/{total} tests");
        }
    });
    if !quiet {
        errln!();
    }
    runs
}

/// Splits the runs into comparison entries, a reported failure count and the per-test JSON rows.
fn collect_results<'a>(
    tests: &'a [CampaignTest],
    runs: &'a [Result<TestRun, SessionError>],
) -> (Vec<CampaignEntry<'a>>, usize, Vec<serde_json::Value>) {
    let mut entries = Vec::new();
    let mut failed = 0;
    let mut json_rows = Vec::new();
    for (t, r) in tests.iter().zip(runs) {
        match r {
            Ok(run) => {
                entries.push(CampaignEntry {
                    label: &t.label,
                    test: &run.stored,
                });
                json_rows.push(test_json_row(t, &run.stored));
            }
            Err(e) => {
                failed += 1;
                errln!(
                    "servotest: test {} ({} {} {}): {e}",
                    t.index,
                    t.label,
                    t.request.specimen,
                    t.request.controller.as_str()
                );
                json_rows.push(serde_json::json!({
                    "row": "test", "index": t.index, "set": t.label, "specimen": t.request.specimen,
                    "controller": t.request.controller.as_str(), "status": "error", "reason": e.to_string(),
                }));
            }
        }
    }
    (entries, failed, json_rows)
}

/// The JSON row of a completed test: its identity, status and results.
fn test_json_row(t: &CampaignTest, s: &StoredTest) -> serde_json::Value {
    let mut o = serde_json::Map::new();
    o.insert("row".into(), "test".into());
    o.insert("index".into(), t.index.into());
    o.insert("set".into(), t.label.clone().into());
    o.insert("id".into(), s.id.into());
    o.insert("specimen".into(), s.specimen.clone().into());
    o.insert("procedure".into(), s.procedure.clone().into());
    o.insert("controller".into(), s.controller.clone().into());
    o.insert("rig".into(), s.rig.clone().into());
    o.insert("seed".into(), s.seed.into());
    o.insert("status".into(), s.status.as_str().into());
    o.insert("reason".into(), s.reason.clone().into());
    for res in &s.results {
        o.entry(res.name.clone())
            .or_insert_with(|| serde_json::json!(res.value));
    }
    serde_json::Value::Object(o)
}

/// Records the completed tests as a run of campaign `name` in the database.
fn record_campaign(
    db: &Path,
    name: &str,
    tests: &[CampaignTest],
    runs: &[Result<TestRun, SessionError>],
) -> Result<()> {
    let mut store = servotest::store::Store::open(db)?;
    let done: Vec<(usize, String, i64)> = tests
        .iter()
        .zip(runs)
        .filter_map(|(t, r)| {
            r.as_ref()
                .ok()
                .map(|run| (t.index, t.label.clone(), run.stored.id))
        })
        .collect();
    store.record_campaign(name, &done)?;
    Ok(())
}

/// Appends the pair rows and the summary to the test rows and prints them all as JSON.
fn print_json(
    json_rows: &mut Vec<serde_json::Value>,
    pairs: &[PairRow],
    summary: &CampaignSummary,
    name: &str,
) -> Result<()> {
    for p in pairs {
        let mut v = serde_json::to_value(p)?;
        if let Some(o) = v.as_object_mut() {
            o.insert("row".into(), "pair".into());
        }
        json_rows.push(v);
    }
    let mut v = serde_json::to_value(summary)?;
    if let Some(o) = v.as_object_mut() {
        o.insert("row".into(), "summary".into());
        o.insert("campaign".into(), name.into());
    }
    json_rows.push(v);
    outln!("{}", serde_json::to_string_pretty(json_rows)?);
    Ok(())
}

/// Prints the campaign header line and the per-test table.
fn print_test_table(name: &str, n_tests: usize, jobs: usize, db: &Path, entries: &[CampaignEntry]) {
    outln!(
        "campaign {}: {} tests, {} jobs, database {}",
        name,
        n_tests,
        jobs,
        db.display()
    );
    outln!(
        "{:>3} {:>5}  {:<20} {:<10} {:<4} {:<11} {:>10} {:>8} {:>8} {:>10} {:>7}",
        "#",
        "id",
        "set",
        "specimen",
        "ctrl",
        "status",
        "ISE V^2s",
        "RMS kN",
        "max kN",
        "k N/mm",
        "E GPa"
    );
    for e in entries {
        let t = e.test;
        let g = |d: &res::Declared| d.in_results(&t.results).unwrap_or(f64::NAN);
        outln!(
            "{:>3} {:>5}  {:<20} {:<10} {:<4} {:<11} {:>10} {:>8} {:>8} {:>10} {:>7}",
            entries
                .iter()
                .position(|x| std::ptr::eq(x.test, t))
                .unwrap_or(0),
            t.id,
            e.label,
            t.specimen,
            t.controller,
            t.status.as_str(),
            fmt(g(&res::ISE), 4),
            fmt(g(&res::RMS_ERROR), 3),
            fmt(g(&res::MAX_ABS_ERROR), 3),
            fmt(g(&res::STIFFNESS), 0),
            fmt(g(&res::MODULUS), 1),
        );
    }
}

/// Prints the MCS against P+I comparison table, its footnote and the summary line.
fn print_comparison_table(pairs: &[PairRow], summary: &CampaignSummary) {
    outln!("\nMCS against P+I (ratio < 1: MCS tracks its reference model better)");
    outln!(
        "{:<20} {:<10} {:>10} {:>10} {:>8} {:>8} {:>8} {:>10} {:>8} {:>7} {:>6} {:>8} {:>6}",
        "set",
        "specimen",
        "ISE MCS",
        "ISE P+I",
        "ratio",
        "RMS MCS",
        "RMS P+I",
        "k MCS",
        "k ref",
        "E MCS",
        "E ref",
        "Rp02 P+I",
        "Rp ref"
    );
    for p in pairs {
        outln!(
            "{:<20} {:<10} {:>10} {:>10} {:>8} {:>8} {:>8} {:>10} {:>8} {:>7} {:>6} {:>8} {:>6}",
            p.label,
            p.specimen,
            fmt(p.ise_mcs_v2s, 4),
            fmt(p.ise_pi_v2s, 4),
            if p.status_mcs == "completed" && p.status_pi == "completed" {
                fmt(p.ratio_mcs_over_pi, 3)
            } else {
                format!("{}*", fmt(p.ratio_mcs_over_pi, 3))
            },
            fmt(p.rms_error_mcs_kn, 3),
            fmt(p.rms_error_pi_kn, 3),
            fmt(p.stiffness_mcs_n_per_mm, 0),
            fmt(p.stiffness_reference_n_per_mm, 0),
            fmt(p.modulus_mcs_gpa, 1),
            fmt(p.modulus_reference_gpa, 0),
            fmt(p.rp02_pi_mpa, 1),
            fmt(p.proof_stress_reference_mpa, 0),
        );
    }
    if pairs
        .iter()
        .any(|p| p.status_mcs != "completed" || p.status_pi != "completed")
    {
        outln!(
            "* a test of the pair did not complete (see its status): its ISE covers only the time it ran"
        );
    }
    outln!(
        "\n{} pairs; MCS has the lower ISE in {}; geometric-mean ISE ratio MCS/P+I = {}",
        summary.pairs,
        summary.mcs_lower_ise,
        fmt(summary.geometric_mean_ratio, 4)
    );
}

/// Arguments of `servotest campaign-plot`.
#[derive(Debug, Args)]
pub struct CampaignPlotArgs {
    /// Campaign name (in procedures/) or path; its newest run in the database is drawn.
    pub file: String,
    /// Output directory for the PNG and SVG files.
    #[arg(long)]
    pub out: PathBuf,
    /// The global `--db` (given before or after the subcommand).
    #[arg(skip)]
    pub db: Option<PathBuf>,
}

/// `servotest campaign-plot`: cumulative ISE over time per specimen, MCS
/// against P+I, one figure per set (as the thesis's figs. 7.19, 7.20, 7.29
/// and 7.30).
pub fn campaign_plot(a: CampaignPlotArgs) -> Result<()> {
    use servotest::plot::{Panel, Series, grid_figure};
    let home = definitions();
    let (c, cpath) = servotest::procedure::load_campaign(&a.file, home.dirs("procedures"))?;
    let db = a.db.unwrap_or_else(default_db);
    let store = servotest::store::Store::open_readonly(&db)?;
    let tests = store.latest_campaign(&c.name)?;
    if tests.is_empty() {
        anyhow::bail!(
            "no run of campaign `{}` in {}: run `servotest campaign {}` first",
            c.name,
            db.display(),
            a.file
        );
    }
    // label -> specimen -> series
    let mut sets: Vec<(String, Vec<Panel>)> = Vec::new();
    for (_, label, id) in &tests {
        let Some(t) = store.get_test(*id)? else {
            continue;
        };
        let samples = store.samples(*id)?;
        let (events, cycles) = (store.events(*id)?, store.cycles(*id)?);
        // The same cumulative ISE as `plot` draws, ending at the stored `ise_v2s`.
        let points = servotest::plot::FigureRecord {
            test: &t,
            samples: &samples,
            events: &events,
            cycles: &cycles,
        }
        .ise_curve();
        if points.len() < 2 {
            errln!("servotest: test {id} has too few samples or cycles to draw: skipped");
            continue;
        }
        let name =
            ControllerKind::parse(&t.controller).map_or(t.controller.as_str(), |k| k.label());
        let series = Series::line(
            format!("{name} ({}, seed {})", t.status.as_str(), t.seed),
            points,
        );
        let set = match sets.iter_mut().position(|(l, _)| l == label) {
            Some(i) => &mut sets[i].1,
            None => {
                sets.push((label.clone(), Vec::new()));
                &mut sets.last_mut().expect("just pushed").1
            }
        };
        match set.iter_mut().find(|p| p.title == t.specimen) {
            Some(p) => p.series.push(series),
            None => set.push(Panel {
                title: t.specimen.clone(),
                x_label: "time (s)".into(),
                y_label: "cumulative ISE (V^2 s)".into(),
                log_y_floor: Some(1e-4),
                bounds: None,
                series: vec![series],
            }),
        }
    }
    for (label, _) in &sets {
        for e in ["png", "svg"] {
            let f = a.out.join(format!("{}-{}-ise.{e}", c.name, label));
            servotest::output::refuse_clash("--out", &f, Some(&db), &[cpath.as_ref()])?;
        }
    }
    for (label, panels) in &sets {
        let files = grid_figure(
            &a.out,
            &format!("{}-{}-ise", c.name, label),
            &format!(
                "campaign {}, {}: cumulative ISE of x_m - y (simulated, esh model)",
                c.name, label
            ),
            panels,
        )?;
        for f in files {
            outln!("{}", f.display());
        }
    }
    Ok(())
}
