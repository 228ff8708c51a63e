//! The figures of one recorded test: signals (load with x_m and demand,
//! command, MCS gains, tracking error and ISE) and, for ramps, the
//! stress-strain curve with the fitted modulus line, the offset line and
//! Rp0.2 marked.

use std::path::{Path, PathBuf};

use super::{Panel, PlotError, Series, grid_figure};
use crate::control::ControllerKind;
use crate::record::{ResultValue, Sample};
use crate::store::StoredTest;

fn result(results: &[ResultValue], name: &str) -> Option<f64> {
    results
        .iter()
        .find(|r| r.name == name)
        .map(|r| r.value)
        .filter(|v| v.is_finite())
}

fn panel(title: &str, y_label: &str, series: Vec<Series>) -> Panel {
    Panel {
        title: title.into(),
        x_label: "time (s)".into(),
        y_label: y_label.into(),
        log_y_floor: None,
        series,
    }
}

/// Keeps at most about `n` points of a long record for drawing (every k-th sample).
fn thin(samples: &[Sample], n: usize) -> impl Iterator<Item = &Sample> {
    let step = samples.len().div_ceil(n.max(1)).max(1);
    samples.iter().step_by(step)
}

/// Writes `test-ID-signals.{png,svg}` and, when the test has an Rp0.2,
/// `test-ID-stress-strain.{png,svg}` into `dir`; returns the files.
pub fn test_figures(
    dir: &Path,
    t: &StoredTest,
    samples: &[Sample],
) -> Result<Vec<PathBuf>, PlotError> {
    let s: Vec<&Sample> = thin(samples, 20_000).collect();
    let pts = |f: &dyn Fn(&Sample) -> f64| s.iter().map(|x| (x.t_s, f(x))).collect::<Vec<_>>();
    let mut ise = 0.0;
    let dt = if samples.len() > 1 {
        samples[1].t_s - samples[0].t_s
    } else {
        0.0
    };
    let ise_pts: Vec<(f64, f64)> = samples
        .iter()
        .map(|x| {
            ise += (x.model_v - x.load_v).powi(2) * dt;
            (x.t_s, ise)
        })
        .collect::<Vec<_>>();
    let ise_pts: Vec<(f64, f64)> = ise_pts
        .iter()
        .step_by(samples.len().div_ceil(20_000).max(1))
        .copied()
        .collect();
    let mut panels = vec![
        panel(
            "load",
            "load (kN)",
            vec![
                Series::line("demand r", pts(&|x| x.demand_v * 5.0)),
                Series::line("reference model x_m", pts(&|x| x.model_v * 5.0)),
                Series::line("measured load y", pts(&|x| x.load_kn)),
            ],
        ),
        panel(
            "valve command",
            "command u (V)",
            vec![Series::line("u", pts(&|x| x.command_v))],
        ),
    ];
    let kind = ControllerKind::parse(&t.controller);
    if let Some(kind) = kind.filter(|k| k.adapts()) {
        let mut g = vec![
            Series::line("K", pts(&|x| x.gain_k1)),
            Series::line("K_r", pts(&|x| x.gain_kr)),
        ];
        if s.iter().any(|x| x.gain_k2 != 0.0) {
            g.push(Series::line("K2", pts(&|x| x.gain_k2)));
        }
        panels.push(panel(&format!("{} gains", kind.label()), "gain (1)", g));
    }
    panels.push(panel(
        "tracking error",
        "x_m - y (kN)",
        vec![Series::line(
            "x_m - y",
            pts(&|x| (x.model_v - x.load_v) * 5.0),
        )],
    ));
    panels.push(panel(
        "ISE",
        "cumulative ISE (V^2 s)",
        vec![Series::line("ISE of x_m - y", ise_pts)],
    ));
    let title = format!(
        "test {}: {} on {} with {} ({} rig, simulated with seed {}), status {}",
        t.id,
        t.procedure,
        t.specimen,
        t.controller,
        t.rig,
        t.seed,
        t.status.as_str()
    );
    let mut files = grid_figure(dir, &format!("test-{}-signals", t.id), &title, &panels)?;

    if let Some(rp) = result(&t.results, "rp02_mpa") {
        // S0 of the specimen as recorded (round, rectangular or tube).
        let area = serde_json::from_value::<crate::specimen::Specimen>(t.specimen_json.clone())
            .map_or(f64::NAN, |s| s.area_mm2());
        let curve: Vec<(f64, f64)> = thin(samples, 20_000)
            .map(|x| (x.strain * 100.0, x.load_kn * 1e3 / area))
            .collect();
        let e = result(&t.results, "offset_line_modulus_gpa").unwrap_or(f64::NAN) * 1e3;
        let b = if result(&t.results, "modulus_gpa").map(|m| (m * 1e3 - e).abs() < 1e-6)
            == Some(true)
        {
            result(&t.results, "modulus_intercept_mpa").unwrap_or(0.0)
        } else {
            0.0
        };
        // Rm, or the highest stress of a test that stopped before its maximum.
        let top = result(&t.results, "rm_mpa")
            .or(result(&t.results, "max_stress_mpa"))
            .unwrap_or(rp)
            * 1.05;
        // Fitted modulus line from zero stress, and the same line offset by 0.2 %.
        let line = |off: f64| -> Vec<(f64, f64)> {
            let eps0 = (0.0 - b) / e + off;
            let eps1 = (top - b) / e + off;
            vec![(eps0 * 100.0, 0.0), (eps1 * 100.0, top)]
        };
        let eps_rp = (rp - b) / e + 0.002;
        let p = Panel {
            title: format!("stress-strain: Rp0.2 = {rp:.1} MPa, E = {:.1} GPa", e / 1e3),
            x_label: "strain (%)".into(),
            y_label: "stress (MPa)".into(),
            log_y_floor: None,
            series: vec![
                Series::line("measured", curve),
                Series::line("modulus line", line(0.0)),
                Series::line("0.2 % offset line", line(0.002)),
                Series {
                    label: format!("Rp0.2 = {rp:.1} MPa"),
                    points: vec![(eps_rp * 100.0, rp)],
                    markers: true,
                },
            ],
        };
        files.extend(grid_figure(
            dir,
            &format!("test-{}-stress-strain", t.id),
            &title,
            &[p],
        )?);
    }
    Ok(files)
}
