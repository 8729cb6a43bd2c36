//! The paper's dense null-space formula for the Riemannian Jacobian (eq. rie_grad_mu), as a
//! cross-check of the sparse KKT path ([`super::sensitivity`]).
//!
//! ```text
//!   dx/dgamma = -N (N^T M_mu N)^-1 N^T J_w B,   M_mu = H + Sigma
//! ```
//!
//! with N an orthonormal basis of `null(J)` from a full SVD of `J^T` (faer). It reports the
//! paper's numerically checkable conditions: the rank of `J^T` (LICQ, condition 2) and the
//! rank / condition of `N^T M_mu N` (transversality, condition 6). (The paper scales the
//! first block row by mu_target for stability; with `Sigma` formed from the multipliers as
//! here, no `mu/h^2` term appears and the scaling changes nothing.)

use super::sensitivity::{check_lengths, cost_gradient_columns, rows_of};
use super::{IocError, NUM_GAMMA};
use crate::arm::{ArmConfig, ArmDoc};
use crate::ipm::{barrier_diagonal, Solution};
use crate::nlp::Nlp;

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
///
/// Its accuracy is about `eps * cond(N^T M_mu N)`: with a bound active, `Sigma ~ z^2/mu`
/// (about 1e11 at the IPM's final mu) enters `N^T M_mu N` through dense sums and the
/// information of the soft directions is lost to round-off (about 5 digits in the tests).
/// The sparse KKT path keeps `Sigma` on the diagonal and does not lose it.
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
