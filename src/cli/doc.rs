//! `rioc doc`: solve one arm pointing DOC and print the optimal movement as JSON.

use super::args::{checked_weights, parse_list, parse_number};
use crate::arm::{ArmConfig, ArmDoc, CostTerm, DocSpec, NUM_COSTS};
use crate::config::load_solver_settings;
use crate::ipm::Workspace;
use anyhow::Context;
use serde::Serialize;
use std::collections::BTreeMap;
use std::path::PathBuf;

/// Arguments of `rioc doc`.
#[derive(Debug, clap::Args)]
pub struct DocArgs {
    /// Configuration file (arm, limits, cost scales, solver settings).
    #[arg(long, default_value = "config/arm.yaml")]
    pub config: PathBuf,
    /// Initial posture q1,q2 in radians.
    #[arg(long, value_name = "Q1,Q2", allow_hyphen_values = true)]
    pub q_init: String,
    /// x position of the vertical bar, metres.
    #[arg(long, allow_hyphen_values = true)]
    pub bar_x: String,
    /// Movement duration, seconds.
    #[arg(long)]
    pub duration: String,
    /// Number of shooting intervals N (>= 2).
    #[arg(long, default_value_t = 50)]
    pub nodes: usize,
    /// The seven cost weights in the order joint_velocity, joint_acceleration,
    /// distance_to_bar, ee_velocity, ee_acceleration, torque, power; >= 0, summing to 1
    /// (a vector with another positive sum is normalised, with a note on stderr).
    #[arg(long, value_name = "W1,...,W7")]
    pub weights: String,
    /// Write the JSON here instead of standard output.
    #[arg(long)]
    pub out: Option<PathBuf>,
}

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
    let q = parse_list("--q-init", &args.q_init, 2)?;
    let bar_x = parse_number("--bar-x", &args.bar_x)?;
    let duration = parse_number("--duration", &args.duration)?;
    if duration <= 0.0 {
        anyhow::bail!("--duration: must be positive, got {duration}");
    }
    if args.nodes < 2 {
        anyhow::bail!("--nodes: must be at least 2, got {}", args.nodes);
    }
    let w = parse_list("--weights", &args.weights, NUM_COSTS)?;
    let (w, normalized) = checked_weights("--weights", &w)?;
    let mut weights = [0.0; NUM_COSTS];
    weights.copy_from_slice(&w);
    let spec = DocSpec {
        q_init: [q[0], q[1]],
        bar_x,
        duration,
        nodes: args.nodes,
        weights,
        final_rest: true,
    };
    Ok((spec, normalized))
}

/// Runs `rioc doc`.
pub fn run(args: &DocArgs) -> anyhow::Result<()> {
    let (spec, normalized) = spec_from_args(args)?;
    if normalized {
        eprintln!(
            "note: --weights did not sum to 1; normalised to {:?}",
            spec.weights
        );
    }
    let cfg = ArmConfig::load(&args.config)?;
    let settings = load_solver_settings(&args.config)?;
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
    Ok(())
}
