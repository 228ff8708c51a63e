//! Property tests (proptest) that feed hostile
//! input to every user-facing parser and check that nothing panics and that
//! every error names its file.
//!
//! Targets:
//! * `specimen_*`, `procedure_*`, `campaign_*`, `frame_*`: the definition
//!   loaders (`Specimen::from_toml`, `specimen::load_with_sets`,
//!   `TestSpec::from_toml`, `Campaign::from_toml`, `Frame::from_toml`), fed arbitrary text and structured mutations of
//!   the shipped files (delete, duplicate or swap lines, replace a value with
//!   a random number, NaN, a negative, a huge number or a string, insert an
//!   unknown key, truncate, insert junk);
//! * `csv_*`: `analysis::import::read_curve` and `analyze_tensile` on what it
//!   returns, fed arbitrary bytes, CSV made of hostile cells, and mutations of
//!   a valid curve;
//! * `packet_*`: `rig::protocol::decode` and `SeqCheck`, fed arbitrary bytes
//!   and mutated valid packets.
//!
//! Each target runs `SERVOTEST_FUZZ_CASES` cases (default 2048, so the whole
//! file takes well under a minute in a debug build) and prints its number of
//! executions and its time; `SERVOTEST_FUZZ_SECONDS=S` repeats batches until
//! each target has run S seconds (a long run:
//! `SERVOTEST_FUZZ_SECONDS=25 cargo test --release --test it fuzz:: -- --nocapture --test-threads 1`). Failures are saved to
//! `tests/fuzz.proptest-regressions` and replayed first on the next run. The
//! hand-made corpus in `tests/corpus/` runs through the loaders in
//! `corpus_files_are_refused_or_loaded_without_panics`.
//!
//! cargo-fuzz (libFuzzer) is not used: proptest runs on stable inside
//! `cargo test`, so CI runs these on every push.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Instant;

use proptest::prelude::*;
use proptest::sample::Index;
use proptest::test_runner::{Config, FileFailurePersistence, TestCaseError, TestRunner};

use servotest::analysis::{
    CurveColumns, ForceUnit, ImportError, LengthUnit, StressUnit, read_curve,
};
use servotest::analysis::{TensileOptions, analyze_tensile};
use servotest::error::DefinitionError;
use servotest::frame::Frame;
use servotest::procedure::Campaign;
use servotest::procedure::{Cyclic, Program, Sweep, TestSpec};
use servotest::rig::protocol::{
    self, COMMAND_LEN, CommandPacket, DecodeError, MAGIC, Packet, SAMPLE_LEN, SamplePacket,
    SeqCheck, SeqVerdict, VERSION, WireMode,
};
use servotest::specimen::{self, Specimen};

fn manifest() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

/// Cases per target: `SERVOTEST_FUZZ_CASES`, default 2048.
fn cases() -> u32 {
    std::env::var("SERVOTEST_FUZZ_CASES")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(2048)
}

/// Seconds per target for long runs: `SERVOTEST_FUZZ_SECONDS`, unset by default.
fn seconds() -> Option<f64> {
    std::env::var("SERVOTEST_FUZZ_SECONDS")
        .ok()
        .and_then(|s| s.parse().ok())
}

/// Runs `test` on `cases()` values of `strategy`, counting executions
/// (shrinking included), and reports the count and time on stderr. With
/// `SERVOTEST_FUZZ_SECONDS`, batches of `cases()` (each with a fresh random
/// seed) repeat until that many seconds have passed.
fn fuzz<S: Strategy>(
    name: &str,
    strategy: S,
    test: impl Fn(S::Value) -> Result<(), TestCaseError>,
) {
    let n = AtomicU64::new(0);
    let t0 = Instant::now();
    loop {
        let mut runner = TestRunner::new(Config {
            cases: cases(),
            failure_persistence: Some(Box::new(FileFailurePersistence::Direct(
                "tests/fuzz.proptest-regressions",
            ))),
            ..Config::default()
        });
        let result = runner.run(&strategy, |v| {
            n.fetch_add(1, Ordering::Relaxed);
            test(v)
        });
        if let Err(e) = result {
            panic!("fuzz {name}: {e}");
        }
        if seconds().is_none_or(|s| t0.elapsed().as_secs_f64() >= s) {
            break;
        }
    }
    eprintln!(
        "fuzz {name}: {} executions in {:.1} s",
        n.load(Ordering::Relaxed),
        t0.elapsed().as_secs_f64()
    );
}

// ------------------------------------------------------------ text mutations

/// Values a mutation writes after `key =`.
fn hostile_value() -> impl Strategy<Value = String> {
    prop_oneof![
        any::<f64>().prop_map(toml_float),
        any::<i64>().prop_map(|x| x.to_string()),
        (-1e6f64..1e6).prop_map(toml_float),
        prop::sample::select(vec![
            "nan",
            "+nan",
            "-nan",
            "inf",
            "-inf",
            "0",
            "0.0",
            "-0.0",
            "-1",
            "-1.0",
            "1e308",
            "-1e308",
            "1e-308",
            "5e-324",
            "1e999",
            "99999999999999999999",
            "0x7fffffffffffffff",
            "\"ten\"",
            "\"\"",
            "''",
            "true",
            "[]",
            "[1.0, nan]",
            "{}",
            "{ a = 1 }",
            "1979-05-27T07:32:00Z",
            "\"\\u0000\"",
            "\"sine\"",
            "\"ramp\"",
            "\"square\"",
            "[[[[[[[[1]]]]]]]]",
        ])
        .prop_map(str::to_string),
        "\\PC{0,12}",
    ]
}

