//! The registry's own checks: names unique, families resolve, units kept.

use super::*;

#[test]
fn every_name_is_declared_once_and_found() {
    let mut names: Vec<&str> = all().map(|d| d.name).collect();
    names.extend(families().map(|f| f.declared.name));
    let n = names.len();
    names.sort();
    names.dedup();
    assert_eq!(names.len(), n, "a name is declared twice");
    for d in all() {
        assert!(std::ptr::eq(lookup(d.name).unwrap(), d), "{}", d.name);
        assert!(!d.name.contains("{}"), "{} belongs in FAMILIES", d.name);
    }
}

/// Every `pub static` declared in the registry's files is in its file's
/// list (`DECLARED`, `FAMILIES`): a declaration left out of them would not
/// be found by `lookup`.
#[test]
fn every_static_of_the_files_is_listed() {
    for text in [include_str!("names.rs"), include_str!("run.rs")] {
        let statics = text
            .lines()
            .filter_map(|l| l.trim().strip_prefix("pub static "))
            .filter_map(|l| l.split_once(':'))
            .filter(|(_, ty)| {
                ty.trim_start().starts_with("Declared") || ty.trim_start().starts_with("Family")
            })
            .map(|(id, _)| id.to_string());
        let macros = ["\nblock!(", "\nrate!("].into_iter().flat_map(|m| {
            text.split(m)
                .skip(1)
                .filter_map(|p| p.trim_start().split(',').next())
                .map(str::to_string)
        });
        for id in statics.chain(macros).filter(|id| !id.starts_with('$')) {
            assert!(
                text.contains(&format!("    &{id},\n")),
                "{id} is declared but not listed"
            );
        }
    }
}

#[test]
fn families_build_and_find_their_members() {
    assert_eq!(BLOCK_CYCLES.name(3), "block_3_cycles");
    assert_eq!(lookup("block_12_cycles"), Some(&BLOCK_CYCLES.declared));
    assert_eq!(
        lookup("strain_rate_seg2_per_s"),
        Some(&STRAIN_RATE.declared)
    );
    assert_eq!(
        lookup("strain_rate_seg2_set_per_s"),
        Some(&STRAIN_RATE_SET.declared)
    );
    assert_eq!(lookup("rp0.1_mpa"), Some(&RP_OFFSET.declared));
    assert_eq!(lookup("rp02_mpa"), Some(&RP02));
    assert_eq!(
        lookup("limit_load_kn_first_tripped_at_s"),
        Some(&LIMIT_FIRST_TRIPPED_AT.declared)
    );
    assert_eq!(lookup("limit_load_kn_trips"), Some(&LIMIT_TRIPS.declared));
    assert_eq!(
        lookup("initial_gains_from_test"),
        Some(&INITIAL_GAINS_FROM_TEST)
    );
    assert_eq!(lookup("initial_gain_k1"), Some(&INITIAL_GAIN.declared));
    let g = FINAL_GAIN.of_unit("k2", 0.5, "s");
    assert_eq!((g.name.as_str(), g.unit.as_str()), ("final_gain_k2", "s"));
    assert_eq!(lookup("block__cycles"), None);
}

#[test]
fn an_unknown_name_loads_and_is_grouped_by_its_prefix() {
    assert_eq!(lookup("some_old_result"), None);
    assert_eq!(group_of("some_old_result"), Group::Other);
    assert_eq!(group_of("flag_old"), Group::Checks);
    assert_eq!(group_of("link_old_count"), Group::Link);
    assert_eq!(group_of("rp02_mpa"), Group::Tensile);
}

#[test]
fn a_result_takes_its_unit_from_its_declaration() {
    let r = ResultValue::of(&RP02, 276.3);
    assert_eq!((r.name.as_str(), r.unit.as_str()), ("rp02_mpa", "MPa"));
    assert_eq!(RP02.in_results(&[r]), Some(276.3));
    assert_eq!(RP02.flags, &[&FLAG_NO_OFFSET_CROSSING]);
    assert_eq!(RP02.rounding, Rounding::ToMultiple(1.0));
}

#[test]
fn checks_say_which_value_fails() {
    assert_eq!(
        R_SQUARED.failed_check(0.5),
        Some(Check::AtLeast(MIN_R_SQUARED))
    );
    assert_eq!(R_SQUARED.failed_check(0.97), None);
    assert_eq!(ISE.failed_check(f64::NAN), Some(Check::Finite));
    assert_eq!(FLAG_OVERSHOOT.failed_check(1.0), Some(Check::Absent));
    assert_eq!(
        COMMAND_AT_LIMIT.failed_check(60.0),
        Some(Check::AtMost(50.0))
    );
}

/// The ISO report's rows and symbols, and the flags that qualify them, as
/// the report (`cli::iso_report`'s `ISO_RESULTS` and `flags_of`) lists them.
#[test]
fn the_iso_report_rows_carry_their_symbols_and_flags() {
    let rows: Vec<(&str, &str)> = ISO_6892_REPORT.iter().map(|d| (d.name, d.label)).collect();
    assert_eq!(
        rows,
        [
            ("reh_mpa", "ReH"),
            ("rel_mpa", "ReL"),
            ("rp02_mpa", "Rp0.2"),
            ("rt05_mpa", "Rt0.5"),
            ("rm_mpa", "Rm"),
            ("max_stress_mpa", "highest stress (no Rm)"),
            ("ae_pct", "Ae"),
            ("ag_pct", "Ag"),
            ("agt_pct", "Agt"),
            ("a_pct", "A"),
            ("at_pct", "At"),
            ("z_pct", "Z"),
            ("n_value", "n (ISO 10275)"),
            ("modulus_gpa", "E (Annex G)"),
            ("modulus_from_stiffness_gpa", "E (stiffness)"),
            ("final_area_mm2", "Su"),
        ]
    );
    let flags = |d: &Declared| d.flags.iter().map(|f| f.name).collect::<Vec<_>>();
    assert_eq!(flags(&REH), ["flag_no_discontinuous_yield"]);
    assert_eq!(flags(&AE), ["flag_no_discontinuous_yield"]);
    assert_eq!(flags(&RT05), ["flag_no_offset_crossing"]);
    assert_eq!(flags(&MAX_STRESS), ["flag_rm_not_reached"]);
    assert_eq!(
        flags(&AGT),
        [
            "flag_ag_plateau",
            "flag_rm_not_reached",
            "flag_ag_on_crosshead"
        ]
    );
    assert_eq!(flags(&AT), ["flag_no_fracture", "flag_a_on_crosshead"]);
    assert_eq!(
        flags(&MODULUS),
        [
            "flag_modulus_r_squared",
            "flag_modulus_sm_rel",
            "flag_modulus_few_points"
        ]
    );
    for d in [&Z, &N_VALUE, &MODULUS_FROM_STIFFNESS, &FINAL_AREA] {
        assert!(d.flags.is_empty(), "{}", d.name);
    }
}
