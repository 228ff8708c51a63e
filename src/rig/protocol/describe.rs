//! The front end's description of its channels (protocol version 2, the
//! answer to `HELLO`; docs/rig-protocol.md, "Description packet"), what a
//! frame file says they are ([`Description::of_frame`]), what version 1
//! fixes ([`Description::v1`]), and the check of one against the other
//! ([`Description::mismatch`]).
//!
//! Why the front end describes and the host judges: the front end is what
//! is wired to the transducers, so it reports; the host holds the frame
//! file and the test record, so one comparison in servotest (not one in
//! every converter box's firmware) names the channel and both values, and
//! the record keeps what the hardware said.

use super::{DecodeError, HEADER_LEN, VERSION_2, header_of, u16_at, u32_at, u64_at};
use crate::frame::Frame;

/// Packet kind byte of a [`Description`] (version 2, front end to host,
/// the answer to `HELLO`).
pub const KIND_DESCRIPTION: u8 = 3;
/// The measuring channels a description carries, in wire order.
pub const CHANNELS: [&str; 3] = ["load", "stroke", "strain"];
/// One channel record, bytes.
pub const CHANNEL_LEN: usize = 80;
/// The valve record, bytes.
pub const VALVE_LEN: usize = 24;
/// Length of a description packet: header, 8 bytes of status, three
/// channel records, the valve record.
pub const DESCRIPTION_LEN: usize = HEADER_LEN + 8 + 3 * CHANNEL_LEN + VALVE_LEN;
/// Sensitivities and spans agree when within this fraction of each other:
/// the same decimal written another way, never another transducer.
pub const RELATIVE_TOLERANCE: f64 = 1e-9;

const UNIT_LEN: usize = 8;
const QUANTITY_LEN: usize = 16;
const SERIAL_LEN: usize = 32;

/// One measuring channel as the front end has it.
#[derive(Debug, Clone, PartialEq)]
pub struct ChannelDescription {
    /// False when the front end has no such channel (it reads 0 counts).
    pub present: bool,
    /// A/D converter resolution, bits (8 to 24 when present).
    pub bits: u8,
    /// +1, or -1 when the signal falls as the quantity rises.
    pub sign: i8,
    /// Engineering units per volt (positive).
    pub sensitivity: f64,
    /// Converter span, ± V.
    pub span_v: f64,
    /// The engineering unit (`kN`, `mm`), at most 8 bytes.
    pub unit: String,
    /// What it measures (`force`, `displacement`, `extension`, `pressure`),
    /// at most 16 bytes.
    pub quantity: String,
    /// The transducer's serial, at most 32 bytes; empty when the front end
    /// cannot tell (then it is not checked).
    pub serial: String,
}

/// The valve command output as the front end has it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ValveDescription {
    /// D/A converter resolution, bits (8 to 24).
    pub bits: u8,
    /// D/A span, ± V.
    pub span_v: f64,
    /// The command limit, ± V (the span when nothing limits below it).
    pub limit_v: f64,
}

/// A front end's status and channels: the version-2 answer to `HELLO`.
#[derive(Debug, Clone, PartialEq)]
pub struct Description {
    /// The front end's sample interval, µs.
    pub interval_us: u32,
    /// Status bits, see [`super::status`].
    pub status: u16,
    /// Load, stroke and strain, in [`CHANNELS`] order.
    pub channels: [ChannelDescription; 3],
    /// The valve.
    pub valve: ValveDescription,
}

/// Where a front end and a frame file disagree: the first differing field.
#[derive(Debug, Clone, PartialEq)]
pub struct Mismatch {
    /// `load`, `stroke`, `strain` or `valve`.
    pub channel: &'static str,
    /// The field (`sensitivity`, `bits`, ...).
    pub field: &'static str,
    /// The frame file's value, with its unit.
    pub frame: String,
    /// The front end's value, with its unit.
    pub front_end: String,
}

