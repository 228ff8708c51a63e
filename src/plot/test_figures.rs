//! The figures of one recorded test: signals (load with x_m and demand
//! where the test was in load control; strain with its demand and x_m
//! where it was in strain control; command, MCS gains, the active loop's
//! tracking error and ISE), for cyclic tests the
//! per-cycle peak, valley and stiffness against the cycle number, and, for
//! ramps, the stress-strain curve with the fitted modulus line, the offset
//! line and Rp0.2 marked (lines clipped to the curve's axes). Every summary
//! a figure states is the stored result or computed as it was
//! ([`FigureRecord`]).

use crate::results as res;
use std::path::{Path, PathBuf};

use super::{FigureRecord, Panel, PlotError, Series, grid_figure};
use crate::control::ControllerKind;
use crate::record::{CycleRow, ResultValue, Sample};
use crate::store::StoredTest;

/// Strain span of the stress-strain figure's yielding panel, %: the
/// yield-point extension of a structural steel (1-3 %, S355 1.5 % after ReH
/// at 0.19 %) and the 0.2 % proof strain fit inside with margin.
const YIELD_PANEL_PCT: f64 = 4.0;

/// The finite value of the declared result `d` among `results`.
fn result(results: &[ResultValue], d: &res::Declared) -> Option<f64> {
    d.in_results(results).filter(|v| v.is_finite())
}

fn panel(title: &str, y_label: &str, series: Vec<Series>) -> Panel {
    Panel {
        title: title.into(),
        x_label: "time (s)".into(),
        y_label: y_label.into(),
        log_y_floor: None,
        bounds: None,
        series,
    }
}

/// Keeps at most about `n` points of a long record for drawing (every k-th sample).
fn thin(samples: &[Sample], n: usize) -> impl Iterator<Item = &Sample> {
    let step = samples.len().div_ceil(n.max(1)).max(1);
    samples.iter().step_by(step)
}

/// The stress-strain curve of a recorded test, (strain %, stress MPa),
/// thinned to about 20 000 points: the stress on the specimen's original
/// cross-section S0 as recorded (round, rectangular or tube; measured in a
/// series), the strain the analysis used (the extensometer's, on the
/// crosshead past its range: `analysis::tensile_strain`); NaN when the
/// stored specimen cannot be read.
pub fn stress_strain_curve(t: &StoredTest, samples: &[Sample]) -> Vec<(f64, f64)> {
    let spec = serde_json::from_value::<crate::specimen::Specimen>(t.specimen_json.clone()).ok();
    let area = spec.as_ref().map_or(f64::NAN, |s| s.area_mm2());
    let strain = match &spec {
        Some(s) => {
            let scales = t.scales();
            let rail = crate::analysis::rail_strain(&scales.strain, s.gauge_length_mm);
            crate::analysis::tensile_strain(samples, rail, s.length_mm).strain
        }
        None => samples.iter().map(|x| x.strain).collect(),
    };
    let step = samples.len().div_ceil(20_000).max(1);
    samples
        .iter()
        .zip(strain)
        .step_by(step)
        .map(|(x, e)| (e * 100.0, x.load_kn * 1e3 / area))
        .collect()
}

/// The stress-strain curves of a series' tests in one panel,
/// `series-NAME-stress-strain.{png,svg}` in `dir`: one line per specimen,
/// labelled with its specimen id. Returns the files.
pub fn series_stress_strain_figure(
    dir: &Path,
    series: &str,
    title: &str,
    curves: Vec<(String, Vec<(f64, f64)>)>,
) -> Result<Vec<PathBuf>, PlotError> {
    let p = Panel {
        title: "stress-strain, every specimen of the series".into(),
        x_label: "strain (%)".into(),
        y_label: "stress (MPa)".into(),
        log_y_floor: None,
        bounds: None,
        series: curves
            .into_iter()
            .map(|(label, pts)| Series::line(label, pts))
            .collect(),
    };
    let stem: String = series
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' || c == '_' {
                c
            } else {
                '_'
            }
        })
        .collect();
    grid_figure(dir, &format!("series-{stem}-stress-strain"), title, &[p])
}

/// Every file [`test_figures`] may write for test `id` into `dir`.
pub fn test_figure_paths(dir: &Path, id: i64) -> Vec<PathBuf> {
    ["signals", "cycles", "stress-strain"]
        .iter()
        .flat_map(|n| ["png", "svg"].map(|e| dir.join(format!("test-{id}-{n}.{e}"))))
        .collect()
}

