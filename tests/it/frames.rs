//! Frame definitions (issue 33, first step): every shipped frame loads and
//! sources its values, a bad frame file is refused with its file, line and
//! field, a local `frames/` folder shadows a shipped frame by name, and
//! `servotest frames --json` lists them.

use std::path::{Path, PathBuf};

use servotest::frame::{self, DEFAULT_FRAME, Frame};
use servotest::locate::{Origin, Roots};

fn frames_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("frames")
}

fn shipped_text(name: &str) -> String {
    std::fs::read_to_string(frames_dir().join(format!("{name}.toml"))).unwrap()
}

/// Every leaf value's dotted path in `t` (below `prefix`).
fn leaves(t: &toml::Table, prefix: &str, out: &mut Vec<String>) {
    for (k, v) in t {
        let path = if prefix.is_empty() {
            k.clone()
        } else {
            format!("{prefix}.{k}")
        };
        match v {
            toml::Value::Table(t) => leaves(t, &path, out),
            _ => out.push(path),
        }
    }
}

#[test]
fn every_shipped_frame_loads_and_sources_every_value() {
    let list = frame::list(Roots::single(env!("CARGO_MANIFEST_DIR")).dirs("frames")).unwrap();
    let ids: Vec<&str> = list.iter().map(|(f, _)| f.id.as_str()).collect();
    assert_eq!(ids, ["actuator-rig", "demo-100kn", "esh-thesis"]);
    assert!(ids.contains(&DEFAULT_FRAME));
    for (f, origin) in &list {
        assert_eq!(*origin, Origin::Shipped);
        let text = shipped_text(&f.id);
        let table: toml::Table = toml::from_str(&text).unwrap();
        let mut all = Vec::new();
        leaves(&table, "", &mut all);
        for key in all {
            if key.starts_with("sources.") || ["description", "source"].contains(&key.as_str()) {
                continue;
            }
            // Sourced by its own path or by an enclosing table's.
            let sourced = f
                .sources
                .keys()
                .any(|s| key == *s || key.starts_with(&format!("{s}.")));
            let made_up_channel_name = key.ends_with(".quantity") || key.ends_with(".unit");
            assert!(
                sourced || made_up_channel_name || key == "id",
                "{}: `{key}` has no [sources] note",
                f.id
            );
        }
    }
    // The made-up frame says so.
    let demo = &list[1].0;
    assert!(
        demo.description.starts_with("MADE UP"),
        "{}",
        demo.description
    );
    assert_eq!(demo.channel("load").unwrap().bits, 16);
    assert_eq!(demo.channel("load").unwrap().sensitivity, 10.0);
}

/// esh-thesis.toml with `from` replaced by `to` (which must occur).
fn bad(name: &str, from: &str, to: &str) -> String {
    let t = shipped_text(name);
    assert!(t.contains(from), "{from}");
    t.replacen(from, to, 1)
}

/// 1-based line of the first line of `text` that starts with `start`.
fn line_of(text: &str, start: &str) -> usize {
    text.lines().position(|l| l.starts_with(start)).unwrap() + 1
}

