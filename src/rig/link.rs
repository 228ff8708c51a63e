//! The host side of the front-end link: [`UdpRig`], the rig behind
//! `--rig udp://HOST:PORT`. It speaks the protocol of [`super::protocol`] to a
//! front end that owns the clock and the converters, and owns the host's half
//! of the fault handling and the link statistics of the test record.
//! [`Rig::read`] blocks until the next sample (tick k is sample k); a missing
//! sample is a tick of its own; a stray sequence jump is dropped; sustained
//! loss ([`LOSS_BUDGET`]) and a lost link ([`LOST_LINK_INTERVALS`], or the
//! watchdog bit) end the test, and [`Rig::make_safe`] then sends zero and
//! `STOP`. Nothing is allocated per tick. The rules: docs/rig-protocol.md,
//! "Fail-safe and faults".
//!
//! The session speaks protocol version 2 when the front end does, else 1
//! ([`UdpRig::connect`]), and runs only on the frame the front end has:
//! a version-2 front end describes its channels and the host checks them
//! against the frame file; a version-1 front end has the channels version
//! 1 fixes. Counts convert with the frame's [`Scales`], so a reading
//! reaches the loop as the double an in-process rig gives.

mod stats;

use std::io;
use std::net::{SocketAddr, ToSocketAddrs, UdpSocket};
use std::time::{Duration, Instant};

use super::protocol::describe::{Description, Mismatch};
use super::protocol::v2::{
    self, CommandPacket, PACKET_BUF_LEN, Packet, SamplePacket, Wire, counts, in_range, volts,
};
use super::protocol::{self, RECV_BUF_LEN, SeqCheck, SeqVerdict, WireMode, flags, status};
use super::{Reading, Rig, RigError};
use crate::frame::{Frame, Scales};
use crate::record::ResultValue;
use crate::results as res;

pub use stats::{LatencyHistogram, LinkCounters};

/// The link is lost after this many sample intervals without a sample (or
/// this many consecutive samples missing from the sequence). The front end's
/// watchdog zeroes the valve after 3 intervals without a command, and a host
/// without samples sends none; 2 intervals more give the front end's sample
/// with the watchdog bit time to arrive and name the cause. Silence beyond
/// that means the front end or the network is gone.
pub const LOST_LINK_INTERVALS: u32 = 5;
/// The window of [`LOSS_BUDGET`]: the last this many ticks.
pub const LOSS_WINDOW_TICKS: u32 = 128;
/// More than this many filled-in ticks (gaps and reordered samples) in the
/// last [`LOSS_WINDOW_TICKS`] end the test: about 10 % of the samples. The
/// protocol and the thesis give no figure; the choice: a loop that holds
/// its last reading on one tick in ten no longer controls the specimen it
/// measures (at 1 kHz and a 10 Hz sine that is a stale reading every 36°
/// of phase), and a healthy wired link loses none (the emulator tests lose
/// 0 of 10^5), so the budget sits far from both.
pub const LOSS_BUDGET: u32 = 12;
/// How long [`UdpRig::connect`] waits for the answer to `HELLO`, and the first
/// [`Rig::read`] for the first sample after `START`.
pub const CONNECT_TIMEOUT: Duration = Duration::from_secs(1);
/// `HELLO` is repeated at this period until the front end answers.
const HELLO_REPEAT: Duration = Duration::from_millis(100);

