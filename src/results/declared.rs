//! The declaration types: a result ([`Declared`]), a family of them
//! ([`Family`]), where it is shown ([`Group`]), how a report rounds it
//! ([`Rounding`]) and what makes it valid ([`Check`]).

use std::fmt::Display;

use crate::record::ResultValue;

/// Where a result is shown (`analysis::present`), in the order shown.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Group {
    /// Tensile properties (ISO 6892-1), in the order a report lists them.
    Tensile,
    /// Fatigue life.
    Life,
    /// Stiffness and modulus from the load-stroke loops.
    Stiffness,
    /// How well the load followed its demand.
    Tracking,
    /// The amplitude control's results (`exec::amplitude`).
    AmplitudeControl,
    /// The controller's final gains.
    Controller,
    /// A hardware link's counts and latency.
    Link,
    /// The analysis's flags (value 1 = raised).
    Checks,
    /// Everything else the record keeps.
    Other,
    /// Settings the record keeps as results: what the test was asked to do
    /// or started from, not what it measured.
    Inputs,
}

impl Group {
    /// The group's title as shown.
    pub fn title(self) -> &'static str {
        match self {
            Group::Tensile => "tensile properties",
            Group::Life => "life",
            Group::Stiffness => "stiffness",
            Group::Tracking => "tracking",
            Group::AmplitudeControl => "amplitude control",
            Group::Controller => "controller",
            Group::Link => "link",
            Group::Checks => "checks (1 = raised)",
            Group::Other => "other",
            Group::Inputs => "inputs (settings, not results)",
        }
    }

    /// Whether the group's rows are shown in declaration order (else in
    /// the record's order).
    pub fn ranked(self) -> bool {
        matches!(
            self,
            Group::Tensile | Group::Life | Group::Stiffness | Group::Tracking
        )
    }
}

/// How a report rounds a result (ISO 6892-1:2019 clause 22); stored values
/// are never rounded.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Rounding {
    /// Shown as the analysis gives it (five significant digits).
    None,
    /// Rounded to the nearest multiple of the step, in the result's unit.
    ToMultiple(f64),
}

/// A validity check of one result (the verdict's, `analysis::verdict`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Check {
    /// The value is finite (every result).
    Finite,
    /// The value is at least this.
    AtLeast(f64),
    /// The value is at most this.
    AtMost(f64),
    /// The result is absent: a flag whose presence voids the test.
    Absent,
}

impl Check {
    /// Whether a stored `value` passes the check.
    pub fn passes(self, value: f64) -> bool {
        match self {
            Check::Finite => value.is_finite(),
            Check::AtLeast(x) => value >= x,
            Check::AtMost(x) => value <= x,
            Check::Absent => false,
        }
    }
}

/// One declared result.
#[derive(Debug, PartialEq)]
pub struct Declared {
    /// The stored name (a family's pattern holds `{}` for its parameter).
    pub name: &'static str,
    /// The stored unit (`MPa`, `V^2 s`, `1`, `flag`).
    pub unit: &'static str,
    /// The symbol a report shows (`Rp0.2`); the name when it has none.
    pub label: &'static str,
    /// Where it is shown.
    pub group: Group,
    /// The ISO clause, thesis equation or servotest's own definition.
    pub source: &'static str,
    /// The flags that qualify it: a flagged result is shown with them.
    pub flags: &'static [&'static Declared],
    /// How a report rounds it.
    pub rounding: Rounding,
    /// Its validity checks.
    pub checks: &'static [Check],
}

/// The checks every result has.
const FINITE: &[Check] = &[Check::Finite];

impl Declared {
    /// A result `name` in `unit`, shown in `group`, from `source`; no
    /// flags, no rounding, finite.
    pub const fn new(
        name: &'static str,
        unit: &'static str,
        group: Group,
        source: &'static str,
    ) -> Declared {
        Declared {
            name,
            unit,
            label: name,
            group,
            source,
            flags: &[],
            rounding: Rounding::None,
            checks: FINITE,
        }
    }

