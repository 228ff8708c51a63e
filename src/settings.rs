//! Settings that check themselves: each component's table of a procedure
//! or a frame (`[mcs]`, `[pi]`, `[pdfb]`, `[rig]`, `[actuator]`) says
//! what its values may be in [`Settings::check`], in the component's own
//! module. The file that holds the table (`procedure::validate`,
//! `frame::validate`) only adds the file, the line and the table's name, so
//! a new controller or rig brings its checks with it.

/// A bad value of a settings table: the key within the table and what is
/// allowed.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SettingError {
    /// The key, relative to the table (`ts_s`, `pressure_drop.to_mpa`).
    pub key: String,
    /// What is wrong and what is allowed.
    pub message: String,
}

impl SettingError {
    /// An error at `key` with `message`.
    pub fn new(key: &str, message: impl Into<String>) -> SettingError {
        SettingError {
            key: key.to_string(),
            message: message.into(),
        }
    }
}

/// A settings table that validates its own values.
pub trait Settings {
    /// The table's name in a procedure file (`mcs`).
    const TABLE: &'static str;
    /// Keys older files and records write for a key of today's, as
    /// `(key, old keys)`: serde accepts them (`alias`); a `--set` of one
    /// replaces the others, and the frame's tuning knows them as one.
    const KEY_ALIASES: &'static [(&'static str, &'static [&'static str])] = &[];
    /// Checks every value for a loop at `interval_s`, s.
    fn check(&self, interval_s: f64) -> Result<(), SettingError>;
}

/// `v` is a positive finite number.
pub fn positive(key: &str, v: f64) -> Result<(), SettingError> {
    if v > 0.0 && v.is_finite() {
        Ok(())
    } else {
        Err(SettingError::new(
            key,
            format!("must be a positive number, got {v}"),
        ))
    }
}

/// `v` is a finite number >= 0 (`unit` follows the bound in the message:
/// `" V"`, `" s"` or `""`).
pub fn non_negative(key: &str, v: f64, unit: &str) -> Result<(), SettingError> {
    if v >= 0.0 && v.is_finite() {
        Ok(())
    } else {
        Err(SettingError::new(
            key,
            format!("must be >= 0{unit}, got {v}"),
        ))
    }
}

/// `v` is at most `max` (`why` says where the bound comes from).
pub fn at_most(key: &str, v: f64, max: f64, why: &str) -> Result<(), SettingError> {
    if v <= max {
        return Ok(());
    }
    // 1e300 as written, not as 301 digits.
    let got = if v.abs() >= 1e9 {
        format!("{v:e}")
    } else {
        v.to_string()
    };
    Err(SettingError::new(
        key,
        format!("must be at most {max} ({why}), got {got}"),
    ))
}

/// Today's name of `key` of a `T` table (an old key from
/// [`Settings::KEY_ALIASES`] maps to the key it stands for).
pub fn canonical_key<T: Settings>(key: &str) -> &str {
    T::KEY_ALIASES
        .iter()
        .find(|(_, old)| old.contains(&key))
        .map_or(key, |(new, _)| new)
}