/// Why the link could not be opened.
#[derive(Debug, thiserror::Error)]
pub enum LinkError {
    /// The address is not `HOST:PORT` or does not resolve.
    #[error("cannot resolve front-end address `{addr}`: {why}")]
    Address {
        /// The address as given.
        addr: String,
        /// What went wrong.
        why: String,
    },
    /// A socket call failed.
    #[error("front-end link to {addr}: {err}")]
    Io {
        /// The front end's address.
        addr: SocketAddr,
        /// The error.
        err: io::Error,
    },
    /// The front end did not answer `HELLO`.
    #[error(
        "front end at {addr} did not answer within {} s (is `servotest rig-emulator --listen {addr}` or the converter box running?)",
        CONNECT_TIMEOUT.as_secs_f64()
    )]
    NoAnswer {
        /// The front end's address.
        addr: SocketAddr,
    },
    /// The front end speaks another protocol version.
    #[error(
        "front end at {addr} speaks protocol version {theirs}; this host speaks versions {} and {}",
        protocol::VERSION,
        v2::VERSION
    )]
    Version {
        /// The front end's address.
        addr: SocketAddr,
        /// Its version.
        theirs: u8,
    },
    /// The front end already streams to a host.
    #[error("front end at {addr} is busy: it is streaming to another host")]
    Busy {
        /// The front end's address.
        addr: SocketAddr,
    },
    /// The front end samples at another interval than the procedure's.
    #[error(
        "interval_s = {procedure_s} s, but the front end at {addr} samples every {front_end_s} s: set interval_s to {front_end_s} or restart the front end with that interval"
    )]
    IntervalMismatch {
        /// The front end's address.
        addr: SocketAddr,
        /// The procedure's interval, s.
        procedure_s: f64,
        /// The front end's interval, s.
        front_end_s: f64,
    },
    /// The front end's channels are not the frame file's.
    #[error(
        "front end at {addr} does not have the channels of frame `{frame}`: {mismatch}{}",
        if *version == protocol::VERSION {
            " (the front end speaks protocol version 1, which fixes 12-bit ±10 V converters, load 5 kN/V, stroke 5 mm/V, strain 0.25 mm/V: the frame esh-thesis; a front end for another frame must speak version 2)"
        } else {
            ""
        }
    )]
    FrameMismatch {
        /// The front end's address.
        addr: SocketAddr,
        /// The frame's id.
        frame: String,
        /// The protocol version the front end answered in.
        version: u8,
        /// The first field that differs (boxed: the error stays small).
        mismatch: Box<Mismatch>,
    },
}

impl LinkError {
    /// True if the error is in the definitions (the procedure's interval,
    /// the frame's channels), not in the link itself.
    pub fn is_definition(&self) -> bool {
        matches!(
            self,
            LinkError::IntervalMismatch { .. } | LinkError::FrameMismatch { .. }
        )
    }

    /// True if the frame file and the front end disagree on the channels.
    pub fn is_frame_mismatch(&self) -> bool {
        matches!(self, LinkError::FrameMismatch { .. })
    }
}

/// The host side of the front-end link, a [`Rig`] clocked by the front end.
pub struct UdpRig {
    socket: UdpSocket,
    front_end: SocketAddr,
    addr_text: String,
    interval_s: f64,
    interval_us: u32,
    /// The protocol version of the session.
    wire: Wire,
    /// The frame's channels: counts to volts and back.
    scales: Scales,
    /// The front end's channels as it described them (version 2) or as
    /// version 1 fixes them.
    description: Description,
    started: bool,
    stopped: bool,
    seq: SeqCheck,
    /// Samples still to synthesise before `stash` (a gap).
    gap_left: u32,
    /// The sample that ended a gap, with its arrival time.
    stash: Option<(SamplePacket, Instant)>,
    /// A sample that jumped [`LOST_LINK_INTERVALS`] or more ahead, waiting
    /// for the next sample to confirm or reject the jump.
    jump: Option<(SamplePacket, Instant)>,
    /// Bit i: the tick i ticks back was filled in (no sample of its own).
    filled: u128,
    /// The sample `apply` answers, with its arrival time.
    answer: Option<(u32, Instant)>,
    /// Sequence number and timestamp of the last sample delivered.
    last_rx: Option<(u32, u64)>,
    last_reading: Reading,
    last_sample_at: Instant,
    consecutive_missed: u32,
    last_command_counts: i32,
    hello_status: u16,
    hist: LatencyHistogram,
    c: LinkCounters,
    rx: [u8; RECV_BUF_LEN],
    tx: [u8; PACKET_BUF_LEN],
}