    /// A flag (value 1, unit `flag`) raised by `source`.
    pub const fn flag(name: &'static str, source: &'static str) -> Declared {
        Declared::new(name, "flag", Group::Checks, source)
    }

    /// With the report symbol `label`.
    pub const fn label(mut self, label: &'static str) -> Declared {
        self.label = label;
        self
    }

    /// With the flags that qualify it.
    pub const fn flags(mut self, flags: &'static [&'static Declared]) -> Declared {
        self.flags = flags;
        self
    }

    /// With a report's rounding rule.
    pub const fn rounding(mut self, r: Rounding) -> Declared {
        self.rounding = r;
        self
    }

    /// With its validity checks (include [`Check::Finite`] where it applies).
    pub const fn checks(mut self, c: &'static [Check]) -> Declared {
        self.checks = c;
        self
    }

    /// The first of its checks that a stored `value` fails.
    pub fn failed_check(&self, value: f64) -> Option<Check> {
        self.checks.iter().copied().find(|c| !c.passes(value))
    }

    /// Its value among `results` (the first of that name), if stored.
    pub fn in_results(&self, results: &[ResultValue]) -> Option<f64> {
        results
            .iter()
            .find(|r| r.name == self.name)
            .map(|r| r.value)
    }

    /// Whether `name` is this declaration's stored name.
    pub fn is(&self, name: &str) -> bool {
        self.name == name
    }
}

/// What a family's parameter may be.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Param {
    /// A count from 1 (`block_{n}_cycles`).
    Index,
    /// A decimal number (`rp{pct}_mpa`).
    Number,
    /// A lowercase word with underscores (`limit_{name}_trips`).
    Word,
}

impl Param {
    fn accepts(self, s: &str) -> bool {
        !s.is_empty()
            && s.chars().all(|c| match self {
                Param::Index => c.is_ascii_digit(),
                Param::Number => c.is_ascii_digit() || c == '.',
                Param::Word => c.is_ascii_lowercase() || c.is_ascii_digit() || c == '_',
            })
    }
}

/// A family of results whose name holds a parameter (a block number, a
/// limit name, an offset): one declaration, its members built by
/// [`Family::name`].
#[derive(Debug, PartialEq)]
pub struct Family {
    /// The declaration; its name holds `{}` where the parameter goes.
    pub declared: Declared,
    /// What the parameter may be.
    pub param: Param,
}

impl Family {
    /// The family `declared` (name with `{}`) of parameter kind `param`.
    pub const fn new(param: Param, declared: Declared) -> Family {
        Family { declared, param }
    }

    fn split(&self) -> (&'static str, &'static str) {
        self.declared
            .name
            .split_once("{}")
            .expect("a family's name holds {}")
    }

    /// The stored name of the member for `param`.
    pub fn name(&self, param: impl Display) -> String {
        let (head, tail) = self.split();
        format!("{head}{param}{tail}")
    }

    /// The member for `param` of `value`, in the declared unit.
    pub fn of(&self, param: impl Display, value: f64) -> ResultValue {
        self.of_unit(param, value, self.declared.unit)
    }

    /// The member for `param` of `value` in `unit`, for a family whose unit
    /// is its member's own (the gains: `GainSlot::unit`).
    pub fn of_unit(&self, param: impl Display, value: f64, unit: &str) -> ResultValue {
        ResultValue {
            name: self.name(param),
            value,
            unit: unit.into(),
        }
    }

    /// Whether `name` is a member of the family.
    pub fn matches(&self, name: &str) -> bool {
        let (head, tail) = self.split();
        name.len() > head.len() + tail.len()
            && name.starts_with(head)
            && name.ends_with(tail)
            && self
                .param
                .accepts(&name[head.len()..name.len() - tail.len()])
    }
}
