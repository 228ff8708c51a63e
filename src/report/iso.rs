//! The ISO 6892-1 section of a tensile test's report (a ramp
//! or a segment program): what the standard's test-report clause asks for
//! (ISO 6892-1:2019, clause 22 "Test report", as numbered in the 2016 and
//! 2019 editions; the number is from the edition's contents, not checked
//! against its text here): the reference to the standard with
//! the method and the rate ranges, the specimen's identification and
//! geometry, the rates set and achieved, each result with its flags, and,
//! for a test of a series, the series' statistics. The stress-strain
//! figure follows in the report's figures.

use std::collections::BTreeMap;
use std::fmt::Write as _;

use super::page::esc;
use crate::analysis::{RATE_TOLERANCE, SeriesStats};
use crate::procedure::{ProgramKind, stored_kind};
use crate::results as res;
use crate::store::{SeriesTag, StoredTest};

/// The ISO results in the order a lab reports them, with their symbol:
/// the registry's report rows (`results::ISO_6892_REPORT`).
pub(super) fn iso_results() -> impl Iterator<Item = (&'static str, &'static str)> {
    res::ISO_6892_REPORT.iter().map(|d| (d.name, d.label))
}

/// The flags that qualify the result `key`, as the registry declares them:
/// a flagged result is shown with them; a result the curve cannot support
/// is absent and its row names the flag instead.
pub(super) fn flags_of(key: &str) -> impl Iterator<Item = &'static str> {
    res::lookup(key)
        .map_or(&[][..], |d| d.flags)
        .iter()
        .map(|f| f.name)
}

/// True if the test is a tensile test (its program's kind).
pub(super) fn is_tensile(t: &StoredTest) -> bool {
    stored_kind(&t.procedure_json) == Some(ProgramKind::Tensile)
}

/// The method and ranges of the test: ISO 6892-1 A1 with the ranges of
/// its strain-controlled segments, or method B for a stress-rate ramp.
pub(super) fn method(t: &StoredTest) -> String {
    let p = &t.procedure_json;
    let range = |r: f64| {
        // ISO 6892-1:2019 10.3: ranges 1-4 are 0.00007, 0.00025, 0.002, 0.0067 /s.
        [(1, 0.00007), (2, 0.00025), (3, 0.002), (4, 0.0067)]
            .iter()
            .find(|(_, x)| (r / x - 1.0).abs() <= RATE_TOLERANCE)
            .map_or_else(
                || format!("{r} /s (no ISO range)"),
                |(n, x)| format!("range {n} ({x} /s)"),
            )
    };
    // Strain segments control e_Le; position segments e_Lc = v_c / L_c.
    let lc_mm = t.specimen_json["length_mm"].as_f64().unwrap_or(f64::NAN);
    let segs: Vec<String> = p["segment"]
        .as_array()
        .into_iter()
        .flatten()
        .filter_map(|s| match s["mode"].as_str() {
            Some("strain") => s["rate_per_s"]
                .as_f64()
                .map(|r| format!("{} on the extensometer", range(r))),
            Some("position") => s["rate_mm_per_s"].as_f64().map(|v| {
                format!(
                    "{} on the crosshead ({v} mm/s over L_c = {lc_mm} mm)",
                    range(v / lc_mm)
                )
            }),
            _ => None,
        })
        .collect();
    if !segs.is_empty() {
        return format!(
            "method A1 (closed-loop strain rate on the extensometer): {}",
            segs.join(", then ")
        );
    }
    match p["ramp"]["stress_rate_mpa_per_s"].as_f64() {
        Some(r) => format!("method B (stress rate {r} MPa/s in the elastic range)"),
        None => "as the procedure states".into(),
    }
}

/// The ISO 6892-1 section of the report of `t`.
pub(super) fn iso_section(
    t: &StoredTest,
    series: Option<&(SeriesTag, BTreeMap<String, SeriesStats>)>,
) -> String {
    let mut h = String::new();
    h.push_str("<h2>ISO 6892-1 test report</h2>\n<table>\n");
    let row = |h: &mut String, k: &str, v: &str| {
        let _ = writeln!(h, "<tr><th>{}</th><td>{}</td></tr>", esc(k), v);
    };
    row(
        &mut h,
        "standard",
        "ISO 6892-1:2019, tensile testing at room temperature",
    );
    row(&mut h, "method", &esc(&method(t)));
    row(
        &mut h,
        "procedure",
        &format!(
            "<code>{}</code>: {}",
            esc(&t.procedure),
            esc(t.procedure_json["description"].as_str().unwrap_or(""))
        ),
    );
    let s = &t.specimen_json;
    let id = series.map_or_else(
        || format!("specimen {}", esc(&t.specimen)),
        |(tag, _)| {
            format!(
                "specimen id <b>{}</b> of series <b>{}</b> (row {}), definition {}",
                esc(&tag.specimen_id),
                esc(&tag.series),
                tag.row,
                esc(&t.specimen)
            )
        },
    );
    row(&mut h, "test piece", &id);
    row(
        &mut h,
        "material",
        &esc(s["material"].as_str().unwrap_or("")),
    );
    let geometry = s["geometry"].as_str().unwrap_or("round");
    // The series file's dimension columns, then the lengths.
    let dims: Vec<String> = crate::specimen::DIMENSION_COLUMNS
        .iter()
        .chain(&["gauge_length_mm", "length_mm"])
        .filter_map(|k| {
            s[*k]
                .as_f64()
                .filter(|v| *v > 0.0)
                .map(|v| format!("{k} = {v}"))
        })
        .collect();
    row(
        &mut h,
        "geometry",
        &esc(&format!("{geometry}: {}", dims.join(", "))),
    );
    let rates = rate_lines(t);
    if !rates.is_empty() {
        row(&mut h, "strain rates", &rates.join("<br>"));
    }
    row(
        &mut h,
        "status",
        &format!("{}: {}", esc(t.status.as_str()), esc(&t.reason)),
    );
    results_table(&mut h, t, series);
    let flags: Vec<&str> = t
        .results
        .iter()
        .filter(|r| r.unit == "flag")
        .map(|r| r.name.as_str())
        .collect();
    let _ = writeln!(
        h,
        "<p>Flags (what the curve cannot support, or a condition the standard's tolerance does not meet): {}</p>",
        if flags.is_empty() {
            "none".to_string()
        } else {
            flags
                .iter()
                .map(|f| format!("<code>{}</code>", esc(f)))
                .collect::<Vec<_>>()
                .join(", ")
        }
    );
    h
}

