//! `rioc synth`: a synthetic observed movement (CSV) from chosen weights.

use super::args::count;
use super::{load_setup, parse_finite, parse_nonnegative, parse_positive};
use crate::arm::{CostTerm, DocSpec, NUM_COSTS};
use crate::ioc::{csv, synth, Observation};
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
    /// Seconds of rest written before the movement (at the start posture) and after it (at
    /// the final posture), with the same noise; 0 for none.
    #[arg(long, default_value_t = 0.3, value_parser = parse_nonnegative, allow_hyphen_values = true)]
    pub rest: f64,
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
    let movement = synth::movement(&cfg, &spec, &settings.ipm, args.rate)
        .context("cannot make the synthetic movement")?;
    let mut obs = with_rests(&movement, args.rest, args.rate)?;
    synth::add_noise(&mut obs.q, noise, args.seed).context("--noise-deg")?;
    csv::write_observation(&args.out, &obs)?;
    eprintln!(
        "synth: {} samples ({} s of movement, {} s of rest before and after) at {} Hz \
         (noise {} deg, seed {}) written to {}",
        obs.t.len(),
        args.duration,
        args.rest,
        args.rate,
        args.noise_deg,
        args.seed,
        args.out.display()
    );
    Ok(())
}

/// The noise-free samples of `movement` (times from 0) between `round(rest_s * rate_hz)`
/// samples at its first posture and as many at its last, one sample interval apart; times
/// from 0 at the first rest sample.
pub fn with_rests(
    movement: &synth::Movement,
    rest_s: f64,
    rate_hz: f64,
) -> anyhow::Result<Observation> {
    let (Some(&first), Some(&last), Some(&t_end)) =
        (movement.q.first(), movement.q.last(), movement.t.last())
    else {
        bail!("the synthetic movement has no samples");
    };
    let n = (rest_s * rate_hz).round();
    if n > synth::MAX_SAMPLES as f64 {
        bail!(
            "--rest {rest_s} s at {rate_hz} Hz: more than {} samples",
            synth::MAX_SAMPLES
        );
    }
    let n = n as usize;
    let step = 1.0 / rate_hz;
    let lead = n as f64 * step;
    let mut obs = Observation {
        t: (0..n).map(|k| k as f64 * step).collect(),
        q: vec![first; n],
    };
    obs.t.extend(movement.t.iter().map(|t| t + lead));
    obs.q.extend_from_slice(&movement.q);
    obs.t
        .extend((1..=n).map(|k| lead + t_end + k as f64 * step));
    obs.q.extend(std::iter::repeat_n(last, n));
    Ok(obs)
}
