//! The front-end emulator behind `servotest rig-emulator`: a frame's model
//! ([`EmulatorConfig::frame`]: `esh`, `actuator` or `nominal`) run in real
//! time behind the link protocol, with the frame's channels and converters,
//! a front end's command watchdog and injectable link faults. It owns the
//! front end's half of the protocol: the sample clock, the sessions, the
//! watchdog, the description of its channels (version 2) and the fault
//! injection.
//!
//! [`Emulator::run`] blocks (the CLI); [`Emulator::spawn`] runs it on a
//! thread and returns a handle that stops it (the tests). A receiver thread
//! blocks on the socket; the clock waits on a condition variable with a
//! deadline, moved by the emulator's own lateness, so that late commands
//! measure the host and the link. The model sees the in-process rig's calls
//! with the same quantisation, so a clean link run equals the in-process run
//! with the same seed bit for bit. The clock and the watchdog:
//! docs/rig-protocol.md, "Session", "Fail-safe and faults" and "Emulator".

use std::collections::VecDeque;
use std::io;
use std::net::{SocketAddr, UdpSocket};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Condvar, Mutex, MutexGuard};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::protocol::describe::{DESCRIPTION_LEN, Description};
use super::protocol::v2::{
    CommandPacket, PACKET_BUF_LEN, Packet, SamplePacket, Wire, counts, volts,
};
use super::protocol::{DecodeError, RECV_BUF_LEN, flags, status};
use super::{AnyRig, Reading, Rig};
use crate::frame::Scales;

mod config;

pub use config::EmulatorConfig;

/// Intervals in a row without a valid command after which the watchdog
/// trips (valve to zero, watchdog bit set).
pub const WATCHDOG_INTERVALS: u32 = 3;
/// Most packets the receiver queues for the clock; more are dropped and counted.
const INBOX_CAPACITY: usize = 4096;
/// The clock wakes at least this often (to see `stop`).
const IDLE_WAKE: Duration = Duration::from_millis(50);

/// What the emulator has seen and done (all sessions).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize)]
pub struct EmulatorStats {
    /// Sessions opened by `START`.
    pub sessions: u64,
    /// Sample packets sent.
    pub samples_sent: u64,
    /// Sample packets dropped on purpose (`drop_rate`).
    pub samples_dropped: u64,
    /// Commands that arrived within their interval.
    pub commands_on_time: u64,
    /// Intervals that ended without their command (late or lost).
    pub missed_commands: u64,
    /// Commands that arrived after their interval had ended.
    pub late_commands: u64,
    /// Second and later copies of an interval's command.
    pub duplicate_commands: u64,
    /// Commands outside a session or for a sample never sent.
    pub stray_commands: u64,
    /// Datagrams that did not decode as a command.
    pub malformed_packets: u64,
    /// Datagrams from an address other than the session's host.
    pub foreign_packets: u64,
    /// Malformed datagrams sent on purpose (`malformed_every`).
    pub malformed_sent: u64,
    /// Datagrams the receiver could not queue.
    pub inbox_overflow: u64,
    /// Watchdog trips.
    pub watchdog_trips: u64,
    /// Samples sent more than one interval after their due time (the
    /// emulator itself fell behind).
    pub overruns: u64,
    /// Largest delay of a sample's send after its due time, µs (the
    /// emulator's own clock jitter).
    pub send_jitter_max_us: u64,
    /// Sum of those delays, µs (divide by `samples_sent` for the mean).
    pub send_jitter_sum_us: u64,
    /// DAC counts of the last command received from a host (`STOP` counts as 0).
    pub last_command_counts: i32,
    /// DAC counts on the valve now.
    pub valve_counts: i32,
    /// The host of the open session, if any.
    pub peer: Option<SocketAddr>,
    /// True once `die_after_s` has ended the emulator.
    pub died: bool,
}

