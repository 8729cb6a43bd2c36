//! `rioc replay --plot DIR`: one SVG per identified segment, observed against reconstructed
//! joint angles, and the weights with their standard deviations.

use crate::arm::CostTerm;
use crate::pipeline::SegmentResult;
use plotters::prelude::*;
use std::path::Path;

/// A figure could not be written.
#[derive(Debug, thiserror::Error)]
#[error("figure {path}: {problem}")]
pub struct FigureError {
    pub path: String,
    pub problem: String,
}

/// Writes `segment_<id>.svg` into `dir` (created) for every result with a reconstruction;
/// returns how many.
pub fn write_all(
    dir: &Path,
    results: &[SegmentResult],
    joint_names: [String; 2],
) -> Result<usize, FigureError> {
    std::fs::create_dir_all(dir).map_err(|e| FigureError {
        path: dir.display().to_string(),
        problem: e.to_string(),
    })?;
    let mut n = 0;
    for r in results.iter().filter(|r| r.reconstruction.is_some()) {
        let path = dir.join(format!("segment_{:03}.svg", r.report.id));
        draw(&path, r, &joint_names).map_err(|problem| FigureError {
            path: path.display().to_string(),
            problem,
        })?;
        n += 1;
    }
    Ok(n)
}

fn draw(path: &Path, r: &SegmentResult, names: &[String; 2]) -> Result<(), String> {
    let err = |e: &dyn std::fmt::Display| e.to_string();
    let Some(rec) = &r.reconstruction else {
        return Ok(());
    };
    let root = SVGBackend::new(path, (1000, 420)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| err(&e))?;
    let (left, right) = root.split_horizontally(620);
    let t0 = r.start;
    let deg = |v: f64| v.to_degrees();
    let obs: Vec<(f64, [f64; 2])> = r
        .observed_t
        .iter()
        .zip(&r.observed_q)
        .map(|(&t, q)| (t - t0, [deg(q[0]), deg(q[1])]))
        .collect();
    // Reconstruction times are from the onset already.
    let recon: Vec<(f64, [f64; 2])> = rec
        .t
        .iter()
        .zip(&rec.q)
        .map(|(&t, q)| (t, [deg(q[0]), deg(q[1])]))
        .collect();
    let all = obs
        .iter()
        .chain(&recon)
        .flat_map(|(_, q)| q.iter().copied());
    let (lo, hi) = all.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
        (a.min(v), b.max(v))
    });
    let pad = ((hi - lo) * 0.08).max(1.0);
    let t_end = (r.end - t0).max(1e-3);
    let status = format!("{:?}", r.report.status).to_lowercase();
    let caption = format!(
        "segment {} [{:.2}, {:.2}] s, {status}, rmse {:.3} deg",
        r.report.id,
        r.report.start,
        r.report.end,
        r.report.rmse_deg.unwrap_or(f64::NAN)
    );
    let mut chart = ChartBuilder::on(&left)
        .caption(caption, ("sans-serif", 18))
        .margin(12)
        .x_label_area_size(36)
        .y_label_area_size(48)
        .build_cartesian_2d(0.0..t_end, (lo - pad)..(hi + pad))
        .map_err(|e| err(&e))?;
    chart
        .configure_mesh()
        .x_desc("time from onset [s]")
        .y_desc("joint angle [deg]")
        .draw()
        .map_err(|e| err(&e))?;
    let colors = [BLUE, RED];
    for j in 0..2 {
        let c = colors[j];
        chart
            .draw_series(
                obs.iter()
                    .map(|(t, q)| Circle::new((*t, q[j]), 2, c.mix(0.5).filled())),
            )
            .map_err(|e| err(&e))?
            .label(format!("{} observed", names[j]))
            .legend(move |(x, y)| Circle::new((x + 10, y), 3, c.mix(0.5).filled()));
        chart
            .draw_series(LineSeries::new(
                recon.iter().map(|(t, q)| (*t, q[j])),
                c.stroke_width(2),
            ))
            .map_err(|e| err(&e))?
            .label(format!("{} reconstructed", names[j]))
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(2)));
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .draw()
        .map_err(|e| err(&e))?;

    let terms = CostTerm::ALL;
    let w: Vec<(f64, f64)> = terms
        .iter()
        .map(|c| {
            (
                r.report.weights.get(c.name()).copied().unwrap_or(0.0),
                r.report.weight_std.get(c.name()).copied().unwrap_or(0.0),
            )
        })
        .collect();
    let top = w
        .iter()
        .map(|(v, s)| v + if s.is_finite() { *s } else { 0.0 })
        .fold(0.1f64, f64::max)
        * 1.15;
    let mut bars = ChartBuilder::on(&right)
        .caption("weights (± 1 std)", ("sans-serif", 18))
        .margin(12)
        .x_label_area_size(70)
        .y_label_area_size(44)
        .build_cartesian_2d(0.0..terms.len() as f64, 0.0..top.min(1.5))
        .map_err(|e| err(&e))?;
    bars.configure_mesh()
        .disable_x_mesh()
        .x_labels(terms.len() * 2 + 1)
        .x_label_formatter(&|x| {
            let k = x.floor() as usize;
            if (x - x.floor() - 0.5).abs() < 0.26 && k < terms.len() {
                terms[k].name().replace('_', "\n")
            } else {
                String::new()
            }
        })
        .draw()
        .map_err(|e| err(&e))?;
    bars.draw_series(w.iter().enumerate().map(|(k, (v, _))| {
        Rectangle::new(
            [(k as f64 + 0.15, 0.0), (k as f64 + 0.85, *v)],
            BLUE.mix(0.6).filled(),
        )
    }))
    .map_err(|e| err(&e))?;
    bars.draw_series(
        w.iter()
            .enumerate()
            .filter(|(_, (_, s))| s.is_finite())
            .map(|(k, (v, s))| {
                let x = k as f64 + 0.5;
                PathElement::new(
                    vec![(x, (v - s).max(0.0)), (x, v + s)],
                    BLACK.stroke_width(2),
                )
            }),
    )
    .map_err(|e| err(&e))?;
    root.present().map_err(|e| err(&e))?;
    Ok(())
}
