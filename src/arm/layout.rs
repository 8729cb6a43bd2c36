//! Indexing of the DOC's variables and constraints, and its fixed sparsity patterns.
//!
//! Variables (n = 6N + 4), stage-wise:
//! `x = [q_0, dq_0, tau_0, q_1, dq_1, tau_1, ..., q_{N-1}, dq_{N-1}, tau_{N-1}, q_N, dq_N]`.
//!
//! Constraints (m = 4N + 7 with final rest, 4N + 5 without), in this order:
//! | rows | constraint |
//! |---|---|
//! | 0, 1 | `q_0 - q_init` |
//! | 2, 3 | `dq_0` |
//! | 4 + 4i, +1 | `q_{i+1} - q_i - dt dq_i` (interval i = 0..N-1) |
//! | 4 + 4i + 2, +3 | `dq_{i+1} - dq_i - dt FD(q_i, dq_i, tau_i)` |
//! | 4N + 4, +5 | `dq_N` (only with final rest) |
//! | last | `Px(q_N) - x_bar` |
//!
//! The Hessian pattern has one block per interval over the local variables
//! `(q_i, dq_i, tau_i, dq_{i+1})` (27 structurally nonzero lower entries: the costs of node
//! i and interval i plus the dynamics of interval i) and a final 4 x 4 block over
//! `(q_N, dq_N)`. Blocks overlap on `dq_{i+1}`; the duplicates are summed.

use crate::nlp::SparsityPattern;

use super::cost::{LOCAL, L_DQ, L_DQN, L_Q, L_TAU};

/// Lower-triangle entries `(row, col)` of an interval's local Hessian that can be nonzero,
/// in the order of their values. Missing: `q1-tau` (FD's `M` depends on `q2` only),
/// `dq_k-tau_j` for `k != j`, `tau1-tau2` and `tau-dq_{i+1}`.
pub(crate) const INTERVAL_HESSIAN: [(usize, usize); 27] = [
    (0, 0),
    (1, 0),
    (1, 1),
    (2, 0),
    (2, 1),
    (2, 2),
    (3, 0),
    (3, 1),
    (3, 2),
    (3, 3),
    (L_TAU, 1),
    (L_TAU, L_DQ),
    (L_TAU, L_TAU),
    (L_TAU + 1, 1),
    (L_TAU + 1, L_DQ + 1),
    (L_TAU + 1, L_TAU + 1),
    (L_DQN, 0),
    (L_DQN, 1),
    (L_DQN, 2),
    (L_DQN, 3),
    (L_DQN, L_DQN),
    (L_DQN + 1, 0),
    (L_DQN + 1, 1),
    (L_DQN + 1, 2),
    (L_DQN + 1, 3),
    (L_DQN + 1, L_DQN),
    (L_DQN + 1, L_DQN + 1),
];

/// Lower-triangle entries of the final node's Hessian over `(q_N, dq_N)`.
pub(crate) const FINAL_HESSIAN: [(usize, usize); 10] = [
    (0, 0),
    (1, 0),
    (1, 1),
    (2, 0),
    (2, 1),
    (2, 2),
    (3, 0),
    (3, 1),
    (3, 2),
    (3, 3),
];

/// Half-bandwidth of the KKT matrix permuted by [`Layout::kkt_ordering`]:
/// `max |pos(r) - pos(c)|` over its nonzeros, for every N >= 1. The widest coupling is the
/// Hessian entry between `dq_i` and `dq_{i+1}` (joint and fingertip acceleration costs),
/// one stage (10 rows) plus one apart.
pub const KKT_HALF_BANDWIDTH: usize = 11;

/// Variable and constraint indices of the transcription with N intervals.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Layout {
    /// Number of intervals N.
    pub intervals: usize,
    /// Whether the `dq_N = 0` rows exist.
    pub final_rest: bool,
}

impl Layout {
    pub fn num_variables(&self) -> usize {
        6 * self.intervals + 4
    }

    pub fn num_constraints(&self) -> usize {
        4 * self.intervals + 7 - if self.final_rest { 0 } else { 2 }
    }

    /// Index of `q_i` (i = 0..=N) in x; `q_i[k]` is at `q(i) + k`.
    pub fn q(&self, i: usize) -> usize {
        6 * i
    }

    /// Index of `dq_i` (i = 0..=N).
    pub fn dq(&self, i: usize) -> usize {
        6 * i + 2
    }

