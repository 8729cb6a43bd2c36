//! Inverse optimal control: the cost weights of an observed pointing movement.
//!
//! The observed joint angles, resampled onto the N+1 nodes of the DOC grid, give `q_obs`.
//! With `w = (gamma, 1 - sum gamma)` and `q(gamma)` the optimum of the arm DOC
//! ([`crate::arm::ArmDoc`]) for the weights `w`, the identification problem is
//!
//! ```text
//!   min_gamma  F(gamma) = sum_{i=0..N} |q_obs_i - q_i(gamma)|^2
//!   s.t.       gamma >= 0,  sum gamma <= 1          (equivalently: w on the simplex)
//! ```
//!
//! [`Method::Rioc`] (paper section IV) solves it by projected Levenberg-Marquardt with the
//! Riemannian Jacobian `dq/dgamma` of the DOC optimum ([`sensitivity`]), started from the
//! simplex centre and from an inverse-KKT estimate ([`inverse_kkt`]); [`Method::Bilevel`]
//! is the derivative-free baseline ([`bilevel`]). Both run on the
//! same [`DocEvaluator`] (same DOC, warm starts, objective and budgets) and are summarised
//! by the same code ([`summarize`]): weights, Gauss-Newton standard deviations
//! ([`uncertainty`]), RMSE and the singular values of the Jacobian at the final point.
//!
//! Contract for an outer loop `run(evaluator: &mut DocEvaluator, settings: &IocSettings)
//! -> OuterResult`: it only calls [`DocEvaluator::solve`] (which counts DOC solves), keeps
//! to `settings.max_doc_solves`, `settings.max_wall_time_s` (measured by
//! [`DocEvaluator::elapsed_s`]) and its iteration budget, and returns its best gamma.

pub mod bilevel;
pub mod csv;
pub mod evaluator;
pub mod inverse_kkt;
pub mod null_space;
pub mod pool;
pub mod resample;
pub mod rioc;
pub mod sensitivity;
pub mod simplex;
pub mod synth;
pub mod uncertainty;

pub use evaluator::DocEvaluator;
pub use null_space::{null_space_jacobian, NullSpaceJacobian};
pub use resample::resample;
pub use sensitivity::{RiemannianJacobian, Sensitivity, StartJacobian};

use crate::arm::{ArmConfig, CostTerm, DocError, NUM_COSTS};
use crate::ipm::{IpmError, IpmSettings, SolveStatus};
use crate::kkt::KktError;
pub use crate::report::Method;
use crate::report::{SegmentReport, SegmentStatus};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// Dimension of gamma: the free weights; the seventh is `1 - sum gamma`.
pub const NUM_GAMMA: usize = NUM_COSTS - 1;

/// One observed movement: sample times (s, strictly increasing) and joint angles
/// (rad, shoulder then elbow). The movement is the whole observation: q_init is the first
/// sample and the duration is the last time minus the first.
#[derive(Debug, Clone, PartialEq)]
pub struct Observation {
    pub t: Vec<f64>,
    pub q: Vec<[f64; 2]>,
}

/// Settings of the identification (both methods). Defaults are those of `config/`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct IocSettings {
    /// DOC grid intervals N (the observation is resampled onto N+1 nodes).
    pub nodes: usize,
    /// Outer iterations per start (RIOC: accepted or rejected LM trials; bilevel: its own).
    pub max_iterations: usize,
    /// DOC solves over the whole identification (all starts).
    pub max_doc_solves: usize,
    /// Wall-time budget of the whole identification, seconds.
    pub max_wall_time_s: f64,
    /// Converged when the undamped Gauss-Newton step (on the feasible set) has
    /// `|d gamma|_inf <= step_tol`.
    pub step_tol: f64,
    /// Converged when the Gauss-Newton model predicts a decrease below
    /// `reduction_tol * F`. One standard deviation of gamma changes F by about
    /// `sigma^2 = F / (2N - 6)`, so 1e-6 stops far inside the statistical uncertainty; for
    /// a noise-free movement F itself goes to zero and the test stays scale-free.
    pub reduction_tol: f64,
    /// Run several starts (simplex centre, inverse-KKT estimate, `extra_starts` random
    /// points) and keep the best; otherwise only the inverse-KKT estimate.
    pub multistart: bool,
    /// Additional seeded random starts on the simplex (with `multistart`).
    pub extra_starts: usize,
    /// Seed of the random starts.
    pub seed: u64,
    /// Initial Levenberg-Marquardt damping, relative to the scaled `J^T J` diagonal.
    pub initial_damping: f64,
    /// Barrier parameter of warm-started DOC solves (the previous solution is close).
    pub warm_start_mu: f64,
    /// The DOC solver (default: `IpmSettings` with `tol` 1e-10, so that the DOC optimum,
    /// hence F and its Jacobian, are accurate well below the angles' noise, and `max_iter`
    /// 500: a cold DOC solve takes 10-60 iterations, one that needs more is hopeless and
    /// should not eat the identification's time budget).
    pub ipm: IpmSettings,
}

