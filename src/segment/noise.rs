//! Measurement noise of each joint, estimated from samples at rest.
//!
//! Each sample's residual against the straight line through its two neighbours (a local
//! first-order polynomial, valid for irregular sampling) is divided by its standard
//! deviation under white noise, `sigma sqrt(1 + wa^2 + wb^2)`, so every residual has the
//! noise's standard deviation. The estimate is the MAD of these residuals times 1.4826:
//! robust to a few outliers, and blind to a slow drift (a line has no residual).

use std::collections::VecDeque;

/// Consistency factor of the MAD for Gaussian noise.
const MAD_TO_SIGMA: f64 = 1.482_602_218_505_602;

/// Residuals kept per joint by [`NoiseEstimator`].
const CAPACITY: usize = 1024;

/// The estimator needs at least this many residuals.
pub const MIN_RESIDUALS: usize = 20;

/// A rest slice that cannot give a noise estimate.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RestSliceError {
    #[error("{t} times for {q} postures in the rest slice")]
    LengthMismatch { t: usize, q: usize },
    #[error("rest slice has {n} samples; the noise estimate needs at least {min}")]
    TooFew { n: usize, min: usize },
    #[error("rest slice sample {index}: time or angle is not finite")]
    NonFinite { index: usize },
    #[error("rest slice sample {index}: time does not increase")]
    TimeNotIncreasing { index: usize },
}

/// Normalized residual of the middle of three samples, per joint (rad).
pub(crate) fn residual(t: [f64; 3], q: [[f64; 2]; 3]) -> [f64; 2] {
    let span = t[2] - t[0];
    let wa = (t[2] - t[1]) / span;
    let wb = 1.0 - wa;
    let scale = (1.0 + wa * wa + wb * wb).sqrt();
    let r = |j: usize| (q[1][j] - wa * q[0][j] - wb * q[2][j]) / scale;
    [r(0), r(1)]
}

/// `1.4826 * median(|r|)` of `values` (reordered in place); 0 when empty.
fn mad(values: &mut [f64]) -> f64 {
    if values.is_empty() {
        return 0.0;
    }
    for v in values.iter_mut() {
        *v = v.abs();
    }
    let mid = values.len() / 2;
    MAD_TO_SIGMA * *values.select_nth_unstable_by(mid, f64::total_cmp).1
}

/// Noise standard deviation (deg) of each joint from a slice of samples at rest (`t`
/// increasing, s; `q` in rad). Needs [`MIN_RESIDUALS`] + 2 samples. For `rioc identify` on
/// the rests a CSV holds before and after a movement.
pub fn rest_noise_deg(t: &[f64], q: &[[f64; 2]]) -> Result<[f64; 2], RestSliceError> {
    if t.len() != q.len() {
        return Err(RestSliceError::LengthMismatch {
            t: t.len(),
            q: q.len(),
        });
    }
    let min = MIN_RESIDUALS + 2;
    if t.len() < min {
        return Err(RestSliceError::TooFew { n: t.len(), min });
    }
    for (index, (ti, qi)) in t.iter().zip(q).enumerate() {
        if !(ti.is_finite() && qi[0].is_finite() && qi[1].is_finite()) {
            return Err(RestSliceError::NonFinite { index });
        }
        if index > 0 && *ti <= t[index - 1] {
            return Err(RestSliceError::TimeNotIncreasing { index });
        }
    }
    let mut r = [Vec::new(), Vec::new()];
    for i in 1..t.len() - 1 {
        let x = residual([t[i - 1], t[i], t[i + 1]], [q[i - 1], q[i], q[i + 1]]);
        r[0].push(x[0]);
        r[1].push(x[1]);
    }
    Ok([mad(&mut r[0]).to_degrees(), mad(&mut r[1]).to_degrees()])
}

/// Online estimate over the latest [`CAPACITY`] residuals fed to it (the segmenter feeds
/// the residuals of samples at rest).
#[derive(Debug, Clone, Default)]
pub(crate) struct NoiseEstimator {
    residuals: [VecDeque<f64>; 2],
    since_update: usize,
    /// Current estimate (rad), once there are enough residuals.
    sigma: Option<[f64; 2]>,
}

impl NoiseEstimator {
    pub fn push(&mut self, r: [f64; 2]) {
        for (buf, x) in self.residuals.iter_mut().zip(r) {
            if buf.len() == CAPACITY {
                buf.pop_front();
            }
            buf.push_back(x);
        }
        self.since_update += 1;
        let n = self.residuals[0].len();
        // Recomputed often while few residuals exist, then every 32.
        if n >= MIN_RESIDUALS && (self.sigma.is_none() || self.since_update >= 32 || n < 128) {
            self.update();
        }
    }

