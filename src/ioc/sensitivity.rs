//! The Riemannian Jacobian `dx/dgamma` of the DOC optimum (paper eqs. sc_def_mu, rie_grad_mu).
//!
//! At a barrier solution of the DOC the IPM's optimality conditions hold with
//! `z_l = mu/(x - xl)`, `z_u = mu/(xu - x)`:
//!
//! ```text
//!   grad f(x; w) + J(x)^T lambda - z_l + z_u = 0,   c(x) = 0,   f = sum_k w_k C_k / s_k
//! ```
//!
//! Differentiating along `w = B gamma + e_7`, `B = [I_6; -1^T]`, with the barrier terms
//! (`d(z_u - z_l)/dx = Sigma = z_l/(x - xl) + z_u/(xu - x)`) gives
//!
//! ```text
//!   [ H + Sigma   J^T ] [ dx/dgamma      ]   [ -J_w B ]      H: Lagrangian Hessian (true lambda)
//!   [ J           0   ] [ dlambda/dgamma ] = [   0    ]      J_w = [grad C_1/s_1 ... grad C_7/s_7]
//! ```
//!
//! [`Sensitivity`] solves it with the same sparse KKT back end as the IPM (fast path);
//! [`null_space_jacobian`] evaluates the paper's dense formula
//! `dx/dgamma = -N (N^T M_mu N)^-1 N^T J_w B` (N an orthonormal basis of `null(J)` from an
//! SVD of `J^T`, `M_mu = H + Sigma`) as a cross-check and reports the paper's numerically
//! checkable conditions: rank of `J^T` (LICQ) and rank / condition of `N^T M_mu N`. (The
//! paper scales the first block row by mu_target for stability; with `Sigma` formed from the
//! multipliers as here, no `mu/h^2` term appears and the scaling is not needed.)

use super::{IocError, NUM_GAMMA};
use crate::arm::{ArmConfig, ArmDoc, CostTerm, NUM_COSTS};
use crate::ipm::{barrier_diagonal, Solution};
use crate::kkt::{make_solver, Inertia, KktBackend, KktMatrix, KktSolver};
use crate::nlp::Nlp;

/// Regularisation of the constraint block while factoring (removed again by refinement).
const DELTA_C: f64 = 1e-10;
/// Iterative refinement: at most this many correction steps.
const MAX_REFINEMENT: usize = 10;
/// Iterative refinement stops below this relative residual.
const REFINEMENT_TOL: f64 = 1e-14;

/// `dx/dgamma` at one DOC solution.
#[derive(Debug, Clone, PartialEq)]
pub struct RiemannianJacobian {
    /// `n x 6`, column-major: `dx[k * n + j] = d x_j / d gamma_k`.
    pub dx: Vec<f64>,
    /// Its joint-angle rows, node-major: row `2 i + j` is `d q_{i,j} / d gamma` (N+1 nodes).
    pub dq: Vec<[f64; NUM_GAMMA]>,
    /// Inertia of the factored KKT matrix; `(n, m, 0)` when the second-order sufficient
    /// conditions hold (the solution is a strict local minimum and the Jacobian exists).
    pub inertia: Inertia,
    /// Whether the inertia is `(n, m, 0)`.
    pub second_order: bool,
    /// Largest relative residual `|b - K y|_inf / |b|_inf` over the six columns after
    /// iterative refinement.
    pub residual: f64,
}

/// A KKT matrix with a fixed pattern and its factorisation, solved with refinement.
pub(crate) struct KktSystem {
    pub kkt: KktMatrix,
    solver: Box<dyn KktSolver>,
    pub hess: Vec<f64>,
    pub jac: Vec<f64>,
    pub diag: Vec<f64>,
    sol: Vec<f64>,
    resid: Vec<f64>,
}

impl KktSystem {
    pub fn new(doc: &ArmDoc, backend: KktBackend) -> Result<Self, IocError> {
        let hp = doc.hessian_pattern();
        let jp = doc.jacobian_pattern();
        let kkt = KktMatrix::new(&hp, &jp);
        let ordering = doc.kkt_ordering();
        let mut solver = make_solver(backend, ordering.is_some());
        solver.analyze(&kkt, ordering.as_deref())?;
        Ok(Self {
            solver,
            hess: vec![0.0; hp.nnz()],
            jac: vec![0.0; jp.nnz()],
            diag: vec![0.0; kkt.n],
            sol: Vec::new(),
            resid: Vec::new(),
            kkt,
        })
    }

