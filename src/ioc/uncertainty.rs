//! Gauss-Newton uncertainty of the identified weights.
//!
//! With the joint-angle residuals `r = q(gamma) - q_obs` and the Riemannian Jacobian
//! `A = dq/dgamma` at the solution, the linearised least-squares covariance is
//!
//! ```text
//!   Cov(gamma) = sigma^2 (A^T A)^+,   sigma^2 = SSR / (2N - 6),
//!   Cov(w) = B Cov(gamma) B^T,  B = [I_6; -1^T]  (so var w_7 = 1^T Cov(gamma) 1)
//! ```
//!
//! The degrees of freedom are `2N - 6`, not `2(N+1) - 6`: the two angles of node 0 are
//! fixed to the first sample by the constraint `q_0 = q_init`, their residuals are zero
//! and their Jacobian rows vanish, so they carry no information. `(A^T A)^+` is the
//! pseudo-inverse from the SVD of `A`, singular values below `s_max * rows * eps` dropped,
//! so an unidentifiable direction shows up as a tiny singular value, not as an error.

use super::NUM_GAMMA;
use crate::arm::NUM_COSTS;
use nalgebra::DMatrix;

/// The covariance of gamma, the weights' standard deviations and the Jacobian's spectrum.
#[derive(Debug, Clone, PartialEq)]
pub struct WeightUncertainty {
    /// Singular values of `dq/dgamma`, largest first.
    pub singular_values: Vec<f64>,
    /// Number of singular values kept in the pseudo-inverse.
    pub rank: usize,
    /// Estimated noise variance of one joint angle, rad^2.
    pub sigma2: f64,
    pub gamma_covariance: [[f64; NUM_GAMMA]; NUM_GAMMA],
    pub weight_std: [f64; NUM_COSTS],
}

/// Covariance from the Jacobian rows `dq` (2 per node, N+1 nodes) and the residual sum of
/// squares `ssr`. Non-finite input gives NaN standard deviations, never a panic.
pub fn weight_covariance(dq: &[[f64; NUM_GAMMA]], ssr: f64) -> WeightUncertainty {
    let rows = dq.len();
    let dof = rows as f64 - 2.0 - NUM_GAMMA as f64;
    let sigma2 = if dof > 0.0 { ssr / dof } else { f64::NAN };
    let finite = dq.iter().flatten().all(|v| v.is_finite()) && rows > 0;
    if !finite {
        return WeightUncertainty {
            singular_values: vec![f64::NAN; NUM_GAMMA],
            rank: 0,
            sigma2,
            gamma_covariance: [[f64::NAN; NUM_GAMMA]; NUM_GAMMA],
            weight_std: [f64::NAN; NUM_COSTS],
        };
    }
    let a = DMatrix::from_fn(rows, NUM_GAMMA, |i, k| dq[i][k]);
    let svd = a.svd(false, true);
    let s = svd.singular_values.as_slice().to_vec();
    let v_t = svd.v_t.expect("v_t was requested");
    let smax = s.iter().copied().fold(0.0f64, f64::max);
    let cutoff = smax * rows.max(NUM_GAMMA) as f64 * f64::EPSILON;
    let mut cov = [[0.0; NUM_GAMMA]; NUM_GAMMA];
    let mut rank = 0;
    for (l, &sl) in s.iter().enumerate() {
        if sl.is_nan() || sl <= cutoff {
            continue;
        }
        rank += 1;
        let inv = sigma2 / (sl * sl);
        for i in 0..NUM_GAMMA {
            for j in 0..NUM_GAMMA {
                cov[i][j] += v_t[(l, i)] * inv * v_t[(l, j)];
            }
        }
    }
    let mut weight_std = [0.0; NUM_COSTS];
    for k in 0..NUM_GAMMA {
        weight_std[k] = cov[k][k].max(0.0).sqrt();
    }
    let total: f64 = cov.iter().flatten().sum();
    weight_std[NUM_GAMMA] = total.max(0.0).sqrt();
    let mut singular_values = s;
    singular_values.sort_by(|x, y| y.total_cmp(x));
    WeightUncertainty {
        singular_values,
        rank,
        sigma2,
        gamma_covariance: cov,
        weight_std,
    }
}

/// Singular values of `dq/dgamma` (rows as in [`weight_covariance`]), largest first.
pub fn singular_values(dq: &[[f64; NUM_GAMMA]]) -> Vec<f64> {
    weight_covariance(dq, 0.0).singular_values
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matches_a_hand_computed_diagonal_case() {
        // A = [diag(1..6); diag(1..6)] padded with the node-0 zero rows: A^T A = 2 diag(k^2).
        let mut dq = vec![[0.0; NUM_GAMMA]; 2];
        for _ in 0..2 {
            for k in 0..NUM_GAMMA {
                let mut row = [0.0; NUM_GAMMA];
                row[k] = (k + 1) as f64;
                dq.push(row);
            }
        }
        dq.extend(std::iter::repeat_n([0.0; NUM_GAMMA], 6)); // rows = 20, dof = 12
        let u = weight_covariance(&dq, 1.2);
        assert!((u.sigma2 - 0.1).abs() < 1e-15);
        assert_eq!(u.rank, 6);
        for k in 0..NUM_GAMMA {
            let var = 0.1 / (2.0 * ((k + 1) * (k + 1)) as f64);
            assert!((u.weight_std[k] - var.sqrt()).abs() < 1e-14);
        }
        let var7: f64 = (1..=6).map(|k| 0.1 / (2.0 * (k * k) as f64)).sum();
        assert!((u.weight_std[6] - var7.sqrt()).abs() < 1e-14);
        assert!((u.singular_values[0] - 6.0 * 2f64.sqrt()).abs() < 1e-12);
        assert!((u.singular_values[5] - 2f64.sqrt()).abs() < 1e-12);
    }

    #[test]
    fn singular_jacobian_uses_the_pseudo_inverse() {
        // Columns 0 and 1 identical: that direction is unidentifiable, rank 5.
        let dq: Vec<[f64; NUM_GAMMA]> = (0..20)
            .map(|i| {
                let t = i as f64 * 0.1;
                [t, t, t * t, t.sin(), t.cos(), (2.0 * t).sin()]
            })
            .collect();
        let u = weight_covariance(&dq, 1e-4);
        assert_eq!(u.rank, 5);
        assert!(u.singular_values[5] < 1e-12 * u.singular_values[0]);
        assert!(u.weight_std.iter().all(|s| s.is_finite()));
        // The pseudo-inverse splits the shared column evenly.
        assert!((u.weight_std[0] - u.weight_std[1]).abs() < 1e-9 * u.weight_std[0]);
        let nan = weight_covariance(&[[f64::NAN; NUM_GAMMA]; 12], 1.0);
        assert!(nan.weight_std.iter().all(|s| s.is_nan()));
    }
}
