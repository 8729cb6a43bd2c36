//! Synthetic sessions of one person for the pooled-estimate benchmark and tests: movements
//! from random start postures (DOC optima at the person's weights, sampled at 100 Hz, with
//! Gaussian noise), each with its rest before onset.

use crate::arm::{ArmConfig, ArmModel, DocSpec, NUM_COSTS};
use crate::ioc::pool::{PoolMovement, RestPrior};
use crate::ioc::{synth, IocSettings};
use rand::RngExt;

/// Bar position of the sessions (m).
pub const BAR_X: f64 = 0.55;
/// Sampling rate (Hz).
pub const RATE_HZ: f64 = 100.0;
/// Rest before each onset (s).
pub const REST_S: f64 = 0.3;

/// One synthetic movement and its generating start posture.
#[derive(Debug, Clone, PartialEq)]
pub struct SessionMovement {
    pub movement: PoolMovement,
    pub q_init: [f64; 2],
}

/// A movement of the person with `weights`: random start posture whose fingertip is at
/// least 0.1 m before the bar, random duration 0.8-1.3 s, `noise_rad` on every sample
/// (movement and rest), grid of `ioc.nodes` intervals. Postures whose DOC does not solve
/// are redrawn (up to 20 times).
pub fn movement<R: rand::Rng>(
    cfg: &ArmConfig,
    ioc: &IocSettings,
    weights: &[f64; NUM_COSTS],
    noise_rad: f64,
    id: u32,
    rng: &mut R,
) -> anyhow::Result<SessionMovement> {
    movement_of(cfg, ioc, weights, noise_rad, id, None, rng)
}

/// [`movement`] with a fixed `duration` (s) when given. With a duration that is a
/// multiple of `ioc.nodes / RATE_HZ` every grid node is a sample, so a noise-free movement
/// is reproduced exactly by its DOC (otherwise resampling between samples that straddle a
/// node of the piecewise-linear Euler movement adds a tiny interpolation error).
pub fn movement_of<R: rand::Rng>(
    cfg: &ArmConfig,
    ioc: &IocSettings,
    weights: &[f64; NUM_COSTS],
    noise_rad: f64,
    id: u32,
    duration: Option<f64>,
    rng: &mut R,
) -> anyhow::Result<SessionMovement> {
    let model = ArmModel::new(&cfg.arm);
    let mut last_error = None;
    for _ in 0..20 {
        let q_init = synth::random_posture(rng);
        if model.fingertip(q_init)[0] > BAR_X - 0.1 {
            continue;
        }
        let spec = DocSpec {
            q_init,
            bar_x: BAR_X,
            duration: duration.unwrap_or_else(|| 0.8 + 0.5 * rng.random::<f64>()),
            nodes: ioc.nodes,
            weights: *weights,
            final_rest: true,
        };
        let seed = rng.random::<u64>();
        match synth::rested_observation(cfg, &spec, &ioc.ipm, RATE_HZ, noise_rad, REST_S, seed) {
            Ok(r) => {
                let prior = RestPrior::from_samples(&r.rest)?;
                let movement =
                    PoolMovement::from_observation(id, &r.movement, BAR_X, Some(prior), ioc.nodes)?;
                return Ok(SessionMovement { movement, q_init });
            }
            Err(e) => last_error = Some(e),
        }
    }
    Err(anyhow::anyhow!(
        "no solvable movement in 20 draws: {}",
        last_error.map_or_else(|| "postures too close to the bar".into(), |e| e.to_string())
    ))
}

/// `|a - b|_1`.
pub fn l1(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y).abs()).sum()
}
