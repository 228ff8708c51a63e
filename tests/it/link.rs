//! The front-end link on loopback. The emulator runs in-process on
//! an ephemeral 127.0.0.1 port; the host side is `--rig udp://...` through
//! `run_request`, exactly as the CLI runs it. Interval 0.02 s and short
//! durations keep the whole file to a few seconds; no timing is asserted
//! beyond generous bounds.

use std::io::{BufRead, BufReader, Read};
use std::net::{SocketAddr, UdpSocket};
use std::path::{Path, PathBuf};
use std::process::Stdio;
use std::sync::atomic::AtomicBool;
use std::time::{Duration, Instant};

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use servotest::control::ControllerKind;
use servotest::record::{Sample, Status};
use servotest::rig::protocol::describe::{DESCRIPTION_LEN, Description};
use servotest::rig::protocol::v2::{self, Wire};
use servotest::rig::protocol::{
    self, COMMAND_LEN, CommandPacket, DecodeError, Packet, SAMPLE_LEN, SamplePacket, WireMode,
    flags, status,
};
use servotest::rig::{Emulator, EmulatorConfig, EmulatorHandle, Rig, RigChoice, UdpRig};
use servotest::session::{SessionError, TestRequest, TestRun, run_request};
use servotest::specimen;
use servotest::store::Store;

const SPECIMEN: &str = "al-d10";

use crate::common::allocations_on_this_thread as allocations;

fn project() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn config(seed: u64) -> EmulatorConfig {
    let (spec, _) = specimen::load(SPECIMEN, project().join("specimens")).unwrap();
    let mut c = EmulatorConfig::new(spec);
    c.seed = seed;
    c.interval_s = 0.02;
    c
}

fn emulator(cfg: EmulatorConfig) -> EmulatorHandle {
    Emulator::bind("127.0.0.1:0", cfg).unwrap().spawn().unwrap()
}

fn request(db: &Path, rig: RigChoice, seed: u64, duration_s: f64) -> TestRequest {
    TestRequest {
        procedure: "elastic".into(),
        specimen: SPECIMEN.into(),
        controller: ControllerKind::Mcs,
        rig,
        seed,
        sets: vec![format!("duration_s={duration_s}")],
        specimen_sets: Vec::new(),
        realtime: false,
        db: db.to_path_buf(),
        definitions: project().into(),
        live: None,
        tuning: None,
        operator: "link-test".into(),
        frame: None,
        series: None,
    }
}

fn udp(emu: &EmulatorHandle) -> RigChoice {
    RigChoice::Udp(emu.local_addr().to_string())
}

fn run(req: &TestRequest) -> TestRun {
    run_request(req, &AtomicBool::new(false)).unwrap()
}

fn result(run: &TestRun, name: &str) -> f64 {
    run.stored
        .results
        .iter()
        .find(|r| r.name == name)
        .unwrap_or_else(|| panic!("no result `{name}` in {:?}", run.stored.results))
        .value
}

fn samples(db: &Path, id: i64) -> Vec<Sample> {
    Store::open(db).unwrap().samples(id).unwrap()
}

/// Polls `f` every millisecond for up to 5 s.
fn wait_for<T>(mut f: impl FnMut() -> Option<T>) -> T {
    let t0 = Instant::now();
    loop {
        if let Some(v) = f() {
            return v;
        }
        assert!(t0.elapsed() < Duration::from_secs(5), "timed out waiting");
        std::thread::sleep(Duration::from_millis(1));
    }
}

fn assert_same_loads(a: &[Sample], b: &[Sample]) {
    assert_eq!(a.len(), b.len());
    for (x, y) in a.iter().zip(b) {
        assert_eq!(x.tick, y.tick);
        assert!(
            (x.load_v - y.load_v).abs() < 1e-9,
            "tick {}: load {} V over the link, {} V in-process",
            x.tick,
            x.load_v,
            y.load_v
        );
        assert!((x.command_v - y.command_v).abs() < 1e-9, "tick {}", x.tick);
        assert!((x.strain - y.strain).abs() < 1e-15, "tick {}", x.tick);
    }
}

