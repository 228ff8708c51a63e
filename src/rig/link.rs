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

use std::io;
use std::net::{SocketAddr, ToSocketAddrs, UdpSocket};
use std::time::{Duration, Instant};

use super::protocol::{
    self, COMMAND_LEN, CommandPacket, Packet, RECV_BUF_LEN, SamplePacket, SeqCheck, SeqVerdict,
    WireMode, counts_to_volts, flags, status, volts_to_counts,
};
use super::{Reading, Rig, RigError};
use crate::record::ResultValue;
use crate::results as res;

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
        "front end at {addr} speaks protocol version {theirs}; this host speaks version {}",
        protocol::VERSION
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
}

impl LinkError {
    /// True if the error is in the definitions (the procedure's interval),
    /// not in the link itself.
    pub fn is_definition(&self) -> bool {
        matches!(self, LinkError::IntervalMismatch { .. })
    }
}

/// Receive-to-send latency histogram, allocated once: 0.1 µs bins up to
/// 1 ms, 10 µs bins from 1 ms to 100 ms, one overflow bin; the maximum is
/// kept exactly.
#[derive(Debug, Clone)]
pub struct LatencyHistogram {
    bins: Box<[u32]>,
    count: u64,
    max_ns: u64,
}

const FINE_BINS: usize = 10_000; // 100 ns each, to 1 ms
const COARSE_BINS: usize = 9_900; // 10 µs each, 1 ms to 100 ms

impl Default for LatencyHistogram {
    fn default() -> Self {
        LatencyHistogram::new()
    }
}

impl LatencyHistogram {
    /// An empty histogram (the only allocation it makes).
    pub fn new() -> LatencyHistogram {
        LatencyHistogram {
            bins: vec![0u32; FINE_BINS + COARSE_BINS + 1].into_boxed_slice(),
            count: 0,
            max_ns: 0,
        }
    }

    /// Adds one latency.
    #[inline]
    pub fn record(&mut self, d: Duration) {
        let ns = d.as_nanos().min(u64::MAX as u128) as u64;
        let i = if ns < 1_000_000 {
            (ns / 100) as usize
        } else if ns < 100_000_000 {
            FINE_BINS + ((ns - 1_000_000) / 10_000) as usize
        } else {
            FINE_BINS + COARSE_BINS
        };
        if let Some(b) = self.bins.get_mut(i) {
            *b = b.saturating_add(1);
        }
        self.count += 1;
        self.max_ns = self.max_ns.max(ns);
    }

    /// Number of latencies recorded.
    pub fn count(&self) -> u64 {
        self.count
    }

    /// The largest latency, µs.
    pub fn max_us(&self) -> f64 {
        self.max_ns as f64 / 1e3
    }

    /// The nearest-rank `p` quantile (0 < p <= 1) in µs, as the middle of its
    /// bin (never above the maximum); `None` if empty.
    pub fn quantile_us(&self, p: f64) -> Option<f64> {
        if self.count == 0 {
            return None;
        }
        let rank = ((p.clamp(0.0, 1.0) * self.count as f64).ceil() as u64).max(1);
        let mut seen = 0u64;
        for (i, &n) in self.bins.iter().enumerate() {
            seen += n as u64;
            if seen >= rank {
                let mid_us = if i < FINE_BINS {
                    (i * 100 + 50) as f64 / 1e3
                } else if i < FINE_BINS + COARSE_BINS {
                    (1_000_000 + (i - FINE_BINS) * 10_000 + 5_000) as f64 / 1e3
                } else {
                    self.max_us()
                };
                return Some(mid_us.min(self.max_us()));
            }
        }
        Some(self.max_us())
    }
}

/// Link counters for the record.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct LinkCounters {
    /// Samples delivered to the loop.
    pub samples_received: u64,
    /// Commands sent in answer to samples.
    pub commands_sent: u64,
    /// Sample sequence numbers that never arrived (gaps).
    pub missed_samples: u64,
    /// Intervals whose command the front end did not have in time (its own
    /// count, from the last sample).
    pub late_commands: u64,
    /// Samples repeated or older than the last one accepted, whose ticks
    /// had their own sample.
    pub duplicate_packets: u64,
    /// Samples that arrived after their tick had been filled in (reordered
    /// behind a newer one): lost for the loop, and already counted in
    /// `missed_samples`.
    pub reordered_samples: u64,
    /// Sequence jumps of [`LOST_LINK_INTERVALS`] or more that the next
    /// sample did not continue: stray samples, dropped.
    pub rejected_jumps: u64,
    /// Datagrams from the front end's address that did not decode as a sample.
    pub malformed_packets: u64,
    /// Datagrams from any other address.
    pub foreign_packets: u64,
}