/// Why the emulator could not run.
#[derive(Debug, thiserror::Error)]
pub enum EmulatorError {
    /// Bad settings.
    #[error("rig-emulator: {0}")]
    Config(String),
    /// A socket call failed.
    #[error("rig-emulator: {0}")]
    Io(#[from] io::Error),
}

struct Event {
    from: SocketAddr,
    at: Instant,
    pkt: Result<Packet, DecodeError>,
}

#[derive(Default)]
struct Inbox {
    events: VecDeque<Event>,
    overflow: u64,
}

type Shared = (Mutex<Inbox>, Condvar);

fn lock(m: &Mutex<Inbox>) -> MutexGuard<'_, Inbox> {
    m.lock().unwrap_or_else(|p| p.into_inner())
}

/// One datagram waiting for its send time.
struct Outgoing {
    due: Instant,
    /// When the sample was due without the configured delay (for overruns).
    nominal: Instant,
    /// A sample (not an injected malformed datagram).
    sample: bool,
    /// The sample's sequence number.
    seq: u32,
    len: usize,
    buf: [u8; OUT_LEN],
}

/// An outgoing datagram's buffer: a sample of either version, with room
/// for the injected too-long one.
const OUT_LEN: usize = PACKET_BUF_LEN + 4;

/// An open session: one host, one clock, one model.
struct Session {
    peer: SocketAddr,
    t0: Instant,
    /// The sample awaiting its command.
    k: u32,
    deadline: Instant,
    model: AnyRig,
    got: Option<i32>,
    /// The last sample whose command came on time.
    answered: Option<u32>,
    hold: i32,
    consecutive_missed: u32,
    missed: u32,
    watchdog: bool,
    interlock: bool,
    last_heard: Instant,
    rng: ChaCha8Rng,
    pending: VecDeque<Outgoing>,
}

/// The front-end emulator, bound to its socket.
pub struct Emulator {
    socket: UdpSocket,
    config: EmulatorConfig,
    stats: Arc<Mutex<EmulatorStats>>,
}

impl Emulator {
    /// Validates `config` and binds `listen` (`HOST:PORT`; port 0 picks a free one).
    pub fn bind(listen: &str, config: EmulatorConfig) -> Result<Emulator, EmulatorError> {
        config.validate().map_err(EmulatorError::Config)?;
        let socket = UdpSocket::bind(listen)?;
        Ok(Emulator {
            socket,
            config,
            stats: Arc::new(Mutex::new(EmulatorStats::default())),
        })
    }

    /// The address the emulator listens on.
    pub fn local_addr(&self) -> io::Result<SocketAddr> {
        self.socket.local_addr()
    }

    /// Runs until `stop` is set or `die_after_s` has passed; returns the stats.
    pub fn run(self, stop: &AtomicBool) -> Result<EmulatorStats, EmulatorError> {
        let rx_socket = self.socket.try_clone()?;
        rx_socket.set_read_timeout(Some(Duration::from_millis(20)))?;
        let shared: Shared = (Mutex::new(Inbox::default()), Condvar::new());
        let quit = AtomicBool::new(false);
        std::thread::scope(|sc| {
            sc.spawn(|| receive(&rx_socket, self.config.wire, &shared, &quit));
            let r = Clock {
                socket: &self.socket,
                cfg: &self.config,
                scales: self.config.frame.scales(),
                shared: &self.stats,
                st: EmulatorStats::default(),
                early: Duration::ZERO,
                late_ns: 0.0,
            }
            .run(&shared, stop);
            quit.store(true, Ordering::Relaxed);
            r
        })
    }

    /// Runs the emulator on a thread of its own.
    pub fn spawn(self) -> Result<EmulatorHandle, EmulatorError> {
        let addr = self.local_addr()?;
        let stop = Arc::new(AtomicBool::new(false));
        let stats = self.stats.clone();
        let st = stop.clone();
        let thread = std::thread::Builder::new()
            .name("rig-emulator".into())
            .spawn(move || self.run(&st))?;
        Ok(EmulatorHandle {
            addr,
            stop,
            stats,
            thread: Some(thread),
        })
    }
}

