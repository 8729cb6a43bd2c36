//! The RIOC outer loop: projected Levenberg-Marquardt on the DOC solution manifold.
//!
//! ```text
//!   min_gamma F(gamma) = |r(gamma)|^2,  r = q(gamma) - q_obs,  A = dq/dgamma (Riemannian)
//!   step:  d = argmin |r + A d|^2 + mu_lm d^T D d   s.t.  gamma + d in {gamma >= 0, sum <= 1}
//! ```
//!
//! The constrained step is a 7-dimensional QP on the weight simplex, solved exactly
//! ([`super::simplex`]); `D` is the diagonal of `A^T A` (Marquardt scaling, floored). A
//! trial point costs one warm-started DOC solve; it is accepted when the actual decrease
//! is a positive fraction of the predicted one, and the damping follows Nielsen's rule.
//! Converged when the undamped Gauss-Newton step on the feasible set is shorter than
//! `step_tol` or predicts a decrease below `reduction_tol * F` (status `converged`). A run of
//! [`MAX_REJECTIONS`] rejected steps stops the loop without that test met: no further
//! decrease was found at the DOC's accuracy, but the point is not shown to be stationary
//! (status `stalled`). Budgets (status `max_iterations`): iterations per start, DOC solves
//! and wall time overall.
//!
//! Starts (all with `multistart`, keeping the best): the inverse-KKT estimate, the simplex
//! centre, then `extra_starts` seeded random points of the simplex.

use super::evaluator::DocEvaluator;
use super::inverse_kkt;
use super::simplex::minimize_model_on_simplex;
use super::{IocSettings, OuterResult, NUM_GAMMA};
use crate::arm::NUM_COSTS;
use crate::ipm::Solution;
use crate::report::SegmentStatus;
use rand::SeedableRng;

/// Consecutive rejected trial steps after which the loop stops (status `stalled`).
pub const MAX_REJECTIONS: usize = 12;
/// A step is accepted when actual/predicted decrease exceeds this.
const ACCEPT_RATIO: f64 = 1e-4;

/// One start's outcome.
#[derive(Debug, Clone)]
struct StartOutcome {
    gamma: [f64; NUM_GAMMA],
    objective: f64,
    solution: Option<Solution>,
    status: SegmentStatus,
    reason: String,
    iterations: usize,
}

/// The starts of an identification, in order: the inverse-KKT estimate (at the
/// evaluator's current start posture), the simplex centre (with `multistart`, or when there
/// is no estimate), then `extra_starts` seeded random points (with `multistart`); and the
/// notes on starts that could not be made. Shared by RIOC, the per-movement fit with a
/// fitted start posture and the pooled estimator.
pub fn starts(
    ev: &mut DocEvaluator,
    settings: &IocSettings,
) -> (Vec<([f64; NUM_GAMMA], String)>, Vec<String>) {
    let centre = [1.0 / NUM_COSTS as f64; NUM_GAMMA];
    let mut starts: Vec<([f64; NUM_GAMMA], String)> = Vec::new();
    let mut notes = Vec::new();
    match inverse_kkt::estimate(ev) {
        Ok(est) => starts.push((est.gamma, "inverse-KKT estimate".into())),
        Err(e) => notes.push(format!("no inverse-KKT estimate ({e})")),
    }
    if settings.multistart || starts.is_empty() {
        starts.push((centre, "simplex centre".into()));
    }
    if settings.multistart {
        let mut rng = rand::rngs::StdRng::seed_from_u64(settings.seed);
        for k in 0..settings.extra_starts {
            let g = super::synth::random_gamma(&mut rng);
            starts.push((g, format!("random start {}", k + 1)));
        }
    }
    (starts, notes)
}

