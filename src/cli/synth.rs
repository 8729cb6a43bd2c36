//! `rioc synth`: a synthetic observed movement (CSV) from chosen weights.

use super::args::count;
use super::{load_setup, parse_finite, parse_nonnegative, parse_positive};
use crate::arm::{CostTerm, DocSpec, NUM_COSTS};
use crate::ioc::{csv, synth};
use anyhow::{bail, Context};
use std::path::PathBuf;

/// Solve the DOC at given weights, sample it and write the joint angles as CSV.
#[derive(Debug, Clone, clap::Args)]
pub struct SynthArgs {
    /// Configuration file (sections `arm`, `limits`, `costs`, optional `ioc`).
    /// Without it, the built-in copy of config/arm.yaml (`rioc config print arm`).
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Start posture `shoulder,elbow` (rad).
    #[arg(long, value_name = "A,B", value_delimiter = ',', num_args = 1, required = true,
          value_parser = parse_finite, allow_hyphen_values = true)]
    pub q_init: Vec<f64>,
    /// x coordinate of the vertical bar the fingertip ends on (m).
    #[arg(long, value_parser = parse_finite, allow_hyphen_values = true)]
    pub bar_x: f64,
    /// Movement duration (s).
    #[arg(long, value_parser = parse_positive, allow_hyphen_values = true)]
    pub duration: f64,
    /// The seven cost weights `w1,...,w7` in the order joint_velocity, joint_acceleration,
    /// distance_to_bar, ee_velocity, ee_acceleration, torque, power; nonnegative, sum 1.
    #[arg(long, value_name = "W1,...,W7", value_delimiter = ',', num_args = 1, required = true,
          value_parser = parse_finite, allow_hyphen_values = true)]
    pub weights: Vec<f64>,
    /// DOC grid intervals N (default: the config's `ioc.nodes`, 50).
    #[arg(long, allow_hyphen_values = true)]
    pub nodes: Option<usize>,
    /// Sampling rate of the written movement (Hz).
    #[arg(long, default_value_t = 100.0, value_parser = parse_positive, allow_hyphen_values = true)]
    pub rate: f64,
    /// Standard deviation of the Gaussian noise added to every angle (degrees).
    #[arg(long, default_value_t = 0.0, value_parser = parse_nonnegative, allow_hyphen_values = true)]
    pub noise_deg: f64,
    /// Seed of the noise.
    #[arg(long, default_value_t = 0, allow_hyphen_values = true)]
    pub seed: u64,
    /// Output CSV (`t,shoulder,elbow`).
    #[arg(long)]
    pub out: PathBuf,
}

/// Checks that the weights are nonnegative and sum to 1 (to 1e-6) and removes the rounding
/// of a hand-written list so that they sum to 1 exactly.
pub fn normalized_weights(w: &[f64; NUM_COSTS]) -> anyhow::Result<[f64; NUM_COSTS]> {
    for (k, &v) in CostTerm::ALL.iter().zip(w) {
        if v < 0.0 {
            bail!("--weights: weight of `{}` is negative ({v})", k.name());
        }
    }
    let sum: f64 = w.iter().sum();
    if (sum - 1.0).abs() > 1e-6 {
        bail!("--weights: the seven weights must sum to 1, they sum to {sum}");
    }
    Ok(w.map(|v| v / sum))
}

/// Runs `rioc synth`.
pub fn run(args: &SynthArgs) -> anyhow::Result<()> {
    let (cfg, settings) = {
        let setup = load_setup(args.config.as_deref())?;
        (setup.arm, setup.ioc)
    };
    let q = count("--q-init", &args.q_init, 2)?;
    let w = count("--weights", &args.weights, NUM_COSTS)?;
    let mut weights = [0.0; NUM_COSTS];
    weights.copy_from_slice(w);
    let spec = DocSpec {
        q_init: [q[0], q[1]],
        bar_x: args.bar_x,
        duration: args.duration,
        nodes: args.nodes.unwrap_or(settings.nodes),
        weights: normalized_weights(&weights)?,
        final_rest: true,
    };
    let noise = args.noise_deg.to_radians();
    let obs = synth::observation(&cfg, &spec, &settings.ipm, args.rate, noise, args.seed)
        .context("cannot make the synthetic movement")?;
    csv::write_observation(&args.out, &obs)?;
    eprintln!(
        "synth: {} samples over {} s at {} Hz (noise {} deg, seed {}) written to {}",
        obs.t.len(),
        args.duration,
        args.rate,
        args.noise_deg,
        args.seed,
        args.out.display()
    );
    Ok(())
}
