//! The Rerun live view of `servotest run`.
//!
//! * `--rrd PATH` writes a complete recording; it is decoded here with the
//!   SDK's own decoder (`rerun::external::re_log_encoding`) and must hold the
//!   signal, command, error and gain entities with one load row per tick on
//!   the `tick` and `time` timelines, the metadata and a blueprint. If the
//!   `rerun` 0.36 CLI is on PATH, `rerun rrd print` must list the entities
//!   too (skipped, with a notice, when it is not).
//! * `--live` with no viewer listening warns once and the test completes
//!   with a complete SQLite record.
//! * `--live` to a listening viewer: needs the `rerun` CLI (`pip install
//!   rerun-sdk==0.36.3`) as the receiver; skipped with a notice without it.
//!
//! No window, no GPU, loopback only; every wait is bounded.

use crate::common;
use common::{bin, json};

use std::collections::{BTreeMap, BTreeSet};
use std::io::BufReader;
use std::net::TcpListener;
use std::os::unix::process::CommandExt;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

use rerun::external::re_log_encoding::DecoderApp;
use rerun::log::{Chunk, LogMsg};
use rerun::{StoreKind, TextDocument};

/// A short elastic test (4 s at 50 Hz: 200 ticks) with extra arguments.
fn run_elastic(db: &Path, extra: &[&str]) -> Output {
    let mut c = bin();
    c.args([
        "run",
        "elastic",
        "--specimen",
        "al-d10",
        "--controller",
        "mcs",
        "--set",
        "duration_s=4",
        "--json",
        "--db",
    ])
    .arg(db)
    .args(extra);
    c.output().unwrap()
}

fn result(v: &serde_json::Value, name: &str) -> f64 {
    v["results"][name]
        .as_f64()
        .unwrap_or_else(|| panic!("no result {name} in {}", v["results"]))
}

/// What a recording holds, per entity of the data store.
#[derive(Default)]
struct Rrd {
    /// Temporal rows per entity.
    rows: BTreeMap<String, usize>,
    /// `tick` values per entity.
    ticks: BTreeMap<String, Vec<i64>>,
    /// `cycle` timeline values per entity (the per-cycle entities).
    cycle_numbers: BTreeMap<String, Vec<i64>>,
    /// Scalar values of the per-cycle entities, in file order.
    cycle_values: BTreeMap<String, Vec<f64>>,
    /// Timelines seen per entity.
    timelines: BTreeMap<String, BTreeSet<String>>,
    /// Texts of the static `meta` documents, in file order.
    meta: Vec<String>,
    /// Messages of the blueprint store.
    blueprint_msgs: usize,
}

fn read_rrd(path: &Path) -> Rrd {
    let file = std::fs::File::open(path).unwrap();
    let decoder = DecoderApp::decode_eager(BufReader::new(file))
        .unwrap_or_else(|e| panic!("{} is not an RRD: {e}", path.display()));
    let mut out = Rrd::default();
    for msg in decoder {
        let msg = msg.unwrap_or_else(|e| panic!("decoding {}: {e}", path.display()));
        if msg.store_id().kind() == StoreKind::Blueprint {
            out.blueprint_msgs += 1;
            continue;
        }
        let LogMsg::ArrowMsg(_, arrow) = msg else {
            continue;
        };
        let chunk = Chunk::from_arrow_msg(&arrow).unwrap();
        let entity = chunk.entity_path().to_string();
        let entity = entity.trim_start_matches('/').to_string();
        if chunk.is_static() {
            if entity == "meta" {
                let text = TextDocument::descriptor_text().component;
                for t in chunk.iter_component::<rerun::components::Text>(text) {
                    for t in t.iter() {
                        out.meta.push(t.as_str().to_string());
                    }
                }
            }
            continue;
        }
        *out.rows.entry(entity.clone()).or_default() += chunk.num_rows();
        let tl = out.timelines.entry(entity.clone()).or_default();
        for (name, col) in chunk.timelines() {
            tl.insert(name.to_string());
            if name.as_str() == "tick" {
                out.ticks
                    .entry(entity.clone())
                    .or_default()
                    .extend(col.times_raw().iter().copied());
            }
            if name.as_str() == "cycle" {
                out.cycle_numbers
                    .entry(entity.clone())
                    .or_default()
                    .extend(col.times_raw().iter().copied());
            }
        }
        if entity.starts_with("cycles/") {
            let scalars = rerun::Scalars::descriptor_scalars().component;
            for v in chunk.iter_component::<rerun::components::Scalar>(scalars) {
                out.cycle_values
                    .entry(entity.clone())
                    .or_default()
                    .extend(v.iter().map(|x| x.0.0));
            }
        }
    }
    out
}

