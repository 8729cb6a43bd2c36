//! SVG figures (plotters) of an identification: observed vs reconstructed joint angles, and
//! the identified weights with their standard deviations as error bars.

pub mod convergence;

use plotters::coord::ranged1d::SegmentValue;
use plotters::prelude::*;
use std::path::{Path, PathBuf};
use thiserror::Error;

/// A plotting failure.
#[derive(Debug, Error)]
pub enum PlotError {
    #[error("cannot draw the figure: {0}")]
    Draw(String),
    #[error("nothing to plot: {0}")]
    Empty(&'static str),
    #[error("{what} has {t} times but {q} samples")]
    LengthMismatch {
        what: &'static str,
        t: usize,
        q: usize,
    },
    #[error("cannot write {path}: {source}")]
    Write {
        path: PathBuf,
        source: std::io::Error,
    },
}

fn draw_err<E: std::fmt::Debug>(e: E) -> PlotError {
    PlotError::Draw(format!("{e:?}"))
}

/// A joint-angle time series (s, rad).
#[derive(Debug, Clone, Copy)]
pub struct Series<'a> {
    pub t: &'a [f64],
    pub q: &'a [[f64; 2]],
}

/// One weight bar: the identified value, its standard deviation and, for synthetic data,
/// the true weight.
#[derive(Debug, Clone, PartialEq)]
pub struct WeightBar {
    pub name: String,
    pub value: f64,
    pub std: Option<f64>,
    pub truth: Option<f64>,
}

/// Everything drawn in an identification figure.
#[derive(Debug, Clone)]
pub struct IdentificationFigure<'a> {
    pub title: String,
    pub observed: Series<'a>,
    pub reconstructed: Option<Series<'a>>,
    pub weights: Vec<WeightBar>,
}

const SIZE: (u32, u32) = (1280, 560);
const JOINTS: [(&str, RGBColor); 2] = [
    ("shoulder", RGBColor(31, 119, 180)),
    ("elbow", RGBColor(214, 39, 40)),
];
const FONT: &str = "sans-serif";

/// Renders the figure as SVG text.
pub fn render_svg(figure: &IdentificationFigure) -> Result<String, PlotError> {
    check_series("observation", &figure.observed)?;
    if let Some(r) = &figure.reconstructed {
        check_series("reconstruction", r)?;
    }
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, SIZE).into_drawing_area();
        root.fill(&WHITE).map_err(draw_err)?;
        let root = root.titled(&figure.title, (FONT, 22)).map_err(draw_err)?;
        let (left, right) = root.split_horizontally(SIZE.0 * 11 / 20);
        draw_angles(&left, figure)?;
        draw_weights(&right, &figure.weights)?;
        root.present().map_err(draw_err)?;
    }
    Ok(svg)
}

/// Renders the figure and writes it to `path`.
pub fn write_svg(path: &Path, figure: &IdentificationFigure) -> Result<(), PlotError> {
    let svg = render_svg(figure)?;
    std::fs::write(path, svg).map_err(|source| PlotError::Write {
        path: path.to_path_buf(),
        source,
    })
}

fn check_series(what: &'static str, s: &Series) -> Result<(), PlotError> {
    if s.t.len() != s.q.len() {
        return Err(PlotError::LengthMismatch {
            what,
            t: s.t.len(),
            q: s.q.len(),
        });
    }
    if s.t.is_empty() {
        return Err(PlotError::Empty(what));
    }
    Ok(())
}

/// Finite (min, max) of an iterator, widened so that a constant series still has a range.
fn span(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = values
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
            (lo.min(v), hi.max(v))
        });
    if !lo.is_finite() {
        return (0.0, 1.0);
    }
    let pad = ((hi - lo) * 0.06).max(1e-3);
    (lo - pad, hi + pad)
}

fn draw_angles(
    area: &DrawingArea<SVGBackend, plotters::coord::Shift>,
    figure: &IdentificationFigure,
) -> Result<(), PlotError> {
    let mut all = vec![figure.observed];
    all.extend(figure.reconstructed);
    let (t0, t1) = span(all.iter().flat_map(|s| s.t.iter().copied()));
    let (y0, y1) = span(
        all.iter()
            .flat_map(|s| s.q.iter().flat_map(|q| q.iter().map(|v| v.to_degrees()))),
    );
    // Headroom above the data for the legend.
    let y1 = y1 + 0.3 * (y1 - y0);
    let mut chart = ChartBuilder::on(area)
        .caption(
            "Joint angles: observed (dots) vs reconstructed (lines)",
            (FONT, 17),
        )
        .margin(14)
        .x_label_area_size(42)
        .y_label_area_size(56)
        .build_cartesian_2d(t0..t1, y0..y1)
        .map_err(draw_err)?;
    chart
        .configure_mesh()
        .x_desc("time (s)")
        .y_desc("angle (deg)")
        .label_style((FONT, 14))
        .draw()
        .map_err(draw_err)?;
    for (j, (name, color)) in JOINTS.iter().enumerate() {
        let obs = figure.observed;
        let points = obs
            .t
            .iter()
            .zip(obs.q)
            .map(|(&t, q)| (t, q[j].to_degrees()));
        chart
            .draw_series(points.map(|p| Circle::new(p, 3, color.mix(0.55).filled())))
            .map_err(draw_err)?
            .label(format!("{name} observed"))
            .legend(move |(x, y)| Circle::new((x + 10, y), 3, color.mix(0.55).filled()));
        if let Some(rec) = figure.reconstructed {
            let line = rec
                .t
                .iter()
                .zip(rec.q)
                .map(|(&t, q)| (t, q[j].to_degrees()));
            chart
                .draw_series(LineSeries::new(line, color.stroke_width(2)))
                .map_err(draw_err)?
                .label(format!("{name} reconstructed"))
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2))
                });
        }
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperLeft)
        .label_font((FONT, 14))
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK.mix(0.4))
        .draw()
        .map_err(draw_err)?;
    Ok(())
}