fn timed_out(e: &io::Error) -> bool {
    matches!(
        e.kind(),
        io::ErrorKind::WouldBlock | io::ErrorKind::TimedOut | io::ErrorKind::Interrupted
    )
}

impl UdpRig {
    /// Opens the link to the front end at `addr` (`HOST:PORT`) for a run on
    /// `frame` whose channels convert with `scales`: binds an ephemeral
    /// local port, sends `HELLO` and checks the answer: protocol version,
    /// idle front end, its interval against the procedure's `interval_s`,
    /// and its channels against the frame file's. The stream starts with
    /// the first [`Rig::read`].
    pub fn connect(
        addr: &str,
        interval_s: f64,
        frame: &Frame,
        scales: Scales,
    ) -> Result<UdpRig, LinkError> {
        let bad = |why: String| LinkError::Address {
            addr: addr.to_string(),
            why,
        };
        let addrs: Vec<SocketAddr> = addr
            .to_socket_addrs()
            .map_err(|e| bad(e.to_string()))?
            .collect();
        // Prefer IPv4 (`localhost` may list ::1 first while the front end
        // listens on 127.0.0.1).
        let front_end = addrs
            .iter()
            .find(|a| a.is_ipv4())
            .or(addrs.first())
            .copied()
            .ok_or_else(|| bad("no address".into()))?;
        let io_err = |err| LinkError::Io {
            addr: front_end,
            err,
        };
        let local: SocketAddr = if front_end.is_ipv4() {
            ([0, 0, 0, 0], 0).into()
        } else {
            (std::net::Ipv6Addr::UNSPECIFIED, 0).into()
        };
        let socket = UdpSocket::bind(local).map_err(io_err)?;
        socket
            .set_read_timeout(Some(Duration::from_millis(20)))
            .map_err(io_err)?;
        let mut rig = UdpRig {
            socket,
            front_end,
            addr_text: addr.to_string(),
            interval_s,
            interval_us: (interval_s * 1e6).round() as u32,
            wire: Wire::V2,
            scales,
            description: Description::v1(0, 0),
            started: false,
            stopped: false,
            // START opens the stream at sequence 0 (a lost sample 0 is a gap).
            seq: SeqCheck::expecting(0),
            gap_left: 0,
            stash: None,
            jump: None,
            filled: 0,
            answer: None,
            last_rx: None,
            last_reading: Reading::default(),
            last_sample_at: Instant::now(),
            consecutive_missed: 0,
            last_command_counts: 0,
            hello_status: 0,
            hist: LatencyHistogram::new(),
            c: LinkCounters::default(),
            rx: [0; RECV_BUF_LEN],
            tx: [0; PACKET_BUF_LEN],
        };
        let (wire, hello) = rig.hello()?;
        if hello.status & status::STREAMING != 0 {
            return Err(LinkError::Busy { addr: front_end });
        }
        let fe_s = hello.interval_us as f64 * 1e-6;
        if (hello.interval_us as f64 - interval_s * 1e6).abs() > 0.5 {
            return Err(LinkError::IntervalMismatch {
                addr: front_end,
                procedure_s: interval_s,
                front_end_s: fe_s,
            });
        }
        if let Some(mismatch) = hello.mismatch(frame) {
            return Err(LinkError::FrameMismatch {
                addr: front_end,
                frame: frame.id.clone(),
                version: wire.version(),
                mismatch: Box::new(mismatch),
            });
        }
        rig.hello_status = hello.status;
        rig.wire = wire;
        rig.description = hello;
        // From here on one read timeout spans the lost-link window (at least
        // 1 ms). The kernel rounds socket timeouts up to its tick (8 ms
        // measured on a HZ=250 kernel), so at short intervals a silent link
        // is noticed up to that late; `read` checks the window against the
        // clock after every wake-up.
        let wait = (interval_s * LOST_LINK_INTERVALS as f64).clamp(1e-3, 60.0);
        rig.socket
            .set_read_timeout(Some(Duration::from_secs_f64(wait)))
            .map_err(io_err)?;
        Ok(rig)
    }