    /// Fills K from `hess`, `jac`, `diag` and factors it; a zero pivot is an error.
    pub fn factor(&mut self) -> Result<Inertia, IocError> {
        self.kkt.fill(&self.hess, &self.jac, &self.diag, DELTA_C);
        let inertia = self.solver.factor(&self.kkt)?;
        if inertia.zero > 0 {
            return Err(IocError::Sensitivity(format!(
                "singular KKT matrix at the DOC solution (inertia {inertia:?}): LICQ or the \
                 second-order conditions fail"
            )));
        }
        Ok(inertia)
    }

    /// Solves the unregularised `K y = b` for `nrhs` column-major right-hand sides in
    /// place, refining the regularised factorisation's solution; returns the largest
    /// relative residual.
    pub fn solve_refined(&mut self, rhs: &mut [f64], nrhs: usize) -> Result<f64, IocError> {
        let dim = self.kkt.dim();
        self.sol.clear();
        self.sol.extend_from_slice(rhs);
        self.solver.solve_in_place(&mut self.sol, nrhs)?;
        self.resid.resize(dim * nrhs, 0.0);
        let mut worst = f64::INFINITY;
        for step in 0..=MAX_REFINEMENT {
            let previous = worst;
            worst = 0.0;
            for c in 0..nrhs {
                let cols = c * dim..(c + 1) * dim;
                let r = &mut self.resid[cols.clone()];
                self.kkt.multiply(&self.sol[cols.clone()], r, false);
                let b = &rhs[cols];
                let bnorm = b
                    .iter()
                    .fold(0.0f64, |a, v| a.max(v.abs()))
                    .max(f64::MIN_POSITIVE);
                let mut rnorm = 0.0f64;
                for (ri, bi) in r.iter_mut().zip(b) {
                    *ri = bi - *ri;
                    rnorm = rnorm.max(ri.abs());
                }
                worst = worst.max(rnorm / bnorm);
            }
            if !worst.is_finite() {
                return Err(IocError::Sensitivity("non-finite KKT solution".into()));
            }
            // Done when accurate, or when a correction no longer halves the residual
            // (round-off level reached).
            if worst <= REFINEMENT_TOL || (step > 0 && worst > 0.5 * previous) {
                break;
            }
            self.solver.solve_in_place(&mut self.resid, nrhs)?;
            for (s, d) in self.sol.iter_mut().zip(&self.resid) {
                *s += d;
            }
        }
        rhs.copy_from_slice(&self.sol);
        Ok(worst)
    }
}

/// The fast path: the Riemannian Jacobian by sparse KKT solves (symbolic analysis once).
pub struct Sensitivity {
    pub(crate) sys: KktSystem,
    xl: Vec<f64>,
    xu: Vec<f64>,
    scales: [f64; NUM_COSTS],
    q_pos: Vec<usize>,
    rhs: Vec<f64>,
}

impl Sensitivity {
    /// Sets up the KKT pattern of `doc` for the `backend` (as the IPM's `kkt_backend`).
    pub fn new(doc: &ArmDoc, cfg: &ArmConfig, backend: KktBackend) -> Result<Self, IocError> {
        let sys = KktSystem::new(doc, backend)?;
        let n = doc.num_variables();
        let mut xl = vec![0.0; n];
        let mut xu = vec![0.0; n];
        doc.bounds(&mut xl, &mut xu);
        let nodes = doc.spec().nodes;
        let q_pos = (0..=nodes)
            .flat_map(|i| [doc.q_index(i), doc.q_index(i) + 1])
            .collect();
        Ok(Self {
            sys,
            xl,
            xu,
            scales: cfg.costs.0,
            q_pos,
            rhs: Vec::new(),
        })
    }

    /// The cost scales `s_k` of the normalised terms.
    pub fn scales(&self) -> [f64; NUM_COSTS] {
        self.scales
    }

    /// Positions in x of the joint angles, node-major (`q_{0,0}, q_{0,1}, q_{1,0}, ...`).
    pub fn q_positions(&self) -> &[usize] {
        &self.q_pos
    }

