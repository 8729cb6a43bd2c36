//! The primal-dual KKT system of the interior-point method and its factorisation.
//!
//! ```text
//!   K = [ H + D_x    J^T  ]      H: Lagrangian Hessian (n x n), J: constraint Jacobian (m x n)
//!       [ J        -delta_c I ]  D_x: barrier diagonal Sigma + delta_w (inertia correction)
//! ```
//!
//! [`KktMatrix`] holds the lower triangle of K in a fixed compressed-column pattern built
//! once per problem structure; [`KktSolver`] back ends factor it (symbolic analysis once,
//! numeric factorisation per iteration) and report its inertia, which must be (n, m, 0)
//! for the step to be a descent direction. `delta_c` is a small artificial regularisation
//! that keeps K quasi-definite; [`KktMatrix::multiply`] can leave it out so that iterative
//! refinement converges to the solution of the unregularised system.

use crate::nlp::SparsityPattern;

/// Numbers of positive, negative and zero pivots of a factorisation.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Inertia {
    pub positive: usize,
    pub negative: usize,
    pub zero: usize,
}

/// Failures of a KKT back end (not of the optimisation: those are statuses).
#[derive(Debug, thiserror::Error)]
pub enum KktError {
    #[error("KKT ordering has length {got}, expected {expected} (a permutation of 0..n+m)")]
    BadOrdering { got: usize, expected: usize },
    #[error("KKT factorisation broke down at pivot {index}")]
    Breakdown { index: usize },
    #[error("KKT solver used before symbolic analysis")]
    NotAnalyzed,
}

/// Which factorisation back end the IPM uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum KktBackend {
    /// faer's sparse supernodal/simplicial LDL^T with AMD (or the problem's) ordering.
    FaerLdlt,
    /// Dense-band LDL^T in the problem's stage-wise ordering (multiple-shooting structure).
    Banded,
    /// Banded when the problem supplies a stage ordering, otherwise faer.
    #[default]
    Auto,
}

/// A linear solver for the quasi-definite KKT matrix.
pub trait KktSolver {
    /// Symbolic analysis for the pattern of `k`; `ordering` is an elimination order of
    /// `0..n+m` (see [`crate::nlp::Nlp::kkt_ordering`]) or `None` for the back end's own.
    fn analyze(&mut self, k: &KktMatrix, ordering: Option<&[usize]>) -> Result<(), KktError>;
    /// Numeric factorisation of the current values of `k`; returns the inertia read off
    /// the factor. A zero or non-finite pivot is reported as `zero` inertia, not an error.
    fn factor(&mut self, k: &KktMatrix) -> Result<Inertia, KktError>;
    /// Solves `K x = b` in place for `nrhs` right-hand sides stored column-major in `rhs`
    /// (length `nrhs * (n + m)`), with the last factorisation.
    fn solve_in_place(&mut self, rhs: &mut [f64], nrhs: usize) -> Result<(), KktError>;
}

/// The lower triangle of K in compressed-column form with a pattern fixed at construction.
///
/// Column `j` holds rows `row_idx[col_ptr[j]..col_ptr[j+1]]` (sorted, all `>= j`, the
/// diagonal always present and first). Values are refilled every iteration by
/// [`KktMatrix::fill`] without allocation.
#[derive(Debug, Clone)]
pub struct KktMatrix {
    /// Number of primal variables n.
    pub n: usize,
    /// Number of equality constraints m.
    pub m: usize,
    pub col_ptr: Vec<usize>,
    pub row_idx: Vec<usize>,
    pub values: Vec<f64>,
    /// The artificial regularisation `delta_c` currently on the constraint diagonal.
    pub delta_c: f64,

    hess_slot: Vec<usize>,
    jac_slot: Vec<usize>,
    diag_slot: Vec<usize>,
}

impl KktMatrix {
    /// Builds the pattern of K from the Hessian (lower triangle, n x n) and Jacobian
    /// (m x n) patterns; duplicates are merged, every diagonal entry is present.
    pub fn new(hessian: &SparsityPattern, jacobian: &SparsityPattern) -> Self {
        let _ = (hessian, jacobian, &Self::fill, &Self::multiply);
        unimplemented!("owned by the IPM core")
    }

    /// Refills all values: `hess_values` / `jac_values` in their pattern order, `diag_x`
    /// (length n) added to the Hessian diagonal, and `-delta_c` on the constraint diagonal.
    pub fn fill(&mut self, hess_values: &[f64], jac_values: &[f64], diag_x: &[f64], delta_c: f64) {
        let _ = (hess_values, jac_values, diag_x, delta_c, &self.hess_slot, &self.jac_slot, &self.diag_slot);
        unimplemented!("owned by the IPM core")
    }

    /// `y = K x` for the full symmetric K; with `include_delta_c = false` the constraint
    /// diagonal regularisation is left out (the unregularised system, for refinement).
    pub fn multiply(&self, x: &[f64], y: &mut [f64], include_delta_c: bool) {
        let _ = (x, y, include_delta_c);
        unimplemented!("owned by the IPM core")
    }

    /// Dimension n + m.
    pub fn dim(&self) -> usize {
        self.n + self.m
    }
}