    /// The local address the host receives on.
    pub fn local_addr(&self) -> io::Result<SocketAddr> {
        self.socket.local_addr()
    }

    /// The link counters so far.
    pub fn counters(&self) -> LinkCounters {
        self.c
    }

    /// The latency histogram so far.
    pub fn latency(&self) -> &LatencyHistogram {
        &self.hist
    }

    fn send_command(&mut self, cmd: CommandPacket) -> io::Result<()> {
        self.send_in(self.wire, cmd)
    }

    fn send_in(&mut self, wire: Wire, cmd: CommandPacket) -> io::Result<()> {
        let n = wire.encode_command(&cmd, &mut self.tx);
        self.socket
            .send_to(&self.tx[..n], self.front_end)
            .map(|_| ())
    }

    /// Sends `HELLO` until the front end answers (or [`CONNECT_TIMEOUT`]):
    /// in version 2 first, and from the second repeat on in version 1 as
    /// well, so a version-2 front end is met in version 2 and a version-1
    /// one (which drops the version-2 `HELLO` as malformed) answers
    /// [`HELLO_REPEAT`] later. The answer's version is the session's; a
    /// version-1 answer stands for the channels version 1 fixes.
    fn hello(&mut self) -> Result<(Wire, Description), LinkError> {
        let addr = self.front_end;
        let io_err = |err| LinkError::Io { addr, err };
        let t0 = Instant::now();
        let mut next_hello = t0;
        let mut repeats = 0u32;
        loop {
            let now = Instant::now();
            if now >= t0 + CONNECT_TIMEOUT {
                return Err(LinkError::NoAnswer { addr });
            }
            if now >= next_hello {
                let hello = CommandPacket::session(0, flags::HELLO);
                self.send_in(Wire::V2, hello).map_err(io_err)?;
                if repeats > 0 {
                    self.send_in(Wire::V1, hello).map_err(io_err)?;
                }
                repeats += 1;
                next_hello = now + HELLO_REPEAT;
            }
            match self.socket.recv_from(&mut self.rx) {
                Ok((n, from)) => {
                    if from != addr {
                        self.c.foreign_packets += 1;
                        continue;
                    }
                    let bytes = &self.rx[..n.min(RECV_BUF_LEN)];
                    let version = protocol::version_of(bytes);
                    match version.map(|v| (v, Wire::of(v))) {
                        Some((v, None)) => return Err(LinkError::Version { addr, theirs: v }),
                        Some((_, Some(wire))) => match wire.decode(bytes) {
                            Ok(Packet::Description(d)) => return Ok((wire, *d)),
                            Ok(Packet::Sample(s)) if wire == Wire::V1 => {
                                return Ok((wire, Description::v1(s.interval_us, s.status)));
                            }
                            _ => self.c.malformed_packets += 1,
                        },
                        None => self.c.malformed_packets += 1,
                    }
                }
                Err(e) if timed_out(&e) => {}
                // ICMP errors (port unreachable) surface on some systems: keep trying.
                Err(e) if e.kind() == io::ErrorKind::ConnectionRefused => {}
                Err(e) => return Err(io_err(e)),
            }
        }
    }

    fn lost(&self, why: &str) -> RigError {
        let last = match self.last_rx {
            Some((seq, _)) => format!("last sample {seq}"),
            None => "no sample received".into(),
        };
        RigError::Fault(format!(
            "front-end link lost: {why} (front end {}, {last})",
            self.front_end
        ))
    }

    /// Sends `START` and waits for the stream's first sample.
    fn start(&mut self) -> Result<(), RigError> {
        self.started = true;
        self.send_command(CommandPacket::session(0, flags::START))
            .map_err(|e| self.lost(&format!("cannot send START: {e}")))?;
        // The first sample may take longer than the lost-link window.
        self.last_sample_at = Instant::now() + CONNECT_TIMEOUT
            - Duration::from_secs_f64(self.interval_s * LOST_LINK_INTERVALS as f64)
                .min(CONNECT_TIMEOUT);
        Ok(())
    }

