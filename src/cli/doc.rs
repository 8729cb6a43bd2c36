//! `rioc doc`: solve one arm pointing DOC and print the optimal movement as JSON.

use super::args::{checked_weights, count};
use super::{
    check_bar_reachable, check_output_file, load_setup, parse_finite, parse_positive, Finish,
};
use crate::arm::{ArmDoc, CostTerm, DocSpec, NUM_COSTS};
use crate::ipm::SolveStatus;
use crate::ipm::Workspace;
use anyhow::Context;
use serde::Serialize;
use std::collections::BTreeMap;
use std::path::PathBuf;

/// Arguments of `rioc doc`.
#[derive(Debug, clap::Args)]
pub struct DocArgs {
    /// Configuration file (arm, limits, cost scales, solver settings).
    /// Without it, the built-in copy of config/arm.yaml (`rioc config print arm`).
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Initial posture q1,q2 in radians.
    #[arg(long, value_name = "Q1,Q2", value_delimiter = ',', num_args = 1, required = true,
          value_parser = parse_finite, allow_hyphen_values = true)]
    pub q_init: Vec<f64>,
    /// x position of the vertical bar, metres.
    #[arg(long, value_parser = parse_finite, allow_hyphen_values = true)]
    pub bar_x: f64,
    /// Movement duration, seconds (> 0).
    #[arg(long, value_parser = parse_positive, allow_hyphen_values = true)]
    pub duration: f64,
    /// Number of shooting intervals N (2..=MAX_DOC_NODES, 2000).
    #[arg(long, default_value_t = 50, allow_hyphen_values = true)]
    pub nodes: usize,
    /// The seven cost weights in the order joint_velocity, joint_acceleration,
    /// distance_to_bar, ee_velocity, ee_acceleration, torque, power; >= 0, summing to 1
    /// (a vector with another positive sum is normalised, with a note on stderr).
    #[arg(long, value_name = "W1,...,W7", value_delimiter = ',', num_args = 1, required = true,
          value_parser = parse_finite, allow_hyphen_values = true)]
    pub weights: Vec<f64>,
    /// Write the JSON here instead of standard output.
    #[arg(long)]
    pub out: Option<PathBuf>,
}

/// Largest `--nodes` of `rioc doc`: beyond it one solve takes minutes and its JSON tens of
/// megabytes (N = 400 solves in about 0.05 s; the cost grows about linearly per iteration).
pub const MAX_DOC_NODES: usize = 2000;

/// The JSON written by `rioc doc`.
#[derive(Debug, Serialize)]
pub struct DocOutput {
    pub status: crate::ipm::SolveStatus,
    pub iterations: usize,
    pub objective: f64,
    pub costs: BTreeMap<&'static str, f64>,
    pub weights: BTreeMap<&'static str, f64>,
    pub weights_normalized: bool,
    pub kkt_error: f64,
    pub solve_time_s: f64,
    pub nodes: usize,
    pub dt: f64,
    pub q: Vec<[f64; 2]>,
    pub dq: Vec<[f64; 2]>,
    pub tau: Vec<[f64; 2]>,
}

/// Validated inputs of one DOC solve.
pub fn spec_from_args(args: &DocArgs) -> anyhow::Result<(DocSpec, bool)> {
    let q = count("--q-init", &args.q_init, 2)?;
    if !(2..=MAX_DOC_NODES).contains(&args.nodes) {
        anyhow::bail!(
            "--nodes: must be in 2..={MAX_DOC_NODES}, got {}",
            args.nodes
        );
    }
    let w = count("--weights", &args.weights, NUM_COSTS)?;
    let (w, normalized) = checked_weights("--weights", w)?;
    let mut weights = [0.0; NUM_COSTS];
    weights.copy_from_slice(&w);
    let spec = DocSpec {
        q_init: [q[0], q[1]],
        bar_x: args.bar_x,
        duration: args.duration,
        nodes: args.nodes,
        weights,
        final_rest: true,
    };
    Ok((spec, normalized))
}

/// Runs `rioc doc`: [`Finish::Success`] when the DOC is solved (or acceptable), else
/// [`Finish::Unsuccessful`] with the status; the JSON is written in both cases.
pub fn run(args: &DocArgs) -> anyhow::Result<Finish> {
    let (spec, normalized) = spec_from_args(args)?;
    if let Some(out) = &args.out {
        check_output_file("--out", out)?;
    }
    if normalized {
        eprintln!(
            "note: --weights did not sum to 1; normalised to {:?}",
            spec.weights
        );
    }
    let setup = load_setup(args.config.as_deref())?;
    let (cfg, settings) = (setup.arm, setup.solver);
    check_bar_reachable("--bar-x", spec.bar_x, &cfg)?;
    let doc = ArmDoc::new(&cfg, &spec)?;
    let mut ws = Workspace::new(&doc, &settings)?;
    let sol = ws.solve(&doc, None);
    let traj = doc.trajectory(&sol.x);
    let raw = doc.raw_costs(&sol.x);
    let out = DocOutput {
        status: sol.status,
        iterations: sol.stats.iterations,
        objective: sol.stats.objective,
        costs: CostTerm::ALL
            .iter()
            .map(|c| (c.name(), raw[c.index()]))
            .collect(),
        weights: CostTerm::ALL
            .iter()
            .map(|c| (c.name(), spec.weights[c.index()]))
            .collect(),
        weights_normalized: normalized,
        kkt_error: sol.stats.kkt_error,
        solve_time_s: sol.stats.solve_time_s,
        nodes: spec.nodes,
        dt: traj.dt,
        q: traj.q,
        dq: traj.dq,
        tau: traj.tau,
    };
    let text = serde_json::to_string_pretty(&out)?;
    match &args.out {
        Some(path) => std::fs::write(path, text + "\n")
            .with_context(|| format!("writing {}", path.display()))?,
        None => println!("{text}"),
    }
    Ok(match out.status {
        SolveStatus::Solved | SolveStatus::Acceptable => Finish::Success,
        status => Finish::Unsuccessful(format!("the DOC was not solved: status {status:?}")),
    })
}
