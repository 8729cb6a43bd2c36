//! The bilevel baseline (paper eq. bilevel): a derivative-free outer loop around the DOC.
//!
//! ```text
//!   min_gamma  sum_i |q_obs_i - q_i(gamma)|^2   s.t.  gamma >= 0,  sum gamma <= 1,
//!   w = (gamma, 1 - sum gamma),  q(gamma) = the DOC optimum for the weights w
//! ```
//!
//! The outer loop is COBYLA (Powell 1994, the `cobyla` crate, a translation of NLopt's): it
//! only evaluates the objective, so every evaluation is one DOC solve. The same objective,
//! the same warm-started DOC evaluator and the same budgets (DOC solves, wall time) as RIOC
//! are used, so that the two methods are compared on equal terms.
//!
//! [`search`] is the outer loop on its own, for any objective on the capped simplex; it
//! keeps the best point it has evaluated itself (COBYLA may return a point slightly outside
//! the feasible set, and is not told about the budget's wall time).

use super::{DocEvaluator, IocSettings, OuterResult, NUM_GAMMA};
use crate::report::SegmentStatus;
use std::cell::RefCell;
use std::time::Instant;

/// Dimension of gamma (the seventh weight is `1 - sum gamma`).
const DIM: usize = NUM_GAMMA;

/// Budgets and tolerances of the derivative-free search.
#[derive(Debug, Clone, PartialEq)]
pub struct SearchSettings {
    /// Largest number of objective evaluations (DOC solves).
    pub max_evaluations: usize,
    /// Wall-time budget in seconds; evaluations stop once it is exceeded.
    pub max_wall_time_s: f64,
    /// Initial trust-region radius in gamma (COBYLA's rhobeg).
    pub rho_begin: f64,
    /// Final trust-region radius in gamma (COBYLA's rhoend): the accuracy sought on gamma.
    pub rho_end: f64,
}

