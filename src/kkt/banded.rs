//! Envelope (skyline) LDL^T of the KKT matrix in a stage-wise ordering.
//!
//! In the problem's stage-wise elimination order (variables of stage i, then the dynamics
//! rows linking stage i to i+1, ...) the multiple-shooting KKT matrix is banded with a
//! small half-bandwidth, and every row's nonzeros start close to the diagonal. This back
//! end stores row `i` of the permuted lower triangle densely from its first nonzero column
//! `f(i)` to the diagonal. LDL^T without pivoting creates no fill outside that envelope, so
//! the storage and the slot map of every entry of [`KktMatrix`] are fixed at analysis.
//!
//! No pivoting is needed for a quasi-definite K (positive definite Hessian block after the
//! IPM's inertia correction, `-delta_c I` on the constraints): such a matrix has an LDL^T
//! factorisation in every symmetric ordering (Vanderbei 1995, "Symmetric quasidefinite
//! matrices"). An indefinite K whose leading minors in the chosen order are nonzero
//! factors too; the inertia is then read off the signs of D (Sylvester's law).
//!
//! Algorithm (row-oriented, "bordering"): for each row i, for `j = f(i)..i`,
//! `t_ij = K_ij - sum_{k = max(f(i), f(j))}^{j-1} t_ik L_jk` with `t_ik = L_ik d_k`, then
//! `L_ij = t_ij / d_j` and `d_i = K_ii - sum_j t_ij L_ij`. Both operands of every dot
//! product are contiguous pieces of two stored rows.
//!
//! Cost with row widths `w_i = i - f(i)`: the factorisation does
//! `sum_i sum_{j=f(i)}^{i-1} (j - max(f(i), f(j)))` multiply-adds (at most
//! `sum_i w_i (w_i - 1) / 2`, for a uniform half-bandwidth b about `dim b^2 / 2`) plus
//! `2 w_i` for the scaling of row i; one solve does `2 sum_i w_i` multiply-adds plus `dim`
//! multiplications. [`BandedLdlt::factor_flops`] gives the exact count after analysis. For
//! the arm DOC at N = 50 (dim 511) this is of the order of 10^4 multiply-adds, against
//! ~10^5 for a general supernodal code with its indexing overhead.

use super::ordering::{envelope_first, inverse, reverse_cuthill_mckee};
use super::{Inertia, KktError, KktMatrix, KktSolver};

/// A pivot whose magnitude is below this fraction of the magnitude of the terms it was
/// computed from (`|K_ii| + sum_j |t_ij L_ij|`) is cancellation noise: counted as zero.
const CANCELLATION_TOL: f64 = 1e-13;

/// Envelope LDL^T back end (see the module documentation).
#[derive(Debug, Clone, Default)]
pub struct BandedLdlt {
    state: Option<Analysed>,
}

#[derive(Debug, Clone)]
struct Analysed {
    dim: usize,
    /// `perm[k]` = original index eliminated k-th.
    perm: Vec<usize>,
    /// First stored column of permuted row k.
    first: Vec<usize>,
    /// Row k occupies `env[row_start[k]..row_start[k + 1]]`, columns `first[k]..=k`,
    /// the diagonal last.
    row_start: Vec<usize>,
    /// Position in `env` of every stored value of the analysed [`KktMatrix`].
    slot: Vec<usize>,
    /// Factor storage: strictly lower part holds L, the diagonal position holds d.
    env: Vec<f64>,
    inv_d: Vec<f64>,
    work: Vec<f64>,
    factored: bool,
}

impl BandedLdlt {
    pub fn new() -> Self {
        Self::default()
    }

    /// Stored entries of the envelope (diagonal included), after analysis.
    pub fn envelope_len(&self) -> Option<usize> {
        self.state.as_ref().map(|s| s.env.len())
    }

    /// Largest row width `i - f(i)` (the half-bandwidth), after analysis.
    pub fn half_bandwidth(&self) -> Option<usize> {
        self.state
            .as_ref()
            .map(|s| (0..s.dim).map(|i| i - s.first[i]).max().unwrap_or(0))
    }