/// A running emulator (see [`Emulator::spawn`]); dropping it stops it.
pub struct EmulatorHandle {
    addr: SocketAddr,
    stop: Arc<AtomicBool>,
    stats: Arc<Mutex<EmulatorStats>>,
    thread: Option<JoinHandle<Result<EmulatorStats, EmulatorError>>>,
}

impl EmulatorHandle {
    /// The address the emulator listens on.
    pub fn local_addr(&self) -> SocketAddr {
        self.addr
    }

    /// `udp://ADDR`, the `--rig` value that reaches this emulator.
    pub fn rig_url(&self) -> String {
        format!("udp://{}", self.addr)
    }

    /// The stats so far.
    pub fn stats(&self) -> EmulatorStats {
        *self.stats.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// True once the emulator has ended (died, or failed).
    pub fn is_finished(&self) -> bool {
        self.thread.as_ref().is_none_or(|t| t.is_finished())
    }

    /// Stops the emulator and returns its final stats.
    pub fn stop(mut self) -> Result<EmulatorStats, EmulatorError> {
        self.stop.store(true, Ordering::Relaxed);
        match self.thread.take().map(|t| t.join()) {
            Some(Ok(r)) => r,
            Some(Err(_)) => Err(EmulatorError::Config("the emulator thread panicked".into())),
            None => Ok(self.stats()),
        }
    }
}

impl Drop for EmulatorHandle {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

/// The receiver thread: blocks on the socket, queues what arrives.
fn receive(socket: &UdpSocket, wire: Wire, shared: &Shared, quit: &AtomicBool) {
    let mut buf = [0u8; RECV_BUF_LEN];
    while !quit.load(Ordering::Relaxed) {
        match socket.recv_from(&mut buf) {
            Ok((n, from)) => {
                let ev = Event {
                    from,
                    at: Instant::now(),
                    pkt: wire.decode(&buf[..n.min(RECV_BUF_LEN)]),
                };
                let mut g = lock(&shared.0);
                if g.events.len() >= INBOX_CAPACITY {
                    g.overflow += 1;
                } else {
                    g.events.push_back(ev);
                }
                drop(g);
                shared.1.notify_one();
            }
            Err(e)
                if matches!(
                    e.kind(),
                    io::ErrorKind::WouldBlock
                        | io::ErrorKind::TimedOut
                        | io::ErrorKind::Interrupted
                        | io::ErrorKind::ConnectionRefused
                        | io::ErrorKind::ConnectionReset
                ) => {}
            Err(_) => std::thread::sleep(Duration::from_millis(5)),
        }
    }
}

struct Clock<'a> {
    socket: &'a UdpSocket,
    cfg: &'a EmulatorConfig,
    /// The frame's channels: volts to counts and back.
    scales: Scales,
    shared: &'a Mutex<EmulatorStats>,
    st: EmulatorStats,
    /// How long before a target time the clock stops sleeping and yields.
    early: Duration,
    /// Running mean of the lateness of timed waits, ns.
    late_ns: f64,
}

fn at(t0: Instant, k: u64, d: f64) -> Instant {
    t0 + Duration::from_secs_f64(k as f64 * d)
}

impl Clock<'_> {
    /// Updates the wake-up lateness estimate; `early` is its mean plus
    /// 20 µs, at most a quarter of an interval and 300 µs.
    fn learn(&mut self, late: Duration) {
        self.late_ns = 0.95 * self.late_ns + 0.05 * late.as_nanos() as f64;
        let cap = (self.cfg.interval_s / 4.0).min(300e-6);
        self.early = Duration::from_secs_f64((self.late_ns * 1e-9 + 20e-6).min(cap));
    }

    fn publish(&self) {
        *self.shared.lock().unwrap_or_else(|p| p.into_inner()) = self.st;
    }