/// `x` as a TOML float (TOML spells NaN and infinity in lower case).
fn toml_float(x: f64) -> String {
    if x.is_nan() {
        "nan".into()
    } else if x.is_infinite() {
        if x > 0.0 { "inf".into() } else { "-inf".into() }
    } else {
        format!("{x:?}")
    }
}

/// Keys a mutation inserts: unknown ones, known ones again, table headers.
fn hostile_key() -> impl Strategy<Value = String> {
    prop_oneof![
        "[a-z_]{1,10}",
        "[a-z_]{1,6}\\.[a-z_]{1,6}",
        prop::sample::select(vec![
            "wobble",
            "mcs.wobble",
            "rig.wobble",
            "ramp.wobble",
            "interval_s",
            "diameter_mm",
            "name",
            "\"quoted key\"",
            "sources.x",
            "[mcs]",
            "[rig]",
            "[ramp]",
            "[wobble]",
            "[[run]]",
            "[sources]",
            "[limits]",
        ])
        .prop_map(str::to_string),
    ]
}

#[derive(Debug, Clone)]
enum Edit {
    Delete(Index),
    Duplicate(Index),
    Swap(Index, Index),
    SetValue(Index, String),
    InsertKey(Index, String, String),
    Truncate(Index),
    InsertJunk(Index, String),
    Nest(Index, usize),
    Crlf,
    Bom,
}

fn edit() -> impl Strategy<Value = Edit> {
    prop_oneof![
        1 => any::<Index>().prop_map(Edit::Delete),
        1 => any::<Index>().prop_map(Edit::Duplicate),
        1 => (any::<Index>(), any::<Index>()).prop_map(|(a, b)| Edit::Swap(a, b)),
        4 => (any::<Index>(), hostile_value()).prop_map(|(i, v)| Edit::SetValue(i, v)),
        2 => (any::<Index>(), hostile_key(), hostile_value())
            .prop_map(|(i, k, v)| Edit::InsertKey(i, k, v)),
        1 => any::<Index>().prop_map(Edit::Truncate),
        1 => (any::<Index>(), "\\PC{0,8}|[\\[\\]{}=\"'#,\\n]{1,4}")
            .prop_map(|(i, s)| Edit::InsertJunk(i, s)),
        1 => (any::<Index>(), 1usize..300).prop_map(|(i, d)| Edit::Nest(i, d)),
        1 => Just(Edit::Crlf),
        1 => Just(Edit::Bom),
    ]
}

/// Applies `edits` to `text`, line-wise.
fn apply(text: &str, edits: &[Edit]) -> String {
    let mut lines: Vec<String> = text.split_inclusive('\n').map(str::to_string).collect();
    for e in edits {
        if lines.is_empty() {
            lines.push(String::new());
        }
        let n = lines.len();
        match e {
            Edit::Delete(i) => {
                lines.remove(i.index(n));
            }
            Edit::Duplicate(i) => {
                let l = lines[i.index(n)].clone();
                lines.insert(i.index(n), l);
            }
            Edit::Swap(a, b) => lines.swap(a.index(n), b.index(n)),
            Edit::SetValue(i, v) => {
                // The i-th line holding a `=`, if any.
                let with_eq: Vec<usize> = (0..n).filter(|&k| lines[k].contains('=')).collect();
                if !with_eq.is_empty() {
                    let k = with_eq[i.index(with_eq.len())];
                    let key = lines[k].split_once('=').unwrap().0.to_string();
                    lines[k] = format!("{key}= {v}\n");
                }
            }
            Edit::InsertKey(i, k, v) => {
                let l = if k.starts_with('[') {
                    format!("{k}\n")
                } else {
                    format!("{k} = {v}\n")
                };
                lines.insert(i.index(n + 1), l);
            }
            Edit::Truncate(i) => {
                let all: String = lines.concat();
                let cut: Vec<usize> = all.char_indices().map(|(b, _)| b).collect();
                let at = if cut.is_empty() {
                    0
                } else {
                    cut[i.index(cut.len())]
                };
                lines = vec![all[..at].to_string()];
            }
            Edit::InsertJunk(i, s) => {
                let k = i.index(n);
                let l = &mut lines[k];
                let cut: Vec<usize> = l.char_indices().map(|(b, _)| b).collect();
                let at = if cut.is_empty() {
                    0
                } else {
                    cut[i.index(cut.len())]
                };
                l.insert_str(at, s);
            }
            Edit::Nest(i, d) => {
                let v = format!("{}1{}", "[".repeat(*d), "]".repeat(*d));
                lines.insert(i.index(n + 1), format!("deep = {v}\n"));
            }
            Edit::Crlf => {
                for l in &mut lines {
                    if l.ends_with('\n') && !l.ends_with("\r\n") {
                        l.pop();
                        l.push_str("\r\n");
                    }
                }
            }
            Edit::Bom => lines.insert(0, "\u{feff}".into()),
        }
    }
    lines.concat()
}

