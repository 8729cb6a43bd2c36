//! The person's pooled weights converging over movements: one line per weight after each
//! update, a +/- 1 std band around it, and the true weights when known (synthetic data).

use super::{draw_err, PlotError, FONT};
use plotters::prelude::*;
use std::path::Path;

/// The estimate after one update.
#[derive(Debug, Clone, PartialEq)]
pub struct ConvergenceStep {
    /// The movement (segment id) that triggered the update.
    pub segment_id: u32,
    /// Weights in the order of [`ConvergenceFigure::names`].
    pub weights: Vec<f64>,
    /// Their standard deviations, same order.
    pub std: Vec<f64>,
}

/// The figure: weights named `names`, one step per update that carries an estimate.
#[derive(Debug, Clone, PartialEq)]
pub struct ConvergenceFigure {
    pub title: String,
    pub names: Vec<String>,
    pub steps: Vec<ConvergenceStep>,
    /// The generating weights (synthetic data), same order as `names`.
    pub truth: Option<Vec<f64>>,
}

const SIZE: (u32, u32) = (1000, 560);

/// Renders the figure as SVG text.
pub fn render_convergence_svg(figure: &ConvergenceFigure) -> Result<String, PlotError> {
    let k = figure.names.len();
    if figure.steps.is_empty() {
        return Err(PlotError::Empty("pooled estimates"));
    }
    if k == 0 {
        return Err(PlotError::Empty("weights"));
    }
    for s in &figure.steps {
        if s.weights.len() != k || s.std.len() != k {
            return Err(PlotError::LengthMismatch {
                what: "pooled estimate",
                t: k,
                q: s.weights.len().min(s.std.len()),
            });
        }
    }
    if let Some(t) = &figure.truth {
        if t.len() != k {
            return Err(PlotError::LengthMismatch {
                what: "true weights",
                t: k,
                q: t.len(),
            });
        }
    }
    let n = figure.steps.len();
    let top = figure
        .steps
        .iter()
        .flat_map(|s| s.weights.iter().zip(&s.std).map(|(w, d)| w + d.min(1.0)))
        .chain(figure.truth.iter().flatten().copied())
        .filter(|v| v.is_finite())
        .fold(0.05, f64::max)
        .min(1.05);
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, SIZE).into_drawing_area();
        root.fill(&WHITE).map_err(draw_err)?;
        let root = root.titled(&figure.title, (FONT, 22)).map_err(draw_err)?;
        let x_max = n as f64 + 0.5;
        let mut chart = ChartBuilder::on(&root)
            .caption(
                "Pooled weights after each movement, +/- 1 std (bands), truth (dashed)",
                (FONT, 17),
            )
            .margin(14)
            .x_label_area_size(42)
            .y_label_area_size(56)
            .right_y_label_area_size(10)
            .build_cartesian_2d(0.5..x_max, 0.0..top * 1.1)
            .map_err(draw_err)?;
        let labels: Vec<String> = figure
            .steps
            .iter()
            .map(|s| s.segment_id.to_string())
            .collect();
        chart
            .configure_mesh()
            .x_labels(n.min(20))
            .x_label_formatter(&|x: &f64| {
                let i = x.round() as usize;
                if (x - i as f64).abs() < 1e-6 && i >= 1 {
                    labels.get(i - 1).cloned().unwrap_or_default()
                } else {
                    String::new()
                }
            })
            .x_desc("after movement (segment id)")
            .y_desc("weight")
            .label_style((FONT, 14))
            .draw()
            .map_err(draw_err)?;
        for (j, name) in figure.names.iter().enumerate() {
            let color = Palette99::pick(j).to_rgba();
            let xs = (1..n + 1).map(|i| i as f64);
            let w = |s: &ConvergenceStep| s.weights[j];
            let d = |s: &ConvergenceStep| if s.std[j].is_finite() { s.std[j] } else { 0.0 };
            let mut band: Vec<(f64, f64)> = xs
                .clone()
                .zip(&figure.steps)
                .map(|(x, s)| (x, (w(s) + d(s)).min(top * 1.1)))
                .collect();
            band.extend(
                xs.clone()
                    .zip(&figure.steps)
                    .rev()
                    .map(|(x, s)| (x, (w(s) - d(s)).max(0.0))),
            );
            chart
                .draw_series(std::iter::once(Polygon::new(
                    band,
                    color.mix(0.15).filled(),
                )))
                .map_err(draw_err)?;
            let line: Vec<(f64, f64)> = xs.zip(&figure.steps).map(|(x, s)| (x, w(s))).collect();
            chart
                .draw_series(LineSeries::new(line.clone(), color.stroke_width(2)))
                .map_err(draw_err)?
                .label(name.clone())
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2))
                });
            chart
                .draw_series(line.into_iter().map(|p| Circle::new(p, 3, color.filled())))
                .map_err(draw_err)?;
            if let Some(t) = figure.truth.as_ref().map(|t| t[j]) {
                chart
                    .draw_series(DashedLineSeries::new(
                        [(0.5, t), (x_max, t)],
                        6,
                        4,
                        color.stroke_width(1),
                    ))
                    .map_err(draw_err)?;
            }
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .label_font((FONT, 14))
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK.mix(0.4))
            .draw()
            .map_err(draw_err)?;
        root.present().map_err(draw_err)?;
    }
    Ok(svg)
}

/// Renders the figure and writes it to `path`.
pub fn write_convergence_svg(path: &Path, figure: &ConvergenceFigure) -> Result<(), PlotError> {
    let svg = render_convergence_svg(figure)?;
    std::fs::write(path, svg).map_err(|source| PlotError::Write {
        path: path.to_path_buf(),
        source,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn figure(steps: usize) -> ConvergenceFigure {
        ConvergenceFigure {
            title: "pooled test".into(),
            names: vec!["torque".into(), "jerk".into()],
            steps: (0..steps)
                .map(|i| ConvergenceStep {
                    segment_id: i as u32,
                    weights: vec![0.4, 0.6],
                    std: vec![0.2 / (i + 1) as f64, f64::NAN],
                })
                .collect(),
            truth: Some(vec![0.35, 0.65]),
        }
    }

    #[test]
    fn renders_one_line_per_weight() {
        let svg = render_convergence_svg(&figure(3)).expect("render");
        assert!(svg.starts_with("<svg"));
        for text in [
            "pooled test",
            "torque",
            "jerk",
            "after movement (segment id)",
        ] {
            assert!(svg.contains(text), "missing {text}");
        }
    }

    #[test]
    fn refuses_empty_or_ragged_input() {
        let e = render_convergence_svg(&figure(0)).expect_err("empty");
        assert!(e.to_string().contains("pooled estimates"), "{e}");
        let mut f = figure(2);
        f.steps[1].weights.pop();
        let e = render_convergence_svg(&f).expect_err("ragged");
        assert!(e.to_string().contains("pooled estimate has"), "{e}");
    }
}