    fn run(mut self, shared: &Shared, stop: &AtomicBool) -> Result<EmulatorStats, EmulatorError> {
        let mut sess: Option<Session> = None;
        let mut die_at: Option<Instant> = None;
        let mut events: Vec<Event> = Vec::with_capacity(64);
        loop {
            if stop.load(Ordering::Relaxed) {
                break;
            }
            let now = Instant::now();
            if die_at.is_some_and(|d| now >= d) {
                self.st.died = true;
                self.st.peer = None;
                break;
            }
            let mut wake = now + IDLE_WAKE;
            if let Some(s) = &sess {
                wake = wake.min(s.deadline);
                if let Some(p) = s.pending.front() {
                    wake = wake.min(p.due);
                }
            }
            if let Some(d) = die_at {
                wake = wake.min(d);
            }
            {
                // Timed waits wake late (timer slack, scheduling): sleep
                // until `early` before the target, yield for the rest.
                let mut g = lock(&shared.0);
                loop {
                    let now = Instant::now();
                    if !g.events.is_empty() || now >= wake {
                        break;
                    }
                    let left = wake - now;
                    if left > self.early {
                        let want = now + (left - self.early);
                        g = match shared.1.wait_timeout(g, left - self.early) {
                            Ok((g, _)) => g,
                            Err(p) => p.into_inner().0,
                        };
                        let woke = Instant::now();
                        if woke >= want {
                            self.learn(woke - want);
                        }
                    } else {
                        drop(g);
                        std::thread::yield_now();
                        g = lock(&shared.0);
                    }
                }
                events.extend(g.events.drain(..));
                self.st.inbox_overflow = g.overflow;
            }
            for ev in events.drain(..) {
                self.handle(ev, &mut sess, &mut die_at);
            }
            if let Some(s) = &mut sess {
                self.flush(s);
                if s.got.is_some() || Instant::now() >= s.deadline {
                    self.step(s);
                    self.flush(s);
                }
                if s.last_heard.elapsed().as_secs_f64() > self.cfg.session_timeout_s {
                    self.end(&mut sess);
                }
            }
            self.publish();
        }
        self.publish();
        Ok(self.st)
    }

    fn end(&mut self, sess: &mut Option<Session>) {
        *sess = None;
        self.st.valve_counts = 0;
        self.st.peer = None;
    }

    /// Sends the datagrams that are due.
    fn flush(&mut self, s: &mut Session) {
        let now = Instant::now();
        while s.pending.front().is_some_and(|p| p.due <= now) {
            let Some(p) = s.pending.pop_front() else {
                break;
            };
            let _ = self.socket.send_to(&p.buf[..p.len], s.peer);
            if p.sample {
                self.st.samples_sent += 1;
                let jitter = now.saturating_duration_since(p.due);
                let j = jitter.as_micros() as u64;
                self.st.send_jitter_max_us = self.st.send_jitter_max_us.max(j);
                self.st.send_jitter_sum_us += j;
                // The host gets a full interval from the actual send: the
                // emulator's own lateness (not the configured delay) moves
                // the deadline of the sample still awaiting its command.
                if p.seq == s.k && s.got.is_none() {
                    s.deadline = at(s.t0, s.k as u64 + 1, self.cfg.interval_s) + jitter;
                }
                let late = Duration::from_secs_f64(self.cfg.interval_s + self.cfg.delay_s);
                if now > p.nominal + late {
                    self.st.overruns += 1;
                }
            }
        }
    }

    fn status_sample(&self, s: Option<&Session>) -> SamplePacket {
        let mut st = status::HYDRAULICS_ON;
        if let Some(s) = s {
            st |= status::STREAMING;
            if s.watchdog {
                st |= status::WATCHDOG_TRIPPED;
            }
            if s.interlock {
                st |= status::INTERLOCK;
            }
        }
        SamplePacket {
            seq: 0,
            interval_us: (self.cfg.interval_s * 1e6).round() as u32,
            status: st,
            ..SamplePacket::default()
        }
    }