impl std::fmt::Display for Mismatch {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "channel {}: {} is {} in the frame file, {} at the front end",
            self.channel, self.field, self.frame, self.front_end
        )
    }
}

/// `s` cut to at most `n` bytes at a character boundary.
fn cut(s: &str, n: usize) -> &str {
    let mut end = s.len().min(n);
    while !s.is_char_boundary(end) {
        end -= 1;
    }
    &s[..end]
}

fn put_text(buf: &mut [u8], s: &str) {
    buf.fill(0);
    let s = cut(s, buf.len());
    buf[..s.len()].copy_from_slice(s.as_bytes());
}

fn text(b: &[u8], field: &'static str) -> Result<String, DecodeError> {
    let end = b.iter().position(|&c| c == 0).unwrap_or(b.len());
    if b[end..].iter().any(|&c| c != 0) {
        return Err(DecodeError::Field(field));
    }
    std::str::from_utf8(&b[..end])
        .map(str::to_string)
        .map_err(|_| DecodeError::Field(field))
}

fn f64_at(b: &[u8], i: usize) -> f64 {
    f64::from_bits(u64_at(b, i))
}

fn close(a: f64, b: f64) -> bool {
    a == b || (a - b).abs() <= RELATIVE_TOLERANCE * a.abs().max(b.abs())
}

impl ChannelDescription {
    fn absent() -> ChannelDescription {
        ChannelDescription {
            present: false,
            bits: 0,
            sign: 1,
            sensitivity: 0.0,
            span_v: 0.0,
            unit: String::new(),
            quantity: String::new(),
            serial: String::new(),
        }
    }

    fn encode(&self, b: &mut [u8]) {
        b.fill(0);
        b[0] = self.present as u8;
        b[1] = self.bits;
        b[2] = self.sign as u8;
        b[8..16].copy_from_slice(&self.sensitivity.to_bits().to_le_bytes());
        b[16..24].copy_from_slice(&self.span_v.to_bits().to_le_bytes());
        put_text(&mut b[24..32], &self.unit);
        put_text(&mut b[32..48], &self.quantity);
        put_text(&mut b[48..80], &self.serial);
    }

    fn parse(b: &[u8]) -> Result<ChannelDescription, DecodeError> {
        let present = match b[0] {
            0 => false,
            1 => true,
            _ => return Err(DecodeError::Field("present")),
        };
        let c = ChannelDescription {
            present,
            bits: b[1],
            sign: b[2] as i8,
            sensitivity: f64_at(b, 8),
            span_v: f64_at(b, 16),
            unit: text(&b[24..32], "unit")?,
            quantity: text(&b[32..48], "quantity")?,
            serial: text(&b[48..80], "serial")?,
        };
        if present {
            if !(8..=24).contains(&c.bits) {
                return Err(DecodeError::Field("bits"));
            }
            if c.sign != 1 && c.sign != -1 {
                return Err(DecodeError::Field("sign"));
            }
            if !(c.sensitivity > 0.0 && c.sensitivity.is_finite()) {
                return Err(DecodeError::Field("sensitivity"));
            }
            if !(c.span_v > 0.0 && c.span_v.is_finite()) {
                return Err(DecodeError::Field("span_v"));
            }
        }
        Ok(c)
    }

