//! faer's sparse LDL^T (simplicial or supernodal, chosen by faer from the flop count) as a
//! [`KktSolver`] back end.
//!
//! faer's LDL^T does not pivot across supernodes, so it is only reliable on a
//! quasi-definite K (positive definite Hessian block after inertia correction, negative
//! definite constraint block `-delta_c I`). faer's dynamic regularisation, which forces
//! pivot signs, is switched off: it would hide a wrong inertia from the IPM. The inertia is
//! read off the signs of D; a zero, tiny or non-finite pivot counts as `zero` (and a pivot
//! that stops faer's factorisation counts the remaining pivots as zero too).
//!
//! Known cost of not pivoting: a variable with a zero Hessian diagonal, no bounds and an
//! elimination position before its constraint rows gives an exact zero pivot although K
//! may have the right inertia; the IPM then adds `delta_w > 0` where IPOPT (with a
//! pivoting solver) would not, which can cost iterations (HS006: 10 instead of 5).

use super::{Inertia, KktError, KktMatrix, KktSolver};
use faer::dyn_stack::{MemBuffer, MemStack, StackReq};
use faer::linalg::cholesky::ldlt::factor::{LdltParams, LdltRegularization};
use faer::mat::MatMut;
use faer::sparse::linalg::cholesky::{
    factorize_symbolic_cholesky, supernodal::SupernodalLdltRef, CholeskySymbolicParams, LdltRef,
    SymbolicCholesky, SymbolicCholeskyRaw, SymmetricOrdering,
};
use faer::sparse::{FaerError, SparseColMatRef, SymbolicSparseColMat, SymbolicSparseColMatRef};
use faer::{Conj, Par, Side, Spec};

/// A pivot `d` with `|d| <= ZERO_PIVOT_REL * max(1, max |K_ij|)` is counted as zero.
const ZERO_PIVOT_REL: f64 = 1e-20;

/// Number of right-hand sides the solve scratch is sized for at analysis; a larger
/// request grows it once.
const DEFAULT_NRHS: usize = 2;

/// faer sparse LDL^T back end: symbolic analysis once, numeric factorisation per call into
/// buffers sized at analysis (no allocation in [`KktSolver::factor`]).
///
/// The matrix is permuted once at analysis (AMD or the problem's ordering) into the
/// triangle faer's chosen variant reads natively, with a slot map, so that a numeric
/// factorisation only scatters the values and never permutes or transposes the pattern.
pub struct FaerLdlt {
    state: Option<Analysed>,
}

struct Analysed {
    dim: usize,
    /// `fwd[pos]` is the original row/column eliminated at position `pos`.
    fwd: Vec<usize>,
    /// `slot[p]`: position in `values` of entry `p` of the input lower triangle.
    slot: Vec<usize>,
    pattern: SymbolicSparseColMat<usize>,
    side: Side,
    values: Vec<f64>,
    symbolic: SymbolicCholesky<usize>,
    l_values: Vec<f64>,
    factor_mem: MemBuffer,
    solve_mem: MemBuffer,
    solve_nrhs: usize,
    /// Permuted right-hand sides, `dim * solve_nrhs`.
    work: Vec<f64>,
    factored: bool,
}

impl Default for FaerLdlt {
    fn default() -> Self {
        Self::new()
    }
}

impl FaerLdlt {
    pub fn new() -> Self {
        Self { state: None }
    }

    /// Number of stored entries of the L factor (diagonal included), after analysis.
    pub fn factor_nnz(&self) -> Option<usize> {
        self.state.as_ref().map(|s| s.symbolic.len_val())
    }

    /// Whether faer chose its supernodal (blocked) variant for this pattern.
    pub fn is_supernodal(&self) -> Option<bool> {
        self.state
            .as_ref()
            .map(|s| matches!(s.symbolic.raw(), SymbolicCholeskyRaw::Supernodal(_)))
    }
}