    /// Exact number of multiply-adds of one numeric factorisation, after analysis.
    pub fn factor_flops(&self) -> Option<usize> {
        let s = self.state.as_ref()?;
        let mut flops = 0;
        for i in 0..s.dim {
            let fi = s.first[i];
            for j in fi..i {
                flops += j - fi.max(s.first[j]);
            }
            flops += 2 * (i - fi);
        }
        Some(flops)
    }

    /// The pivots d of the last factorisation in elimination order.
    pub fn pivots(&self) -> Option<Vec<f64>> {
        let s = self.state.as_ref()?;
        Some((0..s.dim).map(|i| s.env[s.row_start[i + 1] - 1]).collect())
    }
}

fn validate_ordering(ordering: &[usize], dim: usize) -> Result<(), KktError> {
    if ordering.len() != dim {
        return Err(KktError::BadOrdering {
            got: ordering.len(),
            expected: dim,
        });
    }
    let mut seen = vec![false; dim];
    for (pos, &i) in ordering.iter().enumerate() {
        if i >= dim || seen[i] {
            return Err(KktError::Analysis {
                reason: format!(
                    "KKT ordering is not a permutation of 0..{dim}: entry {pos} is {i} \
                     (out of range or repeated)"
                ),
            });
        }
        seen[i] = true;
    }
    Ok(())
}

fn validate_pattern(k: &KktMatrix) -> Result<(), KktError> {
    let dim = k.dim();
    let bad = |reason: String| Err(KktError::Analysis { reason });
    if k.col_ptr.len() != dim + 1 || k.col_ptr[dim] != k.row_idx.len() {
        return bad(format!(
            "column pointers ({} of them, last {:?}) do not match {} rows and {} entries",
            k.col_ptr.len(),
            k.col_ptr.last(),
            dim,
            k.row_idx.len()
        ));
    }
    if k.values.len() != k.row_idx.len() {
        return bad(format!(
            "{} values for {} entries",
            k.values.len(),
            k.row_idx.len()
        ));
    }
    for j in 0..dim {
        let (a, b) = (k.col_ptr[j], k.col_ptr[j + 1]);
        if a > b || b > k.row_idx.len() {
            return bad(format!("column pointers decrease at column {j}"));
        }
        if k.row_idx[a..b].iter().any(|&r| r < j || r >= dim) {
            return bad(format!("column {j} has a row outside {j}..{dim}"));
        }
    }
    Ok(())
}

/// `a . b` over the common length, with four independent accumulators so that the
/// additions pipeline (the compiler may not reassociate floating-point sums itself).
#[inline(always)]
fn dot(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len().min(b.len());
    let (a, b) = (&a[..n], &b[..n]);
    let mut acc = [0.0f64; 4];
    let mut ca = a.chunks_exact(4);
    let mut cb = b.chunks_exact(4);
    for (x, y) in (&mut ca).zip(&mut cb) {
        acc[0] += x[0] * y[0];
        acc[1] += x[1] * y[1];
        acc[2] += x[2] * y[2];
        acc[3] += x[3] * y[3];
    }
    let mut s = (acc[0] + acc[1]) + (acc[2] + acc[3]);
    for (x, y) in ca.remainder().iter().zip(cb.remainder()) {
        s += x * y;
    }
    s
}

impl KktSolver for BandedLdlt {
    fn analyze(&mut self, k: &KktMatrix, ordering: Option<&[usize]>) -> Result<(), KktError> {
        validate_pattern(k)?;
        let dim = k.dim();
        let perm = match ordering {
            Some(ord) => {
                validate_ordering(ord, dim)?;
                ord.to_vec()
            }
            None => reverse_cuthill_mckee(k),
        };
        let inv = inverse(&perm);
        let first = envelope_first(k, &inv);
        let mut row_start = Vec::with_capacity(dim + 1);
        row_start.push(0usize);
        for (i, &f) in first.iter().enumerate() {
            row_start.push(row_start[i] + (i - f) + 1);
        }
        let mut slot = Vec::with_capacity(k.nnz());
        for j in 0..dim {
            for &i in &k.row_idx[k.col_ptr[j]..k.col_ptr[j + 1]] {
                let (a, b) = (inv[i], inv[j]);
                let (r, c) = if a >= b { (a, b) } else { (b, a) };
                slot.push(row_start[r] + (c - first[r]));
            }
        }
        self.state = Some(Analysed {
            dim,
            perm,
            first,
            env: vec![0.0; row_start[dim]],
            row_start,
            slot,
            inv_d: vec![0.0; dim],
            work: vec![0.0; dim],
            factored: false,
        });
        Ok(())
    }

