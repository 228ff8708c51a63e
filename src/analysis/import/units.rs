//! Units of an export's columns and metadata: the names a units row
//! (`(mm/mm)`, `[MPa]`, `kN`), a header (`Force (kN)`) or a metadata row
//! may carry, each with its factor to servotest's units (strain 1, MPa, N,
//! mm, mm^2).
//!
//! Factors: 1 ksi = 6.894757 MPa and 1 psi = 0.006894757 MPa (NIST SP 811,
//! B.8: 1 lbf/in^2 = 6.894757 kPa); 1 lbf = 4.448222 N (NIST SP 811); 1 in
//! = 25.4 mm (exact); 1 kgf = 9.80665 N (exact, standard gravity).

use super::MPA_PER_KSI;

/// What a column or a metadata value measures.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Quantity {
    /// Engineering strain; factor to a dimensionless ratio.
    Strain,
    /// Stress; factor to MPa.
    Stress,
    /// Force; factor to N.
    Force,
    /// Length (extension, dimensions); factor to mm.
    Length,
    /// Area; factor to mm^2.
    Area,
}

impl Quantity {
    /// `strain`, `stress`, ...
    pub fn name(self) -> &'static str {
        match self {
            Quantity::Strain => "strain",
            Quantity::Stress => "stress",
            Quantity::Force => "force",
            Quantity::Length => "length",
            Quantity::Area => "area",
        }
    }

    /// The accepted unit names, for messages.
    pub fn allowed(self) -> &'static str {
        match self {
            Quantity::Strain => "mm/mm, in/in, m/m, 1, -, %",
            Quantity::Stress => "MPa, N/mm^2, GPa, kPa, Pa, ksi, psi",
            Quantity::Force => "N, kN, MN, lbf, kip, kgf",
            Quantity::Length => "mm, cm, m, um, in",
            Quantity::Area => "mm^2, cm^2, m^2, in^2",
        }
    }
}

/// The accepted unit names of the quantity named `quantity` (`stress`, ...).
pub fn allowed(quantity: &str) -> &'static str {
    [
        Quantity::Strain,
        Quantity::Stress,
        Quantity::Force,
        Quantity::Length,
        Quantity::Area,
    ]
    .into_iter()
    .find(|q| q.name() == quantity)
    .map_or("", Quantity::allowed)
}

/// A unit: its name as servotest prints it and its factor to servotest's unit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Unit {
    /// Canonical name (`MPa`, `mm/mm`, `%`, ...).
    pub name: &'static str,
    /// Factor to strain (1), MPa, N, mm or mm^2.
    pub factor: f64,
}

const STRAIN: &[(&str, &str, f64)] = &[
    ("mm/mm", "mm/mm", 1.0),
    ("in/in", "in/in", 1.0),
    ("m/m", "m/m", 1.0),
    ("1", "1", 1.0),
    ("-", "1", 1.0),
    ("%", "%", 0.01),
    ("pct", "%", 0.01),
];

const STRESS: &[(&str, &str, f64)] = &[
    ("mpa", "MPa", 1.0),
    ("n/mm^2", "MPa", 1.0),
    ("n/mm2", "MPa", 1.0),
    ("n/mm²", "MPa", 1.0),
    ("gpa", "GPa", 1e3),
    ("kpa", "kPa", 1e-3),
    ("pa", "Pa", 1e-6),
    ("ksi", "ksi", MPA_PER_KSI),
    ("psi", "psi", MPA_PER_KSI * 1e-3),
];

const FORCE: &[(&str, &str, f64)] = &[
    ("n", "N", 1.0),
    ("kn", "kN", 1e3),
    ("mn", "MN", 1e6),
    ("lbf", "lbf", 4.448_222),
    ("kip", "kip", 4_448.222),
    ("kgf", "kgf", 9.806_65),
];

