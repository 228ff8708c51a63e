//! The front-end link protocol (`docs/rig-protocol.md`): the byte layout of
//! the two UDP packets, their encoding and their validating decoding, and
//! the sequence check both ends use.
//!
//! This module owns the wire format and nothing else: no sockets, no clock.
//! Every packet is little-endian with a fixed length and starts with the
//! same 8-byte header (magic, version, kind, length). Decoding never panics:
//! any byte string either decodes to a [`Packet`] or gives a [`DecodeError`].
//!
//! * [`SamplePacket`] (front end to host, once per sample interval): sequence
//!   number, the interval, the front-end timestamp, the three ADC channels
//!   in counts and the status bits.
//! * [`CommandPacket`] (host to front end, one per sample, plus the session
//!   packets `HELLO`, `START`, `STOP`): the echoed sequence number, the valve
//!   DAC counts, the control mode and flags.
//!
//! The types and [`decode`] at this level are version 1 (12-bit counts in
//! an `i16`, channels fixed to the thesis's frame). [`v2`] is version 2
//! (counts in an `i32` for converters up to 24 bits, and a description of
//! the front end's channels in the answer to `HELLO`); [`v2::Wire`] is the
//! form both ends work in, whichever version the session speaks.

pub mod describe;
pub mod v2;

/// Magic number, the first four bytes of every packet: ASCII `SVTL`.
pub const MAGIC: [u8; 4] = *b"SVTL";
/// The version of this module's layouts (version 1). Any change to a layout
/// bumps it; [`v2::VERSION`] is the newest this build speaks.
pub const VERSION: u8 = 1;
/// The version byte of protocol version 2 ([`v2`], [`describe`]).
pub const VERSION_2: u8 = 2;
/// Header length: magic (4), version (1), kind (1), length (2).
pub const HEADER_LEN: usize = 8;
/// Packet kind byte of a [`SamplePacket`].
pub const KIND_SAMPLE: u8 = 1;
/// Packet kind byte of a [`CommandPacket`].
pub const KIND_COMMAND: u8 = 2;
/// Length of a sample packet, bytes.
pub const SAMPLE_LEN: usize = 36;
/// Length of a command packet, bytes.
pub const COMMAND_LEN: usize = 16;
/// A receive buffer of this size holds any valid packet with room to spare,
/// so an oversized datagram is seen (and rejected) rather than truncated to
/// a valid-looking length.
pub const RECV_BUF_LEN: usize = 512;
/// Smallest valid converter count (12-bit, two's complement).
pub const COUNTS_MIN: i16 = -2048;
/// Largest valid converter count.
pub const COUNTS_MAX: i16 = 2047;

/// Status bits of a [`SamplePacket`]. Bits not listed are reserved: senders
/// set them to zero, receivers ignore them.
pub mod status {
    /// The hydraulic power unit is on and the valve can move the actuator.
    pub const HYDRAULICS_ON: u16 = 1 << 0;
    /// The front end's command watchdog tripped: no valid command arrived
    /// within 3 sample intervals, so it drove the valve to zero. Latched
    /// until the next `START`.
    pub const WATCHDOG_TRIPPED: u16 = 1 << 1;
    /// A hardware interlock (e-stop, limit switch, front-end fault) holds the
    /// valve at zero.
    pub const INTERLOCK: u16 = 1 << 2;
    /// The front end is streaming samples to a host (a session is open). A
    /// reply to `HELLO` with this bit clear comes from an idle front end.
    pub const STREAMING: u16 = 1 << 3;
}

/// Flag bits of a [`CommandPacket`]. Bits not listed are reserved: senders
/// set them to zero, receivers ignore them.
pub mod flags {
    /// Asks the front end for one status sample (no session is opened); the
    /// host uses it to learn the interval before the test starts.
    pub const HELLO: u8 = 1 << 0;
    /// Opens a session: the front end resets its state, starts its clock at
    /// sequence 0 and streams samples to the sender of this packet.
    pub const START: u8 = 1 << 1;
    /// Closes the session: valve to zero, the stream stops.
    pub const STOP: u8 = 1 << 2;
}