/// (1) A clean link run is the in-process run: equal ticks, equal loads.
#[test]
fn link_run_equals_in_process_run() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("t.sqlite");
    let emu = emulator(config(7));
    let link = run(&request(&db, udp(&emu), 7, 1.5));
    let local = run(&request(&db, RigChoice::Esh, 7, 1.5));
    assert_eq!(
        link.stored.status,
        Status::Completed,
        "{}",
        link.stored.reason
    );
    assert_eq!(local.stored.status, Status::Completed);
    assert_eq!(link.stored.ticks, 75);
    assert_eq!(link.stored.ticks, local.stored.ticks);
    assert_eq!(link.stored.rig, format!("udp://{}", emu.local_addr()));
    let (a, b) = (samples(&db, link.stored.id), samples(&db, local.stored.id));
    assert_eq!(a.len() as u64, link.stored.ticks);
    assert_same_loads(&a, &b);
    assert!(
        a.iter().any(|s| s.load_v.abs() > 0.5),
        "the test did load the specimen"
    );
    for name in [
        "link_missed_samples",
        "link_late_commands",
        "link_duplicate_packets",
        "link_malformed_packets",
        "link_foreign_packets",
        "link_last_command_counts",
    ] {
        assert_eq!(result(&link, name), 0.0, "{name}");
    }
    assert_eq!(result(&link, "link_samples_received"), 75.0);
    assert_eq!(result(&link, "link_commands_sent"), 75.0);
    let (p50, p99, max) = (
        result(&link, "link_latency_p50_us"),
        result(&link, "link_latency_p99_us"),
        result(&link, "link_latency_max_us"),
    );
    assert!(p50 > 0.0 && p50 <= p99 && p99 <= max, "{p50} {p99} {max}");
    let st = wait_for(|| {
        let s = emu.stats();
        s.peer.is_none().then_some(s)
    });
    assert_eq!(st.sessions, 1);
    assert_eq!(st.commands_on_time, 75);
    assert_eq!(st.watchdog_trips, 0);
    assert_eq!(st.last_command_counts, 0, "STOP leaves the valve at zero");
    emu.stop().unwrap();
}

/// (2) The front end dies 2 s into a 6 s test: aborted, about 2 s kept.
#[test]
fn front_end_death_aborts_and_keeps_the_samples() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("t.sqlite");
    let mut cfg = config(3);
    cfg.die_after_s = Some(2.0);
    let emu = emulator(cfg);
    let t0 = Instant::now();
    let r = run(&request(&db, udp(&emu), 3, 6.0));
    assert!(
        t0.elapsed() < Duration::from_secs(5),
        "the abort took {:?}",
        t0.elapsed()
    );
    let s = &r.stored;
    assert_eq!(s.status, Status::Aborted);
    assert!(s.reason.contains("front-end link lost"), "{}", s.reason);
    assert!((75..=125).contains(&s.ticks), "{} ticks kept", s.ticks);
    assert_eq!(
        samples(&db, s.id).len() as u64,
        s.ticks,
        "every sample committed"
    );
    assert_eq!(result(&r, "link_last_command_counts"), 0.0);
    assert!(emu.is_finished() || wait_for(|| emu.is_finished().then_some(true)));
    assert!(emu.stop().unwrap().died);
}

/// (3) The front end's watchdog trips (samples delayed by 5 intervals, so
/// every command misses its interval): aborted the same way.
#[test]
fn front_end_watchdog_trip_aborts() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("t.sqlite");
    let mut cfg = config(5);
    cfg.delay_s = 0.1;
    let emu = emulator(cfg);
    let r = run(&request(&db, udp(&emu), 5, 4.0));
    let s = &r.stored;
    assert_eq!(s.status, Status::Aborted);
    assert!(s.reason.contains("front-end link lost"), "{}", s.reason);
    assert!(s.reason.contains("watchdog"), "{}", s.reason);
    assert!(s.ticks >= 1 && s.ticks < 20, "{} ticks", s.ticks);
    assert_eq!(samples(&db, s.id).len() as u64, s.ticks);
    assert!(result(&r, "link_late_commands") >= 3.0);
    let st = wait_for(|| {
        let s = emu.stats();
        s.peer.is_none().then_some(s)
    });
    assert_eq!(st.watchdog_trips, 1);
    assert_eq!(st.commands_on_time, 0);
    assert_eq!(st.valve_counts, 0);
    assert_eq!(st.last_command_counts, 0, "the host's last command is zero");
    emu.stop().unwrap();
}

