//! The bilevel baseline (paper eq. bilevel): a derivative-free outer loop around the DOC.
//!
//! ```text
//!   min_gamma  F(gamma) = sum_i |q_obs_i - q_i(gamma)|^2   s.t.  gamma >= 0,  sum gamma <= 1,
//!   w = (gamma, 1 - sum gamma),  q(gamma) = the DOC optimum for the weights w
//! ```
//!
//! Two derivative-free optimisers, as the paper names them: Powell's conjugate-direction
//! method ([`powell`], with line searches restricted to the feasible set; the default, it is
//! by far the faster of the two on this smooth, ill-conditioned objective) and COBYLA
//! ([`cobyla`], the `cobyla` crate). Each objective evaluation is one call of the same
//! warm-started [`DocEvaluator`] RIOC uses, and the budgets (DOC solves, wall time) and
//! tolerances are RIOC's, so that the two methods are compared on equal terms.
//!
//! [`search`] runs an optimiser on any objective over the capped simplex; it keeps the best
//! feasible point evaluated and enforces the budgets itself.

mod cobyla;
mod powell;

use super::{DocEvaluator, IocSettings, OuterResult, NUM_GAMMA};
use crate::report::SegmentStatus;
use std::time::Instant;

/// Dimension of gamma (the seventh weight is `1 - sum gamma`).
const DIM: usize = NUM_GAMMA;

/// The derivative-free optimiser of the outer loop (also `rioc bench ioc --optimizer`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, clap::ValueEnum)]
pub enum Optimizer {
    /// Powell's conjugate directions with bounded Brent line searches.
    #[default]
    Powell,
    /// COBYLA (linear approximations on a simplex of points, Powell 1994).
    Cobyla,
}

impl Optimizer {
    pub fn name(self) -> &'static str {
        match self {
            Optimizer::Powell => "Powell",
            Optimizer::Cobyla => "COBYLA",
        }
    }
}

/// Budgets and tolerances of the derivative-free search.
#[derive(Debug, Clone, PartialEq)]
pub struct SearchSettings {
    /// Largest number of objective evaluations (DOC solves).
    pub max_evaluations: usize,
    /// Wall-time budget in seconds; evaluations stop once it is exceeded.
    pub max_wall_time_s: f64,
    /// COBYLA's initial trust-region radius in gamma (rhobeg).
    pub initial_step: f64,
    /// Accuracy sought on gamma: COBYLA's final radius (rhoend); Powell's line-search
    /// accuracy, and it stops when an iteration moves gamma by less than this (inf-norm).
    pub x_tol: f64,
    /// Powell stops when an iteration decreases F by less than `f_tol * F`.
    pub f_tol: f64,
}

impl Default for SearchSettings {
    fn default() -> Self {
        Self {
            max_evaluations: 2000,
            max_wall_time_s: 60.0,
            initial_step: 0.1,
            x_tol: 1e-7,
            f_tol: 1e-6,
        }
    }
}

/// What one objective evaluation gave.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Evaluation {
    Value(f64),
    /// The objective could not be computed here (the DOC did not solve).
    Failed,
    /// The caller's own budget (e.g. DOC solves) is exhausted: stop evaluating.
    OutOfBudget,
}

/// Why the search stopped.
#[derive(Debug, Clone, PartialEq)]
pub enum SearchStop {
    /// A convergence test held (which one is said).
    Converged(String),
    /// The optimiser stopped without its convergence test met (e.g. COBYLA limited by
    /// round-off): status `stalled`.
    Stalled(String),
    /// The evaluation budget (or the caller's budget) ran out.
    EvaluationLimit,
    /// The wall-time budget ran out.
    TimeLimit,
    /// No evaluation succeeded, or the optimiser reported a failure.
    Failed(String),
}

