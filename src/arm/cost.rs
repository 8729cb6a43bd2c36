//! The seven named cost terms and their per-node derivatives.
//!
//! Every raw cost is `C_k = dt * sum_i |r_k(i)|^2` for a small residual `r_k(i)` of one
//! node (`i = 0..N`) or one interval (`i = 0..N-1`); see [`CostTerm`]. Derivatives are
//! those of `|r|^2`: gradient `2 Jr^T r`, Hessian `2 Jr^T Jr + 2 hess(r_fixed^T r)`, in
//! the variables of one interval, ordered `(q_i, dq_i, tau_i, dq_{i+1})`.

use nalgebra::{SMatrix, Vector2};
use serde::{Deserialize, Serialize};

use super::model::{ArmModel, Matrix2x6, Posture, TipOrder};

/// Number of cost terms.
pub const NUM_COSTS: usize = 7;

/// A named cost term of the pointing DOC (the spec's Table, in this order).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CostTerm {
    /// `dt sum_{i=0..N} |dq_i|^2`
    JointVelocity,
    /// `dt sum_{i=0..N-1} |a_i|^2`, `a_i = (dq_{i+1} - dq_i) / dt`
    JointAcceleration,
    /// `dt sum_{i=0..N} (Px(q_i) - x_bar)^2`
    DistanceToBar,
    /// `dt sum_{i=0..N} |J(q_i) dq_i|^2`
    EeVelocity,
    /// `dt sum_{i=0..N-1} |J(q_i) a_i + Jdot(q_i, dq_i) dq_i|^2`
    EeAcceleration,
    /// `dt sum_{i=0..N-1} |tau_i|^2`
    Torque,
    /// `dt sum_{i=0..N-1} |dq_i * tau_i|^2` (element-wise product)
    Power,
}

impl CostTerm {
    pub const ALL: [CostTerm; NUM_COSTS] = [
        CostTerm::JointVelocity,
        CostTerm::JointAcceleration,
        CostTerm::DistanceToBar,
        CostTerm::EeVelocity,
        CostTerm::EeAcceleration,
        CostTerm::Torque,
        CostTerm::Power,
    ];

    /// The identifier used in configs, reports and messages.
    pub fn name(self) -> &'static str {
        match self {
            CostTerm::JointVelocity => "joint_velocity",
            CostTerm::JointAcceleration => "joint_acceleration",
            CostTerm::DistanceToBar => "distance_to_bar",
            CostTerm::EeVelocity => "ee_velocity",
            CostTerm::EeAcceleration => "ee_acceleration",
            CostTerm::Torque => "torque",
            CostTerm::Power => "power",
        }
    }

    pub fn from_name(name: &str) -> Option<CostTerm> {
        CostTerm::ALL.into_iter().find(|k| k.name() == name)
    }

    /// Index in [`CostTerm::ALL`] and in weight / scale arrays.
    pub fn index(self) -> usize {
        self as usize
    }

    /// True for terms summed over the N+1 nodes, false for those over the N intervals
    /// (which also involve `tau_i` or `dq_{i+1}`).
    pub fn per_node(self) -> bool {
        matches!(
            self,
            CostTerm::JointVelocity | CostTerm::DistanceToBar | CostTerm::EeVelocity
        )
    }
}

impl std::fmt::Display for CostTerm {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// Size of an interval's local variable block `(q_i, dq_i, tau_i, dq_{i+1})`.
pub(crate) const LOCAL: usize = 8;
/// Offsets of the local blocks.
pub(crate) const L_Q: usize = 0;
pub(crate) const L_DQ: usize = 2;
pub(crate) const L_TAU: usize = 4;
pub(crate) const L_DQN: usize = 6;

pub(crate) type LocalGrad = [f64; LOCAL];
/// Lower triangle (`[row][col]`, row >= col) of a local Hessian; the upper part is unused.
pub(crate) type LocalHess = [[f64; LOCAL]; LOCAL];

/// The variables of one node or interval, with the posture's trigonometry.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Local {
    pub q: [f64; 2],
    pub dq: [f64; 2],
    /// Zero (unused) at the final node.
    pub tau: [f64; 2],
    /// Zero (unused) at the final node.
    pub dq_next: [f64; 2],
    pub pose: Posture,
}

/// Data the residuals need besides the variables.
#[derive(Debug, Clone, Copy)]
pub(crate) struct CostContext {
    pub dt: f64,
    pub x_bar: f64,
}