/// (4) Malformed datagrams from the front end's address and datagrams from
/// another address are counted and change nothing: the samples are still
/// the in-process ones.
#[test]
fn malformed_and_foreign_packets_are_counted_and_ignored() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("t.sqlite");
    let mut cfg = config(11);
    cfg.malformed_every = 10;
    let emu = emulator(cfg);
    let emu_addr = emu.local_addr();
    let peer = std::thread::scope(|sc| {
        let sender = sc.spawn(|| {
            let host: SocketAddr = wait_for(|| emu.stats().peer);
            let rogue = UdpSocket::bind("127.0.0.1:0").unwrap();
            // A valid sample with the watchdog bit, far ahead in sequence:
            // accepted, it would abort the test.
            let mut evil = [0u8; SAMPLE_LEN];
            SamplePacket {
                seq: 40,
                interval_us: 20_000,
                timestamp_us: 800_000,
                status: status::HYDRAULICS_ON | status::STREAMING | status::WATCHDOG_TRIPPED,
                ..Default::default()
            }
            .encode(&mut evil);
            for i in 0..20 {
                let garbage = [0xA5u8; 7];
                let pkt: &[u8] = if i % 2 == 0 { &evil } else { &garbage };
                rogue.send_to(pkt, host).unwrap();
                std::thread::sleep(Duration::from_millis(5));
            }
            // Foreign traffic at the front end, too.
            for _ in 0..3 {
                rogue.send_to(&[1, 2, 3], emu_addr).unwrap();
            }
            host
        });
        let r = run(&request(&db, udp(&emu), 11, 2.0));
        (r, sender.join().unwrap())
    });
    let (r, _host) = peer;
    let s = &r.stored;
    assert_eq!(s.status, Status::Completed, "{}", s.reason);
    assert_eq!(s.ticks, 100);
    assert_eq!(result(&r, "link_foreign_packets"), 20.0);
    // One malformed datagram follows every 10th sample; the one after the
    // last sample read (tick 99) is never read.
    assert_eq!(result(&r, "link_malformed_packets"), 9.0);
    assert_eq!(result(&r, "link_missed_samples"), 0.0);
    assert_eq!(result(&r, "link_duplicate_packets"), 0.0);
    let local = run(&request(&db, RigChoice::Esh, 11, 2.0));
    assert_same_loads(&samples(&db, s.id), &samples(&db, local.stored.id));
    let st = emu.stop().unwrap();
    assert!(st.malformed_sent >= 10);
    assert_eq!(st.foreign_packets, 3);
}

/// The host's tick (read, then apply) allocates nothing and answers every
/// sample; `make_safe` ends the session. Against the scripted front end,
/// paced by the host's commands, so that nothing depends on timing: the
/// commands are counted in its log.
#[test]
fn udp_rig_tick_does_not_allocate() {
    for wire in [Wire::V2, Wire::V1] {
        let (addr, front_end) = logging_front_end_in(wire, Fault::None);
        let frame = servotest::frame::thesis();
        let mut rig = UdpRig::connect(&addr.to_string(), 0.02, &frame, frame.scales()).unwrap();
        rig.read().unwrap(); // START and the first sample
        rig.apply(0.1).unwrap();
        let before = allocations();
        for k in 0..25 {
            let r = rig.read().unwrap();
            assert!(r.load_v.abs() < 10.0);
            rig.apply(if k % 2 == 0 { 0.2 } else { -0.2 }).unwrap();
        }
        assert_eq!(
            allocations() - before,
            0,
            "{wire:?}: allocations in 25 ticks"
        );
        rig.make_safe();
        let c = rig.counters();
        assert_eq!((c.samples_received, c.commands_sent), (26, 26));
        assert_eq!(rig.latency().count(), 26);
        assert!(rig.read().is_err(), "the link is closed after make_safe");
        let log = front_end.join().unwrap();
        let plain: Vec<_> = log.iter().filter(|c| c.flags == 0).collect();
        // 26 answers (41 counts = 0.2 V on 12 bits), then the zero.
        assert_eq!(plain.len(), 27, "{wire:?}: {log:?}");
        assert!(plain[1..26].iter().all(|c| c.dac_counts.abs() == 41));
        assert_eq!(plain[26].dac_counts, 0);
        assert!(log.last().unwrap().has(flags::STOP));
    }
}