#[test]
fn a_bad_frame_names_file_line_and_field() {
    let file = Path::new("frames/bad.toml");
    let cases: [(&str, &str, &str, &str, &str, &str); 10] = [
        // (frame, from, to, line starting with, field, says)
        (
            "esh-thesis",
            "sensitivity = 5.0",
            "sensitivity = -5.0",
            "sensitivity = -5.0",
            "channels.load.sensitivity",
            "must be positive kN/V",
        ),
        (
            "esh-thesis",
            "bits = 12",
            "bits = 30",
            "bits = 30",
            "channels.load.bits",
            "8 to 24",
        ),
        (
            "esh-thesis",
            "sign = 1",
            "sign = 2",
            "sign = 2",
            "channels.load.sign",
            "1 or -1",
        ),
        (
            "esh-thesis",
            "capacity = 50.0",
            "capacity = 60.0",
            "capacity = 60.0",
            "channels.load.capacity",
            "sensitivity x span_v = 50 kN",
        ),
        (
            "esh-thesis",
            "force_kn = 50.0",
            "force_kn = 70.0",
            "force_kn = 70.0",
            "capacity.force_kn",
            "at most the load transducer's capacity, 50 kN",
        ),
        (
            "esh-thesis",
            "moving_mass_kg = 25.0",
            "moving_mass_kg = 0.0",
            "moving_mass_kg",
            "model.moving_mass_kg",
            "must be positive kg",
        ),
        (
            "esh-thesis",
            "moving_mass_kg = 25.0",
            "moving_mas_kg = 25.0",
            "moving_mas_kg",
            "model.moving_mas_kg",
            "unknown field",
        ),
        (
            "esh-thesis",
            "interval_s = 0.02",
            "interval_s = 5.0",
            "interval_s",
            "interval_s",
            "[1e-5, 1] s",
        ),
        (
            "esh-thesis",
            "unit = \"kN\"",
            "unit = \"N\"",
            "unit = \"N\"",
            "channels.load.unit",
            "in kN",
        ),
        (
            "actuator-rig",
            "a2_per_s = 81.8",
            "a2_per_s = -81.8",
            "a2_per_s = -81.8",
            "model.plants.b.a2_per_s",
            "positive",
        ),
    ];
    for (name, from, to, line, field, says) in cases {
        let text = bad(name, from, to);
        let e = Frame::from_toml(&text, file).unwrap_err();
        assert_eq!(e.file, file, "{e}");
        assert_eq!(e.line, Some(line_of(&text, line)), "{e}");
        assert_eq!(e.field.as_deref(), Some(field), "{e}");
        assert!(e.to_string().contains(says), "{e}");
    }
    // Neither a model nor a link; both; a link that is no udp://HOST:PORT;
    // a source naming no value.
    let model_at = shipped_text("esh-thesis").find("[model]").unwrap();
    let head = &shipped_text("esh-thesis")[..model_at];
    let e = Frame::from_toml(head, file).unwrap_err();
    assert!(e.message.contains("add a [model]"), "{e}");
    let linked = format!("{head}[link]\nurl = \"udp://127.0.0.1:9000\"\n");
    let f = Frame::from_toml(&linked, file).unwrap();
    assert_eq!(f.behind(), "link udp://127.0.0.1:9000");
    let e = Frame::from_toml(&linked.replace("udp://127.0.0.1:9000", "tcp://x"), file).unwrap_err();
    assert_eq!(e.field.as_deref(), Some("link.url"), "{e}");
    let both = format!(
        "{}\n[link]\nurl = \"udp://h:1\"\n",
        shipped_text("esh-thesis")
            .replace("[sources]\n", "[sources_]\n")
            .split("[sources_]")
            .next()
            .unwrap()
    );
    let e = Frame::from_toml(&both, file).unwrap_err();
    assert!(e.message.contains("not both"), "{e}");
    let typo = bad(
        "esh-thesis",
        "\"model.moving_mass_kg\" =",
        "\"model.moving_mas_kg\" =",
    );
    let e = Frame::from_toml(&typo, file).unwrap_err();
    assert_eq!(
        e.field.as_deref(),
        Some("sources.model.moving_mas_kg"),
        "{e}"
    );
    assert_eq!(
        e.line,
        Some(line_of(&typo, "\"model.moving_mas_kg\"")),
        "{e}"
    );
}

