//! The inverse-KKT initial estimate: weights that make the observed trajectory as
//! stationary as possible.
//!
//! The observed joint angles are completed to a DOC vector `x_obs` (velocities by the Euler
//! relation `dq_i = (q_{i+1} - q_i)/dt`, `dq_N = 0`, torques by inverse dynamics so that
//! every dynamics row holds). With `G = [grad C_1/s_1 ... grad C_7/s_7]` at `x_obs` and
//! `J` the constraint Jacobian there, the stationarity residual (bounds assumed inactive)
//! is minimised over the multipliers and the weights:
//!
//! ```text
//!   min_{w in simplex, lambda} |G w + J^T lambda|^2  =  min_{w in simplex} w^T (P G)^T (P G) w
//! ```
//!
//! `P` projects onto `null(J)`; `P g` is obtained from one sparse KKT solve
//! `[I J^T; J 0] [P g; y] = [g; 0]` per column, and the 7 x 7 QP is solved exactly
//! ([`super::simplex`]). For a noise-free optimal movement `x_obs` is the DOC optimum and the
//! estimate is exact.

use super::evaluator::DocEvaluator;
use super::simplex::minimize_on_simplex;
use super::{gamma_from_weights, IocError, NUM_GAMMA};
use crate::arm::{ArmDoc, CostTerm, NUM_COSTS};
use crate::nlp::Nlp;

/// The estimate and how stationary it makes the observed trajectory.
#[derive(Debug, Clone, PartialEq)]
pub struct InverseKktEstimate {
    pub weights: [f64; NUM_COSTS],
    pub gamma: [f64; NUM_GAMMA],
    /// `min |P G w|^2` at the estimate.
    pub residual: f64,
    /// `|P G w|^2` at the simplex centre, for comparison.
    pub residual_at_centre: f64,
}

/// The observed angles completed to a DOC vector (see the module docs). The rows of the
/// dynamics that involve `tau_i` are affine in it, so one linear 2 x 2 solve per interval
/// makes them hold exactly.
pub fn observed_trajectory(doc: &ArmDoc, q_obs: &[[f64; 2]]) -> Result<Vec<f64>, IocError> {
    let spec = doc.spec();
    let nodes = spec.nodes;
    if q_obs.len() != nodes + 1 {
        return Err(IocError::BadObservation(format!(
            "{} grid values for {} nodes",
            q_obs.len(),
            nodes + 1
        )));
    }
    let dt = spec.duration / nodes as f64;
    let n = doc.num_variables();
    let mut x = vec![0.0; n];
    for (i, q) in q_obs.iter().enumerate() {
        let p = doc.q_index(i);
        x[p..p + 2].copy_from_slice(q);
    }
    for i in 0..nodes {
        let p = doc.dq_index(i);
        for j in 0..2 {
            x[p + j] = (q_obs[i + 1][j] - q_obs[i][j]) / dt;
        }
    }
    // owner[col] = 2 * interval + component for the torque columns.
    let mut owner = vec![usize::MAX; n];
    for i in 0..nodes {
        owner[doc.tau_index(i)] = 2 * i;
        owner[doc.tau_index(i) + 1] = 2 * i + 1;
    }
    let mut c = vec![0.0; doc.num_constraints()];
    doc.eval_constraints(&x, &mut c);
    let pattern = doc.jacobian_pattern();
    let mut values = vec![0.0; pattern.nnz()];
    doc.eval_jacobian(&x, &mut values);
    // Per interval: the (at most two) rows depending on tau_i and their 2 x 2 block.
    let mut rows = vec![[usize::MAX; 2]; nodes];
    let mut blocks = vec![[[0.0f64; 2]; 2]; nodes];
    for ((&r, &col), &v) in pattern.rows.iter().zip(&pattern.cols).zip(&values) {
        let o = owner[col];
        if o == usize::MAX {
            continue;
        }
        let (i, comp) = (o / 2, o % 2);
        let slot = match rows[i].iter().position(|&x| x == r || x == usize::MAX) {
            Some(s) => s,
            None => {
                return Err(IocError::Sensitivity(format!(
                    "torque tau_{i} enters more than two constraint rows"
                )))
            }
        };
        rows[i][slot] = r;
        blocks[i][slot][comp] += v;
    }
    for i in 0..nodes {
        let [[a, b], [cc, d]] = blocks[i];
        let det = a * d - b * cc;
        if rows[i].contains(&usize::MAX) || det == 0.0 || !det.is_finite() {
            return Err(IocError::Sensitivity(format!(
                "cannot solve the dynamics of interval {i} for its torque"
            )));
        }
        let (r0, r1) = (-c[rows[i][0]], -c[rows[i][1]]);
        let p = doc.tau_index(i);
        x[p] = (d * r0 - b * r1) / det;
        x[p + 1] = (a * r1 - cc * r0) / det;
    }
    Ok(x)
}

/// The inverse-KKT estimate at the evaluator's observed trajectory.
pub fn estimate(ev: &mut DocEvaluator) -> Result<InverseKktEstimate, IocError> {
    let x = ev.x_obs().to_vec();
    let n = x.len();
    // Build everything that needs the DOC before borrowing the KKT system mutably.
    let mut g = Vec::new();
    let scales = ev.sensitivity_mut().scales();
    {
        let doc = ev.doc();
        let dim = n + doc.num_constraints();
        g.resize(dim * NUM_COSTS, 0.0);
        for (k, term) in CostTerm::ALL.iter().enumerate() {
            doc.add_cost_gradient(*term, &x, 1.0 / scales[k], &mut g[k * dim..k * dim + n]);
        }
    }
    let mut jac = vec![0.0; ev.doc().jacobian_pattern().nnz()];
    ev.doc().eval_jacobian(&x, &mut jac);
    let sys = &mut ev.sensitivity_mut().sys;
    sys.hess.iter_mut().for_each(|v| *v = 0.0);
    sys.jac.copy_from_slice(&jac);
    sys.diag.iter_mut().for_each(|v| *v = 1.0);
    sys.factor(0.0, super::sensitivity::DELTA_C)?;
    let dim = sys.kkt.dim();
    let mut projected = g;
    sys.solve_refined(&mut projected, NUM_COSTS)?;
    let mut q = [[0.0; NUM_COSTS]; NUM_COSTS];
    for a in 0..NUM_COSTS {
        for b in 0..=a {
            let pa = &projected[a * dim..a * dim + n];
            let pb = &projected[b * dim..b * dim + n];
            let v: f64 = pa.iter().zip(pb).map(|(u, w)| u * w).sum();
            q[a][b] = v;
            q[b][a] = v;
        }
    }
    // minimize 1/2 w^T (2Q) w = |P G w|^2.
    let q2 = q.map(|row| row.map(|v| 2.0 * v));
    let (weights, residual) = minimize_on_simplex(&q2, &[0.0; NUM_COSTS]);
    let centre = [1.0 / NUM_COSTS as f64; NUM_COSTS];
    let residual_at_centre: f64 = (0..NUM_COSTS)
        .flat_map(|a| (0..NUM_COSTS).map(move |b| (a, b)))
        .map(|(a, b)| centre[a] * q[a][b] * centre[b])
        .sum();
    Ok(InverseKktEstimate {
        weights,
        gamma: gamma_from_weights(&weights),
        residual,
        residual_at_centre,
    })
}