/// Sustained sample loss (half the samples dropped): the front end's
/// watchdog or the host's gap limit ends the test, which keeps its ticks.
#[test]
fn sustained_sample_loss_aborts() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("t.sqlite");
    let mut cfg = config(13);
    cfg.drop_rate = 0.5;
    let emu = emulator(cfg);
    let r = run(&request(&db, udp(&emu), 13, 4.0));
    let s = &r.stored;
    assert_eq!(s.status, Status::Aborted);
    assert!(s.reason.contains("front-end link lost"), "{}", s.reason);
    assert!(result(&r, "link_missed_samples") >= 1.0);
    assert_eq!(samples(&db, s.id).len() as u64, s.ticks);
    emu.stop().unwrap();
}

/// The procedure's interval must be the front end's: a definition error
/// before any record is written.
#[test]
fn interval_mismatch_fails_clearly() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("t.sqlite");
    let mut cfg = config(1);
    cfg.interval_s = 0.01;
    let emu = emulator(cfg);
    let err = run_request(&request(&db, udp(&emu), 1, 1.0), &AtomicBool::new(false))
        .expect_err("a mismatch must fail");
    let msg = err.to_string();
    assert!(matches!(err, SessionError::Definition(_)), "{msg}");
    assert!(msg.contains("0.02") && msg.contains("0.01"), "{msg}");
    assert_eq!(emu.stop().unwrap().sessions, 0);
}

/// No front end at the address: a clear error within about a second.
#[test]
fn silent_address_fails_clearly() {
    let dir = tempfile::tempdir().unwrap();
    let silent = UdpSocket::bind("127.0.0.1:0").unwrap();
    let rig = RigChoice::Udp(silent.local_addr().unwrap().to_string());
    let t0 = Instant::now();
    let err = run_request(
        &request(&dir.path().join("t.sqlite"), rig, 1, 1.0),
        &AtomicBool::new(false),
    )
    .expect_err("nobody answers");
    assert!(t0.elapsed() < Duration::from_secs(4));
    assert!(err.to_string().contains("did not answer"), "{err}");
}

#[test]
fn rig_choice_parses_udp_urls() {
    let r: RigChoice = "udp://127.0.0.1:9000".parse().unwrap();
    assert_eq!(r, RigChoice::Udp("127.0.0.1:9000".into()));
    assert_eq!(r.as_str(), "udp://127.0.0.1:9000");
    assert_eq!(
        "udp://localhost:1".parse::<RigChoice>().unwrap(),
        RigChoice::Udp("localhost:1".into())
    );
    for bad in [
        "udp://",
        "udp://host",
        "udp://:9000",
        "udp://h:99999",
        "tcp://h:1",
    ] {
        assert!(bad.parse::<RigChoice>().is_err(), "{bad}");
    }
}

/// The binary: `rig-emulator` on port 0, then `run --rig udp://...`.
#[test]
fn cli_emulator_and_run() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("t.sqlite");
    let mut emu = crate::common::bin()
        .current_dir(project())
        .args([
            "rig-emulator",
            "--listen",
            "127.0.0.1:0",
            "--specimen",
            SPECIMEN,
            "--seed",
            "4",
            "--die-after-s",
            "1.5",
        ])
        .stderr(Stdio::piped())
        .stdout(Stdio::null())
        .spawn()
        .unwrap();
    let mut line = String::new();
    let mut stderr = BufReader::new(emu.stderr.take().unwrap());
    stderr.read_line(&mut line).unwrap();
    let addr = line
        .split("--rig ")
        .nth(1)
        .and_then(|s| s.split(')').next())
        .unwrap_or_else(|| {
            let _ = emu.kill();
            panic!("no address in `{line}`")
        })
        .to_string();
    let out = crate::common::bin()
        .current_dir(project())
        .args([
            "run",
            "elastic",
            "--specimen",
            SPECIMEN,
            "--controller",
            "pi",
        ])
        .args([
            "--seed",
            "4",
            "--rig",
            &addr,
            "--set",
            "duration_s=0.5",
            "--json",
        ])
        .arg("--db")
        .arg(&db)
        .output()
        .unwrap();
    // Read the emulator's closing lines (it ends 1.5 s after START).
    let mut rest = String::new();
    stderr.read_to_string(&mut rest).unwrap();
    let status = emu.wait().unwrap();
    assert!(rest.contains("died as asked"), "{rest}");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["status"], "completed");
    assert_eq!(v["ticks"], 25);
    assert_eq!(v["rig"], addr.as_str());
    assert_eq!(v["results"]["link_missed_samples"], 0.0);
    assert!(
        status.success(),
        "the emulator exits 0 when it dies as asked"
    );
}