/// The host side of the front-end link, a [`Rig`] clocked by the front end.
pub struct UdpRig {
    socket: UdpSocket,
    front_end: SocketAddr,
    addr_text: String,
    interval_s: f64,
    interval_us: u32,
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
    last_command_counts: i16,
    hello_status: u16,
    hist: LatencyHistogram,
    c: LinkCounters,
    rx: [u8; RECV_BUF_LEN],
    tx: [u8; COMMAND_LEN],
}

fn timed_out(e: &io::Error) -> bool {
    matches!(
        e.kind(),
        io::ErrorKind::WouldBlock | io::ErrorKind::TimedOut | io::ErrorKind::Interrupted
    )
}

impl UdpRig {
    /// Opens the link to the front end at `addr` (`HOST:PORT`): binds an
    /// ephemeral local port, sends `HELLO` and checks the answer: protocol
    /// version, idle front end, and its interval against the procedure's
    /// `interval_s`. The stream starts with the first [`Rig::read`].
    pub fn connect(addr: &str, interval_s: f64) -> Result<UdpRig, LinkError> {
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
            tx: [0; COMMAND_LEN],
        };
        let hello = rig.hello()?;
        if hello.has(status::STREAMING) {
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
        rig.hello_status = hello.status;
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
        cmd.encode(&mut self.tx);
        self.socket.send_to(&self.tx, self.front_end).map(|_| ())
    }

    /// Sends `HELLO` until a status sample arrives (or [`CONNECT_TIMEOUT`]).
    fn hello(&mut self) -> Result<SamplePacket, LinkError> {
        let addr = self.front_end;
        let io_err = |err| LinkError::Io { addr, err };
        let t0 = Instant::now();
        let mut next_hello = t0;
        loop {
            let now = Instant::now();
            if now >= t0 + CONNECT_TIMEOUT {
                return Err(LinkError::NoAnswer { addr });
            }
            if now >= next_hello {
                self.send_command(CommandPacket::session(0, flags::HELLO))
                    .map_err(io_err)?;
                next_hello = now + HELLO_REPEAT;
            }
            match self.socket.recv_from(&mut self.rx) {
                Ok((n, from)) => {
                    if from != addr {
                        self.c.foreign_packets += 1;
                        continue;
                    }
                    match protocol::decode(&self.rx[..n.min(RECV_BUF_LEN)]) {
                        Ok(Packet::Sample(s)) => return Ok(s),
                        Err(protocol::DecodeError::Version(v)) => {
                            return Err(LinkError::Version { addr, theirs: v });
                        }
                        _ => self.c.malformed_packets += 1,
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
        // A 12-bit converter cannot produce a value outside [-2048, 2047]
        // (protocol::COUNTS_MIN..=COUNTS_MAX): such a value is a broken
        // front end, never a load (32767 counts would read 800 kN).
        for (channel, c) in [
            ("load", s.load_counts),
            ("stroke", s.stroke_counts),
            ("strain", s.strain_counts),
        ] {
            if !(protocol::COUNTS_MIN..=protocol::COUNTS_MAX).contains(&c) {
                return Err(RigError::Fault(format!(
                    "front-end fault: {channel} converter value {c} counts is outside the 12-bit range [{}, {}] (front end {}, sample {})",
                    protocol::COUNTS_MIN,
                    protocol::COUNTS_MAX,
                    self.front_end,
                    s.seq
                )));
            }
        }
        self.answer = Some((s.seq, at));
        self.last_reading = Reading {
            load_v: counts_to_volts(s.load_counts),
            stroke_v: counts_to_volts(s.stroke_counts),
            strain_v: counts_to_volts(s.strain_counts),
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
                        match protocol::decode(&self.rx[..n.min(RECV_BUF_LEN)]) {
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
                            Ok(Packet::Sample(_)) => {}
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
        let counts = volts_to_counts(u_v);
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
            "protocol_version": protocol::VERSION,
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
