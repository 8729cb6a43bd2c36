//! The whole movement's profile: does a symmetric minimum-jerk movement explain it?
//!
//! The first half of a rise cannot tell the point-to-point shapes apart, so the departure
//! fit ([`super::boundary`]) keeps minimum jerk unless another shape fits better by a
//! margin. The whole movement can tell them apart when it is large for the noise: a DOC
//! optimum is skewed and leaves rest with a finite acceleration, and its nearest
//! minimum-jerk profile misses it by tens of noise variances at 10-40 deg and 0.3 deg (and
//! by about one at 2-5 deg, where no fit can tell). [`min_jerk_explains`] compares the
//! nearest minimum-jerk profile with the nearest of a family of skewed ones
//! ([`SPEED_POWERS`]), whose speed rises like `x^a` and falls like `(1 - x)^b`; minimum
//! jerk is `a = b = 2`.

use std::sync::OnceLock;

/// Powers `a` and `b` of the speed profiles `x^a (1 - x)^b` of the family: starts from
/// a jump in acceleration (`a` < 1: torque jumps and more) to smoother than minimum jerk.
const SPEED_POWERS: [f64; 6] = [0.5, 0.75, 1.0, 1.5, 2.0, 3.0];

/// Minimum jerk is taken to explain the movement unless the best profile of the family
/// lowers the squared residuals by more than this many noise variances of one sample:
/// the 0.99 quantile of chi-square with 2 degrees of freedom (the two powers), so a
/// minimum-jerk movement in noise keeps its prior 99 times in 100.
const EXPLAINED_MARGIN: f64 = 9.21;

/// At most this many points are fitted: longer movements are averaged in bins of
/// consecutive samples (500 Hz over 3 s would be 1500).
const MAX_POINTS: usize = 150;

/// The fit spans the middle half of the rise (the quarter to the three-quarter crossing)
/// and this many times its span on either side.
const WINDOW: f64 = 4.0;

/// Points of each tabulated progress profile on `[0, 1]`.
const TABLE: usize = 1000;

/// Progress `P(x)` of the speed profile `x^a (1 - x)^b`, normalised to 1, tabulated.
struct Shape {
    p: Vec<f64>,
}

impl Shape {
    fn new(a: f64, b: f64) -> Self {
        let speed = |x: f64| x.powf(a) * (1.0 - x).powf(b);
        let mut p = vec![0.0; TABLE + 1];
        // Trapezoid rule on 8 sub-steps per table step (the powers below 1 are steep at
        // the ends).
        let sub = 8;
        let h = 1.0 / (TABLE * sub) as f64;
        let mut acc = 0.0;
        let mut prev = speed(0.0);
        for (i, slot) in p.iter_mut().enumerate().skip(1) {
            for s in 1..=sub {
                let x = ((i - 1) * sub + s) as f64 * h;
                let v = speed(x);
                acc += 0.5 * (prev + v) * h;
                prev = v;
            }
            *slot = acc;
        }
        let total = p[TABLE];
        p.iter_mut().for_each(|v| *v /= total);
        Self { p }
    }

    /// `P(x)`, 0 before 0 and 1 after 1, linear between table points.
    fn at(&self, x: f64) -> f64 {
        if x <= 0.0 {
            return 0.0;
        }
        if x >= 1.0 {
            return 1.0;
        }
        let f = x * TABLE as f64;
        let i = (f as usize).min(TABLE - 1);
        let w = f - i as f64;
        self.p[i] + w * (self.p[i + 1] - self.p[i])
    }

    /// The `x` where `P` first reaches `v` (`0 < v < 1`).
    fn quantile(&self, v: f64) -> f64 {
        let i = self.p.partition_point(|&p| p < v).clamp(1, TABLE);
        let (a, b) = (self.p[i - 1], self.p[i]);
        let w = if b > a { (v - a) / (b - a) } else { 0.0 };
        (i as f64 - 1.0 + w) / TABLE as f64
    }
}

/// The family's shapes, minimum jerk (`a = b = 2`) first.
fn shapes() -> &'static [Shape] {
    static SHAPES: OnceLock<Vec<Shape>> = OnceLock::new();
    SHAPES.get_or_init(|| {
        let mut v = vec![Shape::new(2.0, 2.0)];
        for a in SPEED_POWERS {
            for b in SPEED_POWERS {
                if (a, b) != (2.0, 2.0) {
                    v.push(Shape::new(a, b));
                }
            }
        }
        v
    })
}

/// Whether a symmetric minimum-jerk profile explains the progress `d` (0 at the rest
/// before, 1 at the rest after) of a whole movement sampled at increasing times `t`, rests
/// included, with `noise_var` the variance of one sample's progress: its least-squares fit
/// `c + k P((t - t0) / T)` is within [`EXPLAINED_MARGIN`] noise variances of the best
/// profile of the family. `true` (the prior stands) when the progress does not cross a
/// quarter and three quarters, or too few samples lie between.
pub(crate) fn min_jerk_explains(t: &[f64], d: &[f64], noise_var: f64) -> bool {
    let (Some(t25), Some(t75)) = (crossing(t, d, 0.25), crossing(t, d, 0.75)) else {
        return true;
    };
    if t75 <= t25 || t.iter().filter(|&&x| x > t25 && x < t75).count() < 3 {
        return true;
    }
    // The movement and some rest on either side: WINDOW times its middle half's span
    // (a minimum-jerk movement of duration T spans 0.28 T there).
    let span = WINDOW * (t75 - t25);
    let (a, b) = (
        t.partition_point(|&x| x < t25 - span),
        t.partition_point(|&x| x <= t75 + span),
    );
    let (t, d, var) = binned(&t[a..b], &d[a..b], noise_var);
    let fits: Vec<f64> = shapes()
        .iter()
        .map(|s| best_sse(&t, &d, s, t25, t75))
        .collect();
    let best = fits.iter().copied().fold(f64::INFINITY, f64::min);
    // Minimum jerk gives way only to a profile that explains the movement within the noise
    // (chi-square of n - 4 degrees of freedom, 3 standard deviations up): a window that holds
    // more than one movement is explained by none.
    let dof = (t.len() as f64 - 4.0).max(1.0);
    fits[0] - best <= EXPLAINED_MARGIN * var || best > (dof + 3.0 * (2.0 * dof).sqrt()) * var
}