// ---- (5) protocol unit tests ----

fn sample() -> SamplePacket {
    SamplePacket {
        seq: 0xDEAD_BEEF,
        interval_us: 1000,
        timestamp_us: 0x0123_4567_89AB_CDEF,
        load_counts: -2048,
        stroke_counts: 2047,
        strain_counts: -1,
        status: status::HYDRAULICS_ON | status::STREAMING,
        missed_commands: 42,
    }
}

fn command() -> CommandPacket {
    CommandPacket {
        seq: 7,
        dac_counts: -1234,
        mode: WireMode::Load,
        flags: flags::STOP,
    }
}

#[test]
fn protocol_round_trip() {
    let mut b = [0u8; SAMPLE_LEN];
    sample().encode(&mut b);
    assert_eq!(&b[0..4], b"SVTL");
    assert_eq!(b[4], protocol::VERSION);
    assert_eq!(u16::from_le_bytes([b[6], b[7]]) as usize, SAMPLE_LEN);
    assert_eq!(protocol::decode(&b), Ok(Packet::Sample(sample())));
    let mut c = [0u8; COMMAND_LEN];
    command().encode(&mut c);
    assert_eq!(protocol::decode(&c), Ok(Packet::Command(command())));
    // Little-endian on the wire: the sequence number at offset 8.
    assert_eq!(&c[8..12], &[7, 0, 0, 0]);
    for v in [-10.0, -3.3, 0.0, 0.0049, 4.9, 9.99, 12.0, f64::NAN] {
        let q = servotest::frame::Scales::thesis().load.quantise(v);
        let back = protocol::counts_to_volts(protocol::volts_to_counts(v));
        assert!(v.is_nan() || q.to_bits() == back.to_bits(), "{v}");
    }
}

#[test]
fn protocol_rejects_bad_headers() {
    let mut b = [0u8; SAMPLE_LEN];
    sample().encode(&mut b);
    let mut m = b;
    m[1] ^= 1;
    assert_eq!(protocol::decode(&m), Err(DecodeError::Magic));
    let mut m = b;
    m[4] = 2;
    assert_eq!(protocol::decode(&m), Err(DecodeError::Version(2)));
    let mut m = b;
    m[5] = 9;
    assert_eq!(protocol::decode(&m), Err(DecodeError::Kind(9)));
    // Declared length wrong, datagram truncated, datagram extended.
    let mut m = b;
    m[6] = (SAMPLE_LEN - 1) as u8;
    assert!(matches!(
        protocol::decode(&m),
        Err(DecodeError::Length { .. })
    ));
    assert!(matches!(
        protocol::decode(&b[..SAMPLE_LEN - 1]),
        Err(DecodeError::Length { .. })
    ));
    let mut long = [0u8; SAMPLE_LEN + 1];
    long[..SAMPLE_LEN].copy_from_slice(&b);
    assert!(matches!(
        protocol::decode(&long),
        Err(DecodeError::Length { .. })
    ));
    // A sample's bytes labelled as a command: wrong length for the kind.
    let mut m = b;
    m[5] = protocol::KIND_COMMAND;
    m[6] = SAMPLE_LEN as u8;
    assert!(matches!(
        protocol::decode(&m),
        Err(DecodeError::Length { .. })
    ));
    assert_eq!(protocol::decode(&b[..3]), Err(DecodeError::Short(3)));
    assert_eq!(protocol::decode(&[]), Err(DecodeError::Short(0)));
    let mut c = [0u8; COMMAND_LEN];
    command().encode(&mut c);
    c[14] = 17;
    assert_eq!(protocol::decode(&c), Err(DecodeError::Mode(17)));
}

#[test]
fn protocol_never_panics_on_arbitrary_bytes() {
    let mut rng = ChaCha8Rng::seed_from_u64(6);
    let mut valid = [0u8; SAMPLE_LEN];
    sample().encode(&mut valid);
    for i in 0..50_000 {
        let len = rng.gen_range(0..80);
        let mut buf = vec![0u8; len];
        if i % 2 == 0 {
            rng.fill(&mut buf[..]);
        } else {
            // Valid packets with a few bytes flipped.
            for (j, b) in buf.iter_mut().enumerate() {
                *b = valid.get(j).copied().unwrap_or(0);
            }
            for _ in 0..rng.gen_range(0..3) {
                if len > 0 {
                    let j = rng.gen_range(0..len);
                    buf[j] ^= rng.r#gen::<u8>();
                }
            }
        }
        let _ = protocol::decode(&buf);
    }
}