    /// Index of `tau_i` (i = 0..N-1).
    pub fn tau(&self, i: usize) -> usize {
        6 * i + 4
    }

    /// First row of `q_{i+1} - q_i - dt dq_i`.
    pub fn row_dyn_q(&self, i: usize) -> usize {
        4 + 4 * i
    }

    /// First row of `dq_{i+1} - dq_i - dt FD_i`.
    pub fn row_dyn_dq(&self, i: usize) -> usize {
        4 + 4 * i + 2
    }

    /// First row of `dq_N = 0`, if present.
    pub fn row_final_dq(&self) -> Option<usize> {
        self.final_rest.then_some(4 + 4 * self.intervals)
    }

    /// Row of `Px(q_N) - x_bar`.
    pub fn row_final_px(&self) -> usize {
        self.num_constraints() - 1
    }

    /// Global index of local variable `l` of interval `i`; the local order is
    /// `(q_i, dq_i, tau_i, dq_{i+1})`.
    pub fn local(&self, i: usize, l: usize) -> usize {
        debug_assert!(l < LOCAL);
        if l < L_DQN {
            6 * i + l
        } else {
            self.dq(i + 1) + (l - L_DQN)
        }
    }

    /// Global index of local variable `l < 4` of the final node (`q_N`, `dq_N`).
    pub fn local_final(&self, l: usize) -> usize {
        debug_assert!(l < 4);
        self.q(self.intervals) + L_Q + l
    }

    /// Constraint Jacobian pattern; [`super::ArmDoc`] writes values in this order.
    pub fn jacobian_pattern(&self) -> SparsityPattern {
        let n_int = self.intervals;
        let mut p = SparsityPattern::new(self.num_constraints(), self.num_variables());
        for k in 0..2 {
            p.push(k, self.q(0) + k);
        }
        for k in 0..2 {
            p.push(2 + k, self.dq(0) + k);
        }
        for i in 0..n_int {
            for k in 0..2 {
                let row = self.row_dyn_q(i) + k;
                p.push(row, self.q(i + 1) + k);
                p.push(row, self.q(i) + k);
                p.push(row, self.dq(i) + k);
            }
            for k in 0..2 {
                let row = self.row_dyn_dq(i) + k;
                for l in 0..6 {
                    p.push(row, self.local(i, l));
                }
                p.push(row, self.dq(i + 1) + k);
            }
        }
        if let Some(row) = self.row_final_dq() {
            for k in 0..2 {
                p.push(row + k, self.dq(n_int) + k);
            }
        }
        for k in 0..2 {
            p.push(self.row_final_px(), self.q(n_int) + k);
        }
        p
    }

    /// Lagrangian Hessian pattern (lower triangle); values in this order.
    pub fn hessian_pattern(&self) -> SparsityPattern {
        let n = self.num_variables();
        let mut p = SparsityPattern::new(n, n);
        for i in 0..self.intervals {
            for &(r, c) in &INTERVAL_HESSIAN {
                p.push(self.local(i, r), self.local(i, c));
            }
        }
        for &(r, c) in &FINAL_HESSIAN {
            p.push(self.local_final(r), self.local_final(c));
        }
        p
    }

    /// Stage-wise elimination order of the n + m KKT rows (variables `0..n`, constraint
    /// `j` at `n + j`): the 4 initial constraint rows; then for each stage i < N
    /// `tau_i, dq_i, q_i` and the interval's velocity rows then position rows; then
    /// `dq_N, q_N` and the final constraint rows. The permuted KKT matrix is banded with
    /// half-bandwidth [`KKT_HALF_BANDWIDTH`].
    pub fn kkt_ordering(&self) -> Vec<usize> {
        let n = self.num_variables();
        let mut order = Vec::with_capacity(n + self.num_constraints());
        order.extend((0..4).map(|r| n + r));
        for i in 0..self.intervals {
            for start in [self.tau(i), self.dq(i), self.q(i)] {
                order.extend([start, start + 1]);
            }
            for start in [self.row_dyn_dq(i), self.row_dyn_q(i)] {
                order.extend([n + start, n + start + 1]);
            }
        }
        let last = self.intervals;
        for start in [self.dq(last), self.q(last)] {
            order.extend([start, start + 1]);
        }
        if let Some(row) = self.row_final_dq() {
            order.extend([n + row, n + row + 1]);
        }
        order.push(n + self.row_final_px());
        order
    }
}
