//! The declared results: every result servotest stores or reads, declared
//! once with its stored name, unit, group, source (the ISO clause or
//! thesis equation it comes from), the flags that qualify it, its rounding
//! rule for a report and its validity checks (OpenHTF's measurements
//! declared up front with validators).
//!
//! Analysis produces results through these declarations
//! ([`ResultValue::of`], [`Family::of`]); everything else finds a stored
//! result through them ([`Declared::in_results`], [`lookup`]). A name in an
//! old record that no declaration knows still loads: [`lookup`] gives
//! `None` and the result is shown as stored. Stored values stay unrounded.

mod declared;
mod names;
mod run;

pub use declared::{Check, Declared, Family, Group, Param, Rounding};
pub use names::*;
pub use run::*;

use crate::record::ResultValue;

impl ResultValue {
    /// The result `d` = `value`, in `d`'s unit.
    pub fn of(d: &Declared, value: f64) -> ResultValue {
        debug_assert!(!d.name.contains("{}"), "{} is a family", d.name);
        ResultValue {
            name: d.name.into(),
            value,
            unit: d.unit.into(),
        }
    }

    /// The declaration of this result, if any ([`lookup`]).
    pub fn declared(&self) -> Option<&'static Declared> {
        lookup(&self.name)
    }
}

/// Every single (non-family) declaration, in the order results are shown
/// (each file's list, `DECLARED`, in turn).
pub fn all() -> impl Iterator<Item = &'static Declared> {
    names::DECLARED.iter().chain(run::DECLARED).copied()
}

/// Every family, in the order their members are shown.
pub fn families() -> impl Iterator<Item = &'static Family> {
    run::FAMILIES.iter().copied()
}

/// The declaration of the stored `name`: a single result, else the family
/// it belongs to; `None` for a name no declaration knows (an old record's).
pub fn lookup(name: &str) -> Option<&'static Declared> {
    all()
        .find(|d| d.name == name)
        .or_else(|| families().find(|f| f.matches(name)).map(|f| &f.declared))
}

/// The position of a declaration in [`all`] (families after every single
/// result, in [`families`] order): the order results are shown in.
pub fn rank(d: &Declared) -> usize {
    all()
        .chain(families().map(|f| &f.declared))
        .position(|x| std::ptr::eq(x, d))
        .unwrap_or(usize::MAX)
}

/// The groups of names no declaration knows (an old record's), by prefix.
const UNKNOWN_PREFIXES: [(&str, Group); 4] = [
    ("amplitude_control_", Group::AmplitudeControl),
    ("final_gain_", Group::Controller),
    ("link_", Group::Link),
    ("flag_", Group::Checks),
];

/// The group a stored `name` is shown in: its declaration's; for an
/// unknown name, the group of its prefix, else [`Group::Other`].
pub fn group_of(name: &str) -> Group {
    lookup(name).map_or_else(
        || {
            UNKNOWN_PREFIXES
                .iter()
                .find(|(p, _)| name.starts_with(p))
                .map_or(Group::Other, |(_, g)| *g)
        },
        |d| d.group,
    )
}

#[cfg(test)]
mod tests;
