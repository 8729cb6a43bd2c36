//! COBYLA (Powell 1994, the `cobyla` crate, a translation of NLopt's) on the capped simplex:
//! bounds `0 <= gamma <= 1` and the constraint `1 - sum gamma >= 0`.

use super::{Budgeted, Evaluation, SearchSettings, SearchStop, DIM};
use std::cell::{Cell, RefCell};

/// Runs COBYLA; returns why it stopped (budgets are recorded in `budgeted`).
///
/// COBYLA's trial points may violate `sum gamma <= 1` slightly; [`Budgeted`] evaluates their
/// projection. Where the objective cannot be computed, or once a budget is exhausted (the
/// crate has no stop hook), COBYLA is told a value worse than any seen so far, so it moves
/// away or winds down without further DOC solves.
pub(super) fn minimize<F>(
    budgeted: &mut Budgeted<'_, F>,
    start: &[f64; DIM],
    settings: &SearchSettings,
) -> SearchStop
where
    F: FnMut(&[f64; DIM]) -> Evaluation,
{
    let state = RefCell::new(budgeted);
    let worst = Cell::new(0.0_f64);
    let evaluate = |x: &[f64], _: &mut ()| -> f64 {
        let penalty = 10.0 * worst.get() + 1.0;
        let mut gamma = [0.0; DIM];
        gamma.iter_mut().zip(x).for_each(|(g, v)| *g = *v);
        match state.borrow_mut().eval(&gamma) {
            Some(f) if f.is_finite() => {
                worst.set(worst.get().max(f));
                f
            }
            _ => penalty,
        }
    };
    let sum_cap = |x: &[f64], _: &mut ()| 1.0 - x.iter().sum::<f64>();
    let constraints: [&dyn cobyla::Func<()>; 1] = [&sum_cap];
    let bounds = [(0.0, 1.0); DIM];
    let tolerances = cobyla::StopTols {
        xtol_abs: vec![settings.x_tol; DIM],
        ..cobyla::StopTols::default()
    };
    // Answers given without an evaluation after a budget ran out still count for COBYLA:
    // allow a few extra so that it stops on our budget, not on its own counter.
    let max_eval = settings.max_evaluations.saturating_add(4 * DIM + 8);
    let outcome = cobyla::minimize(
        evaluate,
        start,
        &bounds,
        &constraints,
        (),
        max_eval,
        cobyla::RhoBeg::All(settings.initial_step),
        Some(tolerances),
    );
    match outcome {
        Ok((cobyla::SuccessStatus::MaxEvalReached, _, _)) => SearchStop::EvaluationLimit,
        Ok((cobyla::SuccessStatus::MaxTimeReached, _, _)) => SearchStop::TimeLimit,
        Ok((status, _, _)) => SearchStop::Converged(format!("COBYLA: {status:?}")),
        Err((cobyla::FailStatus::RoundoffLimited, _, _)) => {
            SearchStop::Stalled("COBYLA: round-off limited before its tolerances".to_string())
        }
        Err((status, _, _)) => SearchStop::Failed(format!("COBYLA failed: {status:?}")),
    }
}