impl Local {
    fn accel(&self, dt: f64) -> [f64; 2] {
        [
            (self.dq_next[0] - self.dq[0]) / dt,
            (self.dq_next[1] - self.dq[1]) / dt,
        ]
    }
}

/// Maps the columns of a matrix over `(q, dq, a)` to columns over `(q, dq, dq')`, the
/// local variables the fingertip acceleration depends on, with `a = (dq' - dq) / dt`.
fn expand_accel<const R: usize>(m: &SMatrix<f64, R, 6>, inv_dt: f64) -> SMatrix<f64, R, 6> {
    let mut out = *m;
    for k in 0..2 {
        out.set_column(2 + k, &(m.column(2 + k) - m.column(4 + k) * inv_dt));
        out.set_column(4 + k, &(m.column(4 + k) * inv_dt));
    }
    out
}

/// Adds v at (i, j) of the lower triangle (either argument order).
fn add_lower(h: &mut LocalHess, i: usize, j: usize, v: f64) {
    h[i.max(j)][i.min(j)] += v;
}

/// Adds `coef * (2 Jr^T r)` and, if wanted, the lower triangle of
/// `coef * 2 (Jr^T Jr + hr)` over the local columns `cols` (ascending; Jr and hr are
/// given over those columns).
fn add_least_squares<const C: usize>(
    r: Vector2<f64>,
    jr: &SMatrix<f64, 2, C>,
    hr: Option<&SMatrix<f64, C, C>>,
    cols: [usize; C],
    coef: f64,
    grad: &mut LocalGrad,
    hess: Option<&mut LocalHess>,
) {
    let c2 = 2.0 * coef;
    for (a, &ca) in cols.iter().enumerate() {
        grad[ca] += c2 * (jr[(0, a)] * r.x + jr[(1, a)] * r.y);
    }
    if let Some(h) = hess {
        debug_assert!(cols.windows(2).all(|w| w[0] < w[1]));
        for (a, &ca) in cols.iter().enumerate() {
            for (b, &cb) in cols.iter().enumerate().take(a + 1) {
                let mut v = jr[(0, a)] * jr[(0, b)] + jr[(1, a)] * jr[(1, b)];
                if let Some(hr) = hr {
                    v += hr[(a, b)];
                }
                h[ca][cb] += c2 * v;
            }
        }
    }
}

impl CostTerm {
    /// `|r|^2` of this term at one node or interval.
    pub(crate) fn value(self, model: &ArmModel, loc: &Local, ctx: &CostContext) -> f64 {
        match self {
            CostTerm::JointVelocity => loc.dq[0].powi(2) + loc.dq[1].powi(2),
            CostTerm::JointAcceleration => {
                let a = loc.accel(ctx.dt);
                a[0] * a[0] + a[1] * a[1]
            }
            CostTerm::DistanceToBar => {
                let p = model.tip(&loc.pose, TipOrder::Position, [0.0; 2], [0.0; 2]);
                (p.x - ctx.x_bar).powi(2)
            }
            CostTerm::EeVelocity => model
                .tip(&loc.pose, TipOrder::Velocity, loc.dq, [0.0; 2])
                .norm_squared(),
            CostTerm::EeAcceleration => model
                .tip(&loc.pose, TipOrder::Acceleration, loc.dq, loc.accel(ctx.dt))
                .norm_squared(),
            CostTerm::Torque => loc.tau[0].powi(2) + loc.tau[1].powi(2),
            CostTerm::Power => (loc.dq[0] * loc.tau[0]).powi(2) + (loc.dq[1] * loc.tau[1]).powi(2),
        }
    }