fn shipped(dir: &str, skip_campaigns: bool, only_campaigns: bool) -> Vec<(PathBuf, String)> {
    let mut v: Vec<(PathBuf, String)> = std::fs::read_dir(manifest().join(dir))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .filter(|p| {
            let c = p
                .file_name()
                .unwrap()
                .to_string_lossy()
                .starts_with("campaign");
            (!skip_campaigns || !c) && (!only_campaigns || c)
        })
        .map(|p| {
            let t = std::fs::read_to_string(&p).unwrap();
            (p, t)
        })
        .collect();
    v.sort();
    assert!(!v.is_empty());
    v
}

/// A definition error must name `file`, or `--set` when an override is to
/// blame, and a line it gives must exist.
fn check_def_error(e: &DefinitionError, file: &Path, text: &str) -> Result<(), TestCaseError> {
    let msg = e.to_string();
    let name = file.file_name().unwrap().to_string_lossy();
    prop_assert!(
        msg.contains(name.as_ref()) || e.file == Path::new("--set"),
        "error does not name the file: {msg}"
    );
    prop_assert!(!e.message.trim().is_empty(), "empty message: {msg}");
    if let Some(l) = e.line {
        prop_assert!(
            l >= 1 && l <= text.lines().count().max(1) + 1,
            "line {l} beyond the text: {msg}"
        );
    }
    Ok(())
}

/// What a loaded specimen promises: positive finite geometry and moduli,
/// and a law that calibrates without panicking.
fn check_specimen(s: &Specimen) -> Result<(), TestCaseError> {
    for v in [s.area_mm2(), s.length_mm, s.gauge_length_mm, s.modulus_gpa] {
        prop_assert!(v > 0.0 && v.is_finite(), "{s:?}");
    }
    let k = s.stiffness_n_per_mm();
    prop_assert!(k > 0.0 && k.is_finite(), "stiffness {k}: {s:?}");
    prop_assert!(s.law().is_ok(), "{s:?}");
    Ok(())
}

/// What a loaded procedure promises, and its derived values do not panic.
fn check_procedure(p: &TestSpec) -> Result<(), TestCaseError> {
    prop_assert!(p.interval_s > 0.0 && p.interval_s <= 1.0, "{p:?}");
    prop_assert!(p.mcs.alpha > 0.0 && p.mcs.alpha.is_finite(), "{p:?}");
    prop_assert!(p.mcs.beta >= 0.0 && p.mcs.beta.is_finite(), "{p:?}");
    prop_assert!(p.mcs.ts_s > 0.0 && p.mcs.ts_s.is_finite(), "{p:?}");
    // The physical bounds of issue 22 item 9.
    prop_assert!(p.mcs.ts_s >= 2.0 * p.interval_s, "{p:?}");
    // The bounds of the keys as the file holds them.
    let file = p.to_file();
    if let Some(f) = file.frequency_hz {
        prop_assert!(f <= 0.25 / p.interval_s, "frequency {f}: {p:?}");
    }
    if let Some(c) = file.cycles {
        prop_assert!(c <= 1e9, "cycles {c}");
    }
    // On the thesis's frame, a load limit above its 50 kN cell is refused.
    let mut on_thesis = p.clone();
    if on_thesis.on_frame(&servotest::frame::thesis()).is_ok()
        && let Some(l) = on_thesis.limits.load_kn
    {
        prop_assert!(l.max <= 50.0, "load limit {}", l.max);
    }
    prop_assert!(p.limits.unload_rate_kn_per_s >= 0.5);
    prop_assert!(p.rig.supply_pressure_mpa <= 70.0);
    let _ = p.mcs.derive(p.interval_s);
    let spec = specimen::load("al-d10", manifest().join("specimens"))
        .unwrap()
        .0;
    let _ = p.warnings(&spec);
    if let Ok(a) = p.amplitude_kn(&spec)
        && let Program::Cyclic(Cyclic { mean, .. }) | Program::Sweep(Sweep { mean, .. }) =
            &p.program
    {
        let _ = mean.kn(a);
    }
    Ok(())
}

// ------------------------------------------------------------ definitions

const SPEC_FILE: &str = "fuzz/hostile-specimen.toml";
const PROC_FILE: &str = "fuzz/hostile-procedure.toml";

