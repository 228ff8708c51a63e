//! `servotest frames`: the frame definitions found (`frames/`), one line
//! each, or every field as JSON. The library loads and lists
//! (`servotest::frame::list`); this file prints.

use anyhow::Result;

use super::common::definitions;

/// `frames`: id, load channel, converter bits, what is behind the frame,
/// where it was found, and its description.
pub fn frames(json: bool) -> Result<()> {
    let list = servotest::frame::list(definitions().dirs("frames"))?;
    if json {
        let v: Vec<_> = list
            .iter()
            .map(|(f, origin)| {
                let mut v = serde_json::to_value(f).unwrap_or_default();
                v["behind"] = serde_json::json!(f.behind());
                v["origin"] = serde_json::json!(origin.as_str());
                v
            })
            .collect();
        outln!("{}", serde_json::to_string_pretty(&v)?);
        return Ok(());
    }
    outln!(
        "{:<14} {:>12} {:>10} {:>5}  {:<22} {:<8} description",
        "id",
        "load kN",
        "kN/V",
        "bits",
        "behind",
        "from"
    );
    for (f, origin) in &list {
        let (capacity, sensitivity, bits) = match f.channel("load") {
            Some(c) => (
                format!("±{}", c.capacity),
                c.sensitivity.to_string(),
                c.bits.to_string(),
            ),
            None => ("-".into(), "-".into(), f.valve.bits.to_string()),
        };
        outln!(
            "{:<14} {:>12} {:>10} {:>5}  {:<22} {:<8} {}",
            f.id,
            capacity,
            sensitivity,
            bits,
            f.behind(),
            origin.as_str(),
            f.description
        );
    }
    Ok(())
}
