//! Protocol version 2 (issue 33, item 6): the front end describes its
//! channels and the host runs only on the frame it has. A v2 session with
//! the 16-bit `demo-100kn` front end (the emulator) equals the in-process
//! run of the same frame to the bit; a v1 session still works, on the
//! frame v1 fixes; a front end that is not the frame file's is refused
//! (exit 2) with the channel and both values named.

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::Stdio;
use std::sync::atomic::AtomicBool;
use std::time::Duration;

use servotest::control::ControllerKind;
use servotest::frame::Frame;
use servotest::record::{Sample, Status};
use servotest::rig::protocol::describe::{DESCRIPTION_LEN, Description};
use servotest::rig::protocol::v2::{self, Wire};
use servotest::rig::protocol::{DecodeError, SeqCheck, SeqVerdict, status};
use servotest::rig::{Emulator, EmulatorConfig, EmulatorHandle, LatencyHistogram, RigChoice};
use servotest::session::{SessionError, TestRequest, TestRun, run_request};
use servotest::specimen;
use servotest::store::Store;

const SPECIMEN: &str = "en24t-d10";

/// `run` of the elastic procedure with P+I on the thesis's frame.
const RUN_ON_THESIS: [&str; 8] = [
    "run",
    "elastic",
    "--frame",
    "esh-thesis",
    "--specimen",
    SPECIMEN,
    "--controller",
    "pi",
];

fn project() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn frame(name: &str) -> Frame {
    servotest::frame::load(name, project().join("frames"))
        .unwrap()
        .0
}

fn emulator(frame_name: &str, wire: Wire, seed: u64) -> EmulatorHandle {
    let (spec, _) = specimen::load(SPECIMEN, project().join("specimens")).unwrap();
    let mut c = EmulatorConfig::on_frame(frame(frame_name), spec);
    c.wire = wire;
    c.seed = seed;
    Emulator::bind("127.0.0.1:0", c).unwrap().spawn().unwrap()
}

/// `servotest run elastic --specimen en24t-d10 --controller pi --frame F`.
fn request(db: &Path, rig: RigChoice, frame: &str, seed: u64) -> TestRequest {
    TestRequest {
        procedure: "elastic".into(),
        specimen: SPECIMEN.into(),
        controller: ControllerKind::Pi,
        rig,
        seed,
        sets: vec!["duration_s=1.5".into()],
        specimen_sets: Vec::new(),
        realtime: false,
        db: db.to_path_buf(),
        definitions: project().into(),
        live: None,
        tuning: None,
        operator: "link-v2-test".into(),
        frame: Some(frame.into()),
        series: None,
    }
}

fn udp(emu: &EmulatorHandle) -> RigChoice {
    RigChoice::Udp(emu.local_addr().to_string())
}

fn run(req: &TestRequest) -> TestRun {
    run_request(req, &AtomicBool::new(false)).unwrap()
}

fn samples(db: &Path, id: i64) -> Vec<Sample> {
    Store::open(db).unwrap().samples(id).unwrap()
}

/// Every field of a sample as bits.
fn bits(s: &Sample) -> [u64; 13] {
    [
        s.tick,
        s.t_s.to_bits(),
        s.demand_v.to_bits(),
        s.model_v.to_bits(),
        s.load_v.to_bits(),
        s.load_kn.to_bits(),
        s.stroke_mm.to_bits(),
        s.strain.to_bits(),
        s.command_v.to_bits(),
        s.gain_k1.to_bits(),
        s.gain_k2.to_bits(),
        s.gain_kr.to_bits(),
        0,
    ]
}

/// FNV-1a over the bits of every sample: one number for the report.
fn hash(a: &[Sample]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for s in a {
        for w in bits(s) {
            for b in w.to_le_bytes() {
                h = (h ^ b as u64).wrapping_mul(0x0100_0000_01b3);
            }
        }
    }
    h
}