/// Writes `test-ID-signals.{png,svg}`, for cyclic tests
/// `test-ID-cycles.{png,svg}` and, when the test has an Rp0.2,
/// `test-ID-stress-strain.{png,svg}` into `dir`; returns the files.
pub fn test_figures(dir: &Path, rec: &FigureRecord) -> Result<Vec<PathBuf>, PlotError> {
    let t = rec.test;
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
    let mut files = grid_figure(
        dir,
        &format!("test-{}-signals", t.id),
        &title,
        &signal_panels(rec),
    )?;
    if !rec.cycles.is_empty() {
        files.extend(cycle_figure(dir, rec, &title)?);
    }
    if let Some(rp) = result(&t.results, &res::RP02) {
        files.extend(stress_strain_figure(dir, rec, &title, rp)?);
    }
    Ok(files)
}

/// The panels of `test-ID-signals`: load, strain where the test was in
/// strain control, command, the adaptive gains, the tracking error and
/// the ISE.
fn signal_panels(rec: &FigureRecord) -> Vec<Panel> {
    let (t, samples) = (rec.test, rec.samples);
    let s: Vec<&Sample> = thin(samples, 20_000).collect();
    let pts = |f: &dyn Fn(&Sample) -> f64| s.iter().map(|x| (x.t_s, f(x))).collect::<Vec<_>>();
    let ise_all = rec.ise_curve();
    let ise_pts: Vec<(f64, f64)> = ise_all
        .iter()
        .step_by(ise_all.len().div_ceil(20_000).max(1))
        .chain(ise_all.last())
        .copied()
        .collect();
    let per_cycle_note = if rec.per_tick() {
        ""
    } else {
        " (one sample per cycle: see the cycles figure)"
    };
    // The demand and the reference model are in the active loop's volts
    // (record::Sample): drawn in kN only where the test was in load
    // control, as strain in % where it was in strain control.
    let modes = rec.sample_modes();
    let y_loop = rec.loop_measured_v();
    let strain_v = rec.strain_equivalent_v();
    // kN per unit of the loop's demand and reference model (the frame's).
    let unit_kn = rec.scales().load_unit_kn;
    let step = samples.len().div_ceil(20_000).max(1);
    let in_mode = |mode: &str, f: &dyn Fn(&Sample) -> f64| -> Vec<(f64, f64)> {
        samples
            .iter()
            .zip(&modes)
            .step_by(step)
            .map(|(x, m)| (x.t_s, if *m == mode { f(x) } else { f64::NAN }))
            .collect()
    };
    let mut panels = vec![panel(
        &format!("load{per_cycle_note}"),
        "load (kN)",
        vec![
            Series::line(
                "demand r (load control)",
                in_mode("load", &|x| x.demand_v * unit_kn),
            ),
            Series::line(
                "reference model x_m",
                in_mode("load", &|x| x.model_v * unit_kn),
            ),
            Series::line("measured load y", pts(&|x| x.load_kn)),
        ],
    )];
    if modes.contains(&"strain") {
        panels.push(panel(
            "strain",
            "strain (%)",
            vec![
                Series::line(
                    "demand r (strain control)",
                    in_mode("strain", &|x| x.demand_v / strain_v * 100.0),
                ),
                Series::line(
                    "reference model x_m",
                    in_mode("strain", &|x| x.model_v / strain_v * 100.0),
                ),
                Series::line("measured strain", pts(&|x| x.strain * 100.0)),
            ],
        ));
    }
    panels.push(panel(
        "valve command",
        "command u (V)",
        vec![Series::line("u", pts(&|x| x.command_v))],
    ));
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
    // The active loop's error, as the ISE and `limits.tracking_error_kn`
    // take it (load-equivalent kN in strain control; none in position control).
    let error_kn: Vec<(f64, f64)> = samples
        .iter()
        .zip(&y_loop)
        .step_by(step)
        .map(|(x, y)| (x.t_s, (x.model_v - y) * unit_kn))
        .collect();
    panels.push(panel(
        "tracking error of the active loop",
        "x_m - y (kN; load-equivalent in strain control)",
        vec![Series::line("x_m - y", error_kn)],
    ));
    let ise_title = match result(&t.results, &res::ISE) {
        Some(v) if rec.per_tick() => format!("ISE = {v:.4} V^2 s (as recorded)"),
        Some(v) => format!("ISE by cycle; recorded total {v:.4} V^2 s"),
        None => "ISE".into(),
    };
    panels.push(panel(
        &ise_title,
        "cumulative ISE (V^2 s)",
        vec![Series::line("ISE of x_m - y", ise_pts)],
    ));
    panels
}

