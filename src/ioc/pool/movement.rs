//! One movement of a pooled identification: its observation on the DOC grid and the prior
//! on its start posture from the rest before onset.
//!
//! The start posture `q_0` of every movement is a nuisance parameter fitted with the
//! weights. Its prior is the mean of the `n` rest samples before onset with variance
//! `sigma^2 / n`; in the least-squares objective (whose unit is one angle's `sigma^2`)
//! that is the term `n |q_0 - mean|^2`, i.e. two residual rows `sqrt(n) (q_0 - mean)`.

use super::super::{resample, DocEvaluator, IocError, IocSettings, Observation};
use crate::arm::ArmConfig;
use serde::{Deserialize, Serialize};

/// The rest before a movement's onset: mean posture, number of samples and their spread.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RestPrior {
    /// Mean joint angles of the rest samples (rad).
    pub mean: [f64; 2],
    /// Number of rest samples `n` (the prior's variance is `sigma^2 / n`).
    pub count: usize,
    /// Sample variance of one angle about the mean, both joints pooled (rad^2); `None`
    /// with fewer than two samples.
    pub variance: Option<f64>,
}

impl RestPrior {
    /// The prior from the rest samples before onset (at least one, all finite).
    pub fn from_samples(samples: &[[f64; 2]]) -> Result<Self, IocError> {
        if samples.is_empty() {
            return Err(IocError::BadObservation(
                "no rest samples for the prior".into(),
            ));
        }
        if let Some(i) = samples
            .iter()
            .position(|q| !q.iter().all(|v| v.is_finite()))
        {
            return Err(IocError::BadObservation(format!(
                "rest sample {i} is not finite: {:?}",
                samples[i]
            )));
        }
        let n = samples.len();
        let mean = [0, 1].map(|j| samples.iter().map(|q| q[j]).sum::<f64>() / n as f64);
        let variance = (n >= 2).then(|| {
            let ss: f64 = samples
                .iter()
                .map(|q| (q[0] - mean[0]).powi(2) + (q[1] - mean[1]).powi(2))
                .sum();
            ss / (2 * (n - 1)) as f64
        });
        Ok(Self {
            mean,
            count: n,
            variance,
        })
    }

    /// The prior term `n |q0 - mean|^2` of the objective.
    pub fn penalty(&self, q0: &[f64; 2]) -> f64 {
        self.count as f64 * ((q0[0] - self.mean[0]).powi(2) + (q0[1] - self.mean[1]).powi(2))
    }
}

/// A movement as the pool keeps it (also in the state file): the observed joint angles on
/// the `N + 1` grid nodes, the grid's time span, the bar and the start-posture prior.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PoolMovement {
    /// Segment id.
    pub id: u32,
    /// Observed joint angles on the grid nodes (rad).
    pub q_obs: Vec<[f64; 2]>,
    /// Time of node 0 (s).
    pub t0: f64,
    /// Movement duration (s).
    pub duration: f64,
    /// Bar position (m).
    pub bar_x: f64,
    /// The rest before onset; without it `q_0` is fitted from the movement alone.
    pub prior: Option<RestPrior>,
    /// Mean variance of a grid angle relative to a sample's: resampling interpolates
    /// between two samples with weights `1 - s, s`, so a node's noise variance is
    /// `((1 - s)^2 + s^2) sigma^2`. Maps the rests' per-sample noise to the grid.
    #[serde(default = "unit")]
    pub noise_factor: f64,
}

fn unit() -> f64 {
    1.0
}

/// The mean of `(1 - s)^2 + s^2` over the grid nodes of [`resample`] (same bracketing).
fn interpolation_noise_factor(t: &[f64], nodes: usize) -> f64 {
    let (t0, last) = (t[0], t.len() - 1);
    let tf = t[last] - t0;
    let mut k = 0;
    let mut sum = 0.0;
    for i in 0..=nodes {
        if i == 0 || i == nodes {
            sum += 1.0;
            continue;
        }
        let ti = t0 + tf * i as f64 / nodes as f64;
        while k + 1 < last && t[k + 1] <= ti {
            k += 1;
        }
        let s = ((ti - t[k]) / (t[k + 1] - t[k])).clamp(0.0, 1.0);
        sum += (1.0 - s).powi(2) + s * s;
    }
    sum / (nodes + 1) as f64
}

impl PoolMovement {
    /// Resamples `obs` onto `nodes` intervals (as per-movement identification does).
    pub fn from_observation(
        id: u32,
        obs: &Observation,
        bar_x: f64,
        prior: Option<RestPrior>,
        nodes: usize,
    ) -> Result<Self, IocError> {
        let (q_obs, duration) = resample(obs, nodes)?;
        Ok(Self {
            id,
            q_obs,
            t0: obs.t[0],
            duration,
            bar_x,
            prior,
            noise_factor: interpolation_noise_factor(&obs.t, nodes),
        })
    }

    /// The start posture a fit begins from: the rest mean, else the first sample.
    pub fn initial_q0(&self) -> [f64; 2] {
        self.prior.as_ref().map_or_else(
            || self.q_obs.first().copied().unwrap_or([0.0; 2]),
            |p| p.mean,
        )
    }

    /// Residual rows of this movement in the stacked least-squares problem.
    pub fn rows(&self) -> usize {
        2 * self.q_obs.len() + if self.prior.is_some() { 2 } else { 0 }
    }
}

/// A pooled movement with its DOC evaluator (warm starts persist across pooled updates)
/// and its current start-posture estimate.
pub struct PoolMember {
    pub movement: PoolMovement,
    pub evaluator: DocEvaluator,
    /// Current estimate of `q_0`.
    pub q0: [f64; 2],
}

impl PoolMember {
    /// Sets up the movement's DOC (same N as per-movement identification) at its prior.
    pub fn new(
        cfg: &ArmConfig,
        settings: &IocSettings,
        movement: PoolMovement,
    ) -> Result<Self, IocError> {
        let mut evaluator = DocEvaluator::new(
            cfg,
            settings,
            movement.q_obs.clone(),
            movement.t0,
            movement.duration,
            movement.bar_x,
        )?;
        let q0 = movement.initial_q0();
        evaluator.set_q_init(q0)?;
        Ok(Self {
            movement,
            evaluator,
            q0,
        })
    }
}