fn frames_json(cwd: &Path) -> Vec<serde_json::Value> {
    let o = crate::common::bin()
        .current_dir(cwd)
        .env_remove("SERVOTEST_HOME")
        .args(["frames", "--json"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    crate::common::json(&o).as_array().unwrap().clone()
}

#[test]
fn frames_json_lists_the_three_and_a_local_folder_shadows_by_name() {
    let tmp = tempfile::tempdir().unwrap();
    let v = frames_json(tmp.path());
    let row =
        |v: &[serde_json::Value], id: &str| v.iter().find(|f| f["id"] == id).cloned().unwrap();
    assert_eq!(v.len(), 3);
    for (id, behind) in [
        ("esh-thesis", "model esh"),
        ("actuator-rig", "model actuator"),
        ("demo-100kn", "model esh"),
    ] {
        let f = row(&v, id);
        assert_eq!(f["behind"], behind, "{f}");
        assert_eq!(f["origin"], "shipped", "{f}");
    }
    assert_eq!(
        row(&v, "esh-thesis")["channels"]["load"]["sensitivity"],
        5.0
    );
    // A local frames/esh-thesis.toml shadows the shipped one.
    let local = tmp.path().join("frames");
    std::fs::create_dir_all(&local).unwrap();
    let text = shipped_text("esh-thesis").replace(
        "description = \"ESH",
        "description = \"our own copy of the ESH",
    );
    std::fs::write(local.join("esh-thesis.toml"), text).unwrap();
    let v = frames_json(tmp.path());
    assert_eq!(v.len(), 3);
    let f = row(&v, "esh-thesis");
    assert_eq!(f["origin"], "local", "{f}");
    assert!(
        f["description"]
            .as_str()
            .unwrap()
            .starts_with("our own copy"),
        "{f}"
    );
    assert_eq!(row(&v, "demo-100kn")["origin"], "shipped");
    let (f, path) = frame::load("esh-thesis", Roots::from(tmp.path()).dirs("frames")).unwrap();
    assert_eq!(path, local.join("esh-thesis.toml"));
    assert!(f.description.starts_with("our own copy"));
}

/// `esh-thesis` with only its transducers changed: a 10 kN/V load cell
/// (noise halved in volts, the same 15 N in force) and 16-bit converters on
/// every channel and the valve; its id says so.
fn twin_frame(dir: &Path) -> PathBuf {
    let text =
        shipped_text(DEFAULT_FRAME).replace("id = \"esh-thesis\"", "id = \"esh-twin-10kn16\"");
    let mut out = String::new();
    let mut table = String::new();
    for line in text.lines() {
        if line.starts_with('[') {
            table = line.to_string();
        }
        let l = match (table.as_str(), line) {
            ("[channels.load]", "sensitivity = 5.0") => "sensitivity = 10.0",
            ("[channels.load]", "noise_v = 0.003") => "noise_v = 0.0015",
            (_, "bits = 12") => "bits = 16",
            _ => line,
        };
        out.push_str(l);
        out.push('\n');
    }
    assert_eq!(out.matches("bits = 16").count(), 4, "{out}");
    assert!(out.contains("sensitivity = 10.0"));
    let path = dir.join("esh-twin-10kn16.toml");
    std::fs::write(&path, out).unwrap();
    path
}

/// One run of elastic on al-d10 under `ctl` on `frame`: its samples and
/// its results.
fn elastic_on(
    dir: &Path,
    frame: &str,
    ctl: &str,
) -> (Vec<servotest::record::Sample>, serde_json::Value) {
    let db = dir.join(format!("{ctl}-{}.sqlite", frame.len()));
    let o = crate::common::run_command(
        &db,
        "elastic",
        "al-d10",
        ctl,
        &["--frame", frame, "--seed", "1", "--json"],
        &["cycles=4"],
    )
    .output()
    .unwrap();
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let j = crate::common::json(&o);
    let samples = servotest::store::Store::open(&db)
        .unwrap()
        .samples(1)
        .unwrap();
    (samples, j)
}

/// The same test on two frames that differ only in the load cell's scale
/// (5 and 10 kN/V) and the converters' bits (12 and 16): the loops see
/// their channels in the frame's loop units, so the load traces agree
/// within 2 counts of the coarser converter (2 x 20 V / 4096 x 5 kN/V =
/// 48.8 N), and stiffness and modulus within 0.2 %, under P+I and MCS.
#[test]
fn the_same_test_on_two_frames_gives_the_same_trace() {
    let dir = tempfile::tempdir().unwrap();
    let twin = twin_frame(dir.path());
    let thesis = servotest::frame::Scales::thesis();
    let two_counts_kn = 2.0 * thesis.load.unit_per_count();
    assert!((two_counts_kn - 0.048828125).abs() < 1e-12);
    for ctl in ["pi", "mcs"] {
        let (a, ja) = elastic_on(dir.path(), DEFAULT_FRAME, ctl);
        let (b, jb) = elastic_on(dir.path(), twin.to_str().unwrap(), ctl);
        assert_eq!(a.len(), b.len(), "{ctl}");
        assert!(a.len() > 400, "{ctl}: {} samples", a.len());
        let worst = a
            .iter()
            .zip(&b)
            .map(|(x, y)| (x.load_kn - y.load_kn).abs())
            .fold(0.0, f64::max);
        assert!(
            worst <= two_counts_kn,
            "{ctl}: load traces differ by {worst} kN, more than 2 counts ({two_counts_kn} kN)"
        );
        for r in ["stiffness_n_per_mm", "modulus_gpa"] {
            let (x, y) = (crate::common::result(&ja, r), crate::common::result(&jb, r));
            assert!(
                ((y - x) / x).abs() <= 0.002,
                "{ctl}: {r} {x} on esh-thesis, {y} on the twin"
            );
        }
        assert_eq!(jb["frame"], "esh-twin-10kn16", "{jb}");
    }
}

/// The made-up 100 kN frame (`demo-100kn`: a 10 kN/V cell, 16-bit
/// converters, its own actuator and tuning) runs the ch. 7 elastic and
/// stress-strain procedures and the ISO tensile test on the two steel bars,
/// with the tolerances the same tests hold on esh-thesis
/// (`analysis_sim::stress_strain_pi_tests_recover_the_proof_stress`):
/// stiffness and E from it within 5 %, Rp0.2 within 3 % of the stated
/// proof stress; the tensile test breaks the bar at its stated Rm within
/// 1 %, including en24t-d10, whose 62.7 kN the 50 kN thesis frame refuses.
#[test]
fn the_made_up_100kn_frame_runs_the_steel_tests() {
    let dir = tempfile::tempdir().unwrap();
    let specimens = Path::new(env!("CARGO_MANIFEST_DIR")).join("specimens");
    for name in ["en24t-d10", "en24t-d7"] {
        let spec = servotest::specimen::load(name, specimens.as_path())
            .unwrap()
            .0;
        let (k_ref, e_ref) = (spec.stiffness_n_per_mm(), spec.modulus_gpa);
        for ctl in ["pi", "mcs"] {
            for (proc, status) in [
                ("elastic", "completed"),
                ("stress-strain", "completed"),
                ("tensile", "fractured"),
            ] {
                let db = dir.path().join(format!("{name}-{ctl}-{proc}.sqlite"));
                let o = crate::common::run_command(
                    &db,
                    proc,
                    name,
                    ctl,
                    &["--frame", "demo-100kn", "--seed", "1", "--json"],
                    &[],
                )
                .output()
                .unwrap();
                let what = format!("{proc} {name} {ctl}");
                assert_eq!(
                    o.status.code(),
                    Some(0),
                    "{what}: {}",
                    String::from_utf8_lossy(&o.stderr)
                );
                let j = crate::common::json(&o);
                assert_eq!(j["status"], status, "{what}: {}", j["reason"]);
                let r = |n: &str| crate::common::result(&j, n);
                let near = |x: f64, to: f64, tol: f64, n: &str| {
                    assert!(
                        (x / to - 1.0).abs() < tol,
                        "{what}: {n} {x}, expected {to} within {tol}"
                    );
                };
                match proc {
                    "tensile" => near(
                        r("rm_mpa"),
                        spec.stated_tensile_strength_mpa().unwrap(),
                        0.01,
                        "Rm",
                    ),
                    "elastic" => {
                        near(r("stiffness_n_per_mm"), k_ref, 0.05, "k");
                        near(r("modulus_gpa"), e_ref, 0.05, "E from k");
                    }
                    _ => {
                        near(r("stiffness_n_per_mm"), k_ref, 0.05, "k");
                        near(r("modulus_from_stiffness_gpa"), e_ref, 0.05, "E from k");
                    }
                }
                if proc == "stress-strain" {
                    near(r("rp02_mpa"), spec.proof_stress_mpa, 0.03, "Rp0.2");
                }
            }
        }
    }
}
