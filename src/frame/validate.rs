//! The checks a frame definition must pass when it loads: the id and loop
//! interval, each channel's transducer and converter, the valve, the
//! frame's capacity within its transducers' range, exactly one of a
//! physical model or a link, and `[sources]` naming values of the file.
//! Each error names the file, the line and the field.

use std::path::Path;

use super::{Channel, Frame, Quantity};
use crate::control::{McsSettings, PdfbSettings, PiSettings};
use crate::error::DefinitionError;
use crate::settings::Settings;

/// The converter resolutions allowed, bits.
const BITS: std::ops::RangeInclusive<i64> = 8..=24;
/// The loop intervals allowed, s (as a procedure's `interval_s`).
const INTERVAL_S: std::ops::RangeInclusive<f64> = 1e-5..=1.0;
/// The largest converter span allowed, ± V (industrial conditioners give
/// ±10 V; anything beyond ±50 V is a typing error).
const MAX_SPAN_V: f64 = 50.0;
/// The channels with a conventional name and the quantity each must be.
const NAMED: [(&str, Quantity); 3] = [
    ("load", Quantity::Force),
    ("stroke", Quantity::Displacement),
    ("strain", Quantity::Extension),
];

impl Frame {
    pub(super) fn validate(
        &self,
        table: &toml::Table,
        file: &Path,
        text: &str,
    ) -> Result<(), DefinitionError> {
        let err = |field: &str, msg: String| DefinitionError::field(file, text, field, msg);
        if self.id.trim().is_empty() || self.id.chars().any(|c| c.is_whitespace() || c.is_control())
        {
            return Err(err(
                "id",
                format!(
                    "must be a non-empty id without spaces (the lab store's frame id), got {:?}",
                    self.id
                ),
            ));
        }
        if !(INTERVAL_S.contains(&self.interval_s)) {
            return Err(err(
                "interval_s",
                format!("must be in [1e-5, 1] s, got {}", self.interval_s),
            ));
        }
        if self.channels.is_empty() {
            return Err(err(
                "channels",
                "needs at least one channel ([channels.load], ...)".into(),
            ));
        }
        for (name, c) in &self.channels {
            check_channel(name, c).map_err(|(k, m)| err(&format!("channels.{name}.{k}"), m))?;
        }
        self.validate_valve(file, text)?;
        self.validate_tuning(file, text)?;
        self.validate_capacity(file, text)?;
        self.validate_behind(file, text)?;
        validate_sources(self, table, file, text)
    }

    fn validate_tuning(&self, file: &Path, text: &str) -> Result<(), DefinitionError> {
        let err = |field: &str, msg: String| DefinitionError::field(file, text, field, msg);
        let t = &self.tuning;
        match (t.load_unit_kn, self.channels.contains_key("load")) {
            (None, true) => {
                return Err(err(
                    "tuning.load_unit_kn",
                    "is required on a frame with a load channel: the load per unit of the load loop's signal, kN (5 on esh-thesis, the thesis's 1 V of load)".into(),
                ));
            }
            (Some(u), _) if !(u.is_finite() && u > 0.0) => {
                return Err(err(
                    "tuning.load_unit_kn",
                    format!("must be a positive number of kN, got {u}"),
                ));
            }
            _ => {}
        }
        if !(t.stroke_unit_mm.is_finite() && t.stroke_unit_mm > 0.0) {
            return Err(err(
                "tuning.stroke_unit_mm",
                format!("must be a positive number of mm, got {}", t.stroke_unit_mm),
            ));
        }
        let d = self.interval_s;
        tuning_table::<PiSettings>("pi", &t.pi, d, file, text)?;
        tuning_table::<McsSettings>("mcs", &t.mcs, d, file, text)?;
        // The position loop is a P+I on stroke: its keys are [pi]'s.
        tuning_table::<PiSettings>("position", &t.position, d, file, text)?;
        tuning_table::<PdfbSettings>("pdfb", &t.pdfb, d, file, text)
    }