fn rerun_cli() -> Option<PathBuf> {
    let out = Command::new("rerun").arg("--version").output().ok()?;
    let v =
        String::from_utf8_lossy(&out.stdout).to_string() + &String::from_utf8_lossy(&out.stderr);
    // PyPI also has an unrelated `rerun` file watcher: insist on the viewer, 0.36.
    (out.status.success() && v.contains("rerun") && v.contains("0.36"))
        .then(|| PathBuf::from("rerun"))
}

const SIGNALS: [&str; 7] = [
    "signals/demand_kn",
    "signals/model_kn",
    "signals/load_kn",
    "signals/stroke_mm",
    "signals/strain",
    "command/u_v",
    "error/tracking_v",
];

fn check_recording(rrd: &Rrd, ticks: usize, record_id: i64) {
    for e in SIGNALS.iter().chain(&["gains/K", "gains/K_r"]) {
        assert_eq!(
            rrd.rows.get(*e).copied(),
            Some(ticks),
            "{e}: one row per tick expected; entities: {:?}",
            rrd.rows
        );
        let tl = &rrd.timelines[*e];
        assert!(tl.contains("tick") && tl.contains("time"), "{e}: {tl:?}");
    }
    // Order-1 MCS: no K2.
    assert!(!rrd.rows.contains_key("gains/K2_s"));
    let mut t = rrd.ticks["signals/load_kn"].clone();
    t.sort_unstable();
    assert_eq!(t, (0..ticks as i64).collect::<Vec<_>>(), "load ticks");
    assert!(
        rrd.rows.contains_key("stress_strain/curve"),
        "{:?}",
        rrd.rows
    );
    // Per-cycle rows of a cyclic test (4 s at 0.4 Hz: one cycle closed).
    assert!(
        rrd.rows.contains_key("cycles/stiffness_n_per_mm"),
        "{:?}",
        rrd.rows
    );
    assert!(rrd.blueprint_msgs > 0, "no blueprint in the recording");
    let last = rrd.meta.last().expect("no meta document");
    for want in [
        format!("| record id | {record_id} |"),
        "| specimen | al-d10 |".to_string(),
        "| procedure | elastic |".into(),
        "| controller | mcs |".into(),
        "| seed | 1 |".into(),
        "| status | completed |".into(),
        "rows_recorded".into(),
    ] {
        assert!(last.contains(&want), "meta lacks `{want}`:\n{last}");
    }
}