    /// Answers `HELLO`: in version 2 with the description of the frame's
    /// channels (and the status), in version 1 with a status sample.
    fn answer_hello(&self, sess: Option<&Session>, to: SocketAddr) {
        let st = self.status_sample(sess);
        let _ = match self.cfg.wire {
            Wire::V2 => {
                let mut buf = [0u8; DESCRIPTION_LEN];
                Description::of_frame(&self.cfg.frame, st.interval_us, st.status).encode(&mut buf);
                self.socket.send_to(&buf, to)
            }
            Wire::V1 => {
                let mut buf = [0u8; PACKET_BUF_LEN];
                let n = Wire::V1.encode_sample(&st, &mut buf);
                self.socket.send_to(&buf[..n], to)
            }
        };
    }

    fn handle(&mut self, ev: Event, sess: &mut Option<Session>, die_at: &mut Option<Instant>) {
        let peer = sess.as_ref().map(|s| s.peer);
        let cmd = match ev.pkt {
            Ok(Packet::Command(c)) => c,
            _ if peer.is_some_and(|p| p != ev.from) => {
                self.st.foreign_packets += 1;
                return;
            }
            _ => {
                self.st.malformed_packets += 1;
                return;
            }
        };
        if cmd.has(flags::HELLO) {
            self.answer_hello(sess.as_ref(), ev.from);
            return;
        }
        if cmd.has(flags::START) {
            let busy = sess
                .as_ref()
                .is_some_and(|s| s.peer != ev.from && s.last_heard.elapsed().as_secs_f64() < 0.5);
            if busy {
                self.st.foreign_packets += 1;
            } else {
                self.start(ev.from, ev.at, sess, die_at);
            }
            return;
        }
        let Some(s) = sess.as_mut() else {
            self.st.stray_commands += 1;
            return;
        };
        if s.peer != ev.from {
            self.st.foreign_packets += 1;
            return;
        }
        s.last_heard = ev.at;
        if cmd.has(flags::STOP) {
            self.st.last_command_counts = 0;
            self.end(sess);
            return;
        }
        let behind = s.k.wrapping_sub(cmd.seq) as i32;
        if behind == 0 && ev.at <= s.deadline {
            if s.got.is_none() {
                let v = &self.scales.valve;
                s.got = Some(cmd.dac_counts.clamp(v.min_count as i32, v.max_count as i32));
                s.answered = Some(cmd.seq);
                self.st.commands_on_time += 1;
            } else {
                self.st.duplicate_commands += 1;
            }
            self.st.last_command_counts = cmd.dac_counts;
        } else if s.answered == Some(cmd.seq) {
            self.st.duplicate_commands += 1;
        } else if behind >= 0 {
            // For this sample after its interval ended, or for an older one.
            self.st.late_commands += 1;
            self.st.last_command_counts = cmd.dac_counts;
        } else {
            self.st.stray_commands += 1;
        }
    }

    fn start(
        &mut self,
        peer: SocketAddr,
        heard: Instant,
        sess: &mut Option<Session>,
        die_at: &mut Option<Instant>,
    ) {
        let cfg = self.cfg;
        let Ok(model) = cfg.model() else {
            // Checked in `bind`: cannot fail here.
            return;
        };
        let t0 = Instant::now();
        let cap = (cfg.delay_s / cfg.interval_s).ceil().min(100_000.0) as usize * 2 + 4;
        let mut s = Session {
            peer,
            t0,
            k: 0,
            deadline: at(t0, 1, cfg.interval_s),
            model,
            got: None,
            answered: None,
            hold: 0,
            consecutive_missed: 0,
            missed: 0,
            watchdog: false,
            interlock: false,
            last_heard: heard,
            rng: ChaCha8Rng::seed_from_u64(cfg.seed ^ 0x5EED_D20B_0000_0001),
            pending: VecDeque::with_capacity(cap),
        };
        if die_at.is_none() {
            *die_at = cfg
                .die_after_s
                .and_then(|d| t0.checked_add(Duration::try_from_secs_f64(d).ok()?));
        }
        self.st.sessions += 1;
        self.st.peer = Some(peer);
        self.st.valve_counts = 0;
        let r = s.model.read();
        self.emit(&mut s, r.ok());
        self.flush(&mut s);
        *sess = Some(s);
    }