    /// `dx/dgamma` at `sol`, a solution of `doc` for its current weights.
    pub fn jacobian(
        &mut self,
        doc: &ArmDoc,
        sol: &Solution,
    ) -> Result<RiemannianJacobian, IocError> {
        let n = doc.num_variables();
        let dim = self.sys.kkt.dim();
        check_lengths(doc, sol)?;
        let x = &sol.x;
        doc.eval_hessian(x, 1.0, &sol.lambda, &mut self.sys.hess);
        doc.eval_jacobian(x, &mut self.sys.jac);
        barrier_diagonal(
            x,
            &self.xl,
            &self.xu,
            &sol.z_lower,
            &sol.z_upper,
            &mut self.sys.diag,
        );
        let inertia = self.sys.factor()?;
        self.rhs.clear();
        self.rhs.resize(dim * NUM_GAMMA, 0.0);
        cost_gradient_columns(doc, x, &self.scales, &mut self.rhs, dim, -1.0);
        let mut rhs = std::mem::take(&mut self.rhs);
        let residual = self.sys.solve_refined(&mut rhs, NUM_GAMMA);
        self.rhs = rhs;
        let residual = residual?;
        let mut dx = vec![0.0; n * NUM_GAMMA];
        for k in 0..NUM_GAMMA {
            dx[k * n..(k + 1) * n].copy_from_slice(&self.rhs[k * dim..k * dim + n]);
        }
        let dq = rows_of(&dx, n, &self.q_pos);
        let second_order = inertia.positive == n && inertia.negative == self.sys.kkt.m;
        Ok(RiemannianJacobian {
            dx,
            dq,
            inertia,
            second_order,
            residual,
        })
    }
}

/// Writes `factor * J_w B` into the first `n` entries of the six columns of `out` (column
/// stride `stride`): column k is `factor * (grad C_k/s_k - grad C_7/s_7)`.
pub(crate) fn cost_gradient_columns(
    doc: &ArmDoc,
    x: &[f64],
    scales: &[f64; NUM_COSTS],
    out: &mut [f64],
    stride: usize,
    factor: f64,
) {
    let n = x.len();
    let last = CostTerm::ALL[NUM_GAMMA];
    for k in 0..NUM_GAMMA {
        let col = &mut out[k * stride..k * stride + n];
        doc.add_cost_gradient(CostTerm::ALL[k], x, factor / scales[k], col);
        doc.add_cost_gradient(last, x, -factor / scales[NUM_GAMMA], col);
    }
}

/// Picks rows `pos` of an `n x 6` column-major matrix.
pub(crate) fn rows_of(dx: &[f64], n: usize, pos: &[usize]) -> Vec<[f64; NUM_GAMMA]> {
    pos.iter()
        .map(|&p| std::array::from_fn(|k| dx[k * n + p]))
        .collect()
}

fn check_lengths(doc: &ArmDoc, sol: &Solution) -> Result<(), IocError> {
    let (n, m) = (doc.num_variables(), doc.num_constraints());
    if sol.x.len() != n || sol.z_lower.len() != n || sol.z_upper.len() != n || sol.lambda.len() != m
    {
        return Err(IocError::Sensitivity(format!(
            "solution sizes (x {}, z_l {}, z_u {}, lambda {}) do not match the DOC (n {n}, m {m})",
            sol.x.len(),
            sol.z_lower.len(),
            sol.z_upper.len(),
            sol.lambda.len()
        )));
    }
    Ok(())
}

/// The paper's dense null-space formula and its checkable conditions.
#[derive(Debug, Clone, PartialEq)]
pub struct NullSpaceJacobian {
    /// `n x 6` column-major, as [`RiemannianJacobian::dx`].
    pub dx: Vec<f64>,
    /// Joint-angle rows, as [`RiemannianJacobian::dq`].
    pub dq: Vec<[f64; NUM_GAMMA]>,
    /// Singular values of `J^T` (n x m), largest first.
    pub constraint_singular_values: Vec<f64>,
    /// Numerical rank of `J^T` (LICQ holds when it equals m).
    pub constraint_rank: usize,
    /// Eigenvalues of the reduced Hessian `N^T M_mu N`, ascending.
    pub reduced_eigenvalues: Vec<f64>,
    /// Numerical rank of `N^T M_mu N` (must be `n - m`).
    pub reduced_rank: usize,
    /// Its condition number `max |eig| / min |eig|`.
    pub reduced_condition: f64,
}

