//! Unit tests of MCS: the thesis example, the adaptive law and EMCS.

mod basics {
    use super::super::*;

    #[test]
    fn ce_order1_is_ts_over_8() {
        let d = McsSettings::default().derive(0.02).unwrap();
        assert!((d.ce[0] - 0.04375).abs() < 1e-12, "{:?}", d.ce);
        assert!((d.sigma - (0.001 - 0.01 * 0.02)).abs() < 1e-15);
        assert!((d.am[0] + 4.0 / 0.35).abs() < 1e-12);
    }

    #[test]
    fn ce_order2_matches_thesis_2_7() {
        let s = McsSettings {
            order: 2,
            ts_s: 0.25,
            ..Default::default()
        };
        let d = s.derive(0.01).unwrap();
        assert!((d.ce[0] - 0.01953).abs() < 5e-6, "{:?}", d.ce);
        assert!((d.ce[1] - 0.01624).abs() < 5e-6, "{:?}", d.ce);
    }

    /// `rate_scale = "model"` is a change of state coordinates x' = S x,
    /// S = diag(1, T), T = t_s/4: A_m' = S A_m S^-1, B_m' = S B_m (the same
    /// reference model), P' solves the Lyapunov equation in them, and the
    /// rig's C_e gives the same y_e for the same error.
    #[test]
    fn model_rate_scale_is_a_change_of_coordinates() {
        let base = McsSettings {
            order: 2,
            ts_s: 0.35,
            ..Default::default()
        };
        let scaled = McsSettings {
            rate_scale: RateScale::Model,
            ..base.clone()
        };
        let (d, ds) = (base.derive(0.02).unwrap(), scaled.derive(0.02).unwrap());
        let t = 0.35 / 4.0;
        assert_eq!((d.rate_time_s, ds.rate_time_s), (1.0, t));
        let want_am = [d.am[0], d.am[1] / t, d.am[2] * t, d.am[3]];
        for (a, b) in ds.am.iter().zip(want_am) {
            assert!((a - b).abs() < 1e-12, "{:?} vs {want_am:?}", ds.am);
        }
        assert!((ds.bm[1] - d.bm[1] * t).abs() < 1e-12);
        // P' A_m' + A_m'^T P' = -Q in the scaled coordinates.
        let (a, p) = (&ds.am, &ds.p);
        let r = |i: usize, j: usize| {
            (0..2)
                .map(|k| p[i * 2 + k] * a[k * 2 + j] + a[k * 2 + i] * p[k * 2 + j])
                .sum::<f64>()
        };
        assert!((r(0, 0) + 10.0).abs() < 1e-9 && (r(1, 1) + 1.0).abs() < 1e-9);
        assert!(r(0, 1).abs() < 1e-9);
        let rig = |s: &McsSettings| {
            McsSettings {
                output_weight: OutputWeight::Rig,
                ..s.clone()
            }
            .derive(0.02)
            .unwrap()
            .ce
        };
        let (c, cs) = (rig(&base), rig(&scaled));
        let (e1, e2) = (0.3, -2.0);
        let ye = c[0] * e1 + c[1] * e2;
        let ye_s = cs[0] * e1 + cs[1] * (t * e2);
        assert!((ye - ye_s).abs() < 1e-12, "{ye} vs {ye_s}");
        // Order 1 ignores it.
        let o1 = McsSettings {
            rate_scale: RateScale::Model,
            ..Default::default()
        };
        assert_eq!(
            o1.derive(0.02).unwrap(),
            McsSettings::default().derive(0.02).unwrap()
        );
    }

    #[test]
    fn bad_order_and_q_are_errors() {
        assert_eq!(
            McsSettings {
                order: 3,
                ..Default::default()
            }
            .derive(0.02),
            Err(McsError::Order(3))
        );
        let s = McsSettings {
            q: vec![1.0, 2.0],
            ..Default::default()
        };
        assert_eq!(s.derive(0.02), Err(McsError::Q(1)));
    }

    #[test]
    fn reference_model_first_step_is_zero_then_euler() {
        let mut m = ReferenceModel::new(1, 0.35, 0.02);
        assert_eq!(m.step(1.0)[0], 0.0);
        let x1 = m.step(1.0)[0];
        assert!((x1 - 4.0 * 0.02 / 0.35).abs() < 1e-15);
    }

    #[test]
    fn gains_lock_at_the_command_limit() {
        let s = McsSettings {
            alpha: 1e3,
            beta: 1e2,
            command_limit_v: 1.0,
            ..Default::default()
        };
        let mut c = Mcs::new(s, 0.02).unwrap();
        let mut saw_lock = false;
        for _ in 0..50 {
            let u = c.step(5.0, 0.0);
            assert!(u.abs() <= 1.0);
            saw_lock |= c.locked();
        }
        assert!(saw_lock);
    }
}

