//! The pointing test: does a movement end at rest with the fingertip on the bar, within
//! what the measured noise allows?

use crate::arm::{fingertip_x, fingertip_x_gradient};

/// Where a pointing movement must end: the vertical bar at `bar_x`, reached by a fingertip
/// on links of lengths `l1`, `l2` (m).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PointingTarget {
    pub l1: f64,
    pub l2: f64,
    pub bar_x: f64,
}

impl PointingTarget {
    /// Fingertip x (m) at joint angles `q` (rad), from [`crate::arm::fingertip_x`].
    pub fn fingertip_x(&self, q: [f64; 2]) -> f64 {
        fingertip_x(self.l1, self.l2, q)
    }
}

/// Whether a segment is to be identified.
#[derive(Debug, Clone, PartialEq)]
pub enum Verdict {
    /// Ends on the bar: identify it.
    Pointing,
    /// Not a pointing movement, or unusable; the reason says which test failed and why.
    Rejected(String),
}

/// A pointing test passes only with the fingertip at least this many `sigma_x` inside the
/// cap: a rest too short or too noisy to tell the bar from `cap` away (a return ending just
/// beyond the cap, measured over a few samples) must not pass by chance; one ending at the
/// cap passes with at most 2.3 % probability.
pub const CAP_MARGIN_SIGMAS: f64 = 2.0;

/// Tolerances of the pointing test (m): `factor * sigma_x`, clamped to `[floor, cap]`, and
/// never more than `cap - CAP_MARGIN_SIGMAS * sigma_x` (nor below 0).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PointingTolerance {
    pub factor: f64,
    pub floor: f64,
    pub cap: f64,
}

/// The numbers of one pointing test.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PointingCheck {
    /// Mean fingertip x over the final rest (m).
    pub x_end: f64,
    /// Standard deviation of `x_end` from the joint noise through the Jacobian (m).
    pub sigma_x: f64,
    /// Tolerance used (m).
    pub tolerance: f64,
    /// `|x_end - bar_x|` (m).
    pub miss: f64,
    /// Number of final-rest samples.
    pub samples: usize,
    /// Factor, floor and cap the tolerance came from.
    pub limits: PointingTolerance,
}

impl PointingCheck {
    pub fn passed(&self) -> bool {
        self.miss <= self.tolerance
    }

    /// Why the test failed, with the numbers, or `None` when it passed.
    pub fn failure(&self, bar_x: f64) -> Option<String> {
        (!self.passed()).then(|| {
            format!(
                "pointing test: ends with the fingertip at x = {:.4} m, {:.4} m from the bar at \
                 {:.4} m; tolerance {:.4} m ({:.1} x sigma_x {:.5} m over {} rest samples, \
                 floor {:.4} m, cap {:.4} m less {CAP_MARGIN_SIGMAS} sigma_x): not a pointing \
                 movement",
                self.x_end,
                self.miss,
                bar_x,
                self.tolerance,
                self.limits.factor,
                self.sigma_x,
                self.samples,
                self.limits.floor,
                self.limits.cap
            )
        })
    }

    /// For the check of a movement's rest before: why a movement that starts with the
    /// fingertip already on the bar (this check passed) is no pointing movement, or `None`.
    pub fn start_failure(&self, bar_x: f64) -> Option<String> {
        self.passed().then(|| {
            format!(
                "start test: starts with the fingertip already on the bar, at x = {:.4} m, \
                 {:.4} m from the bar at {:.4} m (tolerance {:.4} m): an adjustment on the \
                 bar, not a pointing movement",
                self.x_end, self.miss, bar_x, self.tolerance
            )
        })
    }
}

/// Pointing test on the final rest `q_rest` (rad, at least one sample) with per-joint noise
/// `noise` (rad): the mean posture's fingertip x against `target.bar_x`; `sigma_x` is
/// `sqrt(sum_j (dx/dq_j sigma_j)^2 / n)`. `None` when `q_rest` is empty.
pub fn pointing_test(
    target: &PointingTarget,
    q_rest: &[[f64; 2]],
    noise: [f64; 2],
    tol: &PointingTolerance,
) -> Option<PointingCheck> {
    if q_rest.is_empty() {
        return None;
    }
    let n = q_rest.len() as f64;
    let mean = [
        q_rest.iter().map(|q| q[0]).sum::<f64>() / n,
        q_rest.iter().map(|q| q[1]).sum::<f64>() / n,
    ];
    Some(posture_test(target, mean, q_rest.len(), noise, tol))
}