    fn update(&mut self) {
        let est = |buf: &VecDeque<f64>| {
            let mut v: Vec<f64> = buf.iter().copied().collect();
            mad(&mut v)
        };
        self.sigma = Some([est(&self.residuals[0]), est(&self.residuals[1])]);
        self.since_update = 0;
    }

    /// Starts from `sigma` (rad) until [`MIN_RESIDUALS`] residuals give a measurement.
    pub fn set_prior(&mut self, sigma: [f64; 2]) {
        if self.residuals[0].len() < MIN_RESIDUALS {
            self.sigma = Some(sigma);
        }
    }

    /// Current estimate (rad), `None` before [`MIN_RESIDUALS`] residuals (unless a prior
    /// was set).
    pub fn sigma(&self) -> Option<[f64; 2]> {
        self.sigma
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::rngs::StdRng;
    use rand::{RngExt, SeedableRng};
    use rand_distr::Normal;

    fn noisy_rest(n: usize, sigma: [f64; 2], drift: f64, seed: u64) -> (Vec<f64>, Vec<[f64; 2]>) {
        let mut rng = StdRng::seed_from_u64(seed);
        let unit = Normal::new(0.0, 1.0).expect("valid");
        let mut t = Vec::new();
        let mut q = Vec::new();
        let mut ti = 3.0;
        for _ in 0..n {
            // Irregular sampling around 100 Hz.
            ti += 0.01 * (1.0 + 0.3 * rng.sample::<f64, _>(unit).clamp(-2.0, 2.0));
            t.push(ti);
            q.push([
                -1.0 + drift * ti + sigma[0] * rng.sample(unit),
                0.5 - drift * ti + sigma[1] * rng.sample(unit),
            ]);
        }
        (t, q)
    }

    #[test]
    fn rest_noise_matches_the_true_sigma_despite_drift_and_jitter() {
        let sigma = [0.3f64.to_radians(), 1.0f64.to_radians()];
        // 2 deg/min drift.
        let drift = (2.0f64 / 60.0).to_radians();
        let mut sum = [0.0; 2];
        for seed in 0..8 {
            let (t, q) = noisy_rest(3000, sigma, drift, seed);
            let est = rest_noise_deg(&t, &q).expect("valid slice");
            // One estimate from 3000 correlated residuals: a few percent of spread.
            assert!((est[0] / 0.3 - 1.0).abs() < 0.08, "{est:?}");
            assert!((est[1] / 1.0 - 1.0).abs() < 0.08, "{est:?}");
            sum[0] += est[0] / 0.3 / 8.0;
            sum[1] += est[1] / 8.0;
        }
        assert!(
            (sum[0] - 1.0).abs() < 0.03 && (sum[1] - 1.0).abs() < 0.03,
            "{sum:?}"
        );
    }

    #[test]
    fn an_outlier_does_not_move_the_estimate() {
        let (t, mut q) = noisy_rest(500, [1e-3, 1e-3], 0.0, 9);
        let clean = rest_noise_deg(&t, &q).expect("valid");
        q[250][0] += 0.5;
        let spiked = rest_noise_deg(&t, &q).expect("valid");
        assert!(
            (spiked[0] / clean[0] - 1.0).abs() < 0.02,
            "{clean:?} {spiked:?}"
        );
    }

    #[test]
    fn bad_slices_are_named() {
        let (t, q) = noisy_rest(30, [1e-3, 1e-3], 0.0, 1);
        assert_eq!(
            rest_noise_deg(&t[..5], &q[..5]),
            Err(RestSliceError::TooFew { n: 5, min: 22 })
        );
        assert!(matches!(
            rest_noise_deg(&t, &q[..10]),
            Err(RestSliceError::LengthMismatch { .. })
        ));
        let mut bad = q.clone();
        bad[3][1] = f64::NAN;
        assert_eq!(
            rest_noise_deg(&t, &bad),
            Err(RestSliceError::NonFinite { index: 3 })
        );
        let mut back = t.clone();
        back[7] = back[6];
        assert_eq!(
            rest_noise_deg(&back, &q),
            Err(RestSliceError::TimeNotIncreasing { index: 7 })
        );
    }

    #[test]
    fn online_estimate_follows_the_latest_residuals() {
        let mut e = NoiseEstimator::default();
        let (t, q) = noisy_rest(2 * CAPACITY, [2e-3, 5e-3], 0.0, 4);
        for i in 1..t.len() - 1 {
            e.push(residual(
                [t[i - 1], t[i], t[i + 1]],
                [q[i - 1], q[i], q[i + 1]],
            ));
            if i == MIN_RESIDUALS - 1 {
                assert!(e.sigma().is_none());
            }
        }
        let s = e.sigma().expect("estimate");
        assert!((s[0] / 2e-3 - 1.0).abs() < 0.1, "{s:?}");
        assert!((s[1] / 5e-3 - 1.0).abs() < 0.1, "{s:?}");
    }
}