mod law_tests {
    use super::super::*;

    /// A first-order plant with G_p's DC gain 1.45: y(k+1) = 0.8 y + 0.29 u.
    fn gains_trace(settings: &McsSettings, amplitude_v: f64) -> Vec<[f64; 3]> {
        let mut c = Mcs::new(settings.clone(), 0.02).unwrap();
        let mut y = 0.0;
        (0..500)
            .map(|k| {
                let r = if (k / 125) % 2 == 0 {
                    amplitude_v
                } else {
                    -amplitude_v
                };
                let u = c.step(r, y);
                y = 0.8 * y + 0.29 * u;
                c.gains()
            })
            .collect()
    }

    /// With the floor rho negligible, the normalised law's gains do not
    /// depend on the amplitude: y_e x n is invariant under scaling.
    #[test]
    fn normalised_gains_do_not_depend_on_amplitude() {
        let s = McsSettings {
            adaptation: AdaptationLaw::Normalised,
            norm_rho_units: 1e-9,
            ..Default::default()
        };
        let (a, b) = (gains_trace(&s, 0.5), gains_trace(&s, 8.0));
        for (ga, gb) in a.iter().zip(&b) {
            for i in 0..3 {
                assert!(
                    (ga[i] - gb[i]).abs() <= 1e-9 * (1.0 + ga[i].abs()),
                    "{ga:?} {gb:?}"
                );
            }
        }
        // The thesis law's gains do depend on it (16^2 faster at 8 V).
        let t = McsSettings::default();
        assert!((gains_trace(&t, 0.5)[10][2] - gains_trace(&t, 8.0)[10][2]).abs() > 0.1);
    }

    /// The normaliser is 1 where the envelope y^2 + r^2 equals a^2: the
    /// first update of a step of amplitude a from y = 0 is the thesis law's.
    #[test]
    fn normalised_first_update_equals_the_thesis_law_at_the_reference_level() {
        let n = McsSettings {
            adaptation: AdaptationLaw::Normalised,
            norm_ref_units: 1.5,
            ..Default::default()
        };
        let (mut a, mut b) = (
            Mcs::new(n, 0.02).unwrap(),
            Mcs::new(McsSettings::default(), 0.02).unwrap(),
        );
        for _ in 0..2 {
            a.step(1.5, 0.0);
            b.step(1.5, 0.0);
        }
        assert!(
            (a.gains()[2] / b.gains()[2] - 1.0).abs() < 1e-12,
            "{:?} {:?}",
            a.gains(),
            b.gains()
        );
    }

    /// Leakage alone (no error: y = r = 0) decays the integral gains as
    /// (1 - lambda D)^k; without it they stay exactly where they start.
    #[test]
    fn leakage_decays_the_gains_geometrically_and_zero_is_the_thesis_law() {
        let at = |leakage_per_s: f64| {
            let mut c = Mcs::new(
                McsSettings {
                    k0: vec![2.0],
                    kr0: -3.0,
                    leakage_per_s,
                    ..Default::default()
                },
                0.02,
            )
            .unwrap();
            for _ in 0..100 {
                c.step(0.0, 0.0);
            }
            c.gains()
        };
        assert_eq!(at(0.0), [2.0, 0.0, -3.0]);
        let f = (1.0f64 - 0.5 * 0.02).powi(100);
        let g = at(0.5);
        assert!(
            (g[0] - 2.0 * f).abs() < 1e-12 && (g[2] + 3.0 * f).abs() < 1e-12,
            "{g:?} {f}"
        );
    }

    /// A plant that cannot follow the reference model (an integrator behind
    /// a two-tick delay, driven at a frequency where the model lags it): the
    /// thesis law's gains keep growing, with leakage they settle.
    #[test]
    fn leakage_bounds_the_gains_where_the_plant_cannot_follow_the_model() {
        let run = |leakage_per_s: f64, ticks: usize| {
            let mut c = Mcs::new(
                McsSettings {
                    ts_s: 0.05,
                    adaptation: AdaptationLaw::Normalised,
                    norm_ref_units: 8.0,
                    adaptation_scale_per_unit: 50.0,
                    leakage_per_s,
                    ..Default::default()
                },
                0.001,
            )
            .unwrap();
            let (mut y, mut u1, mut u2) = (0.0, 0.0, 0.0);
            for k in 0..ticks {
                let r = 1.0 + 0.8 * (std::f64::consts::TAU * 20.0 * k as f64 * 0.001).sin();
                let u = c.step(r, y);
                y += 0.05 * u2;
                (u2, u1) = (u1, u);
            }
            c.gains()[2]
        };
        let (a, b) = (run(0.0, 20_000), run(0.0, 40_000));
        assert!(b.abs() > 1.2 * a.abs(), "without leakage K_r {a} then {b}");
        let (a, b) = (run(0.5, 20_000), run(0.5, 40_000));
        assert!((b / a - 1.0).abs() < 0.02, "with leakage K_r {a} then {b}");
    }

