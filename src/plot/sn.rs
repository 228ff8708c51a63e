//! The S-N diagram of an S-N campaign: stress amplitude against cycles on
//! log-log axes, failures as filled circles, runouts as open triangles
//! (with "runout" in the legend), and the fitted Basquin line
//! sigma_a = sigma_f' (2 N)^b over the range of the failures.

use std::path::{Path, PathBuf};

use plotters::prelude::*;

use super::{PlotError, ensure_font};
use crate::analysis::{BasquinFit, SnPoint};
use crate::output::AtomicFile;

fn draw<DB: DrawingBackend>(
    root: DrawingArea<DB, plotters::coord::Shift>,
    title: &str,
    points: &[SnPoint],
    fit: Option<&BasquinFit>,
) -> Result<(), String>
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE).map_err(|e| e.to_string())?;
    let n_lo = points.iter().map(|p| p.cycles).fold(f64::MAX, f64::min);
    let n_hi = points.iter().map(|p| p.cycles).fold(f64::MIN, f64::max);
    let s_lo = points
        .iter()
        .map(|p| p.amplitude_mpa)
        .fold(f64::MAX, f64::min);
    let s_hi = points
        .iter()
        .map(|p| p.amplitude_mpa)
        .fold(f64::MIN, f64::max);
    let (n_lo, n_hi) = ((n_lo / 3.0).max(1.0), (n_hi * 3.0).max(10.0));
    let (s_lo, s_hi) = (s_lo / 1.3, s_hi * 1.3);
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 24))
        .margin(16)
        .x_label_area_size(50)
        .y_label_area_size(70)
        .build_cartesian_2d(
            (n_lo..n_hi)
                .log_scale()
                .with_key_points(one_two_five(n_lo, n_hi)),
            (s_lo..s_hi)
                .log_scale()
                .with_key_points(round_steps(s_lo, s_hi)),
        )
        .map_err(|e| e.to_string())?;
    chart
        .configure_mesh()
        .x_desc("cycles N")
        .y_desc("stress amplitude, MPa")
        .x_label_formatter(&|n| cycles_label(*n))
        .y_label_formatter(&|s| format!("{s:.0}"))
        .label_style(("sans-serif", 14))
        .draw()
        .map_err(|e| e.to_string())?;
    let blue = RGBColor(0, 90, 181);
    let red = RGBColor(220, 50, 32);
    let fails = points.iter().filter(|p| !p.runout);
    chart
        .draw_series(fails.map(|p| Circle::new((p.cycles, p.amplitude_mpa), 6, blue.filled())))
        .map_err(|e| e.to_string())?
        .label("failure")
        .legend(move |(x, y)| Circle::new((x + 10, y), 5, blue.filled()));
    let runouts = points.iter().filter(|p| p.runout);
    chart
        .draw_series(
            runouts
                .map(|p| TriangleMarker::new((p.cycles, p.amplitude_mpa), 8, red.stroke_width(2))),
        )
        .map_err(|e| e.to_string())?
        .label("runout (not in the fit)")
        .legend(move |(x, y)| TriangleMarker::new((x + 10, y), 6, red.stroke_width(2)));
    if let Some(f) = fit {
        let fails = points.iter().filter(|p| !p.runout).map(|p| p.cycles);
        let (a, b) = (
            fails.clone().fold(f64::MAX, f64::min),
            fails.fold(f64::MIN, f64::max),
        );
        let line: Vec<(f64, f64)> = (0..=20)
            .map(|i| {
                let n = a * (b / a).powf(i as f64 / 20.0);
                (n, f.basquin_sf_mpa * (2.0 * n).powf(f.basquin_b))
            })
            .collect();
        chart
            .draw_series(LineSeries::new(line, BLACK.stroke_width(2)))
            .map_err(|e| e.to_string())?
            .label(format!(
                "Basquin: {:.0} MPa (2N)^{:.4}, b in [{:.4}, {:.4}]",
                f.basquin_sf_mpa, f.basquin_b, f.ci95_b[0], f.ci95_b[1]
            ))
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLACK.stroke_width(2)));
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .label_font(("sans-serif", 14))
        .position(SeriesLabelPosition::UpperRight)
        .draw()
        .map_err(|e| e.to_string())?;
    root.present().map_err(|e| e.to_string())
}