    /// The first field where `frame`'s channel `name` differs from this.
    fn mismatch(&self, name: &'static str, frame: &Frame) -> Option<Mismatch> {
        let m = |field, frame: String, front_end: String| {
            Some(Mismatch {
                channel: name,
                field,
                frame,
                front_end,
            })
        };
        let present = |p: bool| if p { "present" } else { "absent" }.to_string();
        let Some(ch) = frame.channel(name) else {
            return self
                .present
                .then(|| m("channel", present(false), present(true)))
                .flatten();
        };
        if !self.present {
            return m("channel", present(true), present(false));
        }
        let quantity = serde_json::to_value(ch.quantity)
            .ok()
            .and_then(|v| v.as_str().map(str::to_string))
            .unwrap_or_default();
        let unit = &ch.unit;
        let serial = cut(&ch.serial, SERIAL_LEN);
        if cut(&quantity, QUANTITY_LEN) != self.quantity {
            m("quantity", quantity, self.quantity.clone())
        } else if cut(unit, UNIT_LEN) != self.unit {
            m("unit", unit.clone(), self.unit.clone())
        } else if !close(ch.sensitivity, self.sensitivity) {
            m(
                "sensitivity",
                format!("{} {unit}/V", ch.sensitivity),
                format!("{} {}/V", self.sensitivity, self.unit),
            )
        } else if ch.sign != self.sign as i64 {
            m("sign", ch.sign.to_string(), self.sign.to_string())
        } else if ch.bits != self.bits as i64 {
            m(
                "bits",
                format!("{} bits", ch.bits),
                format!("{} bits", self.bits),
            )
        } else if !close(ch.span_v, self.span_v) {
            m(
                "span",
                format!("±{} V", ch.span_v),
                format!("±{} V", self.span_v),
            )
        } else if !self.serial.is_empty() && serial != self.serial {
            m("serial", serial.to_string(), self.serial.clone())
        } else {
            None
        }
    }
}

impl Description {
    /// What `frame`'s file says the front end has (what the emulator
    /// serving `frame` answers).
    pub fn of_frame(frame: &Frame, interval_us: u32, status: u16) -> Description {
        let ch = |name: &str| match frame.channel(name) {
            Some(c) => ChannelDescription {
                present: true,
                bits: c.bits.clamp(0, 255) as u8,
                sign: c.sign.clamp(-1, 1) as i8,
                sensitivity: c.sensitivity,
                span_v: c.span_v,
                unit: cut(&c.unit, UNIT_LEN).to_string(),
                quantity: serde_json::to_value(c.quantity)
                    .ok()
                    .and_then(|v| v.as_str().map(str::to_string))
                    .unwrap_or_default(),
                serial: cut(&c.serial, SERIAL_LEN).to_string(),
            },
            None => ChannelDescription::absent(),
        };
        Description {
            interval_us,
            status,
            channels: [ch(CHANNELS[0]), ch(CHANNELS[1]), ch(CHANNELS[2])],
            valve: ValveDescription {
                bits: frame.valve.bits.clamp(0, 255) as u8,
                span_v: frame.valve.span_v,
                limit_v: frame.valve.limit_v.unwrap_or(frame.valve.span_v),
            },
        }
    }

    /// What protocol version 1 fixes (docs/rig-protocol.md): 12-bit ±10 V
    /// converters, a load cell at 5 kN/V, a stroke LVDT at 5 mm/V and an
    /// extensometer at 0.25 mm/V, all positive in tension, the valve's
    /// 12-bit ±10 V D/A; no serials. The thesis's frame, `esh-thesis`.
    pub fn v1(interval_us: u32, status: u16) -> Description {
        let ch = |quantity: &str, unit: &str, sensitivity| ChannelDescription {
            present: true,
            bits: 12,
            sign: 1,
            sensitivity,
            span_v: 10.0,
            unit: unit.into(),
            quantity: quantity.into(),
            serial: String::new(),
        };
        Description {
            interval_us,
            status,
            channels: [
                ch("force", "kN", 5.0),
                ch("displacement", "mm", 5.0),
                ch("extension", "mm", 0.25),
            ],
            valve: ValveDescription {
                bits: 12,
                span_v: 10.0,
                limit_v: 10.0,
            },
        }
    }

