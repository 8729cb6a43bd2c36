//! Boundary refinement: where exactly a movement leaves its first rest and reaches its
//! last one.
//!
//! The detector fires late (once the posture is clearly away from rest); the true onset is
//! found on the progress `d(t)`, the posture projected on the movement direction (0 at the
//! rest before, 1 at the farthest posture). The first half of the rise is fitted by the
//! first half of a minimum-jerk profile, whose duration is tied to the time `d` crosses
//! one half, so only the departure time is searched: a shape fitted to the whole rise is
//! far better determined in noise than a threshold crossing or a local power law. The
//! offset is the same fit on the reversed stream. Clean data (no noise) instead use the
//! last sample still exactly at rest, and when the fit fails the speed falls back to near
//! zero.

/// The fit uses the rise of `d` up to this fraction of the movement.
pub(crate) const FIT_UP_TO: f64 = 0.5;

/// Minimum-jerk progress `10 x^3 - 15 x^4 + 6 x^5` on `[0, 1]`, 0 before and 1 after.
fn min_jerk(x: f64) -> f64 {
    let x = x.clamp(0.0, 1.0);
    x * x * x * (10.0 + x * (6.0 * x - 15.0))
}

/// Sum of squared residuals of `d ~ c + a s((t - t0) / T)` (least squares in `c`, `a`).
fn sse_at(t: &[f64], d: &[f64], t0: f64, duration: f64) -> f64 {
    sse_of_shape(t, d, |ti| min_jerk((ti - t0) / duration))
}

/// Sum of squared residuals of the least-squares fit `d ~ c + a u(t)` for a shape `u`.
fn sse_of_shape(t: &[f64], d: &[f64], u: impl Fn(f64) -> f64) -> f64 {
    let n = t.len() as f64;
    let (mut su, mut suu, mut sd, mut sud, mut sdd) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for (&ti, &di) in t.iter().zip(d) {
        let u = u(ti);
        su += u;
        suu += u * u;
        sd += di;
        sud += u * di;
        sdd += di * di;
    }
    let det = n * suu - su * su;
    if det <= 1e-12 * n * n {
        return f64::INFINITY;
    }
    let a = (n * sud - su * sd) / det;
    let c = (sd - a * su) / n;
    // SSE = d'd - x' Phi'd at the least-squares solution.
    (sdd - c * sd - a * sud).max(0.0)
}

/// Centred moving average of `d` over `2 w + 1` samples (fewer at the ends).
fn smoothed(d: &[f64], w: usize) -> Vec<f64> {
    (0..d.len())
        .map(|i| {
            let (a, b) = (i.saturating_sub(w), (i + w).min(d.len() - 1));
            d[a..=b].iter().sum::<f64>() / (b - a + 1) as f64
        })
        .collect()
}

/// Departure time from rest of the progress `d` (0 at rest, rising towards 1) sampled at
/// increasing times `t`: the first half of a minimum-jerk profile, `c + a s((t - t0) / T)`
/// with `T = 2 (t_50 - t0)` where the smoothed `d` (moving average of half-width `smooth`
/// samples) crosses [`FIT_UP_TO`] at `t_50`, fitted to the samples up to `t_50`, `t0` on
/// the sample grid and then to an eighth of a step. `None` when `d` never gets half way
/// or too few samples precede that.
pub(crate) fn fit_departure(t: &[f64], d: &[f64], smooth: usize) -> Option<f64> {
    if t.len() != d.len() || t.len() < 6 {
        return None;
    }
    let sm = smoothed(d, smooth);
    let k = sm.iter().position(|&x| x >= FIT_UP_TO)?;
    if k < 4 {
        return None;
    }
    let f = (FIT_UP_TO - sm[k - 1]) / (sm[k] - sm[k - 1]);
    let t50 = t[k - 1] + f.clamp(0.0, 1.0) * (t[k] - t[k - 1]);
    let (t, d) = (&t[..=k], &d[..=k]);
    let cost = |t0: f64| sse_at(t, d, t0, 2.0 * (t50 - t0));
    let (best, _) = (0..k - 1)
        .map(|i| (i, cost(t[i])))
        .min_by(|a, b| a.1.total_cmp(&b.1))?;
    let lo = t[best.saturating_sub(1)];
    let hi = t[(best + 1).min(k - 2)];
    let steps = 16;
    let (t0, _) = (0..=steps)
        .map(|s| {
            let x = lo + (hi - lo) * s as f64 / steps as f64;
            (x, cost(x))
        })
        .min_by(|a, b| a.1.total_cmp(&b.1))?;
    // Movements that leave rest with a finite acceleration (DOC optima: the torque jumps
    // at the start) rise like `(t - t0)^2`, not like the minimum-jerk cubic. Both shapes
    // are compared on the early rise (up to [`EARLY`]); the better fit gives the time.
    let Some(e) = sm.iter().position(|&x| x >= EARLY).filter(|&e| e >= 4) else {
        return Some(t0);
    };
    let (te, de) = (&t[..=e], &d[..=e]);
    let sse_mj = sse_at(te, de, t0, 2.0 * (t50 - t0));
    let quad = |x: f64| sse_power(te, de, x, 2.0);
    let (best_q, _) = (0..e - 1)
        .map(|i| (i, quad(te[i])))
        .min_by(|a, b| a.1.total_cmp(&b.1))?;
    let (lo, hi) = (te[best_q.saturating_sub(1)], te[(best_q + 1).min(e - 2)]);
    let (tq, sse_q) = (0..=steps)
        .map(|s| {
            let x = lo + (hi - lo) * s as f64 / steps as f64;
            (x, quad(x))
        })
        .min_by(|a, b| a.1.total_cmp(&b.1))?;
    // The quadratic has to be clearly better: by chance it often is, a little, in noise.
    let n = de.len() as f64;
    let noise = sse_mj / (n - 2.0).max(1.0);
    Some(if sse_q < sse_mj - 3.0 * noise { tq } else { t0 })
}