#[test]
fn specimen_arbitrary_text() {
    let file = Path::new(SPEC_FILE);
    fuzz(
        "specimen_arbitrary_text",
        prop_oneof![
            "\\PC{0,300}",
            prop::collection::vec(any::<u8>(), 0..600)
                .prop_map(|b| String::from_utf8_lossy(&b).into_owned()),
            // Key = value lines from the hostile pools.
            prop::collection::vec((hostile_key(), hostile_value()), 0..20).prop_map(|kv| {
                kv.iter()
                    .map(|(k, v)| format!("{k} = {v}\n"))
                    .collect::<String>()
            }),
        ],
        |text| {
            match Specimen::from_toml(&text, file) {
                Ok(s) => check_specimen(&s)?,
                Err(e) => check_def_error(&e, file, &text)?,
            }
            Ok(())
        },
    );
}

#[test]
fn specimen_mutated_shipped_files() {
    let files = shipped("specimens", false, false);
    let dir = tempfile::tempdir().unwrap();
    fuzz(
        "specimen_mutated_shipped_files",
        (
            any::<Index>(),
            prop::collection::vec(edit(), 1..5),
            prop::collection::vec((hostile_key(), hostile_value()), 0..2),
        ),
        |(i, edits, sets)| {
            let (path, good) = &files[i.index(files.len())];
            let text = apply(good, &edits);
            let file = dir.path().join(path.file_name().unwrap());
            match Specimen::from_toml(&text, &file) {
                Ok(s) => check_specimen(&s)?,
                Err(e) => check_def_error(&e, &file, &text)?,
            }
            // The path loader with overrides (what `run --specimen` uses).
            std::fs::write(&file, &text).unwrap();
            let sets: Vec<String> = sets
                .iter()
                .map(|(k, v)| format!("{}={v}", k.trim_matches(['[', ']'])))
                .collect();
            match specimen::load_with_sets(file.to_str().unwrap(), dir.path(), &sets) {
                Ok((s, _)) => check_specimen(&s)?,
                Err(e) => check_def_error(&e, &file, &text)?,
            }
            Ok(())
        },
    );
}

#[test]
fn frame_mutated_shipped_files() {
    let files = shipped("frames", false, false);
    let dir = tempfile::tempdir().unwrap();
    fuzz(
        "frame_mutated_shipped_files",
        prop::collection::vec(edit(), 1..5).prop_flat_map(|e| (any::<Index>(), Just(e))),
        |(i, edits)| {
            let (path, good) = &files[i.index(files.len())];
            let text = apply(good, &edits);
            let file = dir.path().join(path.file_name().unwrap());
            match Frame::from_toml(&text, &file) {
                // What a loaded frame promises: finite positive scales.
                Ok(f) => {
                    for c in f.channels.values() {
                        prop_assert!(c.counts_per_v().is_finite() && c.counts_per_v() > 0.0);
                        prop_assert!(c.converter_range() >= c.capacity && c.capacity > 0.0);
                    }
                    prop_assert!(f.interval_s > 0.0 && f.model.is_some() != f.link.is_some());
                }
                Err(e) => check_def_error(&e, &file, &text)?,
            }
            Ok(())
        },
    );
}

/// One value replaced: an error about that key points at its line.
#[test]
fn definition_value_replaced_gives_its_line() {
    let specs = shipped("specimens", false, false);
    let procs = shipped("procedures", true, false);
    fuzz(
        "definition_value_replaced_gives_its_line",
        (
            any::<bool>(),
            any::<Index>(),
            any::<Index>(),
            hostile_value(),
        ),
        |(is_spec, f, k, v)| {
            let files = if is_spec { &specs } else { &procs };
            let (path, good) = &files[f.index(files.len())];
            let lines: Vec<&str> = good.lines().collect();
            // Lines `key = value` with their dotted key.
            let mut table = String::new();
            let mut keyed = Vec::new();
            for (n, l) in lines.iter().enumerate() {
                let t = l.trim();
                if t.starts_with('[') {
                    table = t.trim_matches(['[', ']']).to_string();
                } else if let Some((key, _)) = t.split_once('=')
                    && !t.starts_with('#')
                {
                    let key = key.trim().trim_matches('"');
                    let dotted = if table.is_empty() {
                        key.to_string()
                    } else {
                        format!("{table}.{key}")
                    };
                    keyed.push((n, dotted, key.to_string()));
                }
            }
            let (n, dotted, key) = &keyed[k.index(keyed.len())];
            let mut new: Vec<String> = lines.iter().map(|l| l.to_string()).collect();
            new[*n] = format!("{key} = {v}");
            let text = new.join("\n") + "\n";
            let err = if is_spec {
                Specimen::from_toml(&text, path).err()
            } else {
                TestSpec::from_toml(&text, path, &[]).err()
            };
            if let Some(e) = err {
                check_def_error(&e, path, &text)?;
                if e.field.as_deref() == Some(dotted.as_str()) {
                    prop_assert_eq!(e.line, Some(n + 1), "{}", e);
                }
            }
            Ok(())
        },
    );
}

#[test]
fn procedure_arbitrary_text() {
    let file = Path::new(PROC_FILE);
    fuzz(
        "procedure_arbitrary_text",
        prop_oneof![
            "\\PC{0,300}",
            prop::collection::vec(any::<u8>(), 0..600)
                .prop_map(|b| String::from_utf8_lossy(&b).into_owned()),
            prop::collection::vec((hostile_key(), hostile_value()), 0..20).prop_map(|kv| {
                kv.iter()
                    .map(|(k, v)| format!("{k} = {v}\n"))
                    .collect::<String>()
            }),
        ],
        |text| {
            match TestSpec::from_toml(&text, file, &[]) {
                Ok(p) => check_procedure(&p)?,
                Err(e) => check_def_error(&e, file, &text)?,
            }
            Ok(())
        },
    );
}