/// `test-ID-stress-strain`: the curve with the modulus line, the offset
/// line and Rp0.2 (`rp`, MPa) marked, and a panel of the yielding when the
/// test went to large strain.
fn stress_strain_figure(
    dir: &Path,
    rec: &FigureRecord,
    title: &str,
    rp: f64,
) -> Result<Vec<PathBuf>, PlotError> {
    let (t, samples) = (rec.test, rec.samples);
    let curve = stress_strain_curve(t, samples);
    let e = result(&t.results, &res::OFFSET_LINE_MODULUS).unwrap_or(f64::NAN) * 1e3;
    let b = if result(&t.results, &res::MODULUS).map(|m| (m * 1e3 - e).abs() < 1e-6) == Some(true) {
        result(&t.results, &res::MODULUS_INTERCEPT).unwrap_or(0.0)
    } else {
        0.0
    };
    // Rm, or the highest stress of a test that stopped before its maximum.
    let top = result(&t.results, &res::RM)
        .or(result(&t.results, &res::MAX_STRESS))
        .unwrap_or(rp)
        * 1.05;
    // The axes are the measured curve's; the lines are clipped to them.
    let x_hi = curve.iter().map(|p| p.0).fold(0.0, f64::max).max(1e-6) * 1.05;
    let x_lo = curve.iter().map(|p| p.0).fold(0.0, f64::min);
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
        bounds: Some([x_lo, x_hi, 0.0_f64.min(-0.02 * top), top]),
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
    let mut panels = vec![p];
    // A test to large strain squeezes yielding into the first few
    // percent of the axis: a second panel shows it, with ReH and ReL.
    if x_hi > 2.0 * YIELD_PANEL_PCT {
        let mut zoom = panels[0].clone();
        zoom.title = "yielding (first 4 % of strain)".into();
        zoom.bounds = Some([x_lo, YIELD_PANEL_PCT, 0.0_f64.min(-0.02 * top), top]);
        for d in [&res::REH, &res::REL] {
            let sym = d.label;
            if let Some(v) = result(&t.results, d) {
                zoom.series.push(Series::line(
                    format!("{sym} = {v:.1} MPa"),
                    vec![(x_lo, v), (YIELD_PANEL_PCT, v)],
                ));
            }
        }
        panels.push(zoom);
    }
    grid_figure(dir, &format!("test-{}-stress-strain", t.id), title, &panels)
}

/// `test-ID-cycles`: per-cycle peak and valley (measured and commanded),
/// stiffness and ISE against the cycle number, from the `cycles` table.
fn cycle_figure(dir: &Path, rec: &FigureRecord, title: &str) -> Result<Vec<PathBuf>, PlotError> {
    let t = rec.test;
    let by_cycle = |f: &dyn Fn(&CycleRow) -> f64| -> Vec<(f64, f64)> {
        let step = rec.cycles.len().div_ceil(20_000).max(1);
        rec.cycles
            .iter()
            .step_by(step)
            .chain(rec.cycles.last())
            .map(|c| (c.cycle as f64, f(c)))
            .filter(|p| p.1.is_finite())
            .collect()
    };
    let cycle_panel = |title: String, y: &str, series: Vec<Series>| Panel {
        title,
        x_label: "cycle".into(),
        y_label: y.into(),
        log_y_floor: None,
        bounds: None,
        series,
    };
    let k_title = match rec.cycle_stiffness_reference_n_per_mm() {
        Some(k) => format!("stiffness per cycle (reference {k:.0} N/mm)"),
        None => "stiffness per cycle".into(),
    };
    let life = [&res::CYCLES_TO_FAILURE, &res::CYCLES_TO_FAILURE_STIFFNESS]
        .iter()
        .find_map(|n| result(&t.results, n).map(|v| format!(", cycles to failure {v:.0}")))
        .unwrap_or_default();
    let panels = [
        cycle_panel(
            format!("peak and valley per cycle{life}"),
            "load (kN)",
            vec![
                Series::line("peak", by_cycle(&|c| c.peak_kn)),
                Series::line("valley", by_cycle(&|c| c.valley_kn)),
                Series::line("commanded peak", by_cycle(&|c| c.demand_peak_kn)),
                Series::line("commanded valley", by_cycle(&|c| c.demand_valley_kn)),
            ],
        ),
        cycle_panel(
            k_title,
            "stiffness (N/mm)",
            vec![Series::line(
                "(peak - valley) / extension range",
                by_cycle(&|c| c.stiffness_n_per_mm),
            )],
        ),
        cycle_panel(
            "ISE per cycle".into(),
            "ISE (V^2 s)",
            vec![Series::line("ISE of x_m - y", by_cycle(&|c| c.ise_v2s))],
        ),
    ];
    grid_figure(dir, &format!("test-{}-cycles", t.id), title, &panels)
}