/// Result of [`search`]: the best evaluated feasible point.
#[derive(Debug, Clone, PartialEq)]
pub struct SearchResult {
    pub gamma: [f64; DIM],
    pub objective: f64,
    /// Objective evaluations performed (each one a DOC solve for the bilevel method).
    pub evaluations: usize,
    /// Evaluations whose objective could not be computed (DOC not solved).
    pub failed_evaluations: usize,
    pub stop: SearchStop,
}

/// Euclidean projection onto the capped simplex `{g >= 0, sum g <= 1}`.
pub fn project_capped_simplex(g: &[f64; DIM]) -> [f64; DIM] {
    let g = g.map(|v| if v.is_finite() { v } else { 0.0 });
    let clipped = g.map(|v| v.max(0.0));
    if clipped.iter().sum::<f64>() <= 1.0 {
        return clipped;
    }
    // Projection onto {g >= 0, sum g = 1}: g - theta clipped at zero, theta from the sorted
    // values (Held, Wolfe and Crowder 1974; Duchi et al. 2008).
    let mut sorted = g;
    sorted.sort_by(|a, b| b.total_cmp(a));
    let mut cumulative = 0.0;
    let mut theta = 0.0;
    for (k, &v) in sorted.iter().enumerate() {
        cumulative += v;
        let candidate = (cumulative - 1.0) / (k + 1) as f64;
        if v - candidate > 0.0 {
            theta = candidate;
        }
    }
    g.map(|v| (v - theta).max(0.0))
}

/// The objective behind the budgets: counts evaluations, remembers the best feasible point,
/// and refuses to evaluate once a budget is exhausted.
pub(crate) struct Budgeted<'a, F> {
    objective: F,
    settings: &'a SearchSettings,
    started: Instant,
    evaluations: usize,
    failed: usize,
    best: Option<([f64; DIM], f64)>,
    exhausted: Option<SearchStop>,
}

impl<'a, F: FnMut(&[f64; DIM]) -> Evaluation> Budgeted<'a, F> {
    fn new(objective: F, settings: &'a SearchSettings) -> Self {
        Self {
            objective,
            settings,
            started: Instant::now(),
            evaluations: 0,
            failed: 0,
            best: None,
            exhausted: None,
        }
    }

    /// `F` at the projection of `gamma` onto the feasible set: `Some(+inf)` when it could
    /// not be computed, `None` once a budget is exhausted (the optimiser must stop).
    fn eval(&mut self, gamma: &[f64; DIM]) -> Option<f64> {
        if self.exhausted.is_some() {
            return None;
        }
        if self.evaluations >= self.settings.max_evaluations {
            self.exhausted = Some(SearchStop::EvaluationLimit);
            return None;
        }
        if self.started.elapsed().as_secs_f64() > self.settings.max_wall_time_s {
            self.exhausted = Some(SearchStop::TimeLimit);
            return None;
        }
        let gamma = project_capped_simplex(gamma);
        match (self.objective)(&gamma) {
            Evaluation::OutOfBudget => {
                self.exhausted = Some(SearchStop::EvaluationLimit);
                None
            }
            Evaluation::Value(f) if f.is_finite() => {
                self.evaluations += 1;
                if self.best.is_none_or(|(_, b)| f < b) {
                    self.best = Some((gamma, f));
                }
                Some(f)
            }
            _ => {
                self.evaluations += 1;
                self.failed += 1;
                Some(f64::INFINITY)
            }
        }
    }

    fn is_exhausted(&self) -> bool {
        self.exhausted.is_some()
    }
}