    /// Accepts `s` as this tick's sample.
    fn deliver(&mut self, s: SamplePacket, at: Instant) -> Result<Reading, RigError> {
        self.last_sample_at = at;
        self.consecutive_missed = 0;
        self.filled <<= 1;
        self.c.samples_received += 1;
        self.c.late_commands = s.missed_commands as u64;
        if let Some((seq, ts)) = self.last_rx {
            let n = s.seq.wrapping_sub(seq);
            let expected = n as u64 * self.interval_us as u64;
            let dt = s.timestamp_us.wrapping_sub(ts);
            if dt.abs_diff(expected) > (self.interval_us as u64 / 2).max(1) {
                return Err(RigError::Fault(format!(
                    "front-end timestamps advanced {dt} us over {n} samples of {} us (front end {})",
                    self.interval_us, self.front_end
                )));
            }
        }
        self.last_rx = Some((s.seq, s.timestamp_us));
        if s.has(status::WATCHDOG_TRIPPED) {
            return Err(self.lost(
                "the front end's watchdog tripped (no valid command within 3 intervals) and zeroed the valve",
            ));
        }
        if s.has(status::INTERLOCK) {
            return Err(RigError::Fault(format!(
                "front-end interlock: the front end at {} holds the valve at zero (sample {})",
                self.front_end, s.seq
            )));
        }
        if !s.has(status::HYDRAULICS_ON) {
            return Err(RigError::Fault(format!(
                "front end at {} reports hydraulics off (sample {})",
                self.front_end, s.seq
            )));
        }
        // A converter cannot produce a value outside its counts (12 bits:
        // [-2048, 2047]): such a value is a broken front end, never a load
        // (32767 counts would read 800 kN on the thesis's frame).
        let sc = &self.scales;
        for (channel, c, scale) in [
            ("load", s.load_counts, &sc.load),
            ("stroke", s.stroke_counts, &sc.stroke),
            ("strain", s.strain_counts, &sc.strain),
        ] {
            if !in_range(scale, c) {
                return Err(RigError::Fault(format!(
                    "front-end fault: {channel} converter value {c} counts is outside the {}-bit range [{}, {}] (front end {}, sample {})",
                    (scale.max_count + 1.0).log2() as u32 + 1,
                    scale.min_count,
                    scale.max_count,
                    self.front_end,
                    s.seq
                )));
            }
        }
        self.answer = Some((s.seq, at));
        self.last_reading = Reading {
            load_v: volts(&sc.load, s.load_counts),
            stroke_v: volts(&sc.stroke, s.stroke_counts),
            strain_v: volts(&sc.strain, s.strain_counts),
        };
        Ok(self.last_reading)
    }

    /// A tick whose sample is missing: the last reading again, nothing to answer.
    fn synthesise(&mut self) -> Result<Reading, RigError> {
        self.c.missed_samples += 1;
        self.consecutive_missed += 1;
        self.filled = (self.filled << 1) | 1;
        if self.consecutive_missed >= LOST_LINK_INTERVALS {
            return Err(self.lost(&format!(
                "{} consecutive samples missing",
                self.consecutive_missed
            )));
        }
        let lost = self.filled.count_ones();
        if lost > LOSS_BUDGET {
            return Err(self.lost(&format!(
                "sustained loss: {lost} of the last {LOSS_WINDOW_TICKS} samples missing or reordered (at most {LOSS_BUDGET} allowed)"
            )));
        }
        self.answer = None;
        Ok(self.last_reading)
    }