impl Default for SearchSettings {
    fn default() -> Self {
        Self {
            max_evaluations: 2000,
            max_wall_time_s: 60.0,
            rho_begin: 0.05,
            rho_end: 1e-6,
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
    /// COBYLA reached its final radius (or a tolerance, or its round-off limit).
    Converged(String),
    /// The evaluation budget (or the caller's budget) ran out.
    EvaluationLimit,
    /// The wall-time budget ran out.
    TimeLimit,
    /// No evaluation succeeded, or COBYLA reported a failure.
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
    let clipped = g.map(|v| v.max(0.0));
    if clipped.iter().sum::<f64>() <= 1.0 {
        return clipped;
    }
    // Projection onto {g >= 0, sum g = 1}: g - theta clipped at zero, theta from the sorted
    // values (Held, Wolfe and Crowder; Duchi et al. 2008).
    let mut sorted = *g;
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

struct State<F> {
    objective: F,
    started: Instant,
    evaluations: usize,
    failed: usize,
    worst: f64,
    best: Option<([f64; DIM], f64)>,
    out_of_time: bool,
    out_of_budget: bool,
}

/// Minimises `objective` over `{gamma >= 0, sum gamma <= 1}` with COBYLA from `start`.
///
/// When `objective` cannot be evaluated ([`Evaluation::Failed`]: the DOC did not solve),
/// COBYLA is given a value worse than any seen so far, so it moves away; after
/// [`Evaluation::OutOfBudget`] or the end of the wall-time budget the objective is not
/// called again. COBYLA's trial points are
/// projected onto the feasible set before evaluation (its iterates may violate
/// `sum gamma <= 1` slightly), so every recorded value belongs to a feasible point.
pub fn search<F>(objective: F, start: &[f64; DIM], settings: &SearchSettings) -> SearchResult
where
    F: FnMut(&[f64; DIM]) -> Evaluation,
{
    let state = RefCell::new(State {
        objective,
        started: Instant::now(),
        evaluations: 0,
        failed: 0,
        worst: 0.0,
        best: None,
        out_of_time: false,
        out_of_budget: false,
    });
    let evaluate = |x: &[f64], _: &mut ()| -> f64 {
        let mut s = state.borrow_mut();
        let penalty = 10.0 * s.worst + 1.0;
        if s.out_of_budget || s.out_of_time || s.evaluations >= settings.max_evaluations {
            // COBYLA has no stop hook here: answer without a DOC solve until it stops.
            return penalty;
        }
        if s.started.elapsed().as_secs_f64() > settings.max_wall_time_s {
            s.out_of_time = true;
            return penalty;
        }
        let mut gamma = [0.0; DIM];
        for (g, v) in gamma.iter_mut().zip(x) {
            *g = if v.is_finite() { *v } else { 0.0 };
        }
        let gamma = project_capped_simplex(&gamma);
        match (s.objective)(&gamma) {
            Evaluation::OutOfBudget => {
                s.out_of_budget = true;
                penalty
            }
            Evaluation::Value(f) if f.is_finite() => {
                s.evaluations += 1;
                s.worst = s.worst.max(f);
                if s.best.is_none_or(|(_, b)| f < b) {
                    s.best = Some((gamma, f));
                }
                f
            }
            _ => {
                s.evaluations += 1;
                s.failed += 1;
                penalty
            }
        }
    };
    let sum_cap = |x: &[f64], _: &mut ()| 1.0 - x.iter().sum::<f64>();
    let constraints: [&dyn cobyla::Func<()>; 1] = [&sum_cap];
    let x0 = project_capped_simplex(start);
    let bounds = [(0.0, 1.0); DIM];
    let tolerances = cobyla::StopTols {
        xtol_abs: vec![settings.rho_end; DIM],
        ..cobyla::StopTols::default()
    };
    // Evaluations answered without a DOC solve after the budget ran out still count for
    // COBYLA: allow a few extra so that it stops on our budget, not on its own counter.
    let max_eval = settings.max_evaluations.saturating_add(4 * DIM + 8);
    let outcome = cobyla::minimize(
        evaluate,
        &x0,
        &bounds,
        &constraints,
        (),
        max_eval,
        cobyla::RhoBeg::All(settings.rho_begin),
        Some(tolerances),
    );
    let s = state.into_inner();
    let stop = if s.out_of_time {
        SearchStop::TimeLimit
    } else if s.out_of_budget || s.evaluations >= settings.max_evaluations {
        SearchStop::EvaluationLimit
    } else {
        match outcome {
            Ok((cobyla::SuccessStatus::MaxEvalReached, _, _)) => SearchStop::EvaluationLimit,
            Ok((cobyla::SuccessStatus::MaxTimeReached, _, _)) => SearchStop::TimeLimit,
            Ok((status, _, _)) => SearchStop::Converged(format!("COBYLA: {status:?}")),
            Err((cobyla::FailStatus::RoundoffLimited, _, _)) => {
                SearchStop::Converged("COBYLA: round-off limited".to_string())
            }
            Err((status, _, _)) => SearchStop::Failed(format!("COBYLA failed: {status:?}")),
        }
    };
    match s.best {
        Some((gamma, objective)) => SearchResult {
            gamma,
            objective,
            evaluations: s.evaluations,
            failed_evaluations: s.failed,
            stop,
        },
        None => SearchResult {
            gamma: x0,
            objective: f64::INFINITY,
            evaluations: s.evaluations,
            failed_evaluations: s.failed,
            stop: SearchStop::Failed(format!(
                "no objective evaluation succeeded ({} attempted)",
                s.evaluations
            )),
        },
    }
}

/// Initial trust-region radius of the bilevel search in gamma: the weights of a movement
/// are typically 0.05-0.3 away from the simplex centre.
pub const RHO_BEGIN: f64 = 0.1;

/// The bilevel outer loop on a [`DocEvaluator`], from the simplex centre (the classical
/// baseline: no inverse-KKT estimate, no derivatives).
///
/// Budgets: every objective evaluation is one call of [`DocEvaluator::solve`] (one DOC
/// solve, more when its warm start falls back), so `settings.max_doc_solves` bounds COBYLA's
/// iterations, and `settings.max_wall_time_s` the time (both shared with RIOC's
/// definition). COBYLA stops when its trust region reaches `settings.step_tol`, the same
/// accuracy on gamma that RIOC's step test asks for.
pub fn run(evaluator: &mut DocEvaluator, settings: &IocSettings) -> OuterResult {
    let budget = settings.max_doc_solves as u64;
    let search_settings = SearchSettings {
        max_evaluations: settings.max_doc_solves,
        max_wall_time_s: (settings.max_wall_time_s - evaluator.elapsed_s()).max(0.0),
        rho_begin: RHO_BEGIN,
        rho_end: settings.step_tol,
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
    let r = search(objective, &start, &search_settings);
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
            "bilevel (COBYLA, {} evaluations): {reason}{failures}",
            r.evaluations
        ),
        iterations: r.evaluations,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn dist(a: &[f64; DIM], b: &[f64; DIM]) -> f64 {
        a.iter()
            .zip(b)
            .map(|(x, y)| (x - y).powi(2))
            .sum::<f64>()
            .sqrt()
    }

    #[test]
    fn projection_is_feasible_and_idempotent() {
        let cases = [
            [0.1, 0.2, 0.1, 0.0, 0.05, 0.3],
            [-0.5, 0.2, 2.0, 0.1, 0.0, 0.3],
            [0.5, 0.5, 0.5, 0.5, 0.5, 0.5],
            [-1.0; DIM],
        ];
        for g in cases {
            let p = project_capped_simplex(&g);
            assert!(p.iter().all(|&v| v >= 0.0));
            assert!(p.iter().sum::<f64>() <= 1.0 + 1e-12);
            assert!(dist(&p, &project_capped_simplex(&p)) < 1e-14);
        }
        // Inside points are unchanged; (0.5,...)-> each 1/6 by symmetry.
        assert_eq!(project_capped_simplex(&cases[0]), cases[0]);
        let p = project_capped_simplex(&cases[2]);
        assert!(p.iter().all(|&v| (v - 1.0 / 6.0).abs() < 1e-14));
        // Known projection: (-0.5, 0.2, 2, 0.1, 0, 0.3) -> (0, 0, 1, 0, 0, 0).
        let p = project_capped_simplex(&cases[1]);
        assert!(dist(&p, &[0.0, 0.0, 1.0, 0.0, 0.0, 0.0]) < 1e-14, "{p:?}");
    }

    #[test]
    fn finds_interior_minimum_of_a_quadratic() {
        let target = [0.05, 0.2, 0.1, 0.15, 0.02, 0.3];
        let f = |g: &[f64; DIM]| Evaluation::Value(dist(g, &target).powi(2) + 0.5);
        let r = search(f, &[1.0 / 7.0; DIM], &SearchSettings::default());
        assert!(matches!(r.stop, SearchStop::Converged(_)), "{:?}", r.stop);
        assert!(dist(&r.gamma, &target) < 1e-4, "{:?}", r.gamma);
        assert!((r.objective - 0.5).abs() < 1e-8);
    }

    #[test]
    fn respects_bounds_and_the_sum_cap() {
        // Unconstrained minimum at (0.4, 0.4, 0.4, -0.2, 0, 0): the constrained one is the
        // projection (1/3, 1/3, 1/3, 0, 0, 0) since the objective is isotropic.
        let target = [0.4, 0.4, 0.4, -0.2, 0.0, 0.0];
        let f = |g: &[f64; DIM]| Evaluation::Value(dist(g, &target).powi(2));
        let r = search(f, &[1.0 / 7.0; DIM], &SearchSettings::default());
        let expected = [1.0 / 3.0, 1.0 / 3.0, 1.0 / 3.0, 0.0, 0.0, 0.0];
        assert!(dist(&r.gamma, &expected) < 1e-3, "{:?}", r.gamma);
        assert!(r.gamma.iter().all(|&v| v >= 0.0) && r.gamma.iter().sum::<f64>() <= 1.0);
    }

    #[test]
    fn budgets_and_failures_are_reported() {
        let f = |g: &[f64; DIM]| Evaluation::Value(dist(g, &[0.0; DIM]));
        let settings = SearchSettings {
            max_evaluations: 10,
            ..SearchSettings::default()
        };
        let r = search(f, &[0.1; DIM], &settings);
        assert_eq!(r.stop, SearchStop::EvaluationLimit);
        assert_eq!(r.evaluations, 10);

        let mut calls = 0;
        let failing = |_: &[f64; DIM]| {
            calls += 1;
            Evaluation::Failed
        };
        let r = search(failing, &[0.1; DIM], &settings);
        assert!(matches!(r.stop, SearchStop::Failed(_)), "{:?}", r.stop);
        assert_eq!(r.failed_evaluations, 10);
        assert_eq!(calls, 10);

        let slow = |g: &[f64; DIM]| {
            std::thread::sleep(std::time::Duration::from_millis(20));
            Evaluation::Value(g[0])
        };
        let settings = SearchSettings {
            max_wall_time_s: 0.05,
            ..SearchSettings::default()
        };
        let r = search(slow, &[0.1; DIM], &settings);
        assert_eq!(r.stop, SearchStop::TimeLimit);
        assert!(r.evaluations <= 4, "{}", r.evaluations);

        let mut left = 7;
        let budgeted = |g: &[f64; DIM]| {
            if left == 0 {
                return Evaluation::OutOfBudget;
            }
            left -= 1;
            Evaluation::Value(dist(g, &[0.0; DIM]))
        };
        let r = search(budgeted, &[0.1; DIM], &SearchSettings::default());
        assert_eq!(r.stop, SearchStop::EvaluationLimit);
        assert_eq!(r.evaluations, 7);
    }
}