/// Minimises `objective` over `{gamma >= 0, sum gamma <= 1}` from `start` (projected onto
/// the set). Every point handed to `objective` is feasible.
pub fn search<F>(
    optimizer: Optimizer,
    objective: F,
    start: &[f64; DIM],
    settings: &SearchSettings,
) -> SearchResult
where
    F: FnMut(&[f64; DIM]) -> Evaluation,
{
    let mut budgeted = Budgeted::new(objective, settings);
    let start = project_capped_simplex(start);
    let outcome = match optimizer {
        Optimizer::Powell => powell::minimize(&mut budgeted, &start, settings),
        Optimizer::Cobyla => cobyla::minimize(&mut budgeted, &start, settings),
    };
    let stop = match budgeted.exhausted.take() {
        Some(stop) => stop,
        None => outcome,
    };
    match budgeted.best {
        Some((gamma, objective)) => SearchResult {
            gamma,
            objective,
            evaluations: budgeted.evaluations,
            failed_evaluations: budgeted.failed,
            stop,
        },
        None => SearchResult {
            gamma: start,
            objective: f64::INFINITY,
            evaluations: budgeted.evaluations,
            failed_evaluations: budgeted.failed,
            stop: SearchStop::Failed(format!(
                "no objective evaluation succeeded ({} attempted)",
                budgeted.evaluations
            )),
        },
    }
}

/// The bilevel outer loop on a [`DocEvaluator`] with the default optimiser ([`Optimizer::Powell`]).
pub fn run(evaluator: &mut DocEvaluator, settings: &IocSettings) -> OuterResult {
    run_with(evaluator, settings, Optimizer::default())
}

/// The bilevel outer loop from the simplex centre (the classical baseline: no inverse-KKT
/// estimate, no derivatives).
///
/// Budgets: every evaluation is one [`DocEvaluator::solve`] (one DOC solve, more when its
/// warm start falls back), so `settings.max_doc_solves` bounds the optimiser's iterations;
/// `settings.max_wall_time_s` bounds the time. Tolerances: `step_tol` on gamma and
/// `reduction_tol` on the relative decrease of F, as for RIOC.
pub fn run_with(
    evaluator: &mut DocEvaluator,
    settings: &IocSettings,
    optimizer: Optimizer,
) -> OuterResult {
    let budget = settings.max_doc_solves as u64;
    let search_settings = SearchSettings {
        max_evaluations: settings.max_doc_solves,
        max_wall_time_s: (settings.max_wall_time_s - evaluator.elapsed_s()).max(0.0),
        initial_step: SearchSettings::default().initial_step,
        x_tol: settings.step_tol,
        f_tol: settings.reduction_tol,
    };
    let objective = |gamma: &[f64; DIM]| {
        if u64::from(evaluator.doc_solves()) >= budget {
            return Evaluation::OutOfBudget;
        }
        match evaluator.solve(gamma) {
            Ok(_) => Evaluation::Value(evaluator.last_objective()),
            Err(_) => Evaluation::Failed,
        }
    };
    let start = [1.0 / (DIM + 1) as f64; DIM];
    let r = search(optimizer, objective, &start, &search_settings);
    let failures = if r.failed_evaluations > 0 {
        format!(
            ", {} evaluations without a DOC solution",
            r.failed_evaluations
        )
    } else {
        String::new()
    };
    let (status, reason) = match &r.stop {
        SearchStop::Converged(why) => (SegmentStatus::Converged, why.clone()),
        SearchStop::Stalled(why) => (SegmentStatus::Stalled, why.clone()),
        SearchStop::EvaluationLimit => (
            SegmentStatus::MaxIterations,
            format!("DOC-solve budget ({}) exhausted", settings.max_doc_solves),
        ),
        SearchStop::TimeLimit => (
            SegmentStatus::MaxIterations,
            format!(
                "wall-time budget ({} s) exhausted",
                settings.max_wall_time_s
            ),
        ),
        SearchStop::Failed(why) => (SegmentStatus::Failed, why.clone()),
    };
    OuterResult {
        gamma: r.gamma,
        objective: r.objective,
        status,
        reason: format!(
            "bilevel ({}, {} evaluations): {reason}{failures}",
            optimizer.name(),
            r.evaluations
        ),
        iterations: r.evaluations,
    }
}

#[cfg(test)]
mod tests;
