//! Protocol version 2 (docs/rig-protocol.md, "Version 2"): the sample and
//! command packets with converter counts in an `i32` (converters up to 24
//! bits), and the front end's answer to `HELLO`, a [`Description`] of its
//! channels that the host checks against the frame file.
//!
//! [`Wire`] is the version a session speaks. Both ends work in this
//! module's [`SamplePacket`] and [`CommandPacket`] whatever the version: a
//! version-1 packet widens to them on decoding and narrows on encoding.
//! [`counts`] and [`volts`] convert between converter counts and volts with
//! a channel's [`ChannelScale`], the same rounding as
//! [`ChannelScale::quantise`], so a reading crosses the link as the double
//! an in-process rig gives.

use super::describe::{DESCRIPTION_LEN, Description};
use super::{
    CommandPacket as CommandV1, DecodeError, KIND_COMMAND, KIND_SAMPLE, SamplePacket as SampleV1,
    WireMode, check_header, header_of, u16_at, u32_at, u64_at,
};
use crate::frame::ChannelScale;

/// The version byte of this module's layouts.
pub const VERSION: u8 = super::VERSION_2;
pub use super::describe::KIND_DESCRIPTION;
/// Length of a version-2 sample packet, bytes.
pub const SAMPLE_LEN: usize = 44;
/// Length of a version-2 command packet, bytes.
pub const COMMAND_LEN: usize = 20;
/// A buffer this long holds any sample or command packet of either version.
pub const PACKET_BUF_LEN: usize = SAMPLE_LEN;

/// One sample interval's measurement (either version's fields; counts
/// widened to `i32`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct SamplePacket {
    /// Sample sequence number: 0 at `START`, +1 per interval, wrapping.
    pub seq: u32,
    /// The front end's sample interval, microseconds.
    pub interval_us: u32,
    /// Front-end clock at the ADC conversion, microseconds since `START`.
    pub timestamp_us: u64,
    /// Load-cell ADC counts.
    pub load_counts: i32,
    /// Stroke LVDT ADC counts.
    pub stroke_counts: i32,
    /// Extensometer ADC counts.
    pub strain_counts: i32,
    /// Status bits, see [`super::status`].
    pub status: u16,
    /// Intervals of this session whose command did not arrive in time.
    pub missed_commands: u32,
}

impl SamplePacket {
    /// True if `bit` (from [`super::status`]) is set.
    #[inline]
    pub fn has(&self, bit: u16) -> bool {
        self.status & bit != 0
    }
}

/// The answer to one sample, host to front end (also the session packets).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct CommandPacket {
    /// The sequence number of the sample this command answers.
    pub seq: u32,
    /// Valve DAC counts.
    pub dac_counts: i32,
    /// The loop the host closes.
    pub mode: WireMode,
    /// Flag bits, see [`super::flags`].
    pub flags: u8,
}

super::command_methods!(CommandPacket);

/// A decoded packet of either version.
#[derive(Debug, Clone, PartialEq)]
pub enum Packet {
    /// Front end to host.
    Sample(SamplePacket),
    /// Host to front end.
    Command(CommandPacket),
    /// Front end to host, the version-2 answer to `HELLO` (boxed: it is
    /// ten times a sample's size and arrives once a session).
    Description(Box<Description>),
}

/// The protocol version a session speaks.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Wire {
    /// Version 1: 12-bit counts, the thesis's channels.
    V1,
    /// Version 2: 32-bit counts, channels described by the front end.
    V2,
}

/// `i32` counts into a version-1 `i16` field, saturating (a version-1
/// session runs only on 12-bit channels, so nothing saturates in use).
#[inline]
fn narrow(c: i32) -> i16 {
    c.clamp(i16::MIN as i32, i16::MAX as i32) as i16
}

#[inline]
fn i32_at(b: &[u8], i: usize) -> i32 {
    i32::from_le_bytes([b[i], b[i + 1], b[i + 2], b[i + 3]])
}

impl Wire {
    /// The version byte.
    pub fn version(self) -> u8 {
        match self {
            Wire::V1 => super::VERSION,
            Wire::V2 => VERSION,
        }
    }

    /// The version of a version byte, if this build speaks it.
    pub fn of(version: u8) -> Option<Wire> {
        match version {
            super::VERSION => Some(Wire::V1),
            VERSION => Some(Wire::V2),
            _ => None,
        }
    }

    /// The length of a sample packet.
    pub fn sample_len(self) -> usize {
        match self {
            Wire::V1 => super::SAMPLE_LEN,
            Wire::V2 => SAMPLE_LEN,
        }
    }