#[test]
fn rrd_holds_the_signals_one_row_per_tick_and_the_metadata() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("t.sqlite");
    let rrd_path = dir.path().join("run.rrd");
    let o = run_elastic(&db, &["--rrd", rrd_path.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v = json(&o);
    assert_eq!(v["status"], "completed");
    let ticks = v["ticks"].as_u64().unwrap() as usize;
    assert_eq!(ticks, 200);
    assert_eq!(result(&v, "rows_recorded") as usize, ticks);

    let bytes = std::fs::read(&rrd_path).unwrap();
    assert!(bytes.len() > 10_000, "{} bytes only", bytes.len());
    assert_eq!(&bytes[..4], b"RRF2", "RRD magic");
    let rrd = read_rrd(&rrd_path);
    check_recording(&rrd, ticks, v["id"].as_i64().unwrap());

    match rerun_cli() {
        None => println!(
            "NOTICE: `rerun` 0.36 CLI not on PATH: skipped the `rerun rrd print` check \
             (pip install rerun-sdk==0.36.3 to run it)"
        ),
        Some(cli) => {
            let p = Command::new(cli)
                .args(["rrd", "print"])
                .arg(&rrd_path)
                .output()
                .unwrap();
            let text = String::from_utf8_lossy(&p.stdout);
            assert!(p.status.success(), "{}", String::from_utf8_lossy(&p.stderr));
            for e in SIGNALS.iter().chain(&["gains/K", "gains/K_r", "meta"]) {
                assert!(
                    text.contains(&format!("/{e}")),
                    "rrd print lacks {e}:\n{text}"
                );
            }
        }
    }
}

/// A fatigue test's recording holds one row per closed cycle on each
/// per-cycle entity, on the `cycle` timeline (1..=N), with the measured
/// peak, valley and stiffness of the stored `cycles` table (logged live as
/// each cycle closed; `src/live` tests that they arrive before the end).
#[test]
fn rrd_holds_the_per_cycle_rows_on_a_cycle_timeline() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("f.sqlite");
    let rrd_path = dir.path().join("fatigue.rrd");
    let o = bin()
        .args([
            "run",
            "fatigue",
            "--specimen",
            "al-d10",
            "--controller",
            "pi",
        ])
        .args(["--set", "cycles=20", "--json", "--rrd"])
        .arg(&rrd_path)
        .arg("--db")
        .arg(&db)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let id = json(&o)["id"].as_i64().unwrap();
    let stored = servotest::store::Store::open_readonly(&db)
        .unwrap()
        .cycles(id)
        .unwrap();
    let n = stored.len();
    assert!(n >= 19, "{n} cycles stored");
    let rrd = read_rrd(&rrd_path);
    let col =
        |f: fn(&servotest::record::CycleRow) -> f64| -> Vec<f64> { stored.iter().map(f).collect() };
    for e in [
        "cycles/peak_kn",
        "cycles/valley_kn",
        "cycles/stiffness_n_per_mm",
        "cycles/peak_error_kn",
        "cycles/valley_error_kn",
        "cycles/amplitude_kn",
    ] {
        assert_eq!(rrd.rows.get(e).copied(), Some(n), "{e}: {:?}", rrd.rows);
        let mut c = rrd.cycle_numbers[e].clone();
        c.sort_unstable();
        assert_eq!(c, (1..=n as i64).collect::<Vec<_>>(), "{e}");
        let tl = &rrd.timelines[e];
        assert!(tl.contains("tick") && tl.contains("time"), "{e}: {tl:?}");
    }
    let same = |e: &str, want: Vec<f64>| {
        let got = &rrd.cycle_values[e];
        assert_eq!(got.len(), want.len(), "{e}");
        for (g, w) in got.iter().zip(&want) {
            assert!(
                g == w || (g.is_nan() && w.is_nan()),
                "{e}: {got:?} against {want:?}"
            );
        }
    };
    same("cycles/peak_kn", col(|c| c.peak_kn));
    same("cycles/valley_kn", col(|c| c.valley_kn));
    same("cycles/stiffness_n_per_mm", col(|c| c.stiffness_n_per_mm));
}

/// A loopback port with nothing listening (bound, then released).
fn free_port() -> u16 {
    TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port()
}

