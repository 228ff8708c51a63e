//! The typed program (`procedure::program`): every shipped procedure
//! loads into a `TestSpec` whose snapshot is its file's, a key that
//! belongs to no part of the chosen program is refused (in the file and by
//! `--set`), the kind of a stored test comes from its snapshot, and the
//! live view plans with the executive's own `RunPlan`.

use std::path::Path;

use servotest::live::LivePlan;
use servotest::procedure::{
    self, Demand, ProcedureFile, ProgramKind, RunPlan, TestSpec, Waveform, stored_kind,
};
use servotest::specimen;

fn manifest() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn shipped(name: &str) -> (String, std::path::PathBuf) {
    let p = manifest().join("procedures").join(format!("{name}.toml"));
    (std::fs::read_to_string(&p).unwrap(), p)
}

/// Every shipped procedure loads, and its test spec serialises exactly as
/// its file does (the record's `procedure_json` keeps its form).
#[test]
fn shipped_procedures_load_and_snapshot_as_their_file() {
    let all = procedure::list(manifest().join("procedures")).unwrap();
    assert!(all.len() >= 14, "{} procedures", all.len());
    for (loaded, _) in all {
        let text = std::fs::read_to_string(&loaded.path).unwrap();
        let mut file = ProcedureFile::parse(&text, &loaded.path, &[]).unwrap();
        // The limits given as a share of the frame's capacity, resolved on
        // the thesis's frame as the loaded procedure's are.
        file.limits.on_capacity(&servotest::frame::Scales::thesis());
        assert_eq!(
            serde_json::to_value(&loaded.procedure).unwrap(),
            serde_json::to_value(&file).unwrap(),
            "{}",
            loaded.path.display()
        );
        assert_eq!(loaded.procedure.waveform(), file.waveform);
        let json = serde_json::to_value(&loaded.procedure).unwrap();
        assert_eq!(stored_kind(&json), Some(loaded.procedure.program.kind()));
    }
}

/// A sine procedure with a stray `[ramp]` table is refused, naming the
/// file, the line, the key, the program and what it takes.
#[test]
fn a_stray_ramp_table_on_a_sine_program_is_refused() {
    let (text, path) = shipped("fatigue");
    let text = format!("{text}\n[ramp]\nstress_rate_mpa_per_s = 10.0\nstop_strain = 0.01\n");
    let e = TestSpec::from_toml(&text, &path, &[]).unwrap_err();
    assert_eq!(e.field.as_deref(), Some("ramp"), "{e}");
    let header = text.lines().position(|l| l.trim() == "[ramp]").unwrap() + 1;
    assert_eq!(e.line, Some(header), "{e}");
    let shown = e.to_string();
    for want in [
        "fatigue.toml",
        "`ramp` does not belong to a `sine` program",
        "frequency_hz, cycles",
    ] {
        assert!(shown.contains(want), "{want:?} in {shown}");
    }
}

/// The same key by `--set` is refused the same way, naming the override;
/// so is a cyclic key on a ramp, and `cycles` on a spectrum.
#[test]
fn a_set_of_a_key_the_program_does_not_take_is_refused() {
    let (text, path) = shipped("fatigue");
    let e =
        TestSpec::from_toml(&text, &path, &["ramp.stress_rate_mpa_per_s=10".into()]).unwrap_err();
    assert_eq!(e.field.as_deref(), Some("ramp"), "{e}");
    let shown = e.to_string();
    assert!(
        shown.contains("does not belong to a `sine` program"),
        "{shown}"
    );
    assert!(
        shown.contains("--set ramp.stress_rate_mpa_per_s=10"),
        "{shown}"
    );
    for (name, set, key, program) in [
        ("stress-strain", "frequency_hz=1", "frequency_hz", "ramp"),
        ("tensile", "amplitude_kn=2", "amplitude_kn", "segments"),
        ("identify", "cycles=10", "cycles", "sweep"),
        ("fatigue-spectrum", "mean_kn=1", "mean_kn", "spectrum"),
        ("fatigue", "repeat=2", "repeat", "sine"),
    ] {
        let (text, path) = shipped(name);
        let e = TestSpec::from_toml(&text, &path, &[set.into()]).unwrap_err();
        assert_eq!(e.field.as_deref(), Some(key), "{name}: {e}");
        let shown = e.to_string();
        let want = format!("`{key}` does not belong to a `{program}` program");
        assert!(shown.contains(&want), "{name}: {shown}");
    }
    // What the program takes still goes through.
    let (text, path) = shipped("fatigue-blocks");
    TestSpec::from_toml(&text, &path, &["frequency_hz=5".into(), "r_ratio=0".into()]).unwrap();
}

/// The kind of a stored test from its snapshot, old records included
/// (a snapshot is the file as JSON; an unknown waveform has no kind).
#[test]
fn stored_kind_reads_the_snapshot() {
    let kind = |w: &str| stored_kind(&serde_json::json!({ "name": "x", "waveform": w }));
    assert_eq!(kind("ramp"), Some(ProgramKind::Tensile));
    assert_eq!(kind("segments"), Some(ProgramKind::Tensile));
    assert_eq!(kind("sine"), Some(ProgramKind::Cyclic));
    assert_eq!(kind("blocks"), Some(ProgramKind::Cyclic));
    assert_eq!(kind("sweep"), Some(ProgramKind::Identification));
    assert_eq!(kind("creep"), None);
    assert_eq!(stored_kind(&serde_json::json!({})), None);
    assert_eq!(Waveform::Spectrum.kind(), ProgramKind::Cyclic);
}

/// The live view plans with the executive's plan: a fatigue test that
/// ends at `end.runout_cycles` is planned to its runout, not to its
/// `cycles` (the live view's own copy of the plan ignored the runout).
#[test]
fn the_live_plan_is_the_run_plan_and_ends_at_the_runout() {
    let (text, path) = shipped("fatigue");
    let spec = TestSpec::from_toml(&text, &path, &["end.runout_cycles=100".into()]).unwrap();
    let specimen = specimen::load("al-d10", manifest().join("specimens"))
        .unwrap()
        .0;
    let demand = Demand::new(&spec, &specimen).unwrap();
    let run = RunPlan::new(&spec, &demand);
    assert!(run.runout);
    // 100 cycles at 10 Hz, 1 ms a tick.
    assert_eq!(run.max_ticks, 10_000);
    let live = LivePlan::new(&spec, &demand, &specimen, true);
    assert_eq!(live.planned_ticks, run.max_ticks);
    assert_eq!(live.planned_cycles(), Some(100));
    assert_eq!(live.per_cycle, run.per_cycle);
    assert_eq!(live.freq_hz, Some(10.0));
}