#[test]
fn procedure_mutated_shipped_files() {
    let files = shipped("procedures", true, false);
    fuzz(
        "procedure_mutated_shipped_files",
        (
            any::<Index>(),
            prop::collection::vec(edit(), 1..5),
            prop::collection::vec((hostile_key(), hostile_value()), 0..3),
        ),
        |(i, edits, sets)| {
            let (path, good) = &files[i.index(files.len())];
            let text = apply(good, &edits);
            let sets: Vec<String> = sets
                .iter()
                .map(|(k, v)| format!("{}={v}", k.trim_matches(['[', ']'])))
                .collect();
            for s in [&[][..], &sets[..]] {
                match TestSpec::from_toml(&text, path, s) {
                    Ok(p) => check_procedure(&p)?,
                    Err(e) => check_def_error(&e, path, &text)?,
                }
            }
            Ok(())
        },
    );
}

/// `--set KEY=VALUE` at the validation boundary: the bounded keys, with
/// hostile values and values just inside and outside each bound. Accepted
/// procedures keep every promise of [`check_procedure`]; refused ones get
/// a proper error.
#[test]
fn procedure_set_values_at_the_validation_boundary() {
    let files = shipped("procedures", true, false);
    let keys = [
        ("frequency_hz", 250.0),
        ("cycles", 1e9),
        ("mcs.ts_s", 0.002),
        ("limits.load_kn", 50.0),
        ("limits.unload_rate_kn_per_s", 0.5),
        ("rig.supply_pressure_mpa", 70.0),
        ("interval_s", 1e-5),
        ("amplitude_kn", 4.0),
        ("limits.hold_s", 3600.0),
    ];
    let near = (any::<Index>(), -1e-6f64..1e-6).prop_map(move |(i, e)| {
        let (k, b) = keys[i.index(keys.len())];
        format!("{k}={}", toml_float(b * (1.0 + e)))
    });
    let hostile = (any::<Index>(), hostile_value())
        .prop_map(move |(i, v)| format!("{}={v}", keys[i.index(keys.len())].0));
    fuzz(
        "procedure_set_values_at_the_validation_boundary",
        (
            any::<Index>(),
            prop::collection::vec(prop_oneof![near, hostile], 1..4),
        ),
        |(i, sets)| {
            let (path, text) = &files[i.index(files.len())];
            match TestSpec::from_toml(text, path, &sets) {
                Ok(p) => check_procedure(&p)?,
                Err(e) => {
                    prop_assert!(!e.to_string().is_empty());
                    prop_assert!(e.field.is_some() || e.line.is_some(), "{sets:?}: {e}");
                }
            }
            Ok(())
        },
    );
}

#[test]
fn campaign_mutated_shipped_files() {
    let files = shipped("procedures", false, true);
    fuzz(
        "campaign_mutated_shipped_files",
        (any::<Index>(), prop::collection::vec(edit(), 1..5)),
        |(i, edits)| {
            let (path, good) = &files[i.index(files.len())];
            let text = apply(good, &edits);
            if let Err(e) = Campaign::from_toml(&text, path) {
                check_def_error(&e, path, &text)?;
            }
            Ok(())
        },
    );
}

// ------------------------------------------------------------ CSV

fn columns() -> impl Strategy<Value = CurveColumns> {
    let geometry = prop_oneof![
        Just(10.0),
        Just(0.0),
        Just(-1.0),
        Just(f64::NAN),
        Just(f64::INFINITY),
        Just(1e-300),
        Just(1e300),
        0.1f64..100.0,
    ];
    prop_oneof![
        (
            prop::sample::select(vec!["strain", "Strain", "STRAIN", " strain ", "e", ""]),
            prop::sample::select(vec!["stress", "Stress", "load", "strain", "s"]),
            prop::sample::select(vec![StressUnit::Mpa, StressUnit::Ksi, StressUnit::Pa]),
        )
            .prop_map(|(a, b, u)| CurveColumns::StressStrain {
                strain: a.into(),
                stress: b.into(),
                stress_unit: u,
            }),
        (
            prop::sample::select(vec![ForceUnit::N, ForceUnit::Kn]),
            prop::sample::select(vec![LengthUnit::Mm, LengthUnit::M]),
            geometry.clone(),
            geometry,
        )
            .prop_map(|(fu, lu, d, l)| CurveColumns::ForceExtension {
                force: "stress".into(),
                extension: "strain".into(),
                force_unit: fu,
                extension_unit: lu,
                diameter_mm: d,
                gauge_length_mm: l,
            }),
    ]
}

fn skip_rows() -> impl Strategy<Value = Option<usize>> {
    prop_oneof![
        4 => Just(None),
        1 => (0usize..12).prop_map(Some),
        1 => Just(Some(usize::MAX)),
    ]
}