/// Runs `frame` over the link (the emulator speaking `wire`) and in
/// process with the same seed; asserts every sample equal to the bit and
/// returns (rows, hash, the link run).
fn link_equals_in_process(frame_name: &str, wire: Wire, seed: u64) -> (usize, u64, TestRun) {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("t.sqlite");
    let emu = emulator(frame_name, wire, seed);
    let link = run(&request(&db, udp(&emu), frame_name, seed));
    let local = run(&request(&db, RigChoice::Esh, frame_name, seed));
    emu.stop().unwrap();
    assert_eq!(
        link.stored.status,
        Status::Completed,
        "{}",
        link.stored.reason
    );
    assert_eq!(
        local.stored.status,
        Status::Completed,
        "{}",
        local.stored.reason
    );
    assert_eq!(link.stored.ticks, 75);
    let (a, b) = (samples(&db, link.stored.id), samples(&db, local.stored.id));
    assert_eq!(a.len(), 75);
    assert_eq!(a.len(), b.len());
    for (x, y) in a.iter().zip(&b) {
        assert_eq!(
            bits(x),
            bits(y),
            "tick {}: link {x:?}, in-process {y:?}",
            x.tick
        );
    }
    assert!(
        a.iter().any(|s| s.load_kn.abs() > 2.0),
        "the test loaded the bar"
    );
    let (n, h) = (a.len(), hash(&a));
    assert_eq!(h, hash(&b));
    eprintln!("{frame_name} over protocol {wire:?}: {n} samples equal to the bit, FNV-1a {h:016x}");
    (n, h, link)
}

/// (a) The 16-bit, 10 kN/V front end over protocol 2 is the in-process
/// run of `demo-100kn`, sample for sample and bit for bit; the record
/// keeps what the front end said its channels are.
#[test]
fn v2_session_on_demo_100kn_equals_in_process_to_the_bit() {
    let (_, _, link) = link_equals_in_process("demo-100kn", Wire::V2, 7);
    let rig = &link.stored.rig_json;
    assert_eq!(rig["protocol_version"], 2, "{rig}");
    let load = &rig["front_end_channels"]["load"];
    assert_eq!(load["bits"], 16, "{rig}");
    assert_eq!(load["sensitivity"], 10.0, "{rig}");
    assert_eq!(load["serial"], "DEMO-LC-100-0001", "{rig}");
}

/// (b) A version-1 front end still works, on the frame version 1 fixes.
#[test]
fn v1_session_on_esh_thesis_equals_in_process_to_the_bit() {
    let (_, _, link) = link_equals_in_process("esh-thesis", Wire::V1, 5);
    assert_eq!(link.stored.rig_json["protocol_version"], 1);
}

fn refused(emu_frame: &str, wire: Wire, host_frame: &str) -> String {
    let dir = tempfile::tempdir().unwrap();
    let emu = emulator(emu_frame, wire, 1);
    let req = request(&dir.path().join("t.sqlite"), udp(&emu), host_frame, 1);
    let err = run_request(&req, &AtomicBool::new(false)).expect_err("must be refused");
    assert!(matches!(err, SessionError::Definition(_)), "{err}");
    assert_eq!(emu.stop().unwrap().sessions, 0, "no session opened");
    assert!(!dir.path().join("t.sqlite").exists(), "no record written");
    err.to_string()
}

/// (c) The emulator serves demo-100kn, the host runs esh-thesis: refused
/// before any record, naming the channel and both values.
#[test]
fn a_front_end_of_another_frame_is_refused() {
    let msg = refused("demo-100kn", Wire::V2, "esh-thesis");
    assert!(msg.contains("channel load"), "{msg}");
    assert!(
        msg.contains("sensitivity is 5 kN/V in the frame file, 10 kN/V at the front end"),
        "{msg}"
    );
    assert!(msg.contains("esh-thesis"), "{msg}");
    // A version-1 front end has the thesis's channels: refused on another frame.
    let msg = refused("esh-thesis", Wire::V1, "demo-100kn");
    assert!(msg.contains("channel load"), "{msg}");
    assert!(msg.contains("protocol version 1"), "{msg}");
    assert!(msg.contains("10 kN/V in the frame file, 5 kN/V"), "{msg}");
}

/// The emulator speaks version 1 only for a frame version 1 can describe.
#[test]
fn the_emulator_speaks_v1_only_for_the_thesis_frame() {
    let mut c = EmulatorConfig::on_frame(frame("demo-100kn"), specimen::Specimen::no_specimen());
    c.wire = Wire::V1;
    let e = Emulator::bind("127.0.0.1:0", c).err().expect("refused");
    let msg = e.to_string();
    assert!(
        msg.contains("protocol version 1") && msg.contains("demo-100kn"),
        "{msg}"
    );
    assert!(msg.contains("channel load"), "{msg}");
}