    /// Adds `coef` times the gradient (and, if `hess` is given, the lower triangle of the
    /// Hessian) of `|r|^2` with respect to the local variables.
    pub(crate) fn add_derivatives(
        self,
        model: &ArmModel,
        loc: &Local,
        ctx: &CostContext,
        coef: f64,
        grad: &mut LocalGrad,
        hess: Option<&mut LocalHess>,
    ) {
        let c2 = 2.0 * coef;
        match self {
            CostTerm::JointVelocity => {
                for k in 0..2 {
                    grad[L_DQ + k] += c2 * loc.dq[k];
                }
                if let Some(h) = hess {
                    for k in 0..2 {
                        h[L_DQ + k][L_DQ + k] += c2;
                    }
                }
            }
            CostTerm::JointAcceleration => {
                let a = loc.accel(ctx.dt);
                let inv_dt = 1.0 / ctx.dt;
                for k in 0..2 {
                    grad[L_DQN + k] += c2 * a[k] * inv_dt;
                    grad[L_DQ + k] -= c2 * a[k] * inv_dt;
                }
                if let Some(h) = hess {
                    let v = c2 * inv_dt * inv_dt;
                    for k in 0..2 {
                        h[L_DQ + k][L_DQ + k] += v;
                        h[L_DQN + k][L_DQN + k] += v;
                        add_lower(h, L_DQ + k, L_DQN + k, -v);
                    }
                }
            }
            CostTerm::DistanceToBar => {
                let (p, jz) = model.tip_jacobian(&loc.pose, TipOrder::Position, [0.0; 2], [0.0; 2]);
                let r = Vector2::new(p.x - ctx.x_bar, 0.0);
                // Only the x row: the residual is scalar, (Px - x_bar, 0).
                let mut jr = jz.fixed_view::<2, 2>(0, 0).into_owned();
                jr.row_mut(1).fill(0.0);
                let hr = hess.as_ref().map(|_| {
                    model
                        .tip_weighted_hessian(&loc.pose, TipOrder::Position, [0.0; 2], [0.0; 2], r)
                        .fixed_view::<2, 2>(0, 0)
                        .into_owned()
                });
                add_least_squares(r, &jr, hr.as_ref(), [0, 1], coef, grad, hess);
            }
            CostTerm::EeVelocity => {
                let (r, jz) = model.tip_jacobian(&loc.pose, TipOrder::Velocity, loc.dq, [0.0; 2]);
                let jr = jz.fixed_view::<2, 4>(0, 0).into_owned();
                let hr = hess.as_ref().map(|_| {
                    model
                        .tip_weighted_hessian(&loc.pose, TipOrder::Velocity, loc.dq, [0.0; 2], r)
                        .fixed_view::<4, 4>(0, 0)
                        .into_owned()
                });
                add_least_squares(r, &jr, hr.as_ref(), [0, 1, 2, 3], coef, grad, hess);
            }
            CostTerm::EeAcceleration => {
                let a = loc.accel(ctx.dt);
                let inv_dt = 1.0 / ctx.dt;
                let (r, jz): (Vector2<f64>, Matrix2x6) =
                    model.tip_jacobian(&loc.pose, TipOrder::Acceleration, loc.dq, a);
                let jr = expand_accel(&jz, inv_dt);
                let hr = hess.as_ref().map(|_| {
                    let hz =
                        model.tip_weighted_hessian(&loc.pose, TipOrder::Acceleration, loc.dq, a, r);
                    // T^T H T with T the (q, dq, a) <- (q, dq, dq') map, H symmetric.
                    let half = expand_accel(&hz, inv_dt).transpose();
                    expand_accel(&half, inv_dt)
                });
                let cols = [L_Q, L_Q + 1, L_DQ, L_DQ + 1, L_DQN, L_DQN + 1];
                add_least_squares(r, &jr, hr.as_ref(), cols, coef, grad, hess);
            }
            CostTerm::Torque => {
                for k in 0..2 {
                    grad[L_TAU + k] += c2 * loc.tau[k];
                }
                if let Some(h) = hess {
                    for k in 0..2 {
                        h[L_TAU + k][L_TAU + k] += c2;
                    }
                }
            }
            CostTerm::Power => {
                for k in 0..2 {
                    let (dq, tau) = (loc.dq[k], loc.tau[k]);
                    let r = dq * tau;
                    grad[L_DQ + k] += c2 * r * tau;
                    grad[L_TAU + k] += c2 * r * dq;
                }
                if let Some(h) = hess {
                    for k in 0..2 {
                        let (dq, tau) = (loc.dq[k], loc.tau[k]);
                        h[L_DQ + k][L_DQ + k] += c2 * tau * tau;
                        h[L_TAU + k][L_TAU + k] += c2 * dq * dq;
                        // 2 (tau dq) from Jr^T Jr plus 2 r from hess r.
                        add_lower(h, L_DQ + k, L_TAU + k, 2.0 * c2 * dq * tau);
                    }
                }
            }
        }
    }
}