    /// Writes `s` into `buf` in this version; returns its length.
    pub fn encode_sample(self, s: &SamplePacket, buf: &mut [u8; PACKET_BUF_LEN]) -> usize {
        match self {
            Wire::V1 => {
                let mut b = [0u8; super::SAMPLE_LEN];
                SampleV1 {
                    seq: s.seq,
                    interval_us: s.interval_us,
                    timestamp_us: s.timestamp_us,
                    load_counts: narrow(s.load_counts),
                    stroke_counts: narrow(s.stroke_counts),
                    strain_counts: narrow(s.strain_counts),
                    status: s.status,
                    missed_commands: s.missed_commands,
                }
                .encode(&mut b);
                buf[..b.len()].copy_from_slice(&b);
                b.len()
            }
            Wire::V2 => {
                header_of(buf, VERSION, KIND_SAMPLE, SAMPLE_LEN);
                buf[8..12].copy_from_slice(&s.seq.to_le_bytes());
                buf[12..16].copy_from_slice(&s.interval_us.to_le_bytes());
                buf[16..24].copy_from_slice(&s.timestamp_us.to_le_bytes());
                buf[24..28].copy_from_slice(&s.load_counts.to_le_bytes());
                buf[28..32].copy_from_slice(&s.stroke_counts.to_le_bytes());
                buf[32..36].copy_from_slice(&s.strain_counts.to_le_bytes());
                buf[36..38].copy_from_slice(&s.status.to_le_bytes());
                buf[38..40].copy_from_slice(&0u16.to_le_bytes());
                buf[40..44].copy_from_slice(&s.missed_commands.to_le_bytes());
                SAMPLE_LEN
            }
        }
    }

    /// Writes `c` into `buf` in this version; returns its length.
    pub fn encode_command(self, c: &CommandPacket, buf: &mut [u8; PACKET_BUF_LEN]) -> usize {
        match self {
            Wire::V1 => {
                let mut b = [0u8; super::COMMAND_LEN];
                CommandV1 {
                    seq: c.seq,
                    dac_counts: narrow(c.dac_counts),
                    mode: c.mode,
                    flags: c.flags,
                }
                .encode(&mut b);
                buf[..b.len()].copy_from_slice(&b);
                b.len()
            }
            Wire::V2 => {
                header_of(buf, VERSION, KIND_COMMAND, COMMAND_LEN);
                buf[8..12].copy_from_slice(&c.seq.to_le_bytes());
                buf[12..16].copy_from_slice(&c.dac_counts.to_le_bytes());
                buf[16] = c.mode as u8;
                buf[17] = c.flags;
                buf[18..20].copy_from_slice(&0u16.to_le_bytes());
                COMMAND_LEN
            }
        }
    }

    /// Decodes one datagram of this version (any other version is
    /// [`DecodeError::Version`]); never panics.
    pub fn decode(self, bytes: &[u8]) -> Result<Packet, DecodeError> {
        match self {
            Wire::V1 => Ok(match super::decode(bytes)? {
                super::Packet::Sample(s) => Packet::Sample(SamplePacket {
                    seq: s.seq,
                    interval_us: s.interval_us,
                    timestamp_us: s.timestamp_us,
                    load_counts: s.load_counts as i32,
                    stroke_counts: s.stroke_counts as i32,
                    strain_counts: s.strain_counts as i32,
                    status: s.status,
                    missed_commands: s.missed_commands,
                }),
                super::Packet::Command(c) => Packet::Command(CommandPacket {
                    seq: c.seq,
                    dac_counts: c.dac_counts as i32,
                    mode: c.mode,
                    flags: c.flags,
                }),
            }),
            Wire::V2 => decode(bytes),
        }
    }
}

/// Decodes one version-2 datagram, checking magic, version, kind and
/// length, then the fields (a mode byte, a description's values).
pub fn decode(bytes: &[u8]) -> Result<Packet, DecodeError> {
    let kind = check_header(bytes, VERSION, |k| match k {
        KIND_SAMPLE => Some(SAMPLE_LEN),
        KIND_COMMAND => Some(COMMAND_LEN),
        KIND_DESCRIPTION => Some(DESCRIPTION_LEN),
        _ => None,
    })?;
    let b = bytes;
    Ok(match kind {
        KIND_SAMPLE => Packet::Sample(SamplePacket {
            seq: u32_at(b, 8),
            interval_us: u32_at(b, 12),
            timestamp_us: u64_at(b, 16),
            load_counts: i32_at(b, 24),
            stroke_counts: i32_at(b, 28),
            strain_counts: i32_at(b, 32),
            status: u16_at(b, 36),
            missed_commands: u32_at(b, 40),
        }),
        KIND_COMMAND => Packet::Command(CommandPacket {
            seq: u32_at(b, 8),
            dac_counts: i32_at(b, 12),
            mode: WireMode::from_u8(b[16]).ok_or(DecodeError::Mode(b[16]))?,
            flags: b[17],
        }),
        _ => Packet::Description(Box::new(Description::parse(b)?)),
    })
}

/// Converter counts for `v` volts on channel `c`: rounded half away from
/// zero and clamped to the converter's counts, as
/// [`ChannelScale::quantise`] does; NaN gives 0.
#[inline]
pub fn counts(c: &ChannelScale, v: f64) -> i32 {
    let n = crate::fastmath::round_half_away(v * c.counts_per_v).clamp(c.min_count, c.max_count);
    if n.is_nan() { 0 } else { n as i32 }
}

/// Volts for `n` converter counts on channel `c`: `n x volts_per_count`,
/// bit for bit what [`ChannelScale::quantise`] returns for that count.
#[inline]
pub fn volts(c: &ChannelScale, n: i32) -> f64 {
    n as f64 * c.volts_per_count
}

/// True if `n` is a count channel `c`'s converter can produce.
#[inline]
pub fn in_range(c: &ChannelScale, n: i32) -> bool {
    (c.min_count..=c.max_count).contains(&(n as f64))
}
