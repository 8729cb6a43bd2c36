//! `rioc identify`: the cost weights of one observed movement (a CSV file).

use super::{check_bar_reachable, check_output_file, load_setup, parse_finite, Finish};
use crate::arm::CostTerm;
use crate::ioc::{self, csv, Identification, Observation};
use crate::plot::{self, IdentificationFigure, Series, WeightBar};
use crate::report::{Method, Report, RunInfo, SegmentStatus};
use anyhow::{bail, Context};
use std::path::{Path, PathBuf};

/// Identify the cost weights of one pointing movement from a CSV of joint angles.
#[derive(Debug, Clone, clap::Args)]
pub struct IdentifyArgs {
    /// Configuration file (sections `arm`, `limits`, `costs`, optional `ioc`).
    /// Without it, the built-in copy of config/arm.yaml (`rioc config print arm`).
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Observed movement: CSV with header `t,shoulder,elbow` (s, rad); the whole file is
    /// the movement. Repeat it for several movements of one person (segments 0..n-1 in
    /// the order given), pooled into the report's `subject`; `--plot` is then a folder.
    #[arg(long, required = true)]
    pub input: Vec<PathBuf>,
    /// x coordinate of the vertical bar the fingertip ends on (m).
    #[arg(long, value_parser = parse_finite, allow_hyphen_values = true)]
    pub bar_x: f64,
    /// DOC grid intervals N (default: the config's `ioc.nodes`, 50).
    #[arg(long, allow_hyphen_values = true)]
    pub nodes: Option<usize>,
    /// Identification method.
    #[arg(long, value_enum, default_value_t = Method::Rioc)]
    pub method: Method,
    /// Write the report (JSON) here instead of standard output.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Draw observed vs reconstructed joint angles and the weights (SVG).
    #[arg(long)]
    pub plot: Option<PathBuf>,
}

/// Largest DOC grid of `identify` relative to the observation: N above this many times the
/// samples interpolates far below the data's resolution and only costs time.
pub const MAX_NODES_PER_SAMPLE: usize = 4;

/// Runs `rioc identify`. The report is written whatever the status; the command is
/// [`Finish::Success`] only when the identification converged.
pub fn run(args: &IdentifyArgs) -> anyhow::Result<Finish> {
    if args.input.len() > 1 {
        return super::identify_pool::run(args);
    }
    let Some(input) = args.input.first() else {
        bail!("--input: at least one CSV file is required");
    };
    if let Some(out) = &args.out {
        check_output_file("--out", out)?;
    }
    if let Some(plot) = &args.plot {
        check_output_file("--plot", plot)?;
    }
    let setup = load_setup(args.config.as_deref())?;
    let (cfg, mut settings) = (setup.arm, setup.ioc);
    if let Some(n) = args.nodes {
        settings.nodes = n;
        settings.validate().context("--nodes")?;
    }
    check_bar_reachable("--bar-x", args.bar_x, &cfg)?;
    let obs = csv::read_observation(input)?;
    let max_nodes = MAX_NODES_PER_SAMPLE * obs.t.len();
    if settings.nodes > max_nodes {
        bail!(
            "--nodes {}: more than {MAX_NODES_PER_SAMPLE} x the {} samples of {} (at most {max_nodes}); \
             a finer grid than the data only costs time",
            settings.nodes,
            obs.t.len(),
            input.display()
        );
    }
    let fit = ioc::FitSettings::default();
    let id = ioc::identify(&cfg, &settings, &fit, &obs, args.bar_x, args.method, None);

    let report = Report {
        run: RunInfo::new(
            "identify",
            &setup.source,
            &cfg,
            &settings,
            &[("ioc.seed", settings.seed)],
        ),
        segments: vec![id.report.clone()],
        ..Report::default()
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
            input.display(),
            id.report.method.as_str(),
            status_text(&id)
        );
        // The reconstruction's times are from the onset; show the observation likewise.
        let t0 = obs.t.first().copied().unwrap_or(0.0);
        let shown = Observation {
            t: obs.t.iter().map(|t| t - t0).collect(),
            q: obs.q.clone(),
        };
        plot::write_svg(path, &figure(title, &shown, &id, None))
            .with_context(|| format!("cannot draw {}", path.display()))?;
    }
    Ok(if id.report.status != SegmentStatus::Converged {
        Finish::Unsuccessful(format!(
            "identification {}: {}",
            status_text(&id),
            id.report.reason
        ))
    } else {
        Finish::Success
    })
}

fn status_text(id: &Identification) -> String {
    let status = id.report.status.name();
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