    /// Places the streaming sample `s` in the sequence: `Some` with this
    /// tick's reading (delivered, or filled in for a gap), `None` when `s`
    /// gives no tick (a duplicate, a reordered sample, a jump awaiting its
    /// confirmation) and the loop must wait for the next datagram.
    fn sequence(&mut self, s: SamplePacket, at: Instant) -> Option<Result<Reading, RigError>> {
        match self.seq.classify(s.seq) {
            SeqVerdict::Gap { missed } if missed >= LOST_LINK_INTERVALS => {
                let continues = |j: &SamplePacket| {
                    let step = s.seq.wrapping_sub(j.seq) as i32;
                    (1..=LOST_LINK_INTERVALS as i32).contains(&step)
                };
                match self.jump.take() {
                    Some((j, j_at)) if continues(&j) => {
                        // Confirmed by `s`: the samples between vanished.
                        let missed = match self.seq.check(j.seq) {
                            SeqVerdict::Gap { missed } => missed,
                            _ => 1,
                        };
                        self.stash = Some((j, j_at));
                        self.gap_left = missed - 1;
                        Some(self.synthesise())
                    }
                    earlier => {
                        if earlier.is_some() {
                            self.c.rejected_jumps += 1;
                        }
                        self.jump = Some((s, at));
                        None
                    }
                }
            }
            verdict @ (SeqVerdict::Next | SeqVerdict::Gap { .. }) => {
                if self.jump.take().is_some() {
                    // The stream went on below the jump: that one was stray.
                    self.c.rejected_jumps += 1;
                }
                self.seq.check(s.seq);
                Some(match verdict {
                    SeqVerdict::Gap { missed } => {
                        self.stash = Some((s, at));
                        self.gap_left = missed - 1;
                        self.synthesise()
                    }
                    _ => self.deliver(s, at),
                })
            }
            SeqVerdict::Duplicate | SeqVerdict::OutOfOrder => {
                // Ticks back from the last one (0: the last tick itself).
                let age = self
                    .seq
                    .expected()
                    .unwrap_or(0)
                    .wrapping_sub(1)
                    .wrapping_sub(s.seq);
                if age < LOSS_WINDOW_TICKS && (self.filled >> age) & 1 == 1 {
                    self.c.reordered_samples += 1;
                } else {
                    self.c.duplicate_packets += 1;
                }
                None
            }
        }
    }

    fn window(&self) -> Duration {
        Duration::from_secs_f64(self.interval_s * LOST_LINK_INTERVALS as f64)
    }
}

impl Rig for UdpRig {
    fn read(&mut self) -> Result<Reading, RigError> {
        if self.stopped {
            return Err(RigError::Fault("front-end link already stopped".into()));
        }
        if !self.started {
            self.start()?;
        }
        self.answer = None;
        if self.gap_left > 0 {
            self.gap_left -= 1;
            return self.synthesise();
        }
        if let Some((s, at)) = self.stash.take() {
            // The sample after a gap: it arrived before the synthesised ticks.
            return self.deliver(s, at);
        }
        loop {
            match self.socket.recv_from(&mut self.rx) {
                Ok((n, from)) => {
                    let at = Instant::now();
                    if from != self.front_end {
                        self.c.foreign_packets += 1;
                    } else {
                        match self.wire.decode(&self.rx[..n.min(RECV_BUF_LEN)]) {
                            Ok(Packet::Sample(s)) if s.has(status::STREAMING) => {
                                if s.interval_us != self.interval_us {
                                    return Err(RigError::Fault(format!(
                                        "front end at {} changed its interval to {} us (the test runs at {} us)",
                                        self.front_end, s.interval_us, self.interval_us
                                    )));
                                }
                                if let Some(tick) = self.sequence(s, at) {
                                    return tick;
                                }
                            }
                            // A late answer to HELLO: not part of the stream.
                            Ok(Packet::Sample(_) | Packet::Description(_)) => {}
                            Ok(Packet::Command(_)) | Err(_) => self.c.malformed_packets += 1,
                        }
                    }
                }
                Err(e) if timed_out(&e) || e.kind() == io::ErrorKind::ConnectionRefused => {}
                Err(e) => return Err(self.lost(&format!("receive failed: {e}"))),
            }
            if self.last_sample_at.elapsed() >= self.window() {
                return Err(if self.last_rx.is_none() {
                    self.lost(&format!(
                        "no sample within {} s of START",
                        CONNECT_TIMEOUT.as_secs_f64()
                    ))
                } else {
                    self.lost(&format!(
                        "no sample for {LOST_LINK_INTERVALS} intervals ({:.1} ms)",
                        self.window().as_secs_f64() * 1e3
                    ))
                });
            }
        }
    }

