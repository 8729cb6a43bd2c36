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

pub mod banded;
pub mod faer_ldlt;
pub mod ordering;

pub use banded::BandedLdlt;
pub use faer_ldlt::FaerLdlt;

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
    #[error("KKT solve requested without a successful factorisation (singular last factor)")]
    NotFactored,
    #[error("KKT matrix has {got} rows/entries where the analysed pattern has {expected}")]
    PatternMismatch { got: usize, expected: usize },
    #[error("KKT right-hand side has length {got}, expected {expected} ({nrhs} columns of {dim})")]
    RhsLength {
        got: usize,
        expected: usize,
        nrhs: usize,
        dim: usize,
    },
    #[error("KKT symbolic analysis failed: {reason}")]
    Analysis { reason: String },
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

/// The back end the IPM uses: [`KktBackend::FaerLdlt`] always gives faer's sparse LDL^T;
/// [`KktBackend::Banded`] and [`KktBackend::Auto`] (when the problem supplies a stage
/// ordering) use the structure-exploiting envelope LDL^T of [`banded`].
pub fn make_solver(backend: KktBackend, ordering_available: bool) -> Box<dyn KktSolver> {
    match (backend, ordering_available) {
        (KktBackend::FaerLdlt, _) => Box::new(FaerLdlt::new()),
        (KktBackend::Banded, _) | (KktBackend::Auto, true) => Box::new(BandedLdlt::new()),
        (KktBackend::Auto, false) => Box::new(FaerLdlt::new()),
    }
}

/// A linear solver for the quasi-definite KKT matrix. `Send` so that a solver workspace
/// can move to another thread (e.g. a blocking task of the node).
pub trait KktSolver: Send {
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
    /// Hessian entries given in the upper triangle are mirrored to the lower one.
    pub fn new(hessian: &SparsityPattern, jacobian: &SparsityPattern) -> Self {
        let n = hessian.nrows;
        let m = jacobian.nrows;
        let dim = n + m;
        // (row, col) of every structural entry in the lower triangle, with a tag saying
        // where its value comes from.
        let mut entries: Vec<(usize, usize)> =
            Vec::with_capacity(dim + hessian.nnz() + jacobian.nnz());
        entries.extend((0..dim).map(|i| (i, i)));
        for (&r, &c) in hessian.rows.iter().zip(&hessian.cols) {
            entries.push(if r >= c { (r, c) } else { (c, r) });
        }
        for (&r, &c) in jacobian.rows.iter().zip(&jacobian.cols) {
            // J sits below the Hessian block: row n + r, column c (< n <= n + r).
            entries.push((n + r, c));
        }
        let mut sorted: Vec<(usize, usize)> = entries.iter().map(|&(r, c)| (c, r)).collect();
        sorted.sort_unstable();
        sorted.dedup();
        let mut col_ptr = vec![0usize; dim + 1];
        let mut row_idx = Vec::with_capacity(sorted.len());
        for &(c, r) in &sorted {
            col_ptr[c + 1] += 1;
            row_idx.push(r);
        }
        for j in 0..dim {
            col_ptr[j + 1] += col_ptr[j];
        }
        let slot = |r: usize, c: usize| -> usize {
            let range = col_ptr[c]..col_ptr[c + 1];
            let off = row_idx[range.clone()]
                .binary_search(&r)
                .expect("entry inserted above");
            range.start + off
        };
        let diag_slot = (0..dim).map(|i| slot(i, i)).collect();
        let hess_slot = entries[dim..dim + hessian.nnz()]
            .iter()
            .map(|&(r, c)| slot(r, c))
            .collect();
        let jac_slot = entries[dim + hessian.nnz()..]
            .iter()
            .map(|&(r, c)| slot(r, c))
            .collect();
        let nnz = row_idx.len();
        Self {
            n,
            m,
            col_ptr,
            row_idx,
            values: vec![0.0; nnz],
            delta_c: 0.0,
            hess_slot,
            jac_slot,
            diag_slot,
        }
    }

    /// Refills all values: `hess_values` / `jac_values` in their pattern order, `diag_x`
    /// (length n) added to the Hessian diagonal, and `-delta_c` on the constraint diagonal.
    pub fn fill(&mut self, hess_values: &[f64], jac_values: &[f64], diag_x: &[f64], delta_c: f64) {
        debug_assert_eq!(hess_values.len(), self.hess_slot.len());
        debug_assert_eq!(jac_values.len(), self.jac_slot.len());
        debug_assert_eq!(diag_x.len(), self.n);
        self.values.iter_mut().for_each(|v| *v = 0.0);
        for (&s, &v) in self.hess_slot.iter().zip(hess_values) {
            self.values[s] += v;
        }
        for (&s, &v) in self.jac_slot.iter().zip(jac_values) {
            self.values[s] += v;
        }
        for (i, &d) in diag_x.iter().enumerate() {
            self.values[self.diag_slot[i]] += d;
        }
        for i in self.n..self.n + self.m {
            self.values[self.diag_slot[i]] = -delta_c;
        }
        self.delta_c = delta_c;
    }

    /// `y = K x` for the full symmetric K; with `include_delta_c = false` the constraint
    /// diagonal regularisation is left out (the unregularised system, for refinement).
    /// Panics if `x` or `y` does not have length n + m.
    pub fn multiply(&self, x: &[f64], y: &mut [f64], include_delta_c: bool) {
        let dim = self.dim();
        assert!(
            x.len() == dim && y.len() == dim,
            "KktMatrix::multiply: vectors of length {} and {} for dimension {dim}",
            x.len(),
            y.len()
        );
        y.iter_mut().for_each(|v| *v = 0.0);
        for j in 0..dim {
            let (a, b) = (self.col_ptr[j], self.col_ptr[j + 1]);
            let xj = x[j];
            // The diagonal is stored first; the strictly lower entries contribute to both
            // y[i] (column j) and y[j] (their mirror in row j).
            let mut acc = self.values[a] * xj;
            for (&i, &v) in self.row_idx[a + 1..b].iter().zip(&self.values[a + 1..b]) {
                y[i] += v * xj;
                acc += v * x[i];
            }
            y[j] += acc;
        }
        if !include_delta_c {
            for i in self.n..dim {
                y[i] += self.delta_c * x[i];
            }
        }
    }

    /// Position in `values` of the diagonal entry of row/column `i`.
    pub fn diag_slot(&self, i: usize) -> usize {
        self.diag_slot[i]
    }

    /// Dimension n + m.
    pub fn dim(&self) -> usize {
        self.n + self.m
    }

    /// Number of stored entries (lower triangle).
    pub fn nnz(&self) -> usize {
        self.row_idx.len()
    }
}