/// A cell from a hostile pool.
fn cell() -> impl Strategy<Value = String> {
    prop_oneof![
        prop::sample::select(vec![
            "strain",
            "stress",
            "0",
            "1e-5",
            "nan",
            "NaN",
            "inf",
            "-inf",
            "",
            " ",
            "\"",
            "\"\"",
            "\"a,b\"",
            "\"1\"\"2\"",
            "-1",
            "1e308",
            "-1e308",
            "1e309",
            "abc",
            "\u{feff}strain",
            "\t",
            "0x10",
            "1,5",
            "٣",
            "1_000",
        ])
        .prop_map(str::to_string),
        any::<f64>().prop_map(|x| x.to_string()),
        "\\PC{0,6}",
    ]
}

fn hostile_csv() -> impl Strategy<Value = String> {
    (
        prop::collection::vec(prop::collection::vec(cell(), 0..5), 0..30),
        prop::sample::select(vec![",", ";", "\t", ", "]),
        prop::sample::select(vec!["\n", "\r\n", "\r"]),
    )
        .prop_map(|(rows, sep, eol)| rows.iter().map(|r| r.join(sep) + eol).collect::<String>())
}

/// A valid elastic-plastic curve (E = 70 GPa, yield near 250 MPa) with
/// `n` points and an optional preamble.
fn good_csv(n: usize, preamble: bool) -> String {
    let mut s = String::new();
    if preamble {
        s.push_str("{'temperature': 293, 'direction': 'R11'}\n# exported\n");
    }
    s.push_str("time,strain,stress\n");
    for i in 0..n {
        let e = i as f64 * 2e-4;
        let sigma = if e < 250.0 / 70e3 {
            70e3 * e
        } else {
            250.0 + 2000.0 * (e - 250.0 / 70e3)
        };
        s.push_str(&format!("{i},{e},{sigma}\n"));
    }
    s
}

fn check_csv(path: &Path, cols: &CurveColumns, skip: Option<usize>) -> Result<(), TestCaseError> {
    let name = path.file_name().unwrap().to_string_lossy().into_owned();
    match read_curve(path, cols, skip) {
        Ok(c) => {
            prop_assert_eq!(c.strain.len(), c.stress_mpa.len());
            prop_assert!(!c.strain.is_empty());
            prop_assert!(c.first_data_line > c.header_line);
            prop_assert!(
                c.strain.iter().chain(&c.stress_mpa).all(|v| v.is_finite()),
                "read_curve returned a non-finite value: {:?}",
                c
            );
            for opts in [
                TensileOptions::default(),
                TensileOptions {
                    modulus_mpa: Some(70e3),
                    offset: 0.0005,
                    ..TensileOptions::default()
                },
            ] {
                let _ = analyze_tensile(&c.strain, &c.stress_mpa, &opts).map(|t| t.results());
            }
        }
        Err(e) => {
            let msg = e.to_string();
            prop_assert!(msg.contains(&name), "error does not name the file: {}", msg);
            // A cell error's line holds the cell (unless quotes, which may
            // escape or span lines, are in play).
            let bytes = std::fs::read(path).unwrap();
            let text = String::from_utf8_lossy(&bytes);
            let cell = match &e {
                ImportError::NotANumber { line, text, .. }
                | ImportError::NonFinite { line, text, .. }
                | ImportError::OutOfRange { line, text, .. } => Some((*line, text.clone())),
                _ => None,
            };
            if let (Some((line, cell)), false) = (cell, text.contains('"')) {
                let text = text.strip_prefix('\u{feff}').unwrap_or(&text);
                // Lines end at LF, CRLF or a lone CR (classic Mac), as the reader's.
                let physical = text
                    .replace("\r\n", "\n")
                    .replace('\r', "\n")
                    .split('\n')
                    .nth(line - 1)
                    .unwrap_or("")
                    .to_string();
                let cell = cell.strip_suffix("...").unwrap_or(&cell);
                prop_assert!(
                    physical.contains(cell),
                    "{msg}: line {line} is {physical:?}"
                );
            }
        }
    }
    Ok(())
}

#[test]
fn csv_arbitrary_bytes_and_cells() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("hostile.csv");
    fuzz(
        "csv_arbitrary_bytes_and_cells",
        (
            prop_oneof![
                prop::collection::vec(any::<u8>(), 0..1000),
                hostile_csv().prop_map(String::into_bytes),
            ],
            columns(),
            skip_rows(),
        ),
        |(bytes, cols, skip)| {
            std::fs::write(&path, &bytes).unwrap();
            check_csv(&path, &cols, skip)
        },
    );
}