/// How the fake front end of [`every_shutdown_sends_zero_before_stop`]
/// breaks at sample 50.
#[derive(Debug, Clone, Copy)]
enum Fault {
    ImpossibleLoad,
    Watchdog,
    Interlock,
    HydraulicsOff,
    Timestamp,
    /// From sample 40 on, every even sample arrives after the odd one
    /// behind it (sample k+1 before k).
    Reorder,
    /// Sample 50 is preceded by a stray sample numbered 1050 (timestamp to
    /// match), and the stream goes on at 50.
    BogusJump,
    /// Samples 50 to 59 vanish: the stream goes on at 60, 61, ...
    RealJump,
    None,
}

/// [`logging_front_end_in`] speaking protocol version 1.
fn logging_front_end(
    fault: Fault,
) -> (SocketAddr, std::thread::JoinHandle<Vec<v2::CommandPacket>>) {
    logging_front_end_in(Wire::V1, fault)
}

/// A scripted front end on loopback that logs every packet the host sends:
/// it answers HELLO (in version 2 with the thesis frame's description),
/// streams one sample per command (timestamps exact, so no wall-clock
/// pacing is needed), breaks at sample 50 as `fault` says, and returns the
/// log when STOP arrives. It speaks `wire` only.
fn logging_front_end_in(
    wire: Wire,
    fault: Fault,
) -> (SocketAddr, std::thread::JoinHandle<Vec<v2::CommandPacket>>) {
    let sock = UdpSocket::bind("127.0.0.1:0").unwrap();
    sock.set_read_timeout(Some(Duration::from_secs(10)))
        .unwrap();
    let addr = sock.local_addr().unwrap();
    let h = std::thread::spawn(move || {
        let mut log = Vec::new();
        let mut buf = [0u8; 128];
        let mut out = [0u8; v2::PACKET_BUF_LEN];
        let mut send = |sock: &UdpSocket, to: SocketAddr, s: v2::SamplePacket| {
            let n = wire.encode_sample(&s, &mut out);
            sock.send_to(&out[..n], to).unwrap();
        };
        let sample = |seq: u32, streaming: bool| v2::SamplePacket {
            seq,
            interval_us: 20_000,
            timestamp_us: seq as u64 * 20_000,
            status: status::HYDRAULICS_ON | if streaming { status::STREAMING } else { 0 },
            ..v2::SamplePacket::default()
        };
        while let Ok((n, from)) = sock.recv_from(&mut buf) {
            let Ok(v2::Packet::Command(c)) = wire.decode(&buf[..n]) else {
                continue;
            };
            log.push(c);
            if c.has(flags::HELLO) && wire == Wire::V2 {
                let d = Description::of_frame(
                    &servotest::frame::thesis(),
                    20_000,
                    status::HYDRAULICS_ON,
                );
                let mut b = [0u8; DESCRIPTION_LEN];
                d.encode(&mut b);
                sock.send_to(&b, from).unwrap();
            } else if c.has(flags::HELLO) {
                send(&sock, from, sample(0, false));
            } else if c.has(flags::STOP) {
                break;
            } else {
                let seq = if c.has(flags::START) { 0 } else { c.seq + 1 };
                let mut s = sample(seq, true);
                match fault {
                    Fault::Reorder if seq >= 40 && seq % 2 == 0 => {
                        send(&sock, from, sample(seq + 1, true));
                    }
                    Fault::BogusJump if seq == 50 => send(&sock, from, sample(1050, true)),
                    Fault::RealJump if seq == 50 => {
                        send(&sock, from, sample(60, true));
                        s = sample(61, true);
                    }
                    _ if seq == 50 => match fault {
                        Fault::ImpossibleLoad => s.load_counts = i16::MAX as i32,
                        Fault::Watchdog => s.status |= status::WATCHDOG_TRIPPED,
                        Fault::Interlock => s.status |= status::INTERLOCK,
                        Fault::HydraulicsOff => s.status &= !status::HYDRAULICS_ON,
                        Fault::Timestamp => s.timestamp_us += 10 * 20_000,
                        _ => {}
                    },
                    _ => {}
                }
                send(&sock, from, s);
            }
        }
        log
    });
    (addr, h)
}

