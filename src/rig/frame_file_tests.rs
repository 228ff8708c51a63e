//! The shipped frame files against what the rigs still hold in code:
//! `EshParams::default()` (the esh model of a procedure's `[rig]` before it
//! meets a frame, and of the unit tests) must be the `esh-thesis` file's
//! model, and the actuator's plants, supplies and amplifier limit the
//! `actuator-rig` file's, so the two cannot drift apart.

use std::path::Path;

use super::actuator::{SUPPLY_A_MPA, SUPPLY_C_MPA};
use super::{AMPLIFIER_LIMIT_V, Condition, EshParams};
use crate::frame::{self, Frame, Model};

fn shipped(name: &str) -> Frame {
    frame::load(name, Path::new(env!("CARGO_MANIFEST_DIR")).join("frames"))
        .unwrap()
        .0
}

#[test]
fn esh_thesis_is_the_code_s_frame() {
    let f = shipped("esh-thesis");
    assert_eq!(f, frame::thesis(), "the compiled-in esh-thesis is the file");
    let p = EshParams::default();
    assert!(matches!(f.model, Some(Model::Esh(_))), "{:?}", f.model);
    // Every physical value and noise from the file, the numerics default.
    let on_frame = EshParams::on_frame(&f, &f.scales(), &p, &|_| false);
    assert_eq!(on_frame, p);
    // A procedure's physical override holds on the frame, given or not
    // equal to the default; one not given is the frame's.
    let drop = EshParams {
        supply_pressure_mpa: 10.0,
        piston_area_mm2: 5000.0,
        ..p.clone()
    };
    let demo = shipped("demo-100kn");
    let given = |k: &str| k == "supply_pressure_mpa" || k == "piston_area_mm2";
    let on_demo = EshParams::on_frame(&demo, &demo.scales(), &drop, &given);
    assert_eq!(
        (on_demo.supply_pressure_mpa, on_demo.piston_area_mm2),
        (10.0, 5000.0)
    );
    let on_demo = EshParams::on_frame(&demo, &demo.scales(), &drop, &|_| false);
    assert_eq!(
        (on_demo.supply_pressure_mpa, on_demo.piston_area_mm2),
        (13.8, 10000.0)
    );
    assert_eq!(f.capacity.stroke_mm, p.stroke_limit_mm);
    let s = f.scales();
    assert_eq!(f.capacity.force_kn, Some(s.load.range()));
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
    assert_eq!(lvdt.noise_v, EshParams::default().position_noise_v);
}