/// Runs RIOC from every start and leaves the evaluator's last solution at the best point.
pub fn run(ev: &mut DocEvaluator, settings: &IocSettings) -> OuterResult {
    let centre = [1.0 / NUM_COSTS as f64; NUM_GAMMA];
    let (mut starts, mut notes) = starts(ev, settings);
    let mut best: Option<(StartOutcome, String)> = None;
    let mut iterations = 0;
    let mut k = 0;
    while k < starts.len() {
        let (start, label) = starts[k].clone();
        k += 1;
        if out_of_budget(ev, settings).is_some() {
            notes.push(format!("{label} skipped: budget exhausted"));
            continue;
        }
        let out = from_start(ev, settings, &start);
        iterations += out.iterations;
        if out.solution.is_none() {
            notes.push(format!("{label}: {}", out.reason));
            // Without multistart the centre is still the fallback of a failed start.
            if k == starts.len() && best.is_none() && start != centre {
                starts.push((centre, "simplex centre (fallback)".into()));
            }
        }
        let better = match &best {
            None => true,
            Some((b, _)) => out.objective < b.objective,
        };
        if better {
            best = Some((out, label));
        }
    }
    let Some((out, label)) = best else {
        return OuterResult {
            gamma: centre,
            objective: f64::INFINITY,
            status: SegmentStatus::Failed,
            reason: notes.join("; "),
            iterations,
        };
    };
    let Some(sol) = out.solution else {
        return OuterResult {
            gamma: out.gamma,
            objective: f64::INFINITY,
            status: SegmentStatus::Failed,
            reason: format!("no start gave a DOC solution: {}", notes.join("; ")),
            iterations,
        };
    };
    ev.set_last(out.gamma, sol);
    let mut reason = format!("best of {} start(s): {label}: {}", starts.len(), out.reason);
    for n in notes {
        reason.push_str("; ");
        reason.push_str(&n);
    }
    OuterResult {
        gamma: out.gamma,
        objective: out.objective,
        status: out.status,
        reason,
        iterations,
    }
}

fn out_of_budget(ev: &DocEvaluator, settings: &IocSettings) -> Option<String> {
    if ev.doc_solves() as usize >= settings.max_doc_solves {
        Some(format!(
            "DOC-solve budget ({}) used",
            settings.max_doc_solves
        ))
    } else if ev.elapsed_s() > settings.max_wall_time_s {
        Some(format!(
            "wall-time budget ({} s) used",
            settings.max_wall_time_s
        ))
    } else {
        None
    }
}

/// Projected Levenberg-Marquardt from one start.
fn from_start(
    ev: &mut DocEvaluator,
    settings: &IocSettings,
    start: &[f64; NUM_GAMMA],
) -> StartOutcome {
    let mut out = StartOutcome {
        gamma: *start,
        objective: f64::INFINITY,
        solution: None,
        status: SegmentStatus::Failed,
        reason: String::new(),
        iterations: 0,
    };
    ev.forget_last();
    let (mut sol, mut f) = match ev.solve(start).cloned() {
        Ok(s) => (s, ev.last_objective()),
        Err(e) => {
            out.reason = format!("DOC failed at the start: {e}");
            return out;
        }
    };
    let mut gamma = *start;
    let mut r = ev.residuals_of(&sol.x);
    let mut jac = match ev.jacobian() {
        Ok(j) => j.dq,
        Err(e) => {
            out.reason = format!("no Jacobian at the start: {e}");
            out.objective = f;
            out.solution = Some(sol);
            return out;
        }
    };
    let mut damping = settings.initial_damping;
    let mut nu = 2.0;
    let mut rejections = 0;
    let (status, reason) = loop {
        if out.iterations >= settings.max_iterations {
            break (
                SegmentStatus::MaxIterations,
                format!("iteration budget ({}) used", settings.max_iterations),
            );
        }
        if let Some(why) = out_of_budget(ev, settings) {
            break (SegmentStatus::MaxIterations, why);
        }
        let normal = NormalEquations::new(&jac, &r);
        let (_, gn, gn_pred) = normal.step(&gamma, 0.0);
        let step_len = gn.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        if step_len <= settings.step_tol {
            break (
                SegmentStatus::Converged,
                format!("Gauss-Newton step {step_len:.1e} <= step_tol"),
            );
        }
        if gn_pred <= settings.reduction_tol * f {
            break (
                SegmentStatus::Converged,
                format!("predicted decrease {gn_pred:.1e} <= reduction_tol * F"),
            );
        }
        if rejections >= MAX_REJECTIONS {
            break (
                SegmentStatus::Stalled,
                format!(
                    "stalled: {rejections} rejected steps in a row, no further decrease at \
                     the DOC accuracy but the convergence test not met (Gauss-Newton step \
                     {step_len:.1e} > step_tol, predicted decrease {gn_pred:.1e} > \
                     reduction_tol * F = {:.1e})",
                    settings.reduction_tol * f
                ),
            );
        }
        out.iterations += 1;
        let (trial, _, pred) = normal.step(&gamma, damping);
        let accepted = if pred > 0.0 {
            match ev.solve(&trial).is_ok().then(|| ev.last()).flatten() {
                Some((_, s, f_new)) => {
                    let rho = (f - f_new) / pred;
                    (rho > ACCEPT_RATIO).then(|| (s.clone(), f_new, rho))
                }
                None => None,
            }
        } else {
            None
        };
        match accepted {
            Some((s, f_new, rho)) => {
                // The evaluator's last solution is the accepted one: its Jacobian.
                match ev.jacobian() {
                    Ok(j) => jac = j.dq,
                    Err(e) => {
                        gamma = trial;
                        f = f_new;
                        sol = s;
                        break (SegmentStatus::Failed, format!("no Jacobian: {e}"));
                    }
                }
                gamma = trial;
                f = f_new;
                r = ev.residuals_of(&s.x);
                sol = s;
                damping *= (1.0f64 / 3.0).max(1.0 - (2.0 * rho - 1.0).powi(3));
                nu = 2.0;
                rejections = 0;
            }
            None => {
                damping *= nu;
                nu *= 2.0;
                rejections += 1;
            }
        }
    };
    out.gamma = gamma;
    out.objective = f;
    out.solution = Some(sol);
    out.status = status;
    out.reason = format!("{reason} after {} iteration(s)", out.iterations);
    out
}