    fn factor(&mut self, k: &KktMatrix) -> Result<Inertia, KktError> {
        let st = self.state.as_mut().ok_or(KktError::NotAnalyzed)?;
        if k.dim() != st.dim || k.values.len() != st.slot.len() {
            return Err(KktError::PatternMismatch {
                got: k.values.len(),
                expected: st.slot.len(),
            });
        }
        st.factored = false;
        st.env.iter_mut().for_each(|v| *v = 0.0);
        for (&s, &v) in st.slot.iter().zip(&k.values) {
            st.env[s] += v;
        }
        let mut inertia = Inertia::default();
        for i in 0..st.dim {
            let fi = st.first[i];
            let (done, rest) = st.env.split_at_mut(st.row_start[i]);
            let row = &mut rest[..=i - fi];
            // t_ij = K_ij - sum_k t_ik L_jk, left to right.
            for j in fi..i {
                let fj = st.first[j];
                let k0 = fi.max(fj);
                let lj = &done[st.row_start[j] + (k0 - fj)..st.row_start[j] + (j - fj)];
                let s = dot(&row[k0 - fi..j - fi], lj);
                row[j - fi] -= s;
            }
            let (off, diag) = row.split_at_mut(i - fi);
            let mut d = diag[0];
            let mut magnitude = d.abs();
            for (t, &inv) in off.iter_mut().zip(&st.inv_d[fi..i]) {
                let l = *t * inv;
                let p = *t * l;
                d -= p;
                magnitude += p.abs();
                *t = l;
            }
            diag[0] = d;
            if !d.is_finite() || d.abs() <= CANCELLATION_TOL * magnitude || d == 0.0 {
                inertia.zero += 1;
                // Drop the column: later rows then see a finite (if meaningless) factor.
                st.inv_d[i] = 0.0;
            } else {
                if d > 0.0 {
                    inertia.positive += 1;
                } else {
                    inertia.negative += 1;
                }
                st.inv_d[i] = 1.0 / d;
            }
        }
        st.factored = inertia.zero == 0;
        Ok(inertia)
    }

    fn solve_in_place(&mut self, rhs: &mut [f64], nrhs: usize) -> Result<(), KktError> {
        let st = self.state.as_mut().ok_or(KktError::NotAnalyzed)?;
        let dim = st.dim;
        if rhs.len() != nrhs * dim {
            return Err(KktError::RhsLength {
                got: rhs.len(),
                expected: nrhs * dim,
                nrhs,
                dim,
            });
        }
        if !st.factored {
            return Err(KktError::NotFactored);
        }
        if dim == 0 {
            return Ok(());
        }
        for b in rhs.chunks_exact_mut(dim) {
            let w = &mut st.work;
            for (wk, &p) in w.iter_mut().zip(&st.perm) {
                *wk = b[p];
            }
            // L y = b (unit lower triangular), row by row.
            for i in 0..dim {
                let fi = st.first[i];
                let l = &st.env[st.row_start[i]..st.row_start[i + 1] - 1];
                let s = dot(l, &w[fi..i]);
                w[i] -= s;
            }
            for (wk, &inv) in w.iter_mut().zip(&st.inv_d) {
                *wk *= inv;
            }
            // L^T x = y, column i of L^T is row i of L.
            for i in (0..dim).rev() {
                let fi = st.first[i];
                let l = &st.env[st.row_start[i]..st.row_start[i + 1] - 1];
                let xi = w[i];
                for (wk, &lk) in w[fi..i].iter_mut().zip(l) {
                    *wk -= lk * xi;
                }
            }
            for (&wk, &p) in w.iter().zip(&st.perm) {
                b[p] = wk;
            }
        }
        Ok(())
    }
}