impl Default for IocSettings {
    fn default() -> Self {
        Self {
            nodes: 50,
            max_iterations: 50,
            max_doc_solves: 400,
            max_wall_time_s: 30.0,
            step_tol: 1e-7,
            reduction_tol: 1e-6,
            multistart: true,
            extra_starts: 0,
            seed: 0,
            initial_damping: 1e-4,
            warm_start_mu: 1e-6,
            ipm: IpmSettings {
                tol: 1e-10,
                max_iter: 500,
                ..IpmSettings::default()
            },
        }
    }
}

impl IocSettings {
    /// Checks every field; the error names the first bad one.
    pub fn validate(&self) -> Result<(), IocError> {
        let bad = |field: &'static str, reason: String| Err(IocError::BadSetting { field, reason });
        if self.nodes < 4 {
            return bad("nodes", format!("must be >= 4, got {}", self.nodes));
        }
        if self.max_iterations == 0 {
            return bad("max_iterations", "must be >= 1".into());
        }
        if self.max_doc_solves == 0 {
            return bad("max_doc_solves", "must be >= 1".into());
        }
        let positive = [
            ("max_wall_time_s", self.max_wall_time_s),
            ("step_tol", self.step_tol),
            ("reduction_tol", self.reduction_tol),
            ("initial_damping", self.initial_damping),
            ("warm_start_mu", self.warm_start_mu),
        ];
        for (field, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return bad(field, format!("must be finite and > 0, got {v}"));
            }
        }
        self.ipm.validate().map_err(IocError::Ipm)
    }
}