/// The control-mode byte of a command packet: the loop the host closes.
/// The wire code, distinct from the executive's `procedure::ControlMode`
/// (it has `None` for session packets and calls position `Stroke`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u8)]
pub enum WireMode {
    /// No loop: session packets (`HELLO`, `START`, `STOP`).
    None = 0,
    /// Load control (what servotest runs).
    Load = 1,
    /// Stroke (position) control.
    Stroke = 2,
    /// Strain (extensometer) control.
    Strain = 3,
}

impl WireMode {
    /// The mode for a byte, or `None` if the byte is not a defined mode.
    pub fn from_u8(b: u8) -> Option<WireMode> {
        match b {
            0 => Some(WireMode::None),
            1 => Some(WireMode::Load),
            2 => Some(WireMode::Stroke),
            3 => Some(WireMode::Strain),
            _ => None,
        }
    }
}

/// One sample interval's measurement, front end to host.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct SamplePacket {
    /// Sample sequence number: 0 at `START`, +1 per interval, wrapping.
    pub seq: u32,
    /// The front end's sample interval, microseconds.
    pub interval_us: u32,
    /// Front-end clock at the ADC conversion, microseconds since `START`.
    pub timestamp_us: u64,
    /// Load-cell ADC counts (12 bit, ±10 V: 204.8 counts per volt).
    pub load_counts: i16,
    /// Stroke LVDT ADC counts.
    pub stroke_counts: i16,
    /// Extensometer ADC counts.
    pub strain_counts: i16,
    /// Status bits, see [`status`].
    pub status: u16,
    /// Intervals of this session whose command did not arrive before the
    /// interval ended (late or lost), counted by the front end.
    pub missed_commands: u32,
}

/// The answer to one sample, host to front end (also the session packets).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct CommandPacket {
    /// The sequence number of the sample this command answers.
    pub seq: u32,
    /// Valve DAC counts (12 bit, ±10 V).
    pub dac_counts: i16,
    /// The loop the host closes.
    pub mode: WireMode,
    /// Flag bits, see [`flags`].
    pub flags: u8,
}

/// A decoded packet.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Packet {
    /// Front end to host.
    Sample(SamplePacket),
    /// Host to front end.
    Command(CommandPacket),
}

/// Why a datagram is not a valid packet.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum DecodeError {
    /// Shorter than the header.
    #[error("datagram of {0} bytes is shorter than the {HEADER_LEN}-byte header")]
    Short(usize),
    /// The first four bytes are not [`MAGIC`].
    #[error("wrong magic number")]
    Magic,
    /// A protocol version other than the decoder's.
    #[error("protocol version {0} is not the decoder's")]
    Version(u8),
    /// An unknown packet kind.
    #[error("unknown packet kind {0}")]
    Kind(u8),
    /// The declared length, the datagram's length and the kind's length disagree.
    #[error("length: header says {declared} bytes, datagram has {actual}, kind needs {expected}")]
    Length {
        /// Length in the header.
        declared: usize,
        /// Bytes received.
        actual: usize,
        /// The fixed length of the packet kind.
        expected: usize,
    },
    /// An undefined control-mode byte.
    #[error("unknown control mode {0}")]
    Mode(u8),
    /// A field of a version-2 description holds a value the layout does not
    /// allow (docs/rig-protocol.md, "Description packet").
    #[error("description field `{0}` holds a value the layout does not allow")]
    Field(&'static str),
}

#[inline]
fn header(buf: &mut [u8], kind: u8, len: usize) {
    header_of(buf, VERSION, kind, len);
}

/// Writes the 8-byte header of a packet of `version`.
#[inline]
pub(crate) fn header_of(buf: &mut [u8], version: u8, kind: u8, len: usize) {
    buf[0..4].copy_from_slice(&MAGIC);
    buf[4] = version;
    buf[5] = kind;
    buf[6..8].copy_from_slice(&(len as u16).to_le_bytes());
}

#[inline]
pub(crate) fn u16_at(b: &[u8], i: usize) -> u16 {
    u16::from_le_bytes([b[i], b[i + 1]])
}
#[inline]
pub(crate) fn i16_at(b: &[u8], i: usize) -> i16 {
    i16::from_le_bytes([b[i], b[i + 1]])
}
#[inline]
pub(crate) fn u32_at(b: &[u8], i: usize) -> u32 {
    u32::from_le_bytes([b[i], b[i + 1], b[i + 2], b[i + 3]])
}
#[inline]
pub(crate) fn u64_at(b: &[u8], i: usize) -> u64 {
    let mut a = [0u8; 8];
    a.copy_from_slice(&b[i..i + 8]);
    u64::from_le_bytes(a)
}

