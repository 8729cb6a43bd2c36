//! Gauss-Newton covariance of the pooled weights from the gamma information matrix.
//!
//! ```text
//!   Cov(gamma) = s^2 I_gamma^+,   s^2 = max(noise variance, RSS / (n - p)),
//!   Cov(w) = B Cov(gamma) B^T,    B = [I_6; -1^T]
//! ```
//!
//! `I_gamma` is the Schur complement of the stacked `J^T J` (start postures profiled
//! out, [`super::normal::gamma_information`]); its eigenvalues are the squared singular
//! values of the reduced stacked Jacobian. The pseudo-inverse drops eigen-directions below
//! `s_max * rows * eps` in singular value, so an unidentifiable direction shows up as a tiny
//! singular value, not as an error. Taking the larger of the measured noise variance and
//! the residual variance lets model error widen the region, never shrink it.

// Dense 6x6 and 2x2 block algebra reads best with explicit indices.
#![allow(clippy::needless_range_loop)]

use super::super::NUM_GAMMA;
use crate::arm::NUM_COSTS;
use nalgebra::{Matrix6, SymmetricEigen};

const G: usize = NUM_GAMMA;

/// Covariances and the spectrum of the reduced stacked Jacobian.
#[derive(Debug, Clone, PartialEq)]
pub struct PooledUncertainty {
    /// Singular values of the reduced stacked Jacobian, largest first.
    pub singular_values: Vec<f64>,
    /// Largest over smallest singular value (infinite when the smallest is 0).
    pub condition: f64,
    /// Eigen-directions kept in the pseudo-inverse.
    pub rank: usize,
    /// The scale `s^2` used (rad^2).
    pub sigma2: f64,
    pub gamma_covariance: [[f64; G]; G],
    /// 7 x 7, in the order of the cost terms.
    pub weight_covariance: [[f64; NUM_COSTS]; NUM_COSTS],
    pub weight_std: [f64; NUM_COSTS],
}

/// Eigen-decomposition of a symmetric 6x6 matrix: eigenvalues (clamped at 0) and
/// eigenvectors (columns).
pub(crate) fn eigen(m: &[[f64; G]; G]) -> Option<([f64; G], Matrix6<f64>)> {
    if !m.iter().flatten().all(|v| v.is_finite()) {
        return None;
    }
    let a = Matrix6::from_fn(|i, j| m[i][j]);
    let e = SymmetricEigen::new(a);
    let vals = std::array::from_fn(|k| e.eigenvalues[k].max(0.0));
    Some((vals, e.eigenvectors))
}

/// The covariance from the information `info` (6x6), `sigma2` and the number of residual
/// rows (for the rank cut-off). Non-finite input gives NaN results, never a panic.
pub fn pooled_uncertainty(info: &[[f64; G]; G], sigma2: f64, rows: usize) -> PooledUncertainty {
    let Some((vals, vecs)) = eigen(info) else {
        return PooledUncertainty {
            singular_values: vec![f64::NAN; G],
            condition: f64::NAN,
            rank: 0,
            sigma2,
            gamma_covariance: [[f64::NAN; G]; G],
            weight_covariance: [[f64::NAN; NUM_COSTS]; NUM_COSTS],
            weight_std: [f64::NAN; NUM_COSTS],
        };
    };
    let sv: [f64; G] = vals.map(f64::sqrt);
    let smax = sv.iter().copied().fold(0.0f64, f64::max);
    let cutoff = smax * rows.max(G) as f64 * f64::EPSILON;
    let mut cov = [[0.0; G]; G];
    let mut rank = 0;
    for (l, &s) in sv.iter().enumerate() {
        if s <= cutoff {
            continue;
        }
        rank += 1;
        let inv = sigma2 / (s * s);
        for i in 0..G {
            for j in 0..G {
                cov[i][j] += vecs[(i, l)] * inv * vecs[(j, l)];
            }
        }
    }
    // B Cov B^T with B = [I; -1^T].
    let mut wcov = [[0.0; NUM_COSTS]; NUM_COSTS];
    for i in 0..NUM_COSTS {
        for j in 0..NUM_COSTS {
            wcov[i][j] = match (i < G, j < G) {
                (true, true) => cov[i][j],
                (true, false) => -cov[i].iter().sum::<f64>(),
                (false, true) => -(0..G).map(|k| cov[k][j]).sum::<f64>(),
                (false, false) => cov.iter().flatten().sum(),
            };
        }
    }
    let weight_std = std::array::from_fn(|k| wcov[k][k].max(0.0).sqrt());
    let mut singular_values = sv.to_vec();
    singular_values.sort_by(|a, b| b.total_cmp(a));
    let smin = singular_values[G - 1];
    let condition = if smin > 0.0 {
        smax / smin
    } else {
        f64::INFINITY
    };
    PooledUncertainty {
        singular_values,
        condition,
        rank,
        sigma2,
        gamma_covariance: cov,
        weight_covariance: wcov,
        weight_std,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn diagonal_information_gives_hand_computed_covariance() {
        let mut info = [[0.0; G]; G];
        for k in 0..G {
            info[k][k] = ((k + 1) * (k + 1)) as f64;
        }
        let u = pooled_uncertainty(&info, 0.5, 100);
        assert_eq!(u.rank, 6);
        for k in 0..G {
            let var = 0.5 / ((k + 1) * (k + 1)) as f64;
            assert!((u.gamma_covariance[k][k] - var).abs() < 1e-14);
            assert!((u.weight_std[k] - var.sqrt()).abs() < 1e-14);
            assert!((u.weight_covariance[k][6] + var).abs() < 1e-14);
        }
        let var7: f64 = (1..=6).map(|k| 0.5 / (k * k) as f64).sum();
        assert!((u.weight_covariance[6][6] - var7).abs() < 1e-14);
        assert!((u.singular_values[0] - 6.0).abs() < 1e-12);
        assert!((u.condition - 6.0).abs() < 1e-12);
        // Rows of the weight covariance sum to zero: the weights sum to 1.
        for row in &u.weight_covariance {
            assert!(row.iter().sum::<f64>().abs() < 1e-14);
        }
        let nan = pooled_uncertainty(&[[f64::NAN; G]; G], 1.0, 10);
        assert!(nan.weight_std.iter().all(|s| s.is_nan()));
    }
}
