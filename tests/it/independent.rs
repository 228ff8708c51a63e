//! Independent cross-checks through the command line: the thesis's discrete
//! equations, written out again here without the library (plant by partial
//! fractions and scalar exponentials instead of nalgebra's matrix
//! exponential), must match `run --rig nominal` tick by tick.

const D: f64 = 0.02;

/// G_p = 2900/((s+p1)(s+p2)) = a/(s+p1) - a/(s+p2), a = 2900/(p2-p1), each
/// first-order mode discretised exactly under ZOH.
struct Plant {
    e: [f64; 2],
    g: [f64; 2],
    c: [f64; 2],
    x: [f64; 2],
}

impl Plant {
    fn new() -> Plant {
        let disc = (110.0f64 * 110.0 - 4.0 * 2000.0).sqrt();
        let (p1, p2) = ((110.0 - disc) / 2.0, (110.0 + disc) / 2.0);
        let a = 2900.0 / (p2 - p1);
        let e = [(-p1 * D).exp(), (-p2 * D).exp()];
        Plant {
            e,
            g: [(1.0 - e[0]) / p1, (1.0 - e[1]) / p2],
            c: [a, -a],
            x: [0.0; 2],
        }
    }
    fn y(&self) -> f64 {
        self.c[0] * self.x[0] + self.c[1] * self.x[1]
    }
    fn step(&mut self, u: f64) {
        let u = u.clamp(-10.0, 10.0);
        for i in 0..2 {
            self.x[i] = self.e[i] * self.x[i] + self.g[i] * u;
        }
    }
}

fn square(t: f64) -> f64 {
    let ph = 0.4 * t;
    if ph - ph.floor() < 0.5 { 0.9 } else { -0.9 }
}

fn cli_trace(controller: &str, sets: &[String]) -> Vec<(f64, f64, f64)> {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("x.sqlite");
    let csv = dir.path().join("x.csv");
    let o = crate::common::bin()
        .args([
            "run",
            "elastic",
            "--specimen",
            "al-d10",
            "--controller",
            controller,
            "--rig",
            "nominal",
            "--set",
            "cycles=16",
        ])
        .args(sets.iter().flat_map(|s| ["--set", s.as_str()]))
        .arg("--db")
        .arg(&db)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let o = crate::common::bin()
        .args(["export", "1", "--csv"])
        .arg(&csv)
        .arg("--db")
        .arg(&db)
        .output()
        .unwrap();
    assert!(o.status.success());
    let mut r = csv::Reader::from_path(&csv).unwrap();
    let h = r.headers().unwrap().clone();
    let col = |n: &str| h.iter().position(|x| x == n).unwrap();
    let (ct, cl, cu) = (col("t_s"), col("load_v"), col("command_v"));
    r.records()
        .map(|rec| {
            let rec = rec.unwrap();
            (
                rec[ct].parse().unwrap(),
                rec[cl].parse().unwrap(),
                rec[cu].parse().unwrap(),
            )
        })
        .collect()
}

/// The thesis law (selected; the shipped `elastic` runs the normalised
/// one) at three signal scalings, with the shipped anti-windup: the run
/// never saturates, so the anti-windup must not act.
#[test]
fn mcs_order1_on_nominal_matches_the_thesis_equations() {
    for s in [20.0, 50.0, 204.8] {
        mcs_matches_at_scale(s);
    }
}

fn mcs_matches_at_scale(s: f64) {
    let trace = cli_trace(
        "mcs",
        &[
            "mcs.adaptation=thesis".into(),
            format!("mcs.adaptation_scale_per_v={s}"),
        ],
    );
    assert_eq!(trace.len(), 2000);
    // 6.23-6.29 with scaling s, zero initial values.
    let (alpha, beta, ts) = (0.01, 0.001, 0.35);
    let ce = ts / 8.0;
    let sigma = beta - alpha * D;
    let mut p = Plant::new();
    let (mut k, mut kr, mut xm, mut ye1, mut x1, mut r1) = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
    let mut worst: f64 = 0.0;
    for (i, (t, load, cmd)) in trace.iter().enumerate() {
        assert!((t - i as f64 * D).abs() < 1e-9);
        let x = s * p.y();
        let r = s * square(i as f64 * D);
        if i > 0 {
            xm += D * (-4.0 / ts * xm + 4.0 / ts * r1);
        }
        let ye = ce * (xm - x);
        let kn = k + beta * ye * x - sigma * ye1 * x1;
        let krn = kr + beta * ye * r - sigma * ye1 * r1;
        let u = (kn * x + krn * r) / s;
        assert!(u.abs() < 10.0, "the check assumes no saturation");
        (k, kr, ye1, x1, r1) = (kn, krn, ye, x, r);
        worst = worst.max((load - p.y()).abs()).max((cmd - u).abs());
        p.step(u);
    }
    assert!(worst < 1e-5, "scale {s}: worst difference {worst} V");
}

#[test]
fn pi_on_nominal_matches_the_thesis_equations() {
    let trace = cli_trace("pi", &[]);
    let (kp, ki) = (2.0, 24.0);
    let mut p = Plant::new();
    let (mut u1, mut e1) = (0.0, 0.0);
    let mut worst: f64 = 0.0;
    for (i, (_, load, cmd)) in trace.iter().enumerate() {
        let e = square(i as f64 * D) - p.y();
        let u = (u1 + kp * e - (kp - ki * D) * e1).clamp(-10.0, 10.0);
        (u1, e1) = (u, e);
        worst = worst.max((load - p.y()).abs()).max((cmd - u).abs());
        p.step(u);
    }
    assert!(worst < 1e-5, "worst difference {worst} V");
}