#[test]
fn csv_mutated_curves() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("mutated.csv");
    fuzz(
        "csv_mutated_curves",
        (
            1usize..120,
            any::<bool>(),
            prop::collection::vec(
                prop_oneof![
                    1 => any::<Index>().prop_map(Edit::Delete),
                    1 => any::<Index>().prop_map(Edit::Duplicate),
                    1 => (any::<Index>(), any::<Index>()).prop_map(|(a, b)| Edit::Swap(a, b)),
                    3 => (any::<Index>(), prop::collection::vec(cell(), 0..4))
                        .prop_map(|(i, c)| Edit::InsertJunk(i, c.join(","))),
                    1 => any::<Index>().prop_map(Edit::Truncate),
                    1 => Just(Edit::Crlf),
                    1 => Just(Edit::Bom),
                ],
                0..6,
            ),
            columns(),
            skip_rows(),
        ),
        |(n, preamble, edits, cols, skip)| {
            let text = apply(&good_csv(n, preamble), &edits);
            std::fs::write(&path, &text).unwrap();
            check_csv(&path, &cols, skip)
        },
    );
}

// ------------------------------------------------------------ packets

fn sample_packet() -> impl Strategy<Value = SamplePacket> {
    (
        any::<u32>(),
        any::<u32>(),
        any::<u64>(),
        any::<(i16, i16, i16)>(),
        any::<u16>(),
        any::<u32>(),
    )
        .prop_map(|(seq, iv, ts, (l, s, e), st, m)| SamplePacket {
            seq,
            interval_us: iv,
            timestamp_us: ts,
            load_counts: l,
            stroke_counts: s,
            strain_counts: e,
            status: st,
            missed_commands: m,
        })
}

fn command_packet() -> impl Strategy<Value = CommandPacket> {
    (any::<u32>(), any::<i16>(), 0u8..4, any::<u8>()).prop_map(|(seq, dac, mode, flags)| {
        CommandPacket {
            seq,
            dac_counts: dac,
            mode: WireMode::from_u8(mode).unwrap(),
            flags,
        }
    })
}

/// The decoder's contract on any byte string.
fn check_decode(b: &[u8]) -> Result<(), TestCaseError> {
    let r = protocol::decode(b);
    if b.len() < 8 {
        prop_assert_eq!(r, Err(DecodeError::Short(b.len())));
        return Ok(());
    }
    if b[0..4] != MAGIC {
        prop_assert_eq!(r, Err(DecodeError::Magic));
        return Ok(());
    }
    if b[4] != VERSION {
        prop_assert_eq!(r, Err(DecodeError::Version(b[4])));
        return Ok(());
    }
    let declared = u16::from_le_bytes([b[6], b[7]]) as usize;
    match r {
        // A packet decodes only from exactly its bytes: re-encoding gives them back.
        Ok(Packet::Sample(p)) => {
            prop_assert_eq!(b.len(), SAMPLE_LEN);
            prop_assert_eq!(declared, SAMPLE_LEN);
            let mut buf = [0u8; SAMPLE_LEN];
            p.encode(&mut buf);
            prop_assert_eq!(&buf[..], b);
        }
        Ok(Packet::Command(c)) => {
            prop_assert_eq!(b.len(), COMMAND_LEN);
            prop_assert_eq!(declared, COMMAND_LEN);
            let mut buf = [0u8; COMMAND_LEN];
            c.encode(&mut buf);
            prop_assert_eq!(&buf[..], b);
        }
        Err(DecodeError::Length {
            declared: d,
            actual,
            expected,
        }) => {
            prop_assert_eq!(d, declared);
            prop_assert_eq!(actual, b.len());
            prop_assert!(d != actual || d != expected);
        }
        Err(DecodeError::Kind(k)) => prop_assert!(k != 1 && k != 2),
        Err(DecodeError::Mode(m)) => prop_assert!(m > 3),
        Err(e) => prop_assert!(false, "unexpected {e:?} for {b:?}"),
    }
    Ok(())
}

#[test]
fn packet_arbitrary_bytes() {
    fuzz(
        "packet_arbitrary_bytes",
        prop_oneof![
            prop::collection::vec(any::<u8>(), 0..160),
            // The right header, random rest: reaches the length and mode checks.
            (
                0u8..4,
                any::<u16>(),
                prop::collection::vec(any::<u8>(), 0..48)
            )
                .prop_map(|(kind, len, rest)| {
                    let mut b = MAGIC.to_vec();
                    b.extend([VERSION, kind]);
                    b.extend(len.to_le_bytes());
                    b.extend(rest);
                    b
                }),
        ],
        |b| check_decode(&b),
    );
}

#[test]
fn packet_mutated_valid_packets() {
    fuzz(
        "packet_mutated_valid_packets",
        (
            prop_oneof![
                sample_packet().prop_map(|p| {
                    let mut b = [0u8; SAMPLE_LEN];
                    p.encode(&mut b);
                    b.to_vec()
                }),
                command_packet().prop_map(|c| {
                    let mut b = [0u8; COMMAND_LEN];
                    c.encode(&mut b);
                    b.to_vec()
                }),
            ],
            prop::collection::vec((any::<Index>(), any::<u8>()), 0..4),
            -4i32..5,
        ),
        |(mut b, flips, grow)| {
            // Valid packets round-trip.
            check_decode(&b)?;
            prop_assert!(protocol::decode(&b).is_ok());
            for (i, x) in flips {
                let n = b.len();
                b[i.index(n)] ^= x;
            }
            let n = (b.len() as i32 + grow).max(0) as usize;
            b.resize(n, 0xa5);
            check_decode(&b)
        },
    );
}