/// A 2 s P+I elastic run against [`logging_front_end`] breaking as `fault`
/// says: the run (every tick it counts is in the record) and the log of
/// what the host sent.
fn run_against(fault: Fault) -> (TestRun, Vec<v2::CommandPacket>) {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("t.sqlite");
    let (addr, front_end) = logging_front_end(fault);
    let mut req = request(&db, RigChoice::Udp(addr.to_string()), 1, 2.0);
    req.controller = ControllerKind::Pi;
    let r = run(&req);
    let log = front_end.join().unwrap();
    assert_eq!(samples(&db, r.stored.id).len() as u64, r.stored.ticks);
    (r, log)
}

/// (issue 22 items 5 and 6) In every shutdown path the host sends a zero
/// command and then STOP, and the record's `link_last_command_counts` is
/// what was really sent; an impossible converter value is a front-end
/// fault, not a load.
#[test]
fn every_shutdown_sends_zero_before_stop() {
    for (fault, says) in [
        (
            Fault::ImpossibleLoad,
            "front-end fault: load converter value 32767 counts",
        ),
        (Fault::Watchdog, "watchdog"),
        (Fault::Interlock, "interlock"),
        (Fault::HydraulicsOff, "hydraulics off"),
        (Fault::Timestamp, "timestamps advanced"),
        (Fault::Reorder, "sustained loss"),
        (Fault::RealJump, "5 consecutive samples missing"),
        (Fault::BogusJump, ""),
        (Fault::None, ""),
    ] {
        let (r, log) = run_against(fault);
        let s = &r.stored;
        if matches!(fault, Fault::None | Fault::BogusJump) {
            assert_eq!(s.status, Status::Completed, "{}", s.reason);
        } else {
            assert_eq!(s.status, Status::Aborted, "{fault:?}: {}", s.reason);
            assert!(s.reason.contains(says), "{fault:?}: {}", s.reason);
        }
        let n = log.len();
        assert!(n >= 3, "{fault:?}: {log:?}");
        assert!(
            log[n - 1].has(flags::STOP),
            "{fault:?}: last {:?}",
            log[n - 1]
        );
        let zero = log[n - 2];
        assert!(
            zero.flags == 0 && zero.dac_counts == 0,
            "{fault:?}: before STOP {zero:?}"
        );
        // The loop had been commanding the valve (the square loads the bar).
        assert!(
            log.iter().any(|c| c.flags == 0 && c.dac_counts.abs() > 10),
            "{fault:?}"
        );
        assert_eq!(result(&r, "link_last_command_counts"), 0.0, "{fault:?}");
    }
}

/// (issue 22 item 7) A sample that arrives behind a newer one is counted as
/// lost (its tick was filled in), and steady reordering ends the test as
/// sustained loss; one stray jump of 1000 is judged by the next sample and
/// dropped, losing nothing; a real jump (samples 50-59 gone) still ends it.
#[test]
fn reordered_samples_are_loss_and_a_stray_jump_is_judged_by_the_next_sample() {
    let go = |fault: Fault| run_against(fault).0;
    let r = go(Fault::Reorder);
    assert_eq!(r.stored.status, Status::Aborted, "{}", r.stored.reason);
    let missed = result(&r, "link_missed_samples");
    // Every even sample from 40 on was filled in and then arrived late: one
    // in two, so the budget of 12 in 128 is spent at the 13th.
    assert_eq!(missed, (servotest::rig::LOSS_BUDGET + 1) as f64);
    assert_eq!(result(&r, "link_reordered_samples"), missed - 1.0);
    assert_eq!(result(&r, "link_duplicate_packets"), 0.0);
    // 40 whole ticks, 12 pairs (filled, delivered); the 13th fill ends the
    // test at its tick, which is not recorded.
    assert_eq!(r.stored.ticks, 40 + 2 * (missed as u64 - 1));

    let r = go(Fault::BogusJump);
    assert_eq!(r.stored.status, Status::Completed, "{}", r.stored.reason);
    assert_eq!(result(&r, "link_rejected_jumps"), 1.0);
    assert_eq!(result(&r, "link_missed_samples"), 0.0);
    assert_eq!(r.stored.ticks, 100, "2 s at 20 ms: every sample delivered");

    let r = go(Fault::RealJump);
    assert_eq!(r.stored.status, Status::Aborted);
    assert_eq!(result(&r, "link_rejected_jumps"), 0.0);
    assert_eq!(result(&r, "link_missed_samples"), 5.0);
}