/// The pointing test on a rest posture given by its mean `mean` (rad) over `samples`
/// samples (at least 1) with per-joint noise `noise` (rad): also the test of whether a
/// movement started on the bar.
pub fn posture_test(
    target: &PointingTarget,
    mean: [f64; 2],
    samples: usize,
    noise: [f64; 2],
    tol: &PointingTolerance,
) -> PointingCheck {
    let n = samples.max(1) as f64;
    let x_end = target.fingertip_x(mean);
    let g = fingertip_x_gradient(target.l1, target.l2, mean);
    let sigma_x = ((g[0] * noise[0]).powi(2) + (g[1] * noise[1]).powi(2)).sqrt() / n.sqrt();
    // `cap - margin` is the cap itself for a noise-free rest.
    let tolerance = (tol.factor * sigma_x)
        .max(tol.floor)
        .min((tol.cap - CAP_MARGIN_SIGMAS * sigma_x).max(0.0));
    PointingCheck {
        x_end,
        sigma_x,
        tolerance,
        miss: (x_end - target.bar_x).abs(),
        samples: samples.max(1),
        limits: *tol,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const TARGET: PointingTarget = PointingTarget {
        l1: 0.3,
        l2: 0.4,
        bar_x: 0.55,
    };
    const TOL: PointingTolerance = PointingTolerance {
        factor: 4.0,
        floor: 0.003,
        cap: 0.015,
    };

    #[test]
    fn sigma_x_is_the_jacobian_times_the_noise_over_root_n() {
        let q = [-0.3, 1.2];
        // Finite-difference gradient of the fingertip x.
        let h = 1e-6;
        let fd = |j: usize| {
            let (mut a, mut b) = (q, q);
            a[j] += h;
            b[j] -= h;
            (TARGET.fingertip_x(a) - TARGET.fingertip_x(b)) / (2.0 * h)
        };
        let noise = [0.01, 0.02];
        let rest = vec![q; 16];
        let c = pointing_test(&TARGET, &rest, noise, &TOL).expect("samples");
        let want = ((fd(0) * noise[0]).powi(2) + (fd(1) * noise[1]).powi(2)).sqrt() / 4.0;
        assert!(
            (c.sigma_x - want).abs() < 1e-9 * want,
            "{} {want}",
            c.sigma_x
        );
        assert!((c.tolerance - (4.0 * c.sigma_x).clamp(0.003, 0.015)).abs() < 1e-15);
        assert_eq!(c.samples, 16);
    }

    #[test]
    fn tolerance_is_floored_and_capped() {
        let q = [[-0.3, 1.2]];
        let quiet = pointing_test(&TARGET, &q, [0.0, 0.0], &TOL).expect("sample");
        assert_eq!(quiet.tolerance, 0.003);
        // Noisy enough for 4 sigma_x to pass the cap, but 2 sigma_x inside it.
        let s = 0.015 / 5.0 / grad_norm(q[0]);
        let loud = pointing_test(&TARGET, &q, [s, s], &TOL).expect("sample");
        assert!((loud.sigma_x - 0.003).abs() < 1e-12, "{}", loud.sigma_x);
        assert_eq!(loud.tolerance, 0.015 - 2.0 * loud.sigma_x);
        let louder = pointing_test(&TARGET, &q, [0.5, 0.5], &TOL).expect("sample");
        assert_eq!(louder.tolerance, 0.0);
        assert!(pointing_test(&TARGET, &[], [0.0, 0.0], &TOL).is_none());
    }

    /// |d x / d q| at `q` (the fingertip's sensitivity to equal noise on both joints).
    fn grad_norm(q: [f64; 2]) -> f64 {
        let g = fingertip_x_gradient(TARGET.l1, TARGET.l2, q);
        g[0].hypot(g[1])
    }

    /// Shoulder angle `q1` with the elbow putting the fingertip at `x`.
    fn at_x(q1: f64, x: f64) -> [f64; 2] {
        let c = (x - TARGET.l1 * q1.cos()) / TARGET.l2;
        [q1, c.acos() - q1]
    }

    #[test]
    fn a_short_noisy_rest_beyond_the_cap_does_not_pass_by_chance() {
        // A return ending 1.6 cm from the bar, measured over 3 samples whose mean landed
        // 1.1 cm from it: sigma_x 4.5 mm, so 4 sigma_x is beyond the cap and the cap alone
        // would pass it; 2 sigma_x inside the cap leaves 6 mm.
        let q = at_x(-0.3, 0.539);
        let s = 0.0045 * 3f64.sqrt() / grad_norm(q);
        let check = pointing_test(&TARGET, &[q; 3], [s, s], &TOL).expect("samples");
        assert!((check.miss - 0.011).abs() < 1e-12);
        assert!(
            (check.tolerance - 0.006).abs() < 1e-9,
            "{}",
            check.tolerance
        );
        assert!(!check.passed());
        // The same miss measured over a long quiet rest: far beyond 4 sigma_x.
        let quiet = pointing_test(&TARGET, &vec![q; 100], [1e-4, 1e-4], &TOL).expect("samples");
        assert!(!quiet.passed() && quiet.tolerance == 0.003);
        // On the bar, the short noisy rest passes.
        let on = pointing_test(&TARGET, &[at_x(-0.3, 0.553); 3], [s, s], &TOL).expect("samples");
        assert!(on.passed(), "{on:?}");
    }

    #[test]
    fn a_miss_beyond_the_tolerance_fails_with_the_numbers() {
        // Elbow angle putting the fingertip 2 cm short of the bar.
        let q = at_x(-0.3, 0.53);
        let check = pointing_test(&TARGET, &[q; 10], [1e-3, 1e-3], &TOL).expect("samples");
        assert!((check.x_end - 0.53).abs() < 1e-12);
        assert!(!check.passed());
        let why = check.failure(TARGET.bar_x).expect("fails");
        assert!(
            why.contains("pointing test") && why.contains("0.0200 m from the bar"),
            "{why}"
        );
        let on = at_x(-0.3, 0.55);
        let ok = pointing_test(&TARGET, &[on; 10], [1e-3, 1e-3], &TOL).expect("samples");
        assert!(ok.passed() && ok.failure(0.55).is_none());
    }
}