fn draw_weights(
    area: &DrawingArea<SVGBackend, plotters::coord::Shift>,
    weights: &[WeightBar],
) -> Result<(), PlotError> {
    if weights.is_empty() {
        return Err(PlotError::Empty("weights"));
    }
    let top = weights
        .iter()
        .map(|w| {
            let std = w.std.filter(|s| s.is_finite()).unwrap_or(0.0);
            (w.value + std).max(w.truth.unwrap_or(0.0))
        })
        .fold(0.0, f64::max);
    let x_max = (top * 1.15).clamp(0.05, 1.05);
    let caption = if weights.iter().any(|w| w.truth.is_some()) {
        "Weights (bars), +/- 1 std (whiskers), truth (diamonds)"
    } else {
        "Weights (bars), +/- 1 std (whiskers)"
    };
    let n = weights.len();
    let names: Vec<String> = weights.iter().map(|w| w.name.clone()).collect();
    let label = move |v: &SegmentValue<usize>| match v {
        // Rows are drawn bottom-up: the first cost term is the top row.
        SegmentValue::CenterOf(r) | SegmentValue::Exact(r) => names
            .get(n.wrapping_sub(r + 1))
            .cloned()
            .unwrap_or_default(),
        SegmentValue::Last => String::new(),
    };
    let mut chart = ChartBuilder::on(area)
        .caption(caption, (FONT, 17))
        .margin(14)
        .x_label_area_size(42)
        .y_label_area_size(130)
        .build_cartesian_2d(0.0..x_max, (0..n - 1).into_segmented())
        .map_err(draw_err)?;
    chart
        .configure_mesh()
        .disable_y_mesh()
        .light_line_style(WHITE)
        .y_labels(n)
        .y_label_formatter(&label)
        .x_desc("weight")
        .label_style((FONT, 14))
        .draw()
        .map_err(draw_err)?;
    let bar_color = RGBColor(120, 160, 200);
    chart
        .draw_series(weights.iter().enumerate().map(|(i, w)| {
            let value = w.value.clamp(0.0, x_max);
            let row = n - 1 - i;
            let mut bar = Rectangle::new(
                [
                    (0.0, SegmentValue::Exact(row)),
                    (value, SegmentValue::Exact(row + 1)),
                ],
                bar_color.filled(),
            );
            bar.set_margin(6, 6, 0, 0);
            bar
        }))
        .map_err(draw_err)?;
    for (i, w) in weights.iter().enumerate() {
        let centre = || SegmentValue::CenterOf(n - 1 - i);
        if let Some(std) = w.std.filter(|s| s.is_finite() && *s > 0.0) {
            let lo = (w.value - std).clamp(0.0, x_max);
            let hi = (w.value + std).clamp(0.0, x_max);
            let whisker =
                PathElement::new(vec![(lo, centre()), (hi, centre())], BLACK.stroke_width(2));
            chart
                .draw_series(std::iter::once(whisker))
                .map_err(draw_err)?;
            let caps = [lo, hi].map(|x| {
                EmptyElement::at((x, centre()))
                    + PathElement::new(vec![(0, -7), (0, 7)], BLACK.stroke_width(2))
            });
            chart.draw_series(caps).map_err(draw_err)?;
        }
        if let Some(truth) = w.truth.filter(|t| t.is_finite()) {
            let x = truth.clamp(0.0, x_max);
            let diamond = EmptyElement::at((x, centre()))
                + Polygon::new(
                    vec![(0, -7), (6, 0), (0, 7), (-6, 0)],
                    RGBColor(230, 120, 0).filled(),
                );
            chart
                .draw_series(std::iter::once(diamond))
                .map_err(draw_err)?;
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn figure<'a>(t: &'a [f64], q: &'a [[f64; 2]]) -> IdentificationFigure<'a> {
        IdentificationFigure {
            title: "test movement".to_string(),
            observed: Series { t, q },
            reconstructed: Some(Series { t, q }),
            weights: vec![
                WeightBar {
                    name: "joint_velocity".into(),
                    value: 0.3,
                    std: Some(0.05),
                    truth: Some(0.28),
                },
                WeightBar {
                    name: "torque".into(),
                    value: 0.7,
                    std: None,
                    truth: None,
                },
            ],
        }
    }

    #[test]
    fn renders_svg_with_labels() {
        let t: Vec<f64> = (0..20).map(|i| i as f64 * 0.05).collect();
        let q: Vec<[f64; 2]> = t.iter().map(|t| [-1.4 + t, 0.2 + 0.5 * t]).collect();
        let svg = render_svg(&figure(&t, &q)).expect("render");
        assert!(svg.starts_with("<svg"), "{}", &svg[..40]);
        for text in [
            "test movement",
            "joint_velocity",
            "torque",
            "time (s)",
            "elbow reconstructed",
        ] {
            assert!(svg.contains(text), "missing {text}");
        }
    }

    #[test]
    fn rejects_inconsistent_series() {
        let t = [0.0, 1.0];
        let q = [[0.0, 0.0]];
        let e = render_svg(&figure(&t, &q)).expect_err("mismatch");
        assert!(
            e.to_string()
                .contains("observation has 2 times but 1 samples"),
            "{e}"
        );
    }
}
