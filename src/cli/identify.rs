//! `rioc identify`: the cost weights of one observed movement (a CSV file).
//!
//! The file may hold rests before and after the movement ([`super::rests`]): they are
//! found, give the noise and the start posture, and are trimmed; a movement that does not
//! end at rest on the bar is `rejected` without identification. Then the fit verdicts of
//! [`crate::ioc::verdict`] apply (`poor_fit`, `stalled`, `within_noise`, `fit_ratio`).

use super::rests::{self, Examined, NoiseOrigin};
use super::{
    check_bar_reachable, check_output_file, load_setup, parse_finite, parse_nonnegative, Finish,
};
use crate::arm::{ArmConfig, CostTerm};
use crate::ioc::{self, csv, FitSettings, Identification, IocSettings, Observation};
use crate::plot::{self, IdentificationFigure, Series, WeightBar};
use crate::report::{Method, NoiseSource, Report, RunInfo, SegmentReport, SegmentStatus};
use crate::segment::{PointingTarget, SegmenterSettings};
use anyhow::{bail, Context};
use std::path::{Path, PathBuf};

/// Exit codes of `rioc identify` (also in the README).
pub const EXIT_CODES: &str = "\
Exit codes:
  0  every movement converged
  1  any other status: rejected (not a pointing movement: the reason names the failed test
     and its numbers), failed, poor_fit, stalled, max_iterations; the report is still written
  2  usage or input error (bad options, unreadable or invalid CSV, several movements in one
     file, bar out of reach, unwritable output), found before any work";

/// Identify the cost weights of one pointing movement from a CSV of joint angles.
#[derive(Debug, Clone, clap::Args)]
#[command(after_help = EXIT_CODES)]
pub struct IdentifyArgs {
    /// Configuration file (sections `arm`, `limits`, `costs`, optional `ioc`).
    /// Without it, the built-in copy of config/arm.yaml (`rioc config print arm`).
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Observed movement: CSV with header `t,shoulder,elbow` (s, rad), one movement with
    /// optional rests before and after it (they give the noise and the start posture and
    /// are trimmed; `rioc synth` writes 0.3 s of each). Repeat it for several movements of
    /// one person (segments 0..n-1 in the order given), pooled into the report's `subject`;
    /// `--plot` is then a folder.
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
    /// Joint-angle noise standard deviation (deg), `S` for both joints or `S,E`, used when
    /// the file has too little rest to measure it (rests win). Without either, the noise
    /// is estimated from the fit residual (a warning in the reason; no within-noise test).
    #[arg(long, value_name = "S[,E]", value_delimiter = ',', num_args = 1,
          value_parser = parse_nonnegative, allow_hyphen_values = true)]
    pub noise_deg: Vec<f64>,
    /// Model-error allowance (deg): an RMSE above it and above the noise bound is
    /// `poor_fit` (default 5: the paper's model fits real pointing to 4.2 +- 2.2 deg).
    #[arg(long, value_parser = parse_nonnegative, allow_hyphen_values = true)]
    pub model_tolerance_deg: Option<f64>,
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
    let mut fit = FitSettings::default();
    if let Some(t) = args.model_tolerance_deg {
        fit.model_tolerance_deg = t;
    }
    fit.validate().context("--model-tolerance-deg")?;
    let noise = noise_option(&args.noise_deg)?;
    check_bar_reachable("--bar-x", args.bar_x, &cfg)?;
    let obs = csv::read_observation(input)?;
    let examined = examine_file(input, &obs, &cfg, args.bar_x, noise)?;
    check_nodes(&settings, &examined.movement, input)?;
    let id = identify_examined(&cfg, &settings, &fit, &examined, args.bar_x, args.method);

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
        // The reconstruction's times are from the onset; show the movement likewise.
        let moved = &examined.movement;
        let t0 = moved.t.first().copied().unwrap_or(0.0);
        let shown = Observation {
            t: moved.t.iter().map(|t| t - t0).collect(),
            q: moved.q.clone(),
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

/// `--noise-deg`: none, one value for both joints or one per joint.
pub fn noise_option(values: &[f64]) -> anyhow::Result<Option<[f64; 2]>> {
    match values {
        [] => Ok(None),
        [s] => Ok(Some([*s, *s])),
        [s, e] => Ok(Some([*s, *e])),
        more => bail!(
            "--noise-deg: expected 1 or 2 values (both joints, or shoulder,elbow), got {}",
            more.len()
        ),
    }
}

/// Finds the rests of one file and runs the tests of a pointing movement
/// ([`rests::examine`]) with the node's default segmenter settings.
pub fn examine_file(
    path: &Path,
    obs: &Observation,
    cfg: &ArmConfig,
    bar_x: f64,
    noise_deg: Option<[f64; 2]>,
) -> anyhow::Result<Examined> {
    let target = PointingTarget {
        l1: cfg.arm.l1,
        l2: cfg.arm.l2,
        bar_x,
    };
    rests::examine(obs, target, &SegmenterSettings::default(), noise_deg)
        .with_context(|| format!("{}", path.display()))
}

/// The grid may be at most [`MAX_NODES_PER_SAMPLE`] times finer than the movement's samples.
pub fn check_nodes(
    settings: &IocSettings,
    movement: &Observation,
    path: &Path,
) -> anyhow::Result<()> {
    let max_nodes = MAX_NODES_PER_SAMPLE * movement.t.len();
    if settings.nodes > max_nodes {
        bail!(
            "--nodes {}: more than {MAX_NODES_PER_SAMPLE} x the {} samples of the movement in \
             {} (at most {max_nodes}); a finer grid than the data only costs time",
            settings.nodes,
            movement.t.len(),
            path.display()
        );
    }
    Ok(())
}

/// Identifies an examined movement: `rejected` (not identified) when it failed a test,
/// else [`ioc::identify`] on the trimmed samples with the noise found; the reason starts
/// with what was found (rests, noise, tests) and the report carries `noise_deg`.
pub fn identify_examined(
    cfg: &ArmConfig,
    settings: &IocSettings,
    fit: &FitSettings,
    examined: &Examined,
    bar_x: f64,
    method: Method,
) -> Identification {
    let found = examined.notes.join("; ");
    let mut id = match &examined.rejection {
        Some(why) => {
            let span = ioc::observation_span(&examined.movement);
            let reason = format!("{why}; {found}");
            let mut id = Identification::failed(method, span, reason);
            id.report = SegmentReport {
                status: SegmentStatus::Rejected,
                ..id.report
            };
            id
        }
        None => {
            let mut id = ioc::identify(
                cfg,
                settings,
                fit,
                &examined.movement,
                bar_x,
                method,
                examined.noise_deg,
            );
            id.report.reason = if id.report.reason.is_empty() {
                found
            } else {
                format!("{}; {found}", id.report.reason)
            };
            id
        }
    };
    let fit_report = &mut id.report.fit;
    if fit_report.noise_deg.is_empty() {
        if let Some(n) = examined.noise_deg {
            fit_report.noise_deg = n.map(|v| v.max(fit.noise_floor_deg)).to_vec();
        }
    }
    if fit_report.noise_source.is_none() && examined.noise_origin != NoiseOrigin::None {
        fit_report.noise_source = Some(NoiseSource::Measured);
    }
    id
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