impl SamplePacket {
    /// Writes the packet into `buf`.
    pub fn encode(&self, buf: &mut [u8; SAMPLE_LEN]) {
        header(buf, KIND_SAMPLE, SAMPLE_LEN);
        buf[8..12].copy_from_slice(&self.seq.to_le_bytes());
        buf[12..16].copy_from_slice(&self.interval_us.to_le_bytes());
        buf[16..24].copy_from_slice(&self.timestamp_us.to_le_bytes());
        buf[24..26].copy_from_slice(&self.load_counts.to_le_bytes());
        buf[26..28].copy_from_slice(&self.stroke_counts.to_le_bytes());
        buf[28..30].copy_from_slice(&self.strain_counts.to_le_bytes());
        buf[30..32].copy_from_slice(&self.status.to_le_bytes());
        buf[32..36].copy_from_slice(&self.missed_commands.to_le_bytes());
    }

    /// True if `bit` (from [`status`]) is set.
    #[inline]
    pub fn has(&self, bit: u16) -> bool {
        self.status & bit != 0
    }

    pub(crate) fn parse(b: &[u8]) -> SamplePacket {
        SamplePacket {
            seq: u32_at(b, 8),
            interval_us: u32_at(b, 12),
            timestamp_us: u64_at(b, 16),
            load_counts: i16_at(b, 24),
            stroke_counts: i16_at(b, 26),
            strain_counts: i16_at(b, 28),
            status: u16_at(b, 30),
            missed_commands: u32_at(b, 32),
        }
    }
}

impl CommandPacket {
    /// Writes the packet into `buf`.
    pub fn encode(&self, buf: &mut [u8; COMMAND_LEN]) {
        header(buf, KIND_COMMAND, COMMAND_LEN);
        buf[8..12].copy_from_slice(&self.seq.to_le_bytes());
        buf[12..14].copy_from_slice(&self.dac_counts.to_le_bytes());
        buf[14] = self.mode as u8;
        buf[15] = self.flags;
    }
}

/// `session` and `has` for the command packet of either version (the
/// same fields, counts of another width).
macro_rules! command_methods {
    ($t:ident) => {
        impl $t {
            /// A session packet (`flags` from [`crate::rig::protocol::flags`])
            /// with the valve at zero.
            pub fn session(seq: u32, flags: u8) -> $t {
                $t {
                    seq,
                    dac_counts: 0,
                    mode: $crate::rig::protocol::WireMode::None,
                    flags,
                }
            }

            /// True if `flag` (from [`crate::rig::protocol::flags`]) is set.
            #[inline]
            pub fn has(&self, flag: u8) -> bool {
                self.flags & flag != 0
            }
        }
    };
}
pub(crate) use command_methods;
command_methods!(CommandPacket);

/// The version byte of a datagram with a whole header and the right magic.
#[inline]
pub fn version_of(bytes: &[u8]) -> Option<u8> {
    (bytes.len() >= HEADER_LEN && bytes[0..4] == MAGIC).then(|| bytes[4])
}

/// Checks a datagram's header against `version` and the fixed length of
/// its kind (`len_of`, `None` for an unknown kind); returns the kind.
pub(crate) fn check_header(
    bytes: &[u8],
    version: u8,
    len_of: impl Fn(u8) -> Option<usize>,
) -> Result<u8, DecodeError> {
    if bytes.len() < HEADER_LEN {
        return Err(DecodeError::Short(bytes.len()));
    }
    if bytes[0..4] != MAGIC {
        return Err(DecodeError::Magic);
    }
    if bytes[4] != version {
        return Err(DecodeError::Version(bytes[4]));
    }
    let kind = bytes[5];
    let expected = len_of(kind).ok_or(DecodeError::Kind(kind))?;
    let declared = u16_at(bytes, 6) as usize;
    if declared != bytes.len() || declared != expected {
        return Err(DecodeError::Length {
            declared,
            actual: bytes.len(),
            expected,
        });
    }
    Ok(kind)
}