/// Errors of the identification layer (bad input or a numerical breakdown); `identify`
/// turns them into a `Failed` report, it never panics.
#[derive(Debug, thiserror::Error)]
pub enum IocError {
    #[error("ioc setting `{field}`: {reason}")]
    BadSetting { field: &'static str, reason: String },
    #[error("observation: {0}")]
    BadObservation(String),
    #[error("DOC set-up: {0}")]
    Doc(#[from] DocError),
    #[error("DOC solver: {0}")]
    Ipm(#[from] IpmError),
    #[error("DOC not solved for weights {weights:?}: status {status:?}")]
    DocFailed {
        weights: [f64; NUM_COSTS],
        status: SolveStatus,
    },
    #[error("KKT system: {0}")]
    Kkt(#[from] KktError),
    #[error("sensitivity: {0}")]
    Sensitivity(String),
}

/// The reconstructed movement: the DOC optimum at the identified weights, on the DOC grid
/// (times from the observation's first sample).
#[derive(Debug, Clone, PartialEq)]
pub struct Reconstruction {
    pub t: Vec<f64>,
    pub q: Vec<[f64; 2]>,
    pub dq: Vec<[f64; 2]>,
}

/// Result of [`identify`].
#[derive(Debug, Clone, PartialEq)]
pub struct Identification {
    /// `id` 0 and `start`/`end` the observation's first/last time; callers override `id`.
    pub report: SegmentReport,
    /// `None` when no DOC solution was obtained.
    pub reconstruction: Option<Reconstruction>,
    /// `sum_i |q_obs_i - q_i|^2` on the grid (rad^2); infinite when failed.
    pub objective: f64,
    pub gamma: [f64; NUM_GAMMA],
}

impl Identification {
    /// A `Failed` identification without any result, for errors before any DOC solve.
    pub fn failed(method: Method, start: f64, end: f64, reason: String) -> Self {
        Self {
            report: SegmentReport {
                id: 0,
                start,
                end,
                status: SegmentStatus::Failed,
                reason,
                weights: BTreeMap::new(),
                weight_std: BTreeMap::new(),
                rmse_deg: None,
                solve_time_s: 0.0,
                doc_solves: 0,
                method,
                singular_values: Vec::new(),
            },
            reconstruction: None,
            objective: f64::INFINITY,
            gamma: [0.0; NUM_GAMMA],
        }
    }
}

/// What an outer loop hands back: its best point and why it stopped.
#[derive(Debug, Clone, PartialEq)]
pub struct OuterResult {
    pub gamma: [f64; NUM_GAMMA],
    /// `F(gamma)`; infinite when no DOC solve succeeded.
    pub objective: f64,
    /// `Converged`, `MaxIterations` (iteration, DOC-solve or time budget) or `Failed`.
    pub status: SegmentStatus,
    pub reason: String,
    pub iterations: usize,
}

/// The weights `w = (gamma, 1 - sum gamma)`.
pub fn weights_from_gamma(gamma: &[f64; NUM_GAMMA]) -> [f64; NUM_COSTS] {
    let mut w = [0.0; NUM_COSTS];
    w[..NUM_GAMMA].copy_from_slice(gamma);
    w[NUM_GAMMA] = 1.0 - gamma.iter().sum::<f64>();
    w
}

/// The first six weights.
pub fn gamma_from_weights(w: &[f64; NUM_COSTS]) -> [f64; NUM_GAMMA] {
    let mut g = [0.0; NUM_GAMMA];
    g.copy_from_slice(&w[..NUM_GAMMA]);
    g
}

/// Identifies the cost weights of one observed movement ending on the bar `x = bar_x`.
///
/// Never panics on bad input: errors give a `Failed` report whose reason says what is wrong.
pub fn identify(
    cfg: &ArmConfig,
    settings: &IocSettings,
    obs: &Observation,
    bar_x: f64,
    method: Method,
) -> Identification {
    let start = obs.t.first().copied().unwrap_or(0.0);
    let end = obs.t.last().copied().unwrap_or(0.0);
    let mut evaluator = match DocEvaluator::from_observation(cfg, settings, obs, bar_x) {
        Ok(ev) => ev,
        Err(e) => return Identification::failed(method, start, end, e.to_string()),
    };
    let outer = match method {
        Method::Rioc => rioc::run(&mut evaluator, settings),
        Method::Bilevel => bilevel::run(&mut evaluator, settings),
    };
    let mut id = summarize(&mut evaluator, &outer, method);
    id.report.start = start;
    id.report.end = end;
    id
}

/// Builds the [`Identification`] of an outer loop's result: re-uses (or re-solves) the DOC
/// at `outer.gamma`, computes the Riemannian Jacobian there for the singular values and the
/// weight standard deviations, the RMSE over all nodes and joints, and the reconstruction.
pub fn summarize(
    evaluator: &mut DocEvaluator,
    outer: &OuterResult,
    method: Method,
) -> Identification {
    let mut id =
        Identification::failed(method, evaluator.t0(), evaluator.t0(), outer.reason.clone());
    id.gamma = outer.gamma;
    id.report.status = outer.status;
    let at_gamma = evaluator.last_gamma() == Some(outer.gamma);
    let solved = at_gamma || (outer.objective.is_finite() && evaluator.solve(&outer.gamma).is_ok());
    if solved {
        // w_7 = 1 - sum gamma may round to -1e-17 on the simplex face.
        let w = weights_from_gamma(&outer.gamma).map(|v| v.max(0.0));
        id.report.weights = named(&w);
        id.objective = evaluator.last_objective();
        let nodes = evaluator.q_obs().len();
        id.report.rmse_deg = Some((id.objective / (2 * nodes) as f64).sqrt().to_degrees());
        id.reconstruction = evaluator.reconstruction();
        match evaluator.jacobian() {
            Ok(jac) => {
                let unc = uncertainty::weight_covariance(&jac.dq, id.objective);
                id.report.singular_values = unc.singular_values.clone();
                id.report.weight_std = named(&unc.weight_std);
            }
            Err(e) => {
                if !id.report.reason.is_empty() {
                    id.report.reason.push_str("; ");
                }
                id.report.reason.push_str(&format!("no uncertainty: {e}"));
            }
        }
    } else if id.report.status != SegmentStatus::Failed {
        id.report.status = SegmentStatus::Failed;
        id.report.reason = format!("{}; no DOC solution at the final weights", outer.reason);
    }
    id.report.doc_solves = evaluator.doc_solves();
    id.report.solve_time_s = evaluator.elapsed_s();
    id
}

fn named(values: &[f64; NUM_COSTS]) -> BTreeMap<String, f64> {
    CostTerm::ALL
        .iter()
        .zip(values)
        .map(|(k, &v)| (k.name().to_string(), v))
        .collect()
}