/// The sequence check against a plain model of RFC 1982 serial arithmetic.
#[test]
fn packet_sequence_check() {
    fuzz(
        "packet_sequence_check",
        (
            prop::option::of(any::<u32>()),
            prop::collection::vec(
                prop_oneof![
                    any::<u32>().prop_map(|x| (true, x)),
                    (-3i32..6).prop_map(|d| (false, d as u32))
                ],
                0..64,
            ),
        ),
        |(first, steps)| {
            let mut s = first.map_or_else(SeqCheck::new, SeqCheck::expecting);
            let mut expected = first;
            for (absolute, x) in steps {
                // Absolute numbers, or small offsets from the expected one.
                let seq = if absolute {
                    x
                } else {
                    expected.unwrap_or(0).wrapping_add(x)
                };
                let v = s.check(seq);
                match expected {
                    None => prop_assert_eq!(v, SeqVerdict::Next),
                    Some(e) => {
                        let d = seq.wrapping_sub(e) as i32;
                        let want = match d {
                            0 => SeqVerdict::Next,
                            d if d > 0 => SeqVerdict::Gap { missed: d as u32 },
                            -1 => SeqVerdict::Duplicate,
                            _ => SeqVerdict::OutOfOrder,
                        };
                        prop_assert_eq!(v, want);
                    }
                }
                if matches!(v, SeqVerdict::Next | SeqVerdict::Gap { .. }) {
                    expected = Some(seq.wrapping_add(1));
                }
                prop_assert_eq!(s.expected(), expected);
            }
            Ok(())
        },
    );
}

// ------------------------------------------------------------ the corpus

/// Every file in `tests/corpus/`: definitions through the specimen,
/// procedure and campaign loaders, CSVs through `read_curve` (and the
/// analysis), packets through `decode`. Files named `ok-*` must load (or
/// decode); every other file must be refused with an error naming it.
#[test]
fn corpus_files_are_refused_or_loaded_without_panics() {
    let corpus = manifest().join("tests/corpus");
    let files = |sub: &str| -> Vec<PathBuf> {
        let mut v: Vec<PathBuf> = std::fs::read_dir(corpus.join(sub))
            .unwrap()
            .map(|e| e.unwrap().path())
            .collect();
        v.sort();
        assert!(v.len() >= 5, "corpus/{sub} has {} files", v.len());
        v
    };
    let ok = |p: &Path| p.file_name().unwrap().to_string_lossy().starts_with("ok-");
    let named = |p: &Path, msg: &str| {
        let n = p.file_name().unwrap().to_string_lossy();
        assert!(msg.contains(n.as_ref()), "{}: {msg}", p.display());
    };
    let mut n = 0;
    for p in files("specimen") {
        let r = specimen::load(p.to_str().unwrap(), &corpus);
        match (&r, ok(&p)) {
            (Ok(_), true) => {}
            (Err(e), false) => named(&p, &e.to_string()),
            _ => panic!("{}: {r:?}", p.display()),
        }
        // Through the other loaders too: refused, not a panic.
        if let Ok(text) = std::fs::read_to_string(&p) {
            if let Err(e) = TestSpec::from_toml(&text, &p, &[]) {
                named(&p, &e.to_string());
            }
            if let Err(e) = Campaign::from_toml(&text, &p) {
                named(&p, &e.to_string());
            }
        }
        n += 1;
    }
    for p in files("procedure") {
        let r = servotest::procedure::load(p.to_str().unwrap(), &corpus, &[]);
        match (&r, ok(&p)) {
            (Ok(_), true) => {}
            (Err(e), false) => named(&p, &e.to_string()),
            _ => panic!("{}: {:?}", p.display(), r.map(|l| l.path)),
        }
        if let Ok(text) = std::fs::read_to_string(&p)
            && let Err(e) = Specimen::from_toml(&text, &p)
        {
            named(&p, &e.to_string());
        }
        n += 1;
    }
    let cols = CurveColumns::StressStrain {
        strain: "strain".into(),
        stress: "stress".into(),
        stress_unit: StressUnit::Mpa,
    };
    for p in files("csv") {
        let r = read_curve(&p, &cols, None);
        match (&r, ok(&p)) {
            (Ok(c), true) => {
                analyze_tensile(&c.strain, &c.stress_mpa, &TensileOptions::default())
                    .unwrap_or_else(|e| panic!("{}: {e}", p.display()));
            }
            (Err(e), false) => named(&p, &e.to_string()),
            _ => panic!("{}: {r:?}", p.display()),
        }
        n += 1;
    }
    for p in files("packet") {
        let b = std::fs::read(&p).unwrap();
        let r = protocol::decode(&b);
        assert_eq!(r.is_ok(), ok(&p), "{}: {r:?}", p.display());
        check_decode(&b).unwrap();
        n += 1;
    }
    eprintln!("corpus: {n} files");
}