/// Decodes one version-1 datagram, checking magic, version, kind and
/// length (the header's length must equal both the datagram's and the
/// kind's).
pub fn decode(bytes: &[u8]) -> Result<Packet, DecodeError> {
    let kind = check_header(bytes, VERSION, |k| match k {
        KIND_SAMPLE => Some(SAMPLE_LEN),
        KIND_COMMAND => Some(COMMAND_LEN),
        _ => None,
    })?;
    if kind == KIND_SAMPLE {
        return Ok(Packet::Sample(SamplePacket::parse(bytes)));
    }
    let mode = WireMode::from_u8(bytes[14]).ok_or(DecodeError::Mode(bytes[14]))?;
    Ok(Packet::Command(CommandPacket {
        seq: u32_at(bytes, 8),
        dac_counts: i16_at(bytes, 12),
        mode,
        flags: bytes[15],
    }))
}

/// Protocol v1's converters: 12 bits on ±10 V for every channel (the
/// thesis front end, docs/rig-protocol.md).
fn v1_converter() -> crate::frame::ChannelScale {
    crate::frame::ChannelScale::converter(1.0, 12, 10.0, 0.0)
}

/// Converter counts for `v` volts: round(v * 204.8), clamped to the 12-bit
/// range. The same rounding as `frame::ChannelScale::quantise`; NaN gives 0.
#[inline]
pub fn volts_to_counts(v: f64) -> i16 {
    let c = (v * v1_converter().counts_per_v).round();
    if c.is_nan() {
        return 0;
    }
    c.clamp(COUNTS_MIN as f64, COUNTS_MAX as f64) as i16
}

/// Volts for converter counts: counts x 20/4096 V, bit for bit what
/// `frame::ChannelScale::quantise` returns.
#[inline]
pub fn counts_to_volts(c: i16) -> f64 {
    c as f64 * v1_converter().volts_per_count
}

/// What a sequence number is, relative to the ones accepted before.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SeqVerdict {
    /// The next one expected (or the first one seen).
    Next,
    /// Newer than expected: `missed` numbers were skipped.
    Gap {
        /// How many sequence numbers are missing before this one.
        missed: u32,
    },
    /// Equal to the last one accepted.
    Duplicate,
    /// Older than the last one accepted (reordered or replayed).
    OutOfOrder,
}

/// Checks sequence numbers with serial-number arithmetic (RFC 1982), so the
/// 32-bit counter may wrap: a number up to 2^31 - 1 ahead is newer, anything
/// else is older. Only [`SeqVerdict::Next`] and [`SeqVerdict::Gap`] advance
/// the expected number.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct SeqCheck {
    expected: Option<u32>,
}

impl SeqCheck {
    /// A check that accepts any first number.
    pub fn new() -> SeqCheck {
        SeqCheck { expected: None }
    }

    /// A check that expects `first` next.
    pub fn expecting(first: u32) -> SeqCheck {
        SeqCheck {
            expected: Some(first),
        }
    }

    /// The number expected next, if any has been accepted or set.
    pub fn expected(&self) -> Option<u32> {
        self.expected
    }

    /// Classifies `seq` and, if it is new, accepts it.
    #[inline]
    pub fn check(&mut self, seq: u32) -> SeqVerdict {
        let verdict = self.classify(seq);
        if matches!(verdict, SeqVerdict::Next | SeqVerdict::Gap { .. }) {
            self.expected = Some(seq.wrapping_add(1));
        }
        verdict
    }

    /// Classifies `seq` without accepting it (what [`SeqCheck::check`]
    /// would say).
    #[inline]
    pub fn classify(&self, seq: u32) -> SeqVerdict {
        let Some(exp) = self.expected else {
            return SeqVerdict::Next;
        };
        let diff = seq.wrapping_sub(exp) as i32;
        if diff == 0 {
            SeqVerdict::Next
        } else if diff > 0 {
            SeqVerdict::Gap {
                missed: diff as u32,
            }
        } else if diff == -1 {
            SeqVerdict::Duplicate
        } else {
            SeqVerdict::OutOfOrder
        }
    }
}
