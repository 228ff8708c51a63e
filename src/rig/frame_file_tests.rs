//! The shipped frame files against the constants the rigs still use:
//! `frames/esh-thesis.toml` and `frames/actuator-rig.toml` must say what
//! the code does (its scales, converters, `EshParams::default()`, the
//! actuator's plants), so the files and the code cannot drift apart until
//! the rigs read their frame.

use std::path::Path;

use super::actuator::{SUPPLY_A_MPA, SUPPLY_C_MPA};
use super::{
    AMPLIFIER_LIMIT_V, CONVERTER_RANGE_V, COUNTS_PER_V, Condition, EXTENSOMETER_MM_PER_V,
    EshParams, LOAD_KN_PER_V, STROKE_MM_PER_V, VOLTS_PER_COUNT,
};
use crate::frame::{self, Frame, Model};

fn shipped(name: &str) -> Frame {
    frame::load(name, Path::new(env!("CARGO_MANIFEST_DIR")).join("frames"))
        .unwrap()
        .0
}

#[test]
fn esh_thesis_is_the_code_s_frame() {
    let f = shipped("esh-thesis");
    let p = EshParams::default();
    for (name, kn_or_mm_per_v, noise_v) in [
        ("load", LOAD_KN_PER_V, p.load_noise_v),
        ("stroke", STROKE_MM_PER_V, p.stroke_noise_v),
        ("strain", EXTENSOMETER_MM_PER_V, p.strain_noise_v),
    ] {
        let c = f.channel(name).unwrap();
        assert_eq!(c.sensitivity, kn_or_mm_per_v, "{name}");
        assert_eq!(c.span_v, CONVERTER_RANGE_V, "{name}");
        assert_eq!(c.counts_per_v(), COUNTS_PER_V, "{name}");
        assert_eq!(1.0 / c.counts_per_v(), VOLTS_PER_COUNT, "{name}");
        assert_eq!(c.capacity, c.converter_range(), "{name}");
        assert_eq!(c.noise_v, noise_v, "{name}");
        assert_eq!(c.sign, 1, "{name}");
    }
    // procedure::LOAD_CELL_RANGE_KN is defined as ±10 V at LOAD_KN_PER_V
    // (procedure is above rig, so it is not named here).
    assert_eq!(f.capacity.force_kn, Some(CONVERTER_RANGE_V * LOAD_KN_PER_V));
    assert_eq!(f.capacity.stroke_mm, p.stroke_limit_mm);
    assert_eq!(f.valve.span_v, CONVERTER_RANGE_V);
    assert_eq!(2f64.powi(f.valve.bits as i32) / 20.0, COUNTS_PER_V);
    let Some(Model::Esh(m)) = &f.model else {
        panic!("esh-thesis has the esh model: {:?}", f.model)
    };
    let from_file = EshParams {
        supply_pressure_mpa: m.supply_pressure_mpa,
        rated_supply_pressure_mpa: m.rated_supply_pressure_mpa,
        piston_area_mm2: m.piston_area_mm2,
        oil_bulk_modulus_mpa: m.oil_bulk_modulus_mpa,
        oil_volume_mm3: m.oil_volume_mm3,
        moving_mass_kg: m.moving_mass_kg,
        damping_n_s_per_m: m.damping_n_s_per_m,
        valve_bandwidth_rad_s: m.valve_bandwidth_rad_s,
        frame_stiffness_n_per_mm: m.frame_stiffness_n_per_mm,
        stroke_limit_mm: m.stroke_limit_mm,
        load_noise_v: f.channel("load").unwrap().noise_v,
        stroke_noise_v: f.channel("stroke").unwrap().noise_v,
        strain_noise_v: f.channel("strain").unwrap().noise_v,
        // Not the esh frame's: the actuator rig's LVDT (actuator-rig.toml)
        // and the simulation's numerics, which are no property of the machine.
        ..p.clone()
    };
    assert_eq!(from_file, p);
}

#[test]
fn actuator_rig_is_the_code_s_rig() {
    let f = shipped("actuator-rig");
    let Some(Model::Actuator(m)) = &f.model else {
        panic!("actuator-rig has the actuator model: {:?}", f.model)
    };
    assert_eq!(m.supply_a_mpa, SUPPLY_A_MPA);
    assert_eq!(m.supply_c_mpa, SUPPLY_C_MPA);
    for (c, p) in [
        (Condition::A, m.plants.a),
        (Condition::B, m.plants.b),
        (Condition::C, m.plants.c),
    ] {
        let code = c.plant();
        assert_eq!(
            (p.b_per_s3, p.a2_per_s, p.a1_per_s2),
            (code.b, code.a2, code.a1)
        );
    }
    assert_eq!(f.valve.limit_v, Some(AMPLIFIER_LIMIT_V));
    let lvdt = f.channel("stroke").unwrap();
    assert_eq!(lvdt.sensitivity, STROKE_MM_PER_V);
    assert_eq!(lvdt.counts_per_v(), COUNTS_PER_V);
    assert_eq!(lvdt.noise_v, EshParams::default().position_noise_v);
}