/// The 1-2-5 values of each decade within [lo, hi] (the log axis's own key
/// points are every integer multiple of a decade, whose labels run into
/// each other past 3e6 cycles).
fn one_two_five(lo: f64, hi: f64) -> Vec<f64> {
    let mut out = Vec::new();
    let mut decade = 10f64.powi(lo.log10().floor() as i32);
    while decade <= hi {
        for m in [1.0, 2.0, 5.0] {
            let v = m * decade;
            if (lo..=hi).contains(&v) {
                out.push(v);
            }
        }
        decade *= 10.0;
    }
    out
}

/// About six round stress values within [lo, hi], MPa: steps of 1, 2 or 5
/// times a power of ten (a log axis over 73-162 MPa labels only 100).
fn round_steps(lo: f64, hi: f64) -> Vec<f64> {
    let raw = (hi - lo) / 6.0;
    let p = 10f64.powi(raw.log10().floor() as i32);
    let step = [1.0, 2.0, 5.0, 10.0]
        .into_iter()
        .map(|m| m * p)
        .find(|s| *s >= raw)
        .unwrap_or(10.0 * p);
    let first = (lo / step).ceil() as i64;
    let last = (hi / step).floor() as i64;
    (first..=last).map(|i| i as f64 * step).collect()
}

/// A cycle count as a label: 500, 2000, 5e4, 1e6, 2e6.
fn cycles_label(n: f64) -> String {
    if n < 1e4 {
        format!("{n:.0}")
    } else {
        let e = n.log10().floor() as i32;
        let m = n / 10f64.powi(e);
        if (m - m.round()).abs() < 1e-6 {
            format!("{}e{e}", m.round())
        } else {
            format!("{m:.1}e{e}")
        }
    }
}

/// Draws the S-N diagram of `points` (and `fit`) into `DIR/NAME-sn.png`
/// and `DIR/NAME-sn.svg`; returns both paths.
pub fn sn_figure(
    dir: &Path,
    name: &str,
    points: &[SnPoint],
    fit: Option<&BasquinFit>,
) -> Result<Vec<PathBuf>, PlotError> {
    ensure_font()?;
    let err = |path: &Path, message: String| PlotError::Draw {
        path: path.to_path_buf(),
        message,
    };
    std::fs::create_dir_all(dir).map_err(|e| err(dir, e.to_string()))?;
    let stem = crate::output::safe_file_stem(name);
    let title = format!("S-N diagram, campaign {name}");
    let png = dir.join(format!("{stem}-sn.png"));
    let svg = dir.join(format!("{stem}-sn.svg"));
    let size = (1100, 750);
    let png_tmp = AtomicFile::create(&png).map_err(|e| err(&png, e.to_string()))?;
    draw(
        BitMapBackend::new(png_tmp.path(), size).into_drawing_area(),
        &title,
        points,
        fit,
    )
    .map_err(|m| err(&png, m))?;
    let svg_tmp = AtomicFile::create(&svg).map_err(|e| err(&svg, e.to_string()))?;
    draw(
        SVGBackend::new(svg_tmp.path(), size).into_drawing_area(),
        &title,
        points,
        fit,
    )
    .map_err(|m| err(&svg, m))?;
    png_tmp.commit().map_err(|e| err(&png, e.to_string()))?;
    svg_tmp.commit().map_err(|e| err(&svg, e.to_string()))?;
    Ok(vec![png, svg])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn axis_key_points_are_1_2_5_decades_and_round_stresses() {
        assert_eq!(one_two_five(1.5e5, 9e6), vec![2e5, 5e5, 1e6, 2e6, 5e6]);
        assert_eq!(
            round_steps(73.0, 162.0),
            vec![80.0, 100.0, 120.0, 140.0, 160.0]
        );
        let labels: Vec<String> = [500.0, 2e4, 461_600.0, 2e6]
            .into_iter()
            .map(cycles_label)
            .collect();
        assert_eq!(labels, ["500", "2e4", "4.6e5", "2e6"]);
    }
}