/// The early rise on which the minimum-jerk and the quadratic departures are compared.
const EARLY: f64 = 0.2;

/// Sum of squared residuals of `d ~ c + a (t - t0)_+^p` (least squares in `c`, `a`).
fn sse_power(t: &[f64], d: &[f64], t0: f64, p: f64) -> f64 {
    let scale = (t[t.len() - 1] - t0).abs().max(1e-9);
    sse_of_shape(t, d, |ti| ((ti - t0) / scale).max(0.0).powf(p))
}

/// Index of the sample nearest to time `x` in increasing `t`.
pub(crate) fn nearest(t: &[f64], x: f64) -> usize {
    let i = t.partition_point(|&ti| ti < x);
    if i == 0 {
        0
    } else if i == t.len() || (x - t[i - 1]) <= (t[i] - x) {
        i - 1
    } else {
        i
    }
}

/// Clean data: the last index before the first deviation above `eps`.
pub(crate) fn last_at_rest(deviation: &[f64], eps: f64) -> Option<usize> {
    let k = deviation.iter().position(|&x| x > eps)?;
    k.checked_sub(1)
}

/// Fallback: the last index up to `from` whose speed and its predecessor's are at most
/// `near` (one slow sample may be noise), else the slowest index.
pub(crate) fn speed_onset(speed: &[f64], from: usize, near: f64) -> usize {
    let mut best = from;
    for g in (0..=from).rev() {
        if speed[g] <= near && (g == 0 || speed[g - 1] <= near) {
            return g;
        }
        if speed[g] < speed[best] {
            best = g;
        }
    }
    best
}

/// Fallback: the first index from `from` whose speed and its successor's are at most
/// `near`, else the slowest index.
pub(crate) fn speed_offset(speed: &[f64], from: usize, near: f64) -> usize {
    let last = speed.len() - 1;
    let mut best = last;
    for g in from.min(last)..=last {
        if speed[g] <= near && (g == last || speed[g + 1] <= near) {
            return g;
        }
        if speed[g] < speed[best] {
            best = g;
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
    fn the_departure_of_a_clean_minimum_jerk_rise_is_exact() {
        let t: Vec<f64> = (0..200).map(|i| i as f64 * 0.01).collect();
        let d: Vec<f64> = t.iter().map(|&x| min_jerk((x - 0.537) / 0.9)).collect();
        let t0 = fit_departure(&t, &d, 2).expect("fit");
        assert!((t0 - 0.537).abs() < 0.0015, "{t0}");
    }

    #[test]
    fn min_jerk_departures_in_noise_are_within_a_few_samples() {
        let normal = Normal::new(0.0, 1.0).expect("valid");
        let mut errors = Vec::new();
        for seed in 0..20u64 {
            let mut rng = StdRng::seed_from_u64(seed);
            let duration = 0.3 + 0.135 * seed as f64;
            let noise = 0.05; // relative to the travel
            let t: Vec<f64> = (0..400).map(|i| i as f64 * 0.01).collect();
            let d: Vec<f64> = t
                .iter()
                .map(|&x| min_jerk((x - 0.5) / duration) + noise * rng.sample(normal))
                .collect();
            let Some(t0) = fit_departure(&t, &d, 3) else {
                panic!("seed {seed}: no fit");
            };
            errors.push((t0 - 0.5).abs());
        }
        errors.sort_by(f64::total_cmp);
        assert!(errors[10] < 0.035, "{errors:?}");
    }

    #[test]
    fn helpers_pick_the_expected_samples() {
        let t = [0.0, 0.1, 0.2, 0.3];
        assert_eq!(nearest(&t, -1.0), 0);
        assert_eq!(nearest(&t, 0.14), 1);
        assert_eq!(nearest(&t, 0.16), 2);
        assert_eq!(nearest(&t, 9.0), 3);
        assert_eq!(last_at_rest(&[0.0, 0.0, 0.5, 0.0], 0.1), Some(1));
        assert_eq!(last_at_rest(&[0.5], 0.1), None);
        let speed = [0.0, 0.0, 0.1, 0.5, 0.9, 0.4, 0.05, 0.0];
        assert_eq!(speed_onset(&speed, 4, 0.06), 1);
        assert_eq!(speed_offset(&speed, 5, 0.06), 6);
    }
}