/// The lower triangle of `k` permuted by `inv` (new index of each original one), stored
/// as the `side` triangle in compressed columns, and the slot of every input entry.
fn permuted_pattern(
    k: &KktMatrix,
    inv: &[usize],
    side: Side,
) -> (SymbolicSparseColMat<usize>, Vec<usize>) {
    let dim = k.dim();
    let mut entries: Vec<(usize, usize, usize)> = Vec::with_capacity(k.nnz());
    for j in 0..dim {
        for p in k.col_ptr[j]..k.col_ptr[j + 1] {
            let (a, b) = (inv[k.row_idx[p]], inv[j]);
            let (lo, hi) = (a.min(b), a.max(b));
            // (column, row, input position)
            entries.push(match side {
                Side::Lower => (lo, hi, p),
                Side::Upper => (hi, lo, p),
            });
        }
    }
    entries.sort_unstable();
    let mut col_ptr = vec![0usize; dim + 1];
    let mut row_idx = Vec::with_capacity(entries.len());
    let mut slot = vec![0usize; entries.len()];
    for (pos, &(c, r, p)) in entries.iter().enumerate() {
        col_ptr[c + 1] += 1;
        row_idx.push(r);
        slot[p] = pos;
    }
    for j in 0..dim {
        col_ptr[j + 1] += col_ptr[j];
    }
    // Rows are sorted and unique within each column by construction (the input pattern
    // was validated and the permutation is a bijection).
    let pattern = SymbolicSparseColMat::new_checked(dim, dim, col_ptr, None, row_idx);
    (pattern, slot)
}

/// Checks that `k`'s compressed-column pattern is a valid lower triangle with the
/// diagonal present, so that faer's checked constructors cannot panic later.
fn validate_pattern(k: &KktMatrix) -> Result<(), KktError> {
    let dim = k.dim();
    let bad = |reason: String| Err(KktError::Analysis { reason });
    if k.col_ptr.len() != dim + 1 || k.col_ptr[0] != 0 {
        return bad(format!(
            "column pointer array has length {} (expected {})",
            k.col_ptr.len(),
            dim + 1
        ));
    }
    if k.col_ptr[dim] != k.row_idx.len() || k.values.len() != k.row_idx.len() {
        return bad(format!(
            "{} row indices and {} values for {} entries",
            k.row_idx.len(),
            k.values.len(),
            k.col_ptr[dim]
        ));
    }
    for j in 0..dim {
        let (a, b) = (k.col_ptr[j], k.col_ptr[j + 1]);
        if a > b || b > k.row_idx.len() {
            return bad(format!("column pointers decrease at column {j}"));
        }
        let rows = &k.row_idx[a..b];
        if rows.first() != Some(&j) {
            return bad(format!("column {j} does not start with its diagonal"));
        }
        if rows.windows(2).any(|w| w[0] >= w[1]) || rows.last().is_some_and(|&r| r >= dim) {
            return bad(format!(
                "row indices of column {j} unsorted or out of range"
            ));
        }
    }
    Ok(())
}

fn validate_ordering(ordering: &[usize], dim: usize) -> Result<(), KktError> {
    if ordering.len() != dim {
        return Err(KktError::BadOrdering {
            got: ordering.len(),
            expected: dim,
        });
    }
    let mut inv = vec![usize::MAX; dim];
    for (pos, &i) in ordering.iter().enumerate() {
        if i >= dim || inv[i] != usize::MAX {
            return Err(KktError::BadOrdering {
                got: ordering.len(),
                expected: dim,
            });
        }
        inv[i] = pos;
    }
    Ok(())
}