    fn validate_valve(&self, file: &Path, text: &str) -> Result<(), DefinitionError> {
        let err = |field: &str, msg: String| DefinitionError::field(file, text, field, msg);
        let v = &self.valve;
        if !(v.span_v > 0.0 && v.span_v <= MAX_SPAN_V) {
            return Err(err(
                "valve.span_v",
                format!("must be in (0, {MAX_SPAN_V}] V, got {}", v.span_v),
            ));
        }
        if !BITS.contains(&v.bits) {
            return Err(err(
                "valve.bits",
                format!("must be 8 to 24 bits, got {}", v.bits),
            ));
        }
        if let Some(l) = v.limit_v
            && !(l > 0.0 && l <= v.span_v)
        {
            return Err(err(
                "valve.limit_v",
                format!("must be in (0, span_v = {}] V, got {l}", v.span_v),
            ));
        }
        Ok(())
    }

    fn validate_capacity(&self, file: &Path, text: &str) -> Result<(), DefinitionError> {
        let err = |field: &str, msg: String| DefinitionError::field(file, text, field, msg);
        let within = |key: &str, v: f64, unit: &str, channel: &str| {
            if !(v > 0.0 && v.is_finite()) {
                return Err(err(key, format!("must be positive {unit}, got {v}")));
            }
            match self.channel(channel) {
                Some(c) if v > c.capacity => Err(err(
                    key,
                    format!(
                        "must be at most the {channel} transducer's capacity, {} {unit}, got {v}",
                        c.capacity
                    ),
                )),
                _ => Ok(()),
            }
        };
        if let Some(f) = self.capacity.force_kn {
            if self.channel("load").is_none() {
                return Err(err(
                    "capacity.force_kn",
                    "needs a [channels.load] load cell to hold the frame to it".into(),
                ));
            }
            within("capacity.force_kn", f, "kN", "load")?;
        }
        within(
            "capacity.stroke_mm",
            self.capacity.stroke_mm,
            "mm",
            "stroke",
        )
    }

    fn validate_behind(&self, file: &Path, text: &str) -> Result<(), DefinitionError> {
        let err = |field: &str, msg: String| DefinitionError::field(file, text, field, msg);
        match (&self.model, &self.link) {
            (Some(_), Some(_)) => Err(err(
                "link",
                "a frame has either a [model] or a [link] behind it, not both".into(),
            )),
            (None, None) => Err(DefinitionError::other(
                file,
                "says nothing behind the frame: add a [model] (kind = \"esh\", \"nominal\" or \"actuator\") or a [link] (url = \"udp://HOST:PORT\")",
            )),
            (Some(m), None) => {
                m.check()
                    .map_err(|(k, msg)| err(&format!("model.{k}"), msg))?;
                for c in m.channels() {
                    if self.channel(c).is_none() {
                        return Err(err(
                            "channels",
                            format!(
                                "model `{}` reports the channels {}: [channels.{c}] is missing",
                                m.kind(),
                                m.channels().join(", ")
                            ),
                        ));
                    }
                }
                Ok(())
            }
            (None, Some(l)) => check_url(&l.url).map_err(|m| err("link.url", m)),
        }
    }
}

