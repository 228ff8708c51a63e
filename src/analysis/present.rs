//! How a test's results are shown to a technician (`show`, `run`,
//! `report`): grouped, the test's purpose first (tensile properties for a
//! tensile test, life for a fatigue test, stiffness otherwise), in the
//! units of the trade (kN, MPa, %, cycles), integers as integers, and the
//! settings the record keeps beside its results (inputs) apart from them.
//! The stored names, values and units (and `--json`) are unchanged.

use crate::record::ResultValue;
use crate::results::{self as res, Declared, Group};

/// One group of results, in the order shown.
#[derive(Debug, Clone, PartialEq)]
pub struct ResultGroup {
    /// What the group holds (`tensile properties`, `life`, `inputs`, ...).
    pub title: &'static str,
    /// Its rows, in the order shown.
    pub rows: Vec<ShownResult>,
}

/// One result as shown.
#[derive(Debug, Clone, PartialEq)]
pub struct ShownResult {
    /// The stored name.
    pub name: String,
    /// The value as text (`-` when not finite).
    pub value: String,
    /// The unit shown (`cycles`, `%`, `kN`; empty for a pure number).
    pub unit: String,
}

/// The results of one test, grouped and formatted (module doc). The groups
/// and their order are the declarations' (`results::Group`); a name no
/// declaration knows is grouped by its prefix.
pub fn present_results(results: &[ResultValue]) -> Vec<ResultGroup> {
    let has = |marks: &[&Declared]| results.iter().any(|r| marks.iter().any(|d| d.is(&r.name)));
    let sections = [Group::Tensile, Group::Life, Group::Stiffness];
    // The purpose first, then the other two in their usual order.
    let first = if has(res::TENSILE_MARKS) {
        0
    } else if has(res::LIFE_MARKS) {
        1
    } else {
        2
    };
    let mut order = vec![sections[first]];
    order.extend((0..3).filter(|i| *i != first).map(|i| sections[i]));
    order.extend([
        Group::Tracking,
        Group::AmplitudeControl,
        Group::Controller,
        Group::Link,
        Group::Checks,
        Group::Other,
        Group::Inputs,
    ]);
    // (group, rank within it, index in the record)
    let keyed: Vec<(Group, usize, usize)> = results
        .iter()
        .enumerate()
        .map(|(i, r)| {
            let d = res::lookup(&r.name);
            let group = res::group_of(&r.name);
            let rank = match d {
                Some(d) if group.ranked() => res::rank(d),
                _ => 0,
            };
            (group, rank, i)
        })
        .collect();
    let mut groups = Vec::new();
    for g in order {
        let mut picked: Vec<(usize, usize)> = keyed
            .iter()
            .filter(|(group, _, _)| *group == g)
            .map(|&(_, rank, i)| (rank, i))
            .collect();
        picked.sort();
        if !picked.is_empty() {
            groups.push(ResultGroup {
                title: g.title(),
                rows: picked.iter().map(|(_, i)| shown(&results[*i])).collect(),
            });
        }
    }
    groups
}

/// One result in the units of the trade.
fn shown(r: &ResultValue) -> ShownResult {
    let n = r.name.as_str();
    let dimensionless = r.unit == "1";
    let (value, unit) = if dimensionless && (n.contains("strain") || n.ends_with("_fraction")) {
        // Strains and fractions in percent.
        (r.value * 100.0, "%".to_string())
    } else if dimensionless && (n.starts_with("cycles") || n.contains("_cycle")) {
        (
            r.value,
            if res::STABLE_CYCLE.is(n) || res::STABLE_FOUND_CYCLE.is(n) {
                ""
            } else {
                "cycles"
            }
            .to_string(),
        )
    } else if dimensionless || r.unit == "flag" {
        (r.value, String::new())
    } else {
        (
            r.value,
            r.unit.replace("V^2 s", "V² s").replace("kN^2 s", "kN² s"),
        )
    };
    ShownResult {
        name: r.name.clone(),
        value: number(value),
        unit,
    }
}

/// An integer as an integer, anything else with five significant digits
/// (at most six decimals); `-` for a value that is not finite.
pub fn number(v: f64) -> String {
    if !v.is_finite() {
        return "-".into();
    }
    if v == v.trunc() && v.abs() < 1e15 {
        return format!("{}", v as i64);
    }
    let mag = v.abs().log10().floor() as i32;
    let decimals = (4 - mag).clamp(0, 6) as usize;
    format!("{v:.decimals$}")
}

#[cfg(test)]
mod tests {
    use super::*;

    fn r(name: &str, value: f64, unit: &str) -> ResultValue {
        ResultValue::new(name, value, unit)
    }

    #[test]
    fn tensile_first_inputs_last_units_of_the_trade() {
        let res = [
            r("ise_v2s", 0.8777, "V^2 s"),
            r("cycles_counted_peak_valley", 10.0, "1"),
            r("flag_rm_not_reached", 1.0, "flag"),
            r("rp02_mpa", 276.31234, "MPa"),
            r("modulus_gpa", 70.9, "GPa"),
            r("strain_at_max_stress", 0.0123, "1"),
            r("initial_gain_k", 0.0, "1"),
            r("stiffness_n_per_mm", 67348.2, "N/mm"),
        ];
        let g = present_results(&res);
        let titles: Vec<&str> = g.iter().map(|g| g.title).collect();
        assert_eq!(
            titles,
            [
                "tensile properties",
                "life",
                "stiffness",
                "tracking",
                "checks (1 = raised)",
                "inputs (settings, not results)"
            ]
        );
        let names: Vec<&str> = g[0].rows.iter().map(|r| r.name.as_str()).collect();
        assert_eq!(names, ["modulus_gpa", "rp02_mpa", "strain_at_max_stress"]);
        assert_eq!(g[0].rows[1].value, "276.31");
        assert_eq!(
            (g[0].rows[2].value.as_str(), g[0].rows[2].unit.as_str()),
            ("1.2300", "%")
        );
        assert_eq!(
            (g[1].rows[0].value.as_str(), g[1].rows[0].unit.as_str()),
            ("10", "cycles")
        );
        assert_eq!(g[2].rows[0].value, "67348");
        assert_eq!(g[3].rows[0].unit, "V² s");
        assert_eq!(g[5].rows[0].name, "initial_gain_k");
    }

    #[test]
    fn life_first_for_a_failed_fatigue_test_and_its_fraction_is_an_input() {
        let res = [
            r("ise_v2s", 14.0, "V^2 s"),
            r("stiffness_n_per_mm", 4.0e4, "N/mm"),
            r("failure_drop_fraction", 0.5, "1"),
            r("cycles_to_failure", 496.0, "1"),
        ];
        let g = present_results(&res);
        assert_eq!(g[0].title, "life");
        assert_eq!(g[0].rows[0].value, "496");
        let last = g.last().unwrap();
        assert!(last.title.starts_with("inputs"));
        assert_eq!(
            (last.rows[0].value.as_str(), last.rows[0].unit.as_str()),
            ("50", "%")
        );
        // Every result is shown exactly once.
        assert_eq!(g.iter().map(|g| g.rows.len()).sum::<usize>(), res.len());
    }

    #[test]
    fn an_elastic_test_shows_its_stiffness_first() {
        let res = [
            r("ise_v2s", 0.5, "V^2 s"),
            r("cycles_completed", 10.0, "1"),
            r("stiffness_n_per_mm", 4.0e4, "N/mm"),
        ];
        let g = present_results(&res);
        assert_eq!(g[0].title, "stiffness");
        assert_eq!(g[1].title, "life");
    }
}
