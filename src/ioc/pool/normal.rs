//! The stacked Gauss-Newton model of the pooled problem, with the start postures
//! eliminated exactly.
//!
//! Parameters `theta = (gamma, q0_1, ..., q0_M)`. Movement `m`'s residual rows depend on
//! `gamma` and its own `q0_m` only, so `J^T J` has an arrow shape:
//!
//! ```text
//!   [ sum_m G_m   C_1   ...  C_M ]      G_m = A_m^T A_m (6x6),  C_m = A_m^T S_m (6x2),
//!   [ C_1^T       Q_1            ]      Q_m = S_m^T S_m (+ n_m I from the prior) (2x2)
//!   [ ...               ...      ]      A_m = dq/dgamma, S_m = dq/dq_init (Riemannian)
//! ```
//!
//! A damped step (`J^T J + mu D`) eliminates each `q0_m` by its 2x2 block, leaving a 6x6
//! model in gamma (the Schur complement) that is minimised on the simplex exactly
//! ([`minimize_model_on_simplex`]); the `q0_m` steps follow by back-substitution. The
//! undamped Schur complement is the information on gamma with the start postures
//! profiled out: its eigenvalues are the squared singular values of the reduced stacked
//! Jacobian `(I - P_S) A`, reported as the identifiability of the pooled weights.

// Dense 6x6 and 2x2 block algebra reads best with explicit indices.
#![allow(clippy::needless_range_loop)]

use super::super::simplex::minimize_model_on_simplex;
use super::super::{RiemannianJacobian, StartJacobian, NUM_GAMMA};
use super::movement::RestPrior;

const G: usize = NUM_GAMMA;
type Mat6 = [[f64; G]; G];

/// One movement's blocks of `J^T J` and `J^T r`, and its residual sum of squares.
#[derive(Debug, Clone, PartialEq)]
pub struct MovementBlock {
    pub gg: Mat6,
    pub gq: [[f64; 2]; G],
    pub qq: [[f64; 2]; 2],
    pub rg: [f64; G],
    pub rq: [f64; 2],
    /// Data part of the residual sum of squares (rad^2).
    pub data_ss: f64,
    /// Prior part `n |q0 - mean|^2`.
    pub prior_ss: f64,
    /// Residual rows (data and prior).
    pub rows: usize,
    /// Data rows (two per grid node).
    pub data_rows: usize,
}

impl MovementBlock {
    /// Blocks from the residuals `r = q - q_obs` (node-major), the two Jacobians at the
    /// same DOC solution, and the prior at `q0`.
    pub fn new(
        r: &[f64],
        jac: &RiemannianJacobian,
        start: &StartJacobian,
        prior: Option<&RestPrior>,
        q0: &[f64; 2],
    ) -> Self {
        let mut b = Self {
            gg: [[0.0; G]; G],
            gq: [[0.0; 2]; G],
            qq: [[0.0; 2]; 2],
            rg: [0.0; G],
            rq: [0.0; 2],
            data_ss: r.iter().map(|v| v * v).sum(),
            prior_ss: 0.0,
            rows: r.len(),
            data_rows: r.len(),
        };
        for ((a, s), &ri) in jac.dq.iter().zip(&start.dq).zip(r) {
            for i in 0..G {
                b.rg[i] += a[i] * ri;
                for j in 0..G {
                    b.gg[i][j] += a[i] * a[j];
                }
                for j in 0..2 {
                    b.gq[i][j] += a[i] * s[j];
                }
            }
            for i in 0..2 {
                b.rq[i] += s[i] * ri;
                for j in 0..2 {
                    b.qq[i][j] += s[i] * s[j];
                }
            }
        }
        if let Some(p) = prior {
            let n = p.count as f64;
            for j in 0..2 {
                b.qq[j][j] += n;
                b.rq[j] += n * (q0[j] - p.mean[j]);
            }
            b.prior_ss = p.penalty(q0);
            b.rows += 2;
        }
        b
    }

    pub fn ss(&self) -> f64 {
        self.data_ss + self.prior_ss
    }
}

/// The stacked model: per-movement blocks and the Marquardt scaling.
pub struct StackedModel<'a> {
    blocks: &'a [MovementBlock],
    scale_g: [f64; G],
    scale_q: Vec<[f64; 2]>,
}

/// A step of the stacked model.
#[derive(Debug, Clone, PartialEq)]
pub struct StackedStep {
    /// The new gamma (on the feasible set).
    pub gamma: [f64; G],
    /// The gamma step.
    pub d: [f64; G],
    /// The q0 steps, one per movement.
    pub e: Vec<[f64; 2]>,
    /// Predicted decrease of the objective by the undamped Gauss-Newton model.
    pub predicted: f64,
}

fn inv2(m: &[[f64; 2]; 2]) -> Option<[[f64; 2]; 2]> {
    let det = m[0][0] * m[1][1] - m[0][1] * m[1][0];
    let scale = m[0][0].abs().max(m[1][1].abs());
    if !(det.is_finite() && det > 1e-300 && det > 1e-15 * scale * scale) {
        return None;
    }
    Some([
        [m[1][1] / det, -m[0][1] / det],
        [-m[1][0] / det, m[0][0] / det],
    ])
}

