//! How the CLI prints a stored test and a series: the JSON shape shared
//! by `run --json` and `show --json`, the human summary, the events, and
//! a series' one-line-per-test table with its statistics. Printing only:
//! nothing here calls another command.

use servotest::results as res;
use std::collections::BTreeMap;
use std::path::Path;

use servotest::analysis::SeriesStats;
use servotest::control::ControllerKind;
use servotest::record::Event;
use servotest::store::{SeriesMember, StoredTest};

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
        "frame_definition": t.frame_definition,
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
/// adaptation scale per loop unit (recorded as `adaptation_scale_per_unit`;
/// as `adaptation_scale_per_v` before loop units, or as `scale_counts_per_v`
/// before the 50/V default, the same number on `esh-thesis`), the law,
/// the leakage if any, the anti-windup and where the gains started. Records
/// written before the law and anti-windup were selectable ran the thesis
/// law with the lock.
fn mcs_settings_line(c: &serde_json::Value) -> Option<String> {
    if c["kind"] != ControllerKind::Mcs.as_str() {
        return None;
    }
    let num = |k: &str| c[k].as_f64().map_or("?".into(), |v| v.to_string());
    // Today's key, else the old one of a record made before loop units.
    let either = |k: &str, old: &str| {
        c.get(k)
            .or_else(|| c.get(old))
            .and_then(|v| v.as_f64())
            .map_or("?".into(), |v| v.to_string())
    };
    let scale = c
        .get("adaptation_scale_per_unit")
        .or_else(|| c.get("adaptation_scale_per_v"))
        .or_else(|| c.get("scale_counts_per_v"))
        .and_then(|v| v.as_f64())
        .map_or("?".into(), |v| v.to_string());
    let law = c["adaptation"].as_str().unwrap_or("thesis");
    let law = if law == "normalised" {
        format!(
            "normalised (rho {}, a {} loop units)",
            either("norm_rho_units", "norm_rho_v"),
            either("norm_ref_units", "norm_ref_v")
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
        "mcs: order {}, t_s {} s, alpha {}, beta {}, adaptation scale {} /loop unit, {} law, anti-windup {}, start {}",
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
    match &t.frame_definition {
        Some(d) => outln!("frame: {} (definition sha256 {})", t.frame, d.sha256),
        None => outln!("frame: {} (definition not recorded)", t.frame),
    }
    for c in &t.calibrations {
        match &c.calibration {
            Some(k) => outln!(
                "calibration {} ({}): class {}, verified {}, due {} ({}){}",
                c.channel,
                if c.serial.is_empty() {
                    "transducer not recorded"
                } else {
                    &c.serial
                },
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

/// The series `name` on `db`: its tests (`series_tests`), one line
/// each, then the statistics `stats` of the main results.
pub fn print_series(
    name: &str,
    db: &Path,
    tests: &[(SeriesMember, StoredTest)],
    stats: &BTreeMap<String, SeriesStats>,
) {
    outln!("series {name}: {} test(s) in {}", tests.len(), db.display());
    let mut head = format!("{:>5}  {:<12}  {:<10}", "test", "specimen id", "status");
    for d in res::SERIES_MAIN {
        head.push_str(&format!("  {:>9}", d.name));
    }
    outln!("{head}");
    for (m, t) in tests {
        let mut line = format!(
            "{:>5}  {:<12}  {:<10}",
            t.id,
            m.tag.specimen_id,
            t.status.as_str()
        );
        for d in res::SERIES_MAIN {
            match d.in_results(&t.results) {
                Some(v) => line.push_str(&format!("  {v:>9.2}")),
                None => line.push_str(&format!("  {:>9}", "-")),
            }
        }
        outln!("{line}");
    }
    outln!(
        "{:<12} {:>3} {:>10} {:>9} {:>10} {:>10}",
        "result",
        "n",
        "mean",
        "sd",
        "min",
        "max"
    );
    for d in res::SERIES_MAIN {
        if let Some(s) = stats.get(d.name) {
            outln!(
                "{:<12} {:>3} {:>10.3} {:>9.3} {:>10.3} {:>10.3}",
                d.name,
                s.n,
                s.mean,
                s.sd,
                s.min,
                s.max
            );
        }
    }
}

/// The JSON of series `name`: each test (`test_json` with its series,
/// specimen id and, with `row`, its row) and the statistics.
pub fn series_json(
    name: &str,
    tests: &[serde_json::Value],
    stats: &BTreeMap<String, SeriesStats>,
) -> serde_json::Value {
    serde_json::json!({"series": name, "tests": tests, "statistics": stats})
}