impl KktSolver for FaerLdlt {
    fn analyze(&mut self, k: &KktMatrix, ordering: Option<&[usize]>) -> Result<(), KktError> {
        validate_pattern(k)?;
        let dim = k.dim();
        let analysis = |e: FaerError| KktError::Analysis {
            reason: format!("{e:?}"),
        };
        let params = CholeskySymbolicParams::default();
        let fwd: Vec<usize> = match ordering {
            Some(ord) => {
                validate_ordering(ord, dim)?;
                ord.to_vec()
            }
            None => {
                let pattern =
                    SymbolicSparseColMatRef::new_checked(dim, dim, &k.col_ptr, None, &k.row_idx);
                let amd = factorize_symbolic_cholesky(
                    pattern,
                    Side::Lower,
                    SymmetricOrdering::Amd,
                    params,
                )
                .map_err(analysis)?;
                match amd.perm() {
                    Some(p) => p.arrays().0.to_vec(),
                    None => (0..dim).collect(),
                }
            }
        };
        let mut inv = vec![0usize; dim];
        for (pos, &i) in fwd.iter().enumerate() {
            inv[i] = pos;
        }
        // faer's symbolic analysis without a permutation reads the upper triangle, and so
        // does its simplicial numeric variant; the supernodal one reads the lower one.
        let (mut pattern, mut slot) = permuted_pattern(k, &inv, Side::Upper);
        let symbolic = factorize_symbolic_cholesky(
            pattern.as_ref(),
            Side::Upper,
            SymmetricOrdering::Identity,
            params,
        )
        .map_err(analysis)?;
        let side = match symbolic.raw() {
            SymbolicCholeskyRaw::Simplicial(_) => Side::Upper,
            SymbolicCholeskyRaw::Supernodal(_) => {
                (pattern, slot) = permuted_pattern(k, &inv, Side::Lower);
                Side::Lower
            }
        };
        let factor_req = symbolic
            .factorize_numeric_ldlt_scratch::<f64>(Par::Seq, Spec::<LdltParams, f64>::default());
        let solve_req = symbolic.solve_in_place_scratch::<f64>(DEFAULT_NRHS, Par::Seq);
        let alloc = |req: StackReq| {
            MemBuffer::try_new(req).map_err(|_| KktError::Analysis {
                reason: "out of memory for the factorisation workspace".into(),
            })
        };
        let factor_mem = alloc(factor_req)?;
        let solve_mem = alloc(solve_req)?;
        let l_values = vec![0.0; symbolic.len_val()];
        self.state = Some(Analysed {
            dim,
            fwd,
            values: vec![0.0; slot.len()],
            slot,
            pattern,
            side,
            symbolic,
            l_values,
            factor_mem,
            solve_mem,
            solve_nrhs: DEFAULT_NRHS,
            work: vec![0.0; dim * DEFAULT_NRHS],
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
        let all_zero = Inertia {
            positive: 0,
            negative: 0,
            zero: st.dim,
        };
        let mut scale = 1.0f64;
        for (&s, &v) in st.slot.iter().zip(&k.values) {
            st.values[s] = v;
            scale = scale.max(v.abs());
        }
        if !scale.is_finite() {
            return Ok(all_zero);
        }
        let tiny = ZERO_PIVOT_REL * scale;
        let a = SparseColMatRef::new(st.pattern.as_ref(), &st.values);
        let result = st.symbolic.factorize_numeric_ldlt::<f64>(
            &mut st.l_values,
            a,
            st.side,
            LdltRegularization::default(),
            Par::Seq,
            MemStack::new(&mut st.factor_mem),
            Spec::<LdltParams, f64>::default(),
        );
        if result.is_err() {
            // faer stops at an exactly zero or non-finite pivot; the signs of the
            // remaining pivots are unknown, so the whole inertia is reported as zero.
            return Ok(all_zero);
        }
        let mut inertia = Inertia::default();
        let mut count = |d: f64| {
            if !d.is_finite() || d.abs() <= tiny {
                inertia.zero += 1;
            } else if d > 0.0 {
                inertia.positive += 1;
            } else {
                inertia.negative += 1;
            }
        };
        match st.symbolic.raw() {
            SymbolicCholeskyRaw::Simplicial(sym) => {
                for &p in &sym.col_ptr()[..st.dim] {
                    count(st.l_values[p]);
                }
            }
            SymbolicCholeskyRaw::Supernodal(sym) => {
                let ldlt = SupernodalLdltRef::new(sym, &st.l_values);
                for s in 0..sym.n_supernodes() {
                    let block = ldlt.supernode(s).val();
                    for j in 0..block.ncols() {
                        count(block[(j, j)]);
                    }
                }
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
        if nrhs == 0 {
            return Ok(());
        }
        if nrhs > st.solve_nrhs {
            let req = st.symbolic.solve_in_place_scratch::<f64>(nrhs, Par::Seq);
            st.solve_mem = MemBuffer::try_new(req).map_err(|_| KktError::Analysis {
                reason: "out of memory for the solve workspace".into(),
            })?;
            st.work = vec![0.0; dim * nrhs];
            st.solve_nrhs = nrhs;
        }
        let work = &mut st.work[..dim * nrhs];
        for c in 0..nrhs {
            let (b, w) = (
                &rhs[c * dim..(c + 1) * dim],
                &mut work[c * dim..(c + 1) * dim],
            );
            for (wi, &f) in w.iter_mut().zip(&st.fwd) {
                *wi = b[f];
            }
        }
        let ldlt = LdltRef::new(&st.symbolic, &st.l_values);
        ldlt.solve_in_place_with_conj(
            Conj::No,
            MatMut::from_column_major_slice_mut(work, dim, nrhs),
            Par::Seq,
            MemStack::new(&mut st.solve_mem),
        );
        for c in 0..nrhs {
            let (b, w) = (
                &mut rhs[c * dim..(c + 1) * dim],
                &st.work[c * dim..(c + 1) * dim],
            );
            for (&wi, &f) in w.iter().zip(&st.fwd) {
                b[f] = wi;
            }
        }
        Ok(())
    }
}