    /// Conditional anti-windup: a first update that alone jumps past the
    /// limit is taken (the gains do not stay at zero); once at the limit,
    /// an update pushing further out is skipped and one bringing the
    /// command back is taken.
    #[test]
    fn conditional_anti_windup_takes_inward_updates_only() {
        let s = McsSettings {
            alpha: 1.0,
            beta: 0.1,
            command_limit_v: 1.0,
            ..Default::default()
        };
        let mut c = Mcs::new(s, 0.02).unwrap();
        c.step(5.0, 0.0);
        assert_eq!(c.step(5.0, 0.0), 1.0, "saturated");
        let g = c.gains();
        assert!(g[2] > 0.0, "first update taken: {g:?}");
        // Still below the demand: the law pushes outward, the update is skipped.
        c.step(5.0, 0.0);
        assert_eq!(c.gains(), g);
        assert!(c.locked());
        // Far above the model: y_e < 0 pulls the command in, the update is taken.
        c.step(5.0, 50.0);
        assert!(c.gains()[2] < g[2], "{:?}", c.gains());
    }
}

mod emcs_tests {
    use super::super::*;

    /// The EMCS term N y_e/(|y_e| + xi) adds to the command, with the sign of
    /// y_e, and is absent by default.
    #[test]
    fn emcs_term_adds_a_switching_component() {
        let base = McsSettings {
            alpha: 0.0,
            beta: 0.0,
            ..Default::default()
        };
        let mut plain = Mcs::new(base.clone(), 0.02).unwrap();
        let mut emcs = Mcs::new(
            McsSettings {
                emcs_n_v: 0.5,
                emcs_xi: 1e-3,
                ..base
            },
            0.02,
        )
        .unwrap();
        for _ in 0..3 {
            plain.step(1.0, 0.0);
            emcs.step(1.0, 0.0);
        }
        // Zero adaptive weights: plain MCS gives 0; EMCS gives ~N (y_e > 0 >> xi).
        assert_eq!(plain.step(1.0, 0.0), 0.0);
        let u = emcs.step(1.0, 0.0);
        assert!((u - 0.5).abs() < 1e-3, "{u}");
    }
}

mod velocity_tests {
    use super::super::*;

    fn order2(velocity: VelocityEstimate) -> Mcs {
        let s = McsSettings {
            order: 2,
            ts_s: 0.25,
            adaptation_scale_per_unit: 1.0,
            velocity,
            velocity_filter_hz: 20.0,
            ..Default::default()
        };
        Mcs::new(s, 0.005).unwrap()
    }

    #[test]
    fn filtered_estimate_converges_on_a_ramp_and_lags_a_step() {
        let mut m = order2(VelocityEstimate::Filtered);
        for k in 0..400 {
            m.step(0.0, 3.0 * k as f64 * 0.005);
        }
        assert!((m.v_prev - 3.0).abs() < 1e-9, "{}", m.v_prev);
        // One count-sized step of y: the raw difference is 0.01/D = 2 V/s;
        // the filter passes (1 - a) of it, a = exp(-2 pi 20 D).
        let mut f = order2(VelocityEstimate::Filtered);
        let mut d = order2(VelocityEstimate::Difference);
        f.step(0.0, 0.01);
        d.step(0.0, 0.01);
        let a = (-2.0 * std::f64::consts::PI * 20.0 * 0.005).exp();
        assert!((d.v_prev - 2.0).abs() < 1e-12);
        assert!((f.v_prev - (1.0 - a) * 2.0).abs() < 1e-12);
        f.step(0.0, 0.01);
        assert!((f.v_prev - a * (1.0 - a) * 2.0).abs() < 1e-12);
    }

    #[test]
    fn rig_output_weight_needs_order_2() {
        let s = McsSettings {
            output_weight: OutputWeight::Rig,
            ..Default::default()
        };
        assert_eq!(s.derive(0.02).unwrap_err(), McsError::OutputWeight);
        let s2 = McsSettings {
            order: 2,
            ts_s: 0.25,
            output_weight: OutputWeight::Rig,
            ..Default::default()
        };
        assert_eq!(s2.derive(0.005).unwrap().ce, vec![256.0, 16.0]);
    }
}