/// New point, step and predicted decrease.
type StepProposal = ([f64; NUM_GAMMA], [f64; NUM_GAMMA], f64);

/// `A^T A` and `A^T r` of the linearised residual.
struct NormalEquations {
    ata: [[f64; NUM_GAMMA]; NUM_GAMMA],
    atr: [f64; NUM_GAMMA],
    scale: [f64; NUM_GAMMA],
}

impl NormalEquations {
    fn new(a: &[[f64; NUM_GAMMA]], r: &[f64]) -> Self {
        let mut ata = [[0.0; NUM_GAMMA]; NUM_GAMMA];
        let mut atr = [0.0; NUM_GAMMA];
        for (row, &ri) in a.iter().zip(r) {
            for i in 0..NUM_GAMMA {
                atr[i] += row[i] * ri;
                for j in 0..NUM_GAMMA {
                    ata[i][j] += row[i] * row[j];
                }
            }
        }
        let dmax = (0..NUM_GAMMA).map(|i| ata[i][i]).fold(0.0f64, f64::max);
        let floor = if dmax > 0.0 { 1e-10 * dmax } else { 1.0 };
        let scale = std::array::from_fn(|i| ata[i][i].max(floor));
        Self { ata, atr, scale }
    }

    /// The new point `gamma + d` with `d` minimising `|r + A d|^2 + damping d^T D d` over
    /// the feasible set, `d`, and the predicted decrease `|r|^2 - |r + A d|^2`.
    fn step(&self, gamma: &[f64; NUM_GAMMA], damping: f64) -> StepProposal {
        // A tiny floor keeps the undamped model strictly convex on the simplex.
        let damping = damping.max(1e-14);
        let mut h = self.ata;
        for (i, row) in h.iter_mut().enumerate() {
            row[i] += damping * self.scale[i];
        }
        let w = minimize_model_on_simplex(&h, &self.atr, gamma);
        let d: [f64; NUM_GAMMA] = std::array::from_fn(|k| w[k] - gamma[k]);
        let mut quad = 0.0;
        let mut lin = 0.0;
        for i in 0..NUM_GAMMA {
            lin += self.atr[i] * d[i];
            for j in 0..NUM_GAMMA {
                quad += d[i] * self.ata[i][j] * d[j];
            }
        }
        (w, d, -(2.0 * lin + quad))
    }
}
