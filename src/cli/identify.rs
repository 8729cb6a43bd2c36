//! `rioc identify`: the cost weights of one observed movement (a CSV file).

use super::{load_config, parse_finite, DEFAULT_CONFIG};
use crate::arm::CostTerm;
use crate::ioc::{self, csv, Identification, Observation};
use crate::plot::{self, IdentificationFigure, Series, WeightBar};
use crate::report::{Method, Report, SegmentStatus};
use anyhow::{bail, Context};
use std::path::{Path, PathBuf};

/// Identification method on the command line.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum MethodArg {
    /// Riemannian IOC (Gauss-Newton with the DOC's Riemannian Jacobian).
    Rioc,
    /// Derivative-free bilevel baseline (COBYLA around the DOC).
    Bilevel,
}

impl From<MethodArg> for Method {
    fn from(m: MethodArg) -> Method {
        match m {
            MethodArg::Rioc => Method::Rioc,
            MethodArg::Bilevel => Method::Bilevel,
        }
    }
}

/// Identify the cost weights of one pointing movement from a CSV of joint angles.
#[derive(Debug, Clone, clap::Args)]
pub struct IdentifyArgs {
    /// Configuration file (sections `arm`, `limits`, `costs`, optional `ioc`).
    #[arg(long, default_value = DEFAULT_CONFIG)]
    pub config: PathBuf,
    /// Observed movement: CSV with header `t,shoulder,elbow` (s, rad); the whole file is
    /// the movement.
    #[arg(long)]
    pub input: PathBuf,
    /// x coordinate of the vertical bar the fingertip ends on (m).
    #[arg(long, value_parser = parse_finite, allow_hyphen_values = true)]
    pub bar_x: f64,
    /// DOC grid intervals N (default: the config's `ioc.nodes`, 50).
    #[arg(long)]
    pub nodes: Option<usize>,
    /// Identification method.
    #[arg(long, value_enum, default_value_t = MethodArg::Rioc)]
    pub method: MethodArg,
    /// Write the report (JSON) here instead of standard output.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Draw observed vs reconstructed joint angles and the weights (SVG).
    #[arg(long)]
    pub plot: Option<PathBuf>,
}

/// Runs `rioc identify`. The report is written even when the identification fails; the
/// command then returns an error carrying the reason.
pub fn run(args: &IdentifyArgs) -> anyhow::Result<()> {
    let (cfg, mut settings) = load_config(&args.config)?;
    if let Some(n) = args.nodes {
        settings.nodes = n;
        settings.validate().context("--nodes")?;
    }
    let obs = csv::read_observation(&args.input)?;
    // TODO(wave 2): `fit:` settings and the measured noise (rests, --noise-deg).
    let fit = ioc::FitSettings::default();
    let id = ioc::identify(
        &cfg,
        &settings,
        &fit,
        &obs,
        args.bar_x,
        args.method.into(),
        None,
    );

    let report = Report {
        segments: vec![id.report.clone()],
    };
    match &args.out {
        Some(path) => write_report(path, &report)?,
        None => println!(
            "{}",
            serde_json::to_string_pretty(&report).context("cannot serialise the report")?
        ),
    }
    eprint!("{}", summary(&id));
    if let Some(path) = &args.plot {
        let title = format!(
            "{} ({}, {})",
            args.input.display(),
            id.report.method.as_str(),
            status_text(&id)
        );
        plot::write_svg(path, &figure(title, &obs, &id, None))
            .with_context(|| format!("cannot draw {}", path.display()))?;
    }
    if id.report.status == SegmentStatus::Failed {
        bail!("identification failed: {}", id.report.reason);
    }
    Ok(())
}

fn status_text(id: &Identification) -> String {
    let status = format!("{:?}", id.report.status).to_lowercase();
    match id.report.rmse_deg {
        Some(rmse) => format!("{status}, RMSE {rmse:.3} deg"),
        None => status,
    }
}

/// A human-readable summary of one identification (several lines).
pub fn summary(id: &Identification) -> String {
    let r = &id.report;
    let mut s = format!(
        "{}: {} in {:.3} s, {} DOC solves{}\n",
        r.method.as_str(),
        status_text(id),
        r.solve_time_s,
        r.doc_solves,
        if r.reason.is_empty() {
            String::new()
        } else {
            format!(" ({})", r.reason)
        }
    );
    for k in CostTerm::ALL {
        if let Some(w) = r.weights.get(k.name()) {
            let std = r
                .weight_std
                .get(k.name())
                .map(|s| format!(" +/- {s:.4}"))
                .unwrap_or_default();
            s.push_str(&format!("  {:<20} {w:.4}{std}\n", k.name()));
        }
    }
    s
}

/// The figure of one identification: observation, reconstruction, weights with standard
/// deviations, and the true weights when known (synthetic data).
pub fn figure<'a>(
    title: String,
    obs: &'a Observation,
    id: &'a Identification,
    truth: Option<&[f64; 7]>,
) -> IdentificationFigure<'a> {
    let weights = CostTerm::ALL
        .iter()
        .enumerate()
        .map(|(k, term)| WeightBar {
            name: term.name().to_string(),
            value: id.report.weights.get(term.name()).copied().unwrap_or(0.0),
            std: id.report.weight_std.get(term.name()).copied(),
            truth: truth.map(|t| t[k]),
        })
        .collect();
    IdentificationFigure {
        title,
        observed: Series {
            t: &obs.t,
            q: &obs.q,
        },
        reconstructed: id
            .reconstruction
            .as_ref()
            .map(|r| Series { t: &r.t, q: &r.q }),
        weights,
    }
}

/// Writes a report with the given segments as pretty JSON.
pub fn write_report(path: &Path, report: &Report) -> anyhow::Result<()> {
    let json = serde_json::to_string_pretty(report).context("cannot serialise the report")?;
    std::fs::write(path, json + "\n")
        .with_context(|| format!("cannot write report {}", path.display()))
}