/// The rate of each segment of `t`, set and achieved, against ISO
/// 6892-1's tolerance.
fn rate_lines(t: &StoredTest) -> Vec<String> {
    let get = |k: &str| t.results.iter().find(|r| r.name == k);
    let mut rates = Vec::new();
    // Every segment of the program; one without a rate result was too
    // short (less than one window of analysis::rates) to measure one.
    let segments = t.procedure_json["segment"].as_array().map_or_else(
        || {
            (1..)
                .take_while(|n| get(&res::STRAIN_RATE_SET.name(n)).is_some())
                .count()
        },
        |a| a.len(),
    );
    for n in 1..=segments {
        let Some(set) = get(&res::STRAIN_RATE_SET.name(n)) else {
            rates.push(format!(
                "segment {n}: no achieved rate (too short to measure)"
            ));
            continue;
        };
        let v = |f: &res::Family| get(&f.name(n)).map_or(f64::NAN, |r| r.value);
        let out = get(&res::FLAG_STRAIN_RATE_SEG.name(n)).is_some();
        rates.push(format!(
            "segment {n}: set {} /s, achieved {:.6} /s (local {:.6} to {:.6} /s){}",
            set.value,
            v(&res::STRAIN_RATE),
            v(&res::STRAIN_RATE_MIN),
            v(&res::STRAIN_RATE_MAX),
            if out {
                format!(" <b>outside ±{:.0} %</b>", 100.0 * RATE_TOLERANCE)
            } else {
                format!(" within ±{:.0} %", 100.0 * RATE_TOLERANCE)
            }
        ));
    }
    rates
}

/// The ISO results of `t` with their flags (and, for a test of a series,
/// the series' statistics of each).
fn results_table(
    h: &mut String,
    t: &StoredTest,
    series: Option<&(SeriesTag, BTreeMap<String, SeriesStats>)>,
) {
    let get = |k: &str| t.results.iter().find(|r| r.name == k);
    h.push_str("</table>\n<h3>Results</h3>\n<table><tr><th>symbol</th><th>result</th><th>value</th><th>unit</th><th>flags</th>");
    if series.is_some() {
        h.push_str("<th>series n</th><th>mean</th><th>sd</th><th>min</th><th>max</th>");
    }
    h.push_str("</tr>\n");
    for (k, sym) in iso_results() {
        let flagged: Vec<String> = flags_of(k)
            .filter(|f| get(f).is_some())
            .map(|f| format!("<code>{}</code>", esc(f)))
            .collect();
        let Some(r) = get(k) else {
            // Not reported: say which flag stands for it.
            if !flagged.is_empty() {
                let _ = writeln!(
                    h,
                    "<tr class=\"flag\"><td>{}</td><td>{k}</td><td>not reported</td><td></td><td>{}</td></tr>",
                    esc(sym),
                    flagged.join(", ")
                );
            }
            continue;
        };
        let _ = write!(
            h,
            "<tr{}><td>{}</td><td>{k}</td><td class=\"num\">{:.3}</td><td>{}</td><td>{}</td>",
            if flagged.is_empty() {
                ""
            } else {
                " class=\"flag\""
            },
            esc(sym),
            r.value,
            esc(&r.unit),
            flagged.join(", ")
        );
        if let Some((_, stats)) = series {
            match stats.get(k) {
                Some(s) => {
                    let _ = write!(
                        h,
                        "<td class=\"num\">{}</td><td class=\"num\">{:.3}</td><td class=\"num\">{:.3}</td><td class=\"num\">{:.3}</td><td class=\"num\">{:.3}</td>",
                        s.n, s.mean, s.sd, s.min, s.max
                    );
                }
                None => h.push_str("<td colspan=\"5\">-</td>"),
            }
        }
        h.push_str("</tr>\n");
    }
    h.push_str("</table>\n");
}