    fn apply(&mut self, u_v: f64) -> Result<(), RigError> {
        let Some((seq, at)) = self.answer.take() else {
            // A missing sample: nothing to answer, the front end holds its DAC.
            return Ok(());
        };
        let counts = counts(&self.scales.valve, u_v);
        let cmd = CommandPacket {
            seq,
            dac_counts: counts,
            mode: WireMode::Load,
            flags: 0,
        };
        if let Err(e) = self.send_command(cmd) {
            return Err(self.lost(&format!("send failed: {e}")));
        }
        self.hist.record(at.elapsed());
        self.last_command_counts = counts;
        self.c.commands_sent += 1;
        Ok(())
    }

    /// Sends a zero command, then `STOP` (valve zero, end of the stream), in
    /// every case: for the sample not yet answered, else for the last one
    /// received (a watchdog, interlock, hydraulics-off or timestamp fault ends
    /// the run before its sample is answered; the zero then repeats its
    /// sequence number, a duplicate the front end counts, harmless before
    /// `STOP`). `link_last_command_counts` is the last command actually sent:
    /// 0 only if the zero went out. Idempotent.
    fn make_safe(&mut self) {
        if !self.started {
            return;
        }
        let seq = match self.answer.take() {
            Some((seq, _)) => seq,
            None => self.last_rx.map_or(0, |(seq, _)| seq),
        };
        let zero = CommandPacket {
            seq,
            dac_counts: 0,
            mode: WireMode::Load,
            flags: 0,
        };
        if self.send_command(zero).is_ok() {
            self.last_command_counts = 0;
        }
        let _ = self.send_command(CommandPacket::session(seq, flags::STOP));
        self.stopped = true;
    }

    fn describe(&self) -> serde_json::Value {
        serde_json::json!({
            "kind": "udp",
            "front_end": format!("udp://{}", self.addr_text),
            "front_end_resolved": self.front_end.to_string(),
            "protocol_version": self.wire.version(),
            "front_end_channels": self.description.to_json(),
            "interval_s": self.interval_s,
            "front_end_status_at_connect": self.hello_status,
            "lost_link_intervals": LOST_LINK_INTERVALS,
            "watchdog_intervals": 3,
        })
    }

    fn results(&self) -> Vec<ResultValue> {
        let r = ResultValue::of;
        let mut v = Vec::new();
        if self.hist.count() > 0 {
            for (d, p) in [
                (&res::LINK_LATENCY_P50, 0.5),
                (&res::LINK_LATENCY_P99, 0.99),
            ] {
                v.push(r(d, self.hist.quantile_us(p).unwrap_or(f64::NAN)));
            }
            v.push(r(&res::LINK_LATENCY_MAX, self.hist.max_us()));
        }
        let c = &self.c;
        for (d, n) in [
            (&res::LINK_SAMPLES_RECEIVED, c.samples_received),
            (&res::LINK_COMMANDS_SENT, c.commands_sent),
            (&res::LINK_MISSED_SAMPLES, c.missed_samples),
            (&res::LINK_LATE_COMMANDS, c.late_commands),
            (&res::LINK_DUPLICATE_PACKETS, c.duplicate_packets),
            (&res::LINK_REORDERED_SAMPLES, c.reordered_samples),
            (&res::LINK_REJECTED_JUMPS, c.rejected_jumps),
            (&res::LINK_MALFORMED_PACKETS, c.malformed_packets),
            (&res::LINK_FOREIGN_PACKETS, c.foreign_packets),
        ] {
            v.push(r(d, n as f64));
        }
        v.push(r(
            &res::LINK_LAST_COMMAND_COUNTS,
            self.last_command_counts as f64,
        ));
        v
    }

    fn real_time(&self) -> bool {
        true
    }
}

impl Drop for UdpRig {
    fn drop(&mut self) {
        if !self.stopped {
            self.make_safe();
        }
    }
}
