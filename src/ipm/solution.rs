//! What a solve returns ([`Solution`]) and what a warm start passes in ([`WarmStart`]).

use serde::{Deserialize, Serialize};

/// How a solve ended. Only `Solved` and `Acceptable` carry a usable optimum.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SolveStatus {
    /// Scaled KKT error below `tol` (and the unscaled limits hold).
    Solved,
    /// Below the acceptable level for `acceptable_iter` iterations, or when the solver
    /// could not progress further from an acceptable point.
    Acceptable,
    MaxIterations,
    /// Converged to a stationary point of the constraint violation `||c||^2` that is not
    /// feasible: the problem is (locally) infeasible.
    Infeasible,
    /// Breakdown: non-finite evaluations, inertia correction or restoration failed.
    NumericalFailure,
    TimeLimit,
}

impl SolveStatus {
    /// `Solved` or `Acceptable`.
    pub fn is_success(self) -> bool {
        matches!(self, SolveStatus::Solved | SolveStatus::Acceptable)
    }
}

/// Statistics of one solve, measured at the returned point.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct SolveStats {
    /// Iterations (main and restoration).
    pub iterations: usize,
    pub objective: f64,
    /// `||c(x)||_inf`.
    pub primal_infeasibility: f64,
    /// Unscaled `||grad f + J^T lambda - z_l + z_u||_inf`.
    pub dual_infeasibility: f64,
    /// `max_i` of the complementarity products `z_l (x - xl)`, `z_u (xu - x)`.
    pub complementarity: f64,
    /// Scaled KKT error of the original problem (the termination measure).
    pub kkt_error: f64,
    pub final_mu: f64,
    pub solve_time_s: f64,
    pub factorizations: usize,
    /// Factorisations repeated with a larger `delta_w` because of a wrong inertia.
    pub inertia_corrections: usize,
    /// Solves with a factorisation (each iterative-refinement step counts).
    pub kkt_solves: usize,
    pub restoration_iterations: usize,
    /// Accepted second-order-correction steps.
    pub soc_steps: usize,
    /// Line-search trial points evaluated (objective and constraints).
    pub trial_evaluations: usize,
    /// Why the solve stopped, when the status is not `Solved` (empty otherwise).
    pub message: String,
}

/// The result of a solve. Multipliers belong to the original problem with the Lagrangian
/// `L = f + lambda^T c - z_lower^T (x - xl) - z_upper^T (xu - x)`; `z_*` are 0 for
/// infinite bounds.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Solution {
    pub x: Vec<f64>,
    pub lambda: Vec<f64>,
    pub z_lower: Vec<f64>,
    pub z_upper: Vec<f64>,
    pub status: SolveStatus,
    pub stats: SolveStats,
}

/// A starting point for a solve near a previous solution (primal point, optionally the
/// multipliers and the initial barrier parameter). Missing multipliers are initialised as
/// in a cold start; the point is pushed inside the bounds by the `warm_start_*` settings.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct WarmStart {
    pub x: Vec<f64>,
    pub lambda: Option<Vec<f64>>,
    pub z_lower: Option<Vec<f64>>,
    pub z_upper: Option<Vec<f64>>,
    pub mu_init: Option<f64>,
}

impl WarmStart {
    /// Everything from a previous solution; `mu_init` is the barrier value to restart with
    /// (e.g. 1e-4 for a nearby problem; `None` uses the settings' `mu_init`).
    pub fn from_solution(solution: &Solution, mu_init: Option<f64>) -> Self {
        Self {
            x: solution.x.clone(),
            lambda: Some(solution.lambda.clone()),
            z_lower: Some(solution.z_lower.clone()),
            z_upper: Some(solution.z_upper.clone()),
            mu_init,
        }
    }

    /// Only a primal point.
    pub fn primal(x: Vec<f64>) -> Self {
        Self {
            x,
            ..Self::default()
        }
    }
}