/// The description packet round-trips, and its decoder refuses bad fields
/// without panicking.
#[test]
fn description_round_trip() {
    for f in ["esh-thesis", "demo-100kn", "actuator-rig"] {
        let d = Description::of_frame(&frame(f), 20_000, status::HYDRAULICS_ON);
        let mut b = [0u8; DESCRIPTION_LEN];
        d.encode(&mut b);
        assert_eq!(
            v2::decode(&b),
            Ok(v2::Packet::Description(Box::new(d.clone()))),
            "{f}"
        );
        assert_eq!(d.mismatch(&frame(f)), None, "{f}");
        // Every byte flipped in turn: a value or an error, never a panic.
        for i in 0..DESCRIPTION_LEN {
            let mut m = b;
            m[i] ^= 0x5A;
            let _ = v2::decode(&m);
        }
        let mut m = b;
        m[16] = 7; // the load channel's `present`
        assert_eq!(v2::decode(&m), Err(DecodeError::Field("present")));
    }
    assert_eq!(Description::v1(0, 0).mismatch(&frame("esh-thesis")), None);
    let m = Description::v1(0, 0)
        .mismatch(&frame("actuator-rig"))
        .unwrap();
    assert_eq!((m.channel, m.field), ("load", "channel"));
}

/// The binary: `rig-emulator --frame demo-100kn`, then `run --frame
/// esh-thesis` against it exits 2 naming the channel.
#[test]
fn cli_mismatch_exits_2() {
    let dir = tempfile::tempdir().unwrap();
    let mut emu = crate::common::bin()
        .args([
            "rig-emulator",
            "--listen",
            "127.0.0.1:0",
            "--frame",
            "demo-100kn",
        ])
        .args(["--specimen", SPECIMEN, "--die-after-s", "0"])
        .stderr(Stdio::piped())
        .stdout(Stdio::null())
        .spawn()
        .unwrap();
    let mut line = String::new();
    BufReader::new(emu.stderr.take().unwrap())
        .read_line(&mut line)
        .unwrap();
    let addr = line
        .split("--rig ")
        .nth(1)
        .and_then(|s| s.split(')').next())
        .map(str::to_string);
    let out = addr.as_ref().map(|addr| {
        crate::common::bin()
            .args(RUN_ON_THESIS)
            .args(["--rig", addr])
            .arg("--db")
            .arg(dir.path().join("t.sqlite"))
            .output()
            .unwrap()
    });
    let _ = emu.kill();
    let _ = emu.wait();
    assert!(line.contains("frame demo-100kn, protocol 2"), "{line}");
    let out = out.unwrap_or_else(|| panic!("no address in `{line}`"));
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        err.contains("channel load") && err.contains("10 kN/V"),
        "{err}"
    );
}

// ---- protocol unit tests, both versions (moved from link.rs) ----

#[test]
fn sequence_check_rejects_duplicates_and_old_packets() {
    let mut s = SeqCheck::expecting(0);
    assert_eq!(s.check(0), SeqVerdict::Next);
    assert_eq!(s.check(1), SeqVerdict::Next);
    assert_eq!(s.check(1), SeqVerdict::Duplicate);
    assert_eq!(s.check(0), SeqVerdict::OutOfOrder);
    assert_eq!(s.check(4), SeqVerdict::Gap { missed: 2 });
    assert_eq!(s.check(3), SeqVerdict::OutOfOrder, "late after a gap");
    assert_eq!(s.check(5), SeqVerdict::Next);
    assert_eq!(s.expected(), Some(6));
    // Serial-number arithmetic across the wrap.
    let mut w = SeqCheck::expecting(u32::MAX);
    assert_eq!(w.check(u32::MAX), SeqVerdict::Next);
    assert_eq!(w.check(0), SeqVerdict::Next);
    assert_eq!(w.check(0), SeqVerdict::Duplicate);
    assert_eq!(w.check(u32::MAX), SeqVerdict::OutOfOrder);
    assert_eq!(w.check(3), SeqVerdict::Gap { missed: 2 });
    // The first number is free without an expectation.
    assert_eq!(SeqCheck::new().check(1234), SeqVerdict::Next);
}

#[test]
fn latency_histogram_quantiles() {
    let mut h = LatencyHistogram::new();
    assert_eq!(h.quantile_us(0.5), None);
    for us in 1..=100u64 {
        h.record(Duration::from_micros(us));
    }
    h.record(Duration::from_millis(250)); // overflow bin
    assert_eq!(h.count(), 101);
    let p50 = h.quantile_us(0.5).unwrap();
    assert!((p50 - 51.05).abs() < 1e-9, "{p50}");
    let p99 = h.quantile_us(0.99).unwrap();
    assert!((p99 - 100.05).abs() < 1e-9, "{p99}");
    assert_eq!(h.max_us(), 250_000.0);
    assert_eq!(h.quantile_us(1.0), Some(250_000.0));
    let mut h = LatencyHistogram::new();
    h.record(Duration::from_micros(1500));
    assert!((h.quantile_us(0.5).unwrap() - 1500.0).abs() <= 5.0);
}