/// Dense evaluation of `-N (N^T M_mu N)^-1 N^T J_w B` (O(n^3); for checks, not the loop).
pub fn null_space_jacobian(
    doc: &ArmDoc,
    cfg: &ArmConfig,
    sol: &Solution,
) -> Result<NullSpaceJacobian, IocError> {
    use faer::{Mat, Side};
    check_lengths(doc, sol)?;
    let (n, m) = (doc.num_variables(), doc.num_constraints());
    let x = &sol.x;
    let hp = doc.hessian_pattern();
    let mut hv = vec![0.0; hp.nnz()];
    doc.eval_hessian(x, 1.0, &sol.lambda, &mut hv);
    let (mut xl, mut xu, mut sigma) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
    doc.bounds(&mut xl, &mut xu);
    barrier_diagonal(x, &xl, &xu, &sol.z_lower, &sol.z_upper, &mut sigma);
    let mut mmu = Mat::<f64>::zeros(n, n);
    for ((&r, &c), &v) in hp.rows.iter().zip(&hp.cols).zip(&hv) {
        mmu[(r, c)] += v;
        if r != c {
            mmu[(c, r)] += v;
        }
    }
    for (i, s) in sigma.iter().enumerate() {
        mmu[(i, i)] += s;
    }
    let jp = doc.jacobian_pattern();
    let mut jv = vec![0.0; jp.nnz()];
    doc.eval_jacobian(x, &mut jv);
    let mut jt = Mat::<f64>::zeros(n, m);
    for ((&r, &c), &v) in jp.rows.iter().zip(&jp.cols).zip(&jv) {
        jt[(c, r)] += v;
    }
    let mut jw = vec![0.0; n * NUM_GAMMA];
    cost_gradient_columns(doc, x, &cfg.costs.0, &mut jw, n, 1.0);
    let jwb = Mat::<f64>::from_fn(n, NUM_GAMMA, |i, k| jw[k * n + i]);

    let svd = jt
        .svd()
        .map_err(|e| IocError::Sensitivity(format!("SVD of J^T did not converge: {e:?}")))?;
    let sv: Vec<f64> = (0..m.min(n)).map(|i| svd.S().column_vector()[i]).collect();
    let smax = sv.first().copied().unwrap_or(0.0);
    let tol = smax * (n.max(m) as f64) * f64::EPSILON;
    let rank = sv.iter().filter(|&&s| s > tol).count();
    let basis = svd.U().subcols(rank, n - rank);
    let reduced = basis.transpose() * &mmu * basis;
    let evd = reduced
        .self_adjoint_eigen(Side::Lower)
        .map_err(|e| IocError::Sensitivity(format!("eigen-decomposition failed: {e:?}")))?;
    let d = n - rank;
    let eig: Vec<f64> = (0..d).map(|i| evd.S().column_vector()[i]).collect();
    let emax = eig.iter().fold(0.0f64, |a, e| a.max(e.abs()));
    let emin = eig.iter().fold(f64::INFINITY, |a, e| a.min(e.abs()));
    let etol = emax * d as f64 * f64::EPSILON;
    let reduced_rank = eig.iter().filter(|e| e.abs() > etol).count();
    if reduced_rank < d {
        return Err(IocError::Sensitivity(format!(
            "reduced Hessian N^T M N is singular (rank {reduced_rank} of {d})"
        )));
    }
    // X = V diag(1/eig) V^T (N^T J_w B); dx = -N X.
    let v = evd.U();
    let mut proj = v.transpose() * (basis.transpose() * &jwb);
    for i in 0..d {
        for k in 0..NUM_GAMMA {
            proj[(i, k)] /= eig[i];
        }
    }
    let dxm = -(basis * (v * &proj));
    let dx: Vec<f64> = (0..NUM_GAMMA)
        .flat_map(|k| (0..n).map(move |i| (k, i)))
        .map(|(k, i)| dxm[(i, k)])
        .collect();
    let nodes = doc.spec().nodes;
    let q_pos: Vec<usize> = (0..=nodes)
        .flat_map(|i| [doc.q_index(i), doc.q_index(i) + 1])
        .collect();
    let dq = rows_of(&dx, n, &q_pos);
    Ok(NullSpaceJacobian {
        dx,
        dq,
        constraint_singular_values: sv,
        constraint_rank: rank,
        reduced_eigenvalues: eig,
        reduced_rank,
        reduced_condition: emax / emin,
    })
}