/// The samples averaged in bins of consecutive ones, at most [`MAX_POINTS`], with the
/// variance of the mean of a full bin.
fn binned(t: &[f64], d: &[f64], var: f64) -> (Vec<f64>, Vec<f64>, f64) {
    let size = t.len().div_ceil(MAX_POINTS).max(1);
    if size == 1 {
        return (t.to_vec(), d.to_vec(), var);
    }
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    let tb = t.chunks(size).map(mean).collect();
    let db = d.chunks(size).map(mean).collect();
    (tb, db, var / size as f64)
}

/// First time the moving average of 5 samples of `d` reaches `v`, between samples.
fn crossing(t: &[f64], d: &[f64], v: f64) -> Option<f64> {
    let sm = super::boundary::smoothed(d, 2);
    let k = sm.iter().position(|&x| x >= v)?;
    if k == 0 {
        return None;
    }
    let w = (v - sm[k - 1]) / (sm[k] - sm[k - 1]);
    Some(t[k - 1] + w.clamp(0.0, 1.0) * (t[k] - t[k - 1]))
}

/// Smallest squared residual of `c + k s((t - t0) / T)` over `t0` and `T`: started where
/// the shape's quartiles fall on the crossings `t25` and `t75`, then a grid around the
/// best point, refined four times (to 0.1 % of the duration).
fn best_sse(t: &[f64], d: &[f64], s: &Shape, t25: f64, t75: f64) -> f64 {
    let (x25, x75) = (s.quantile(0.25), s.quantile(0.75));
    let mut len = (t75 - t25) / (x75 - x25);
    let mut t0 = t25 - len * x25;
    let mut best = super::boundary::sse_of_shape(t, d, |ti| s.at((ti - t0) / len));
    for step in [0.1, 0.03, 0.01, 0.003, 0.001] {
        let (c0, cl) = (t0, len);
        for i in -2..=2 {
            for j in -2..=2 {
                let l = cl * (1.0 + step * j as f64);
                let o = c0 + step * cl * i as f64;
                let sse = super::boundary::sse_of_shape(t, d, |ti| s.at((ti - o) / l));
                if sse < best {
                    (best, t0, len) = (sse, o, l);
                }
            }
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::rngs::StdRng;
    use rand::{RngExt, SeedableRng};
    use rand_distr::Normal;

    #[test]
    fn the_tabulated_minimum_jerk_is_minimum_jerk() {
        let s = &shapes()[0];
        for i in 0..=20 {
            let x = i as f64 / 20.0;
            let mj = super::super::boundary::min_jerk(x);
            assert!((s.at(x) - mj).abs() < 1e-5, "{x}: {} vs {mj}", s.at(x));
        }
        assert!((s.quantile(0.5) - 0.5).abs() < 1e-6);
    }

    /// Progress of the shape `(a, b)` from 0.5 s for `len` s, at 100 Hz over 3 s, with
    /// Gaussian noise of standard deviation `sd`.
    fn stream(a: f64, b: f64, len: f64, sd: f64, seed: u64) -> (Vec<f64>, Vec<f64>) {
        let s = Shape::new(a, b);
        let mut rng = StdRng::seed_from_u64(seed);
        let normal = Normal::new(0.0, sd).expect("valid");
        let t: Vec<f64> = (0..300).map(|i| i as f64 * 0.01).collect();
        let d = t
            .iter()
            .map(|&x| s.at((x - 0.5) / len) + rng.sample(normal))
            .collect();
        (t, d)
    }

    #[test]
    fn minimum_jerk_in_noise_keeps_its_prior_and_a_skewed_profile_does_not() {
        // 3 % of the travel (10 deg at 0.3 deg): minimum jerk explains itself in all but
        // a few of 40 noisy streams; a profile that leaves rest with a jump in
        // acceleration and ends slowly (a = 1, b = 2.5) is told apart in nearly all.
        let sd = 0.03;
        let kept = (0..40)
            .filter(|&seed| {
                let (t, d) = stream(2.0, 2.0, 1.0, sd, seed);
                min_jerk_explains(&t, &d, sd * sd)
            })
            .count();
        assert!(kept >= 37, "minimum jerk kept {kept} of 40");
        let told = (0..40)
            .filter(|&seed| {
                let (t, d) = stream(1.0, 2.5, 1.0, sd, 100 + seed);
                !min_jerk_explains(&t, &d, sd * sd)
            })
            .count();
        assert!(told >= 36, "skewed told apart {told} of 40");
    }

    #[test]
    fn a_stream_without_its_second_half_keeps_the_prior() {
        let (t, d) = stream(1.0, 2.5, 1.0, 0.0, 0);
        assert!(min_jerk_explains(&t[..80], &d[..80], 1e-4));
    }
}