impl<'a> StackedModel<'a> {
    pub fn new(blocks: &'a [MovementBlock]) -> Self {
        let mut diag = [0.0; G];
        for b in blocks {
            for (i, d) in diag.iter_mut().enumerate() {
                *d += b.gg[i][i];
            }
        }
        let dmax = diag.iter().copied().fold(0.0f64, f64::max);
        let floor = if dmax > 0.0 { 1e-10 * dmax } else { 1.0 };
        let scale_g = diag.map(|v| v.max(floor));
        let scale_q = blocks
            .iter()
            .map(|b| {
                let m = b.qq[0][0].max(b.qq[1][1]);
                let f = if m > 0.0 { 1e-10 * m } else { 1.0 };
                [b.qq[0][0].max(f), b.qq[1][1].max(f)]
            })
            .collect();
        Self {
            blocks,
            scale_g,
            scale_q,
        }
    }

    /// The step minimising `|r + J s|^2 + damping s^T D s` with gamma on the feasible set,
    /// or `None` when a start-posture block is singular.
    pub fn step(&self, gamma: &[f64; G], damping: f64) -> Option<StackedStep> {
        let damping = damping.max(1e-14);
        let mut h = [[0.0; G]; G];
        let mut g = [0.0; G];
        let mut inverses = Vec::with_capacity(self.blocks.len());
        for (b, sq) in self.blocks.iter().zip(&self.scale_q) {
            let mut qq = b.qq;
            qq[0][0] += damping * sq[0];
            qq[1][1] += damping * sq[1];
            let qi = inv2(&qq)?;
            // C Q^-1 (6x2)
            let cq: [[f64; 2]; G] = std::array::from_fn(|i| {
                [0, 1].map(|j| b.gq[i][0] * qi[0][j] + b.gq[i][1] * qi[1][j])
            });
            for i in 0..G {
                g[i] += b.rg[i] - (cq[i][0] * b.rq[0] + cq[i][1] * b.rq[1]);
                for j in 0..G {
                    h[i][j] += b.gg[i][j] - (cq[i][0] * b.gq[j][0] + cq[i][1] * b.gq[j][1]);
                }
            }
            inverses.push(qi);
        }
        for i in 0..G {
            h[i][i] += damping * self.scale_g[i];
            for j in 0..i {
                let v = 0.5 * (h[i][j] + h[j][i]);
                h[i][j] = v;
                h[j][i] = v;
            }
        }
        let new_gamma = minimize_model_on_simplex(&h, &g, gamma);
        let d: [f64; G] = std::array::from_fn(|k| new_gamma[k] - gamma[k]);
        let e: Vec<[f64; 2]> = self
            .blocks
            .iter()
            .zip(&inverses)
            .map(|(b, qi)| {
                let rhs = [0, 1].map(|j| b.rq[j] + (0..G).map(|i| b.gq[i][j] * d[i]).sum::<f64>());
                [0, 1].map(|j| -(qi[j][0] * rhs[0] + qi[j][1] * rhs[1]))
            })
            .collect();
        let predicted = -self.model_change(&d, &e);
        Some(StackedStep {
            gamma: new_gamma,
            d,
            e,
            predicted,
        })
    }

    /// `2 g^T s + s^T J^T J s` (undamped) for the step `s = (d, e)`.
    fn model_change(&self, d: &[f64; G], e: &[[f64; 2]]) -> f64 {
        let mut v = 0.0;
        for (b, em) in self.blocks.iter().zip(e) {
            for i in 0..G {
                v += 2.0 * b.rg[i] * d[i];
                for j in 0..G {
                    v += d[i] * b.gg[i][j] * d[j];
                }
                for j in 0..2 {
                    v += 2.0 * d[i] * b.gq[i][j] * em[j];
                }
            }
            for i in 0..2 {
                v += 2.0 * b.rq[i] * em[i];
                for j in 0..2 {
                    v += em[i] * b.qq[i][j] * em[j];
                }
            }
        }
        v
    }
}

/// The undamped Schur complement `sum_m (G_m - C_m Q_m^-1 C_m^T)`: the information on
/// gamma with the start postures profiled out. `None` when a `Q_m` is singular.
pub fn gamma_information(blocks: &[MovementBlock]) -> Option<Mat6> {
    let mut h = [[0.0; G]; G];
    for b in blocks {
        let qi = inv2(&b.qq)?;
        for i in 0..G {
            for j in 0..G {
                let mut c = 0.0;
                for k in 0..2 {
                    for l in 0..2 {
                        c += b.gq[i][k] * qi[k][l] * b.gq[j][l];
                    }
                }
                h[i][j] += b.gg[i][j] - c;
            }
        }
    }
    for i in 0..G {
        for j in 0..i {
            let v = 0.5 * (h[i][j] + h[j][i]);
            h[i][j] = v;
            h[j][i] = v;
        }
    }
    Some(h)
}