/// Checks one channel; Err((key within the channel, message)).
fn check_channel(name: &str, c: &Channel) -> Result<(), (&'static str, String)> {
    if let Some((_, q)) = NAMED.iter().find(|(n, _)| *n == name)
        && c.quantity != *q
    {
        return Err((
            "quantity",
            format!(
                "the `{name}` channel measures {}, got {}",
                q.as_str(),
                c.quantity.as_str()
            ),
        ));
    }
    if c.unit != c.quantity.unit() {
        return Err((
            "unit",
            format!(
                "a {} channel is in {}, got {:?}",
                c.quantity.as_str(),
                c.quantity.unit(),
                c.unit
            ),
        ));
    }
    for (key, v) in [("transducer_id", &c.transducer_id), ("serial", &c.serial)] {
        if v.trim().is_empty() {
            return Err((key, "must not be empty".into()));
        }
    }
    let u = &c.unit;
    if !(c.capacity > 0.0 && c.capacity.is_finite()) {
        return Err((
            "capacity",
            format!("must be positive {u}, got {}", c.capacity),
        ));
    }
    if !(c.sensitivity > 0.0 && c.sensitivity.is_finite()) {
        return Err((
            "sensitivity",
            format!(
                "must be positive {u}/V (a reversed signal is sign = -1), got {}",
                c.sensitivity
            ),
        ));
    }
    if c.sign != 1 && c.sign != -1 {
        return Err(("sign", format!("must be 1 or -1, got {}", c.sign)));
    }
    if !BITS.contains(&c.bits) {
        return Err(("bits", format!("must be 8 to 24 bits, got {}", c.bits)));
    }
    if !(c.span_v > 0.0 && c.span_v <= MAX_SPAN_V) {
        return Err((
            "span_v",
            format!("must be in (0, {MAX_SPAN_V}] V, got {}", c.span_v),
        ));
    }
    if !(c.noise_v >= 0.0 && c.noise_v < c.span_v) {
        return Err((
            "noise_v",
            format!("must be in [0, span_v = {}) V, got {}", c.span_v, c.noise_v),
        ));
    }
    // The transducer's capacity must fit on the converter (with a
    // relative tolerance for the decimal product).
    let range = c.converter_range();
    if c.capacity > range * (1.0 + 1e-12) {
        return Err((
            "capacity",
            format!(
                "must be at most sensitivity x span_v = {range} {u} (what the converter carries), got {}",
                c.capacity
            ),
        ));
    }
    Ok(())
}

/// Checks a link's `udp://HOST:PORT`.
fn check_url(url: &str) -> Result<(), String> {
    let bad = || format!("must be udp://HOST:PORT with a port 1-65535, got {url:?}");
    let rest = url.strip_prefix("udp://").ok_or_else(bad)?;
    let (host, port) = rest.rsplit_once(':').ok_or_else(bad)?;
    match port.parse::<u16>() {
        Ok(p) if p > 0 && !host.is_empty() && !host.contains('/') => Ok(()),
        _ => Err(bad()),
    }
}

/// Checks `[tuning.NAME]` (`t`) as a `T` table: its keys are `T`'s, and
/// over `T`'s defaults its values pass `T`'s own checks at the frame's
/// loop interval `interval_s`.
fn tuning_table<T: Settings + serde::de::DeserializeOwned>(
    name: &str,
    t: &toml::Table,
    interval_s: f64,
    file: &Path,
    text: &str,
) -> Result<(), DefinitionError> {
    if t.is_empty() {
        return Ok(());
    }
    let at = |key: &str| format!("tuning.{name}.{key}");
    let settings: T = toml::Value::Table(t.clone())
        .try_into()
        .map_err(|e: toml::de::Error| {
            let m = e.message().trim().to_string();
            // "unknown field `x`, expected ...": the field is `x`.
            let key = m
                .strip_prefix("unknown field `")
                .and_then(|r| r.split('`').next())
                .map_or_else(|| format!("tuning.{name}"), at);
            DefinitionError::field(
                file,
                text,
                &key,
                format!("{m} (the keys of a procedure's [{}])", T::TABLE),
            )
        })?;
    settings
        .check(interval_s)
        .map_err(|e| DefinitionError::field(file, text, &at(&e.key), e.message))
}

/// Checks that every `[sources]` key names a value or a table of the file
/// (`channels.load.sensitivity`, `model`): a key naming nothing is a typo
/// that would leave a value unsourced.
fn validate_sources(
    frame: &Frame,
    table: &toml::Table,
    file: &Path,
    text: &str,
) -> Result<(), DefinitionError> {
    for key in frame.sources.keys() {
        let mut at: Option<&toml::Value> = None;
        let mut t = Some(table);
        for part in key.split('.') {
            at = t.and_then(|t| t.get(part));
            t = at.and_then(|v| v.as_table());
        }
        if at.is_none() || key.starts_with("sources") {
            return Err(DefinitionError::field(
                file,
                text,
                &format!("sources.{key}"),
                "names no value of the frame; a key is a value's dotted path (`interval_s`, `channels.load.sensitivity`, `model.piston_area_mm2`) or a table's (`valve`)",
            ));
        }
    }
    Ok(())
}
