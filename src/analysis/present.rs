//! How a test's results are shown to a technician (`show`, `run`,
//! `report`): grouped, the test's purpose first (tensile properties for a
//! tensile test, life for a fatigue test, stiffness otherwise), in the
//! units of the trade (kN, MPa, %, cycles), integers as integers, and the
//! settings the record keeps beside its results (inputs) apart from them.
//! The stored names, values and units (and `--json`) are unchanged.

use crate::record::ResultValue;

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

/// Tensile properties (ISO 6892-1), in the order a test report lists them.
const TENSILE: &[&str] = &[
    "modulus_gpa",
    "rp02_mpa",
    "rm_mpa",
    "max_stress_mpa",
    "rt05_mpa",
    "proportional_limit_mpa",
    "agt_pct",
    "ag_pct",
    "at_pct",
    "a_pct",
    "n_value",
    "strain_at_rm",
    "strain_at_max_stress",
    "r_squared",
    "modulus_sm_rel_pct",
    "points_in_fit",
    "modulus_intercept_mpa",
    "modulus_r1_mpa",
    "modulus_r2_mpa",
    "n_value_from_strain",
    "n_value_to_strain",
];

/// Fatigue life.
const LIFE: &[&str] = &[
    "cycles_to_failure",
    "runout",
    "cycles_completed",
    "cycles_to_failure_stiffness",
    "cycles_to_failure_peak_load",
    "cycles_counted_peak_valley",
    "stable_cycle",
    "stable_cycle_amplitude_kn",
    "stable_found_cycle",
    "stable_found_amplitude_kn",
    "max_abs_amplitude_error_kn",
    "peak_error_last_cycle_kn",
];

/// The names that say a test's purpose was its life.
const LIFE_MARKS: &[&str] = &[
    "cycles_to_failure",
    "runout",
    "cycles_to_failure_stiffness",
    "cycles_to_failure_peak_load",
];

/// Stiffness and modulus from the load-stroke loops.
const STIFFNESS: &[&str] = &[
    "stiffness_n_per_mm",
    "stiffness_se_n_per_mm",
    "stiffness_points",
    "specimen_check_stiffness_n_per_mm",
    "cycle_stiffness_reference_n_per_mm",
    "cycle_stiffness_last_n_per_mm",
    "stable_found_stiffness_n_per_mm",
    "machine_stiffness_n_per_mm",
    "machine_stiffness_se_n_per_mm",
];

/// How well the load followed its demand.
const TRACKING: &[&str] = &[
    "ise_v2s",
    "ise_kn2s",
    "rms_error_kn",
    "max_abs_error_kn",
    "ise_first_cycle_v2s",
    "ise_last_cycle_v2s",
    "peak_load_kn",
    "max_abs_strain",
];

/// Settings the record keeps as results: what the test was asked to do
/// or started from, not what it measured.
const INPUTS: &[&str] = &[
    "failure_drop_fraction",
    "amplitude_control_target_peak_kn",
    "amplitude_control_target_valley_kn",
    "initial_gains_from_test",
    "pi_tuning_id",
];

/// Whether `name` is an input (see [`INPUTS`]; also the initial gains).
fn is_input(name: &str) -> bool {
    INPUTS.contains(&name) || name.starts_with("initial_gain_")
}

/// The results of one test, grouped and formatted (module doc).
pub fn present_results(results: &[ResultValue]) -> Vec<ResultGroup> {
    let has = |names: &[&str]| results.iter().any(|r| names.contains(&r.name.as_str()));
    let tensile = has(&["rp02_mpa", "rm_mpa", "max_stress_mpa"]);
    let life = has(LIFE_MARKS);
    let sections: [(&'static str, &[&str]); 3] = [
        ("tensile properties", TENSILE),
        ("life", LIFE),
        ("stiffness", STIFFNESS),
    ];
    // The purpose first, then the other two in their usual order.
    let first = if tensile {
        0
    } else if life {
        1
    } else {
        2
    };
    let mut order: Vec<(&'static str, &[&str])> = vec![sections[first]];
    order.extend((0..3).filter(|i| *i != first).map(|i| sections[i]));
    order.push(("tracking", TRACKING));
    let mut used = vec![false; results.len()];
    let mut groups = Vec::new();
    let mut take = |title: &'static str, pick: &dyn Fn(&str) -> Option<usize>| {
        let mut picked: Vec<(usize, usize)> = results
            .iter()
            .enumerate()
            .filter(|(i, r)| !used[*i] && !is_input(&r.name))
            .filter_map(|(i, r)| pick(&r.name).map(|rank| (rank, i)))
            .collect();
        picked.sort();
        for (_, i) in &picked {
            used[*i] = true;
        }
        if !picked.is_empty() {
            groups.push(ResultGroup {
                title,
                rows: picked.iter().map(|(_, i)| shown(&results[*i])).collect(),
            });
        }
    };
    for (title, names) in order {
        take(title, &|n| names.iter().position(|x| *x == n));
    }
    take("amplitude control", &|n| {
        n.starts_with("amplitude_control_").then_some(0)
    });
    take("controller", &|n| n.starts_with("final_gain_").then_some(0));
    take("link", &|n| n.starts_with("link_").then_some(0));
    take("checks (1 = raised)", &|n| {
        n.starts_with("flag_").then_some(0)
    });
    take("other", &|_| Some(0));
    let inputs: Vec<ShownResult> = results
        .iter()
        .filter(|r| is_input(&r.name))
        .map(shown)
        .collect();
    if !inputs.is_empty() {
        groups.push(ResultGroup {
            title: "inputs (settings, not results)",
            rows: inputs,
        });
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
            if n == "stable_cycle" || n == "stable_found_cycle" {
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