    /// Ends interval k: steps the model with its command (or the hold, or
    /// zero), reads sample k+1 and queues it.
    fn step(&mut self, s: &mut Session) {
        let u = match s.got.take() {
            Some(c) => {
                s.consecutive_missed = 0;
                c
            }
            None => {
                s.missed = s.missed.saturating_add(1);
                self.st.missed_commands += 1;
                s.consecutive_missed += 1;
                s.hold
            }
        };
        if s.consecutive_missed >= WATCHDOG_INTERVALS && !s.watchdog {
            s.watchdog = true;
            self.st.watchdog_trips += 1;
        }
        let u = if s.watchdog || s.interlock { 0 } else { u };
        s.hold = u;
        self.st.valve_counts = u;
        if s.model.apply(volts(&self.scales.valve, u)).is_err() {
            s.interlock = true;
        }
        s.k = s.k.wrapping_add(1);
        s.deadline = at(s.t0, s.k as u64 + 1, self.cfg.interval_s);
        let r = if s.interlock {
            None
        } else {
            s.model.read().ok()
        };
        self.emit(s, r);
    }

    /// Queues sample `s.k` with reading `r` (`None`: the model failed, interlock).
    fn emit(&mut self, s: &mut Session, r: Option<Reading>) {
        if r.is_none() {
            s.interlock = true;
        }
        let r = r.unwrap_or_default();
        let d = self.cfg.interval_s;
        let mut p = self.status_sample(Some(s));
        p.seq = s.k;
        p.timestamp_us = (s.k as f64 * d * 1e6).round() as u64;
        let sc = &self.scales;
        p.load_counts = counts(&sc.load, r.load_v);
        p.stroke_counts = counts(&sc.stroke, r.stroke_v);
        p.strain_counts = counts(&sc.strain, r.strain_v);
        p.missed_commands = s.missed;
        let nominal = at(s.t0, s.k as u64, d);
        let due = nominal + Duration::from_secs_f64(self.cfg.delay_s);
        let drop = s.rng.r#gen::<f64>() < self.cfg.drop_rate;
        let wire = self.cfg.wire;
        let sample = || {
            let mut out = Outgoing {
                due,
                nominal,
                sample: true,
                seq: s.k,
                len: 0,
                buf: [0; OUT_LEN],
            };
            let mut b = [0u8; PACKET_BUF_LEN];
            out.len = wire.encode_sample(&p, &mut b);
            out.buf[..PACKET_BUF_LEN].copy_from_slice(&b);
            out
        };
        if drop {
            self.st.samples_dropped += 1;
        } else {
            s.pending.push_back(sample());
        }
        let every = self.cfg.malformed_every;
        if every > 0 && (s.k as u64 + 1).is_multiple_of(every as u64) {
            let mut out = sample();
            out.sample = false;
            let n = out.len;
            match (s.k as u64 / every as u64) % 5 {
                0 => out.buf[0] ^= 0xFF,                          // wrong magic
                1 => out.buf[4] = wire.version().wrapping_add(1), // wrong version
                2 => {
                    out.len = n + 4; // longer than its header says
                }
                3 => {
                    out.len = 5; // shorter than a header
                }
                _ => {
                    // A command packet: the wrong direction.
                    let mut c = [0u8; PACKET_BUF_LEN];
                    out.len = wire.encode_command(&CommandPacket::session(s.k, 0), &mut c);
                    out.buf[..PACKET_BUF_LEN].copy_from_slice(&c);
                }
            }
            self.st.malformed_sent += 1;
            s.pending.push_back(out);
        }
    }
}