    /// The first field where `frame`'s file and this description differ;
    /// `None` if they agree. The valve's limit is checked only against a
    /// frame that states one.
    pub fn mismatch(&self, frame: &Frame) -> Option<Mismatch> {
        for (c, name) in self.channels.iter().zip(CHANNELS) {
            if let Some(m) = c.mismatch(name, frame) {
                return Some(m);
            }
        }
        let (v, fv) = (&self.valve, &frame.valve);
        let m = |field, frame: String, front_end: String| {
            Some(Mismatch {
                channel: "valve",
                field,
                frame,
                front_end,
            })
        };
        if fv.bits != v.bits as i64 {
            m(
                "bits",
                format!("{} bits", fv.bits),
                format!("{} bits", v.bits),
            )
        } else if !close(fv.span_v, v.span_v) {
            m(
                "span",
                format!("±{} V", fv.span_v),
                format!("±{} V", v.span_v),
            )
        } else if let Some(l) = fv.limit_v
            && !close(l, v.limit_v)
        {
            m("limit", format!("±{l} V"), format!("±{} V", v.limit_v))
        } else {
            None
        }
    }

    /// Writes the packet (kind 3, version 2) into `buf`.
    pub fn encode(&self, buf: &mut [u8; DESCRIPTION_LEN]) {
        buf.fill(0);
        header_of(buf, VERSION_2, KIND_DESCRIPTION, DESCRIPTION_LEN);
        buf[8..12].copy_from_slice(&self.interval_us.to_le_bytes());
        buf[12..14].copy_from_slice(&self.status.to_le_bytes());
        buf[14] = CHANNELS.len() as u8;
        for (i, c) in self.channels.iter().enumerate() {
            let at = 16 + i * CHANNEL_LEN;
            c.encode(&mut buf[at..at + CHANNEL_LEN]);
        }
        let v = &mut buf[16 + 3 * CHANNEL_LEN..];
        v[0] = self.valve.bits;
        v[8..16].copy_from_slice(&self.valve.span_v.to_bits().to_le_bytes());
        v[16..24].copy_from_slice(&self.valve.limit_v.to_bits().to_le_bytes());
    }

    /// Parses a description whose header and length are checked.
    pub(super) fn parse(b: &[u8]) -> Result<Description, DecodeError> {
        if b[14] as usize != CHANNELS.len() {
            return Err(DecodeError::Field("channels"));
        }
        let ch = |i: usize| ChannelDescription::parse(&b[16 + i * CHANNEL_LEN..][..CHANNEL_LEN]);
        let v = &b[16 + 3 * CHANNEL_LEN..];
        let valve = ValveDescription {
            bits: v[0],
            span_v: f64_at(v, 8),
            limit_v: f64_at(v, 16),
        };
        if !(8..=24).contains(&valve.bits) {
            return Err(DecodeError::Field("valve bits"));
        }
        if !(valve.span_v > 0.0 && valve.span_v.is_finite()) {
            return Err(DecodeError::Field("valve span_v"));
        }
        if !(valve.limit_v > 0.0 && valve.limit_v <= valve.span_v) {
            return Err(DecodeError::Field("valve limit_v"));
        }
        Ok(Description {
            interval_us: u32_at(b, 8),
            status: u16_at(b, 12),
            channels: [ch(0)?, ch(1)?, ch(2)?],
            valve,
        })
    }

    /// The description for the test record.
    pub fn to_json(&self) -> serde_json::Value {
        let ch = |c: &ChannelDescription| {
            serde_json::json!({
                "present": c.present, "bits": c.bits, "sign": c.sign,
                "sensitivity": c.sensitivity, "span_v": c.span_v,
                "unit": c.unit, "quantity": c.quantity, "serial": c.serial,
            })
        };
        let mut o = serde_json::Map::new();
        for (c, name) in self.channels.iter().zip(CHANNELS) {
            o.insert(name.into(), ch(c));
        }
        o.insert(
            "valve".into(),
            serde_json::json!({
                "bits": self.valve.bits, "span_v": self.valve.span_v, "limit_v": self.valve.limit_v,
            }),
        );
        serde_json::Value::Object(o)
    }
}