#[test]
fn live_without_a_viewer_warns_once_and_the_test_goes_on() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("t.sqlite");
    let url = format!("rerun+http://127.0.0.1:{}/proxy", free_port());
    let o = run_elastic(&db, &["--live", &url]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    let v = json(&o);
    assert_eq!(v["status"], "completed");
    let ticks = v["ticks"].as_u64().unwrap();
    assert_eq!(result(&v, "rows_recorded") as u64, ticks);
    assert_eq!(err.matches("no Rerun viewer answers").count(), 1, "{err}");
    assert!(err.contains(&url), "{err}");

    // With --rrd as well, the file is still written in full.
    let rrd_path = dir.path().join("both.rrd");
    let o = run_elastic(&db, &["--rrd", rrd_path.to_str().unwrap(), "--live", &url]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v = json(&o);
    let rrd = read_rrd(&rrd_path);
    check_recording(
        &rrd,
        v["ticks"].as_u64().unwrap() as usize,
        v["id"].as_i64().unwrap(),
    );
}

#[test]
fn live_url_must_be_a_proxy_url() {
    let dir = tempfile::tempdir().unwrap();
    let o = run_elastic(&dir.path().join("t.sqlite"), &["--live", "http://nowhere"]);
    assert_eq!(
        o.status.code(),
        Some(2),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
}

/// The `rerun` receiver in its own process group (the pip `rerun` is a
/// Python wrapper around the real binary: signals go to the whole group).
struct Viewer(Child);
impl Viewer {
    fn signal(&self, sig: &str) {
        let _ = Command::new("kill")
            .args([sig, "--", &format!("-{}", self.0.id())])
            .status();
    }
}
impl Drop for Viewer {
    fn drop(&mut self) {
        if let Ok(None) = self.0.try_wait() {
            self.signal("-KILL");
        }
        let _ = self.0.wait();
    }
}

fn wait_port(port: u16, within: Duration) -> bool {
    let t0 = Instant::now();
    while t0.elapsed() < within {
        if std::net::TcpStream::connect(("127.0.0.1", port)).is_ok() {
            return true;
        }
        std::thread::sleep(Duration::from_millis(100));
    }
    false
}

#[test]
fn live_reaches_a_listening_viewer() {
    let Some(cli) = rerun_cli() else {
        println!(
            "NOTICE: `rerun` 0.36 CLI not on PATH: skipped the live-streaming check \
             (pip install rerun-sdk==0.36.3 to run it)"
        );
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("t.sqlite");
    let received = dir.path().join("received.rrd");
    let port = free_port();
    let mut viewer = Viewer(
        Command::new(cli)
            .args(["--bind", "127.0.0.1", "--port", &port.to_string(), "--save"])
            .arg(&received)
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .process_group(0)
            .spawn()
            .unwrap(),
    );
    assert!(
        wait_port(port, Duration::from_secs(30)),
        "the rerun receiver did not start"
    );
    let url = format!("rerun+http://127.0.0.1:{port}/proxy");
    let o = run_elastic(&db, &["--live", &url]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    assert!(!err.contains("no Rerun viewer"), "{err}");
    let v = json(&o);
    // The receiver writes as data arrives; it finishes the file when it stops.
    viewer.signal("-INT");
    let t0 = Instant::now();
    while t0.elapsed() < Duration::from_secs(20) {
        if let Ok(Some(_)) = viewer.0.try_wait() {
            break;
        }
        std::thread::sleep(Duration::from_millis(100));
    }
    drop(viewer);
    let rrd = read_rrd(&received);
    check_recording(
        &rrd,
        v["ticks"].as_u64().unwrap() as usize,
        v["id"].as_i64().unwrap(),
    );
}

/// The loop side of the live sink (a sample per tick, a cycle row per
/// closed cycle, into the bounded channel) allocates nothing: the same
/// counting allocator as the recorder's test. The logger thread writes an
/// `.rrd` file meanwhile; what it allocates is on its own thread.
#[test]
fn live_sink_loop_side_does_not_allocate_per_tick_or_cycle() {
    use servotest::live::{LiveConfig, LivePlan, LiveSink};
    use servotest::record::{CycleRow, Sample, SampleSink};
    let dir = tempfile::tempdir().unwrap();
    let cfg = LiveConfig {
        rrd: Some(dir.path().join("a.rrd")),
        url: None,
        progress: false,
    };
    let plan = LivePlan {
        interval_s: 0.001,
        planned_ticks: 400_000,
        freq_hz: Some(10.0),
        per_cycle: false,
        stride_ticks: 1,
        cycle_stride: 1,
        mcs_order: Some(1),
        area_mm2: 78.54,
        modulus_mpa: 72e3,
        simulated: true,
        load_unit_kn: 5.0,
    };
    let mut sink = LiveSink::start(&cfg, plan, "alloc test").unwrap();
    let mut k = 0u64;
    let step = |sink: &mut LiveSink, k: &mut u64| {
        sink.push(&Sample {
            tick: *k,
            t_s: *k as f64 * 0.001,
            ..Sample::default()
        });
        if (*k + 1).is_multiple_of(100) {
            sink.cycle(&CycleRow {
                cycle: (*k + 1) / 100,
                t_end_s: *k as f64 * 0.001,
                ..CycleRow::default()
            });
        }
        sink.tick(std::time::Instant::now());
        *k += 1;
    };
    // Warm-up: std's channel allocates its per-thread context once.
    for _ in 0..20_000 {
        step(&mut sink, &mut k);
    }
    let before = crate::common::allocations_on_this_thread();
    for _ in 0..200_000 {
        step(&mut sink, &mut k);
    }
    let allocs = crate::common::allocations_on_this_thread() - before;
    assert!(
        allocs < 16,
        "{allocs} allocations for 200 000 ticks and 2000 cycles"
    );
}