const LENGTH: &[(&str, &str, f64)] = &[
    ("mm", "mm", 1.0),
    ("cm", "cm", 10.0),
    ("m", "m", 1e3),
    ("um", "um", 1e-3),
    ("µm", "um", 1e-3),
    ("in", "in", 25.4),
];

const AREA: &[(&str, &str, f64)] = &[
    ("mm^2", "mm^2", 1.0),
    ("mm2", "mm^2", 1.0),
    ("mm²", "mm^2", 1.0),
    ("cm^2", "cm^2", 100.0),
    ("cm2", "cm^2", 100.0),
    ("cm²", "cm^2", 100.0),
    ("m^2", "m^2", 1e6),
    ("m2", "m^2", 1e6),
    ("m²", "m^2", 1e6),
    ("in^2", "in^2", 645.16),
    ("in2", "in^2", 645.16),
    ("in²", "in^2", 645.16),
];

/// The text of a unit cell without its brackets and spaces: `(mm/mm)` ->
/// `mm/mm`, `[ MPa ]` -> `MPa`.
pub fn strip(cell: &str) -> &str {
    let t = cell.trim();
    let t = t
        .strip_prefix('(')
        .and_then(|s| s.strip_suffix(')'))
        .or_else(|| t.strip_prefix('[').and_then(|s| s.strip_suffix(']')))
        .unwrap_or(t);
    t.trim()
}

/// The unit of `quantity` named by `cell` (brackets allowed, case ignored).
pub fn parse(quantity: Quantity, cell: &str) -> Option<Unit> {
    let table = match quantity {
        Quantity::Strain => STRAIN,
        Quantity::Stress => STRESS,
        Quantity::Force => FORCE,
        Quantity::Length => LENGTH,
        Quantity::Area => AREA,
    };
    let key = strip(cell).to_lowercase().replace(' ', "");
    table
        .iter()
        .find(|(k, _, _)| *k == key)
        .map(|&(_, name, factor)| Unit { name, factor })
}

/// True if `cell` names a unit of any quantity, or is bracketed like one
/// (`(s)`, `[V]`): what makes a row after the header a units row.
pub fn looks_like_unit(cell: &str) -> bool {
    let t = cell.trim();
    let bracketed =
        (t.starts_with('(') && t.ends_with(')')) || (t.starts_with('[') && t.ends_with(']'));
    bracketed
        || [
            Quantity::Strain,
            Quantity::Stress,
            Quantity::Force,
            Quantity::Length,
            Quantity::Area,
        ]
        .iter()
        .any(|&q| parse(q, t).is_some())
}

/// The unit written at the end of a header cell, `Force (kN)` or
/// `Stress [MPa]`, if it is one of `quantity`'s.
pub fn in_header(quantity: Quantity, header: &str) -> Option<Unit> {
    let h = header.trim();
    let open = match h.chars().last()? {
        ')' => '(',
        ']' => '[',
        _ => return None,
    };
    let at = h.rfind(open)?;
    parse(quantity, &h[at..])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn units_by_name() {
        assert_eq!(parse(Quantity::Strain, "(mm/mm)").unwrap().factor, 1.0);
        assert_eq!(parse(Quantity::Strain, " [%] ").unwrap().factor, 0.01);
        assert_eq!(parse(Quantity::Stress, "(N/mm²)").unwrap().name, "MPa");
        assert_eq!(parse(Quantity::Force, "kN").unwrap().factor, 1e3);
        assert_eq!(parse(Quantity::Length, "(in)").unwrap().factor, 25.4);
        assert_eq!(parse(Quantity::Area, "mm^2").unwrap().factor, 1.0);
        assert!(parse(Quantity::Force, "(MPa)").is_none());
        assert!(looks_like_unit("(s)") && looks_like_unit("MPa") && !looks_like_unit("abc"));
        assert_eq!(in_header(Quantity::Force, "Force (kN)").unwrap().name, "kN");
        assert!(in_header(Quantity::Strain, "Tensile strain (Strain 1)").is_none());
    }
}
