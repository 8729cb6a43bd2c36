//! Boundary refinement: where exactly a movement leaves its first rest and reaches its
//! last one.
//!
//! The detector fires late (once the posture is clearly away from rest); the true onset is
//! found on the progress `d(t)`, the posture projected on the direction of the departure
//! (0 at the rest before, 1/2 at the first posture half as far as the farthest one). The first half of the rise is fitted by the
//! first half of a point-to-point profile (minimum jerk, minimum acceleration or their
//! blend), whose duration is tied to the time `d` crosses one half, so only the departure
//! time and the shape are searched: a shape fitted to the whole rise is far better
//! determined in noise than a threshold crossing or a local power law. The
//! offset is the same fit on the reversed stream. Clean data (no noise) instead use the
//! last sample still exactly at rest, and when the fit fails the speed falls back to near
//! zero.

use super::BoundaryShape;

/// The fit uses the rise of `d` up to this fraction of the movement.
pub(crate) const FIT_UP_TO: f64 = 0.5;

/// Minimum-jerk progress `10 x^3 - 15 x^4 + 6 x^5` on `[0, 1]`, 0 before and 1 after.
pub(crate) fn min_jerk(x: f64) -> f64 {
    let x = x.clamp(0.0, 1.0);
    x * x * x * (10.0 + x * (6.0 * x - 15.0))
}

/// Sum of squared residuals of the least-squares fit `d ~ c + a u(t)` for a shape `u`.
pub(crate) fn sse_of_shape(t: &[f64], d: &[f64], u: impl Fn(f64) -> f64) -> f64 {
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
pub(crate) fn smoothed(d: &[f64], w: usize) -> Vec<f64> {
    (0..d.len())
        .map(|i| {
            let (a, b) = (i.saturating_sub(w), (i + w).min(d.len() - 1));
            d[a..=b].iter().sum::<f64>() / (b - a + 1) as f64
        })
        .collect()
}

/// Departure time from rest of the progress `d` (0 at rest, rising towards 1) sampled at
/// increasing times `t`: the first half of a point-to-point profile, `c + a s((t - t0) / T)`
/// with `T = 2 r (t_50 - t0)` where the smoothed `d` (moving average of half-width `smooth`
/// samples) crosses [`FIT_UP_TO`] at `t_50` and `r` one of [`DURATION_RATIOS`], fitted to
/// the samples up to `t_50`, `t0` on the sample grid and then to a sixteenth of a step.
/// The shape `s` is a blend ([`blend`]) of minimum jerk (leaves rest with zero
/// acceleration, like a minimum-jerk hand path) and minimum acceleration (leaves rest with
/// a finite acceleration): fitting one shape to a movement of another biases its onset by
/// tens of ms. The symmetric minimum jerk is kept unless another of [`SHAPES`] fits better
/// by [`SHAPE_MARGIN`] residual variances ([`Departure::kept`]); a [`FRONT_LOADED`] shape
/// (a DOC optimum: its torque jumps at the start and its speed peaks early) is taken over
/// that one when its squared residuals are smaller by more than [`FRONT_LOADED_MARGIN`]
/// times `noise_var`, the variance of one sample of `d` from the sensor noise, or, with
/// `prefer` [`BoundaryShape::Doc`], unless they are larger by more than that
/// ([`Departure::best`]). When minimum jerk does not explain the whole movement
/// (`min_jerk_explains` false, [`super::profile`]), the published time is that of the best
/// fit of all, with no margin. `None` when `d` never gets half way or too few samples
/// precede that.
pub(crate) fn fit_departure(
    t: &[f64],
    d: &[f64],
    smooth: usize,
    noise_var: f64,
    min_jerk_explains: bool,
    prefer: BoundaryShape,
) -> Option<Departure> {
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
    let best_of = |shapes: &[f64]| {
        shapes
            .iter()
            .flat_map(|&b| DURATION_RATIOS.iter().map(move |&r| (b, r)))
            .filter(|&candidate| candidate != (0.0, 1.0))
            .filter_map(|(beta, r)| fit_shape(t, d, t50, beta, r))
            .min_by(|a, b| a.1.total_cmp(&b.1))
    };
    let front = best_of(&FRONT_LOADED);
    // Another of SHAPES must fit better than the symmetric minimum jerk by SHAPE_MARGIN
    // residual variances: in noise one of the many candidates always fits a little better
    // by chance, and the freer choice makes the time less certain.
    let base = match (fit_shape(t, d, t50, 0.0, 1.0), best_of(&SHAPES)) {
        (Some(plain), Some(other)) => {
            let variance = plain.1 / (d.len() as f64 - 3.0).max(1.0);
            Some(if other.1 < plain.1 - SHAPE_MARGIN * variance {
                other
            } else {
                plain
            })
        }
        (plain, other) => plain.or(other),
    };
    let kept = base.or(front)?.0;
    let best = match (base, front) {
        _ if !min_jerk_explains => [fit_shape(t, d, t50, 0.0, 1.0), best_of(&SHAPES), front]
            .into_iter()
            .flatten()
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .map_or(kept, |f| f.0),
        (Some(b), Some(f)) => {
            let margin = FRONT_LOADED_MARGIN * noise_var;
            let front_wins = match prefer {
                BoundaryShape::MinimumJerk => f.1 < b.1 - margin,
                BoundaryShape::Doc => f.1 <= b.1 + margin,
            };
            if front_wins {
                f.0
            } else {
                b.0
            }
        }
        _ => kept,
    };
    Some(Departure { kept, best })
}

/// The departure time of [`fit_departure`] by two choices of shape.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Departure {
    /// Of [`SHAPES`] only, the symmetric minimum jerk kept unless another fits better by
    /// [`SHAPE_MARGIN`]: the time the segmenter's tests were measured on (rest before,
    /// continuation, duration).
    pub kept: f64,
    /// The best fit, [`FRONT_LOADED`] shapes included: the published boundary.
    pub best: f64,
}

/// The departure `(t0, sse)` of the blend `beta` with duration `2 r (t50 - t0)` fitted to
/// the rise `d(t)`: `t0` on the sample grid, then to a sixteenth of a step.
fn fit_shape(t: &[f64], d: &[f64], t50: f64, beta: f64, r: f64) -> Option<(f64, f64)> {
    let k = t.len() - 1;
    let cost = |t0: f64| {
        let duration = 2.0 * r * (t50 - t0);
        sse_of_shape(t, d, |ti| blend((ti - t0) / duration, beta))
    };
    let (i, _) = (0..k - 1)
        .map(|i| (i, cost(t[i])))
        .min_by(|a, b| a.1.total_cmp(&b.1))?;
    let (lo, hi) = (t[i.saturating_sub(1)], t[(i + 1).min(k - 2)]);
    let steps = 16;
    (0..=steps)
        .map(|s| {
            let x = lo + (hi - lo) * s as f64 / steps as f64;
            (x, cost(x))
        })
        .min_by(|a, b| a.1.total_cmp(&b.1))
}

/// A shape other than the symmetric minimum jerk is taken when its residual is smaller by
/// this many residual variances (2: a pure minimum-jerk movement in noise keeps its fit; the
/// scenario corpus of `rioc bench segment` is within 1 ms of its best medians).
const SHAPE_MARGIN: f64 = 2.0;

/// Shapes of [`fit_departure`]: the weight of minimum acceleration in the blend.
const SHAPES: [f64; 3] = [0.0, 0.5, 1.0];

/// Front-loaded shapes of [`fit_departure`]: blends past minimum acceleration (weights
/// above 1), whose acceleration starts larger and decays sooner, so that the speed peaks
/// before the half-way time (still rising everywhere up to the weight 5). Optima of the arm
/// DOC leave rest like this: the torque jumps at the start, and a slow movement's speed
/// can peak at a quarter of its duration; with only [`SHAPES`] their onsets came out
/// tens of ms early (slow movements of the scenario corpus at 0.3 deg, 40 sessions: median
/// onset error 64 ms, 58 ms early; with these 26 ms, 22 ms early).
const FRONT_LOADED: [f64; 3] = [1.5, 2.0, 2.5];

/// A front-loaded shape must lower the squared residuals by this many noise variances of
/// one sample: the penalty of its one more free choice (Akaike's 2 per parameter). With
/// none (0), minimum-jerk movements at 30-50 Hz took front-loaded fits by chance (median
/// onset error 30-36 ms -> 64-67 ms); with 2, 34-38 ms.
const FRONT_LOADED_MARGIN: f64 = 2.0;

/// Profile durations of [`fit_departure`], in units of `2 (t_50 - t0)`: a symmetric
/// profile has 1, a skewed one (DOC optima often peak early or late) another.
const DURATION_RATIOS: [f64; 9] = [0.5, 0.6, 0.7, 0.85, 1.0, 1.2, 1.4, 1.7, 2.0];

/// Blend `(1 - beta) mj + beta ma` of the minimum-jerk (`mj = 10 x^3 - 15 x^4 + 6 x^5`)
/// and minimum-acceleration (`ma = 3 x^2 - 2 x^3`) progress on `[0, 1]`; both are 1/2 at
/// `x = 1/2`, so `T = 2 (t_50 - t0)` holds for every blend.
fn blend(x: f64, beta: f64) -> f64 {
    let x = x.clamp(0.0, 1.0);
    (1.0 - beta) * min_jerk(x) + beta * x * x * (3.0 - 2.0 * x)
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
    use crate::recording::scenario::{Generator, LabelKind, ScenarioClass, ScenarioSettings};
    use rand::rngs::StdRng;
    use rand::{RngExt, SeedableRng};
    use rand_distr::Normal;

    #[test]
    fn the_departure_of_a_clean_rise_is_exact_for_every_shape() {
        let t: Vec<f64> = (0..300).map(|i| i as f64 * 0.01).collect();
        for beta in SHAPES.into_iter().chain(FRONT_LOADED) {
            for r in [0.6, 1.0, 1.7] {
                // A profile of duration 0.9 s from 0.537 s, of the blend `beta`, whose
                // half-way time is where `r` says (the fit's own parametrisation).
                let duration = 0.9;
                let d: Vec<f64> = t
                    .iter()
                    .map(|&x| blend((x - 0.537) / (r * duration), beta))
                    .collect();
                let t0 = fit_departure(&t, &d, 2, 0.0, true, BoundaryShape::MinimumJerk)
                    .expect("fit")
                    .best;
                assert!((t0 - 0.537).abs() < 0.0015, "beta {beta} r {r}: {t0}");
            }
        }
    }

    #[test]
    fn departures_of_slow_doc_optima_need_the_front_loaded_shapes() {
        // Slow pointing movements of the scenario corpus, noise-free, sampled at 100 Hz:
        // optima of the arm DOC whose speed can peak at a quarter of the duration. Errors
        // of this session (ms): kept -21 -46 -195 -49 -99 -34; best -5 3 -54 -8 -20 -8.
        let setup = crate::cli::load_setup(None).expect("built-in arm");
        let sc = ScenarioSettings::class(ScenarioClass::SlowMovements);
        let g = Generator::new(&setup.arm, &setup.ioc.ipm, &sc).expect("generator");
        let s = g.session(1_000_004).expect("session");
        let (mut kept, mut best) = (Vec::new(), Vec::new());
        for l in s.labels.iter().filter(|l| l.kind == LabelKind::Pointing) {
            let (q0, q1) = (s.truth_at(l.start - 0.05).0, s.truth_at(l.end + 0.05).0);
            let u = [q1[0] - q0[0], q1[1] - q0[1]];
            let norm = u[0] * u[0] + u[1] * u[1];
            let t: Vec<f64> = (0..)
                .map(|k| l.start - 0.5 + k as f64 * 0.01)
                .take_while(|&x| x < l.end)
                .collect();
            let d: Vec<f64> = t
                .iter()
                .map(|&x| {
                    let q = s.truth_at(x).0;
                    ((q[0] - q0[0]) * u[0] + (q[1] - q0[1]) * u[1]) / norm
                })
                .collect();
            let dep =
                fit_departure(&t, &d, 10, 0.0, true, BoundaryShape::MinimumJerk).expect("fit");
            kept.push((dep.kept - l.start).abs());
            best.push((dep.best - l.start).abs());
        }
        assert!(best.len() >= 5, "{best:?}");
        let median = |v: &mut Vec<f64>| {
            v.sort_by(f64::total_cmp);
            v[v.len() / 2]
        };
        let worst = best.iter().copied().fold(0.0, f64::max);
        assert!(median(&mut kept) > 0.030, "kept {kept:?}");
        assert!(median(&mut best) <= 0.010, "best {best:?}");
        assert!(worst <= 0.060, "best {best:?}");
    }

    /// Noise-free progress of each pointing movement of `sessions` of `class` at 100 Hz, from
    /// 0.3 s before its start to 0.3 s after its end, on the direction start to end
    /// (0 before, 1 after), with the variance of one sample's progress at `noise_deg` on
    /// each joint: `(t relative to the start, d, duration, variance)`.
    fn doc_progress(
        class: ScenarioClass,
        sessions: std::ops::Range<u64>,
        noise_deg: f64,
    ) -> Vec<(Vec<f64>, Vec<f64>, f64, f64)> {
        let setup = crate::cli::load_setup(None).expect("built-in arm");
        let sc = ScenarioSettings::class(class);
        let g = Generator::new(&setup.arm, &setup.ioc.ipm, &sc).expect("generator");
        let mut out = Vec::new();
        for seed in sessions {
            let s = g.session(seed).expect("session");
            for l in s.labels.iter().filter(|l| l.kind == LabelKind::Pointing) {
                let (q0, q1) = (s.truth_at(l.start - 0.05).0, s.truth_at(l.end + 0.05).0);
                let u = [q1[0] - q0[0], q1[1] - q0[1]];
                let norm = u[0] * u[0] + u[1] * u[1];
                let duration = l.end - l.start;
                let t: Vec<f64> = (0..)
                    .map(|k| k as f64 * 0.01 - 0.3)
                    .take_while(|&x| x < duration + 0.3)
                    .collect();
                let d = t
                    .iter()
                    .map(|&x| {
                        let q = s.truth_at(l.start + x).0;
                        ((q[0] - q0[0]) * u[0] + (q[1] - q0[1]) * u[1]) / norm
                    })
                    .collect();
                out.push((t, d, duration, noise_deg.to_radians().powi(2) / norm));
            }
        }
        out
    }

    /// The whole-movement minimum-jerk profile `c + a s((t - t0) / T)` nearest to `d` in
    /// least squares: `(t0, T, sse)`, on a 10 ms grid and then a 2 ms one.
    fn nearest_min_jerk(t: &[f64], d: &[f64], duration: f64) -> (f64, f64, f64) {
        let cost = |t0: f64, len: f64| sse_of_shape(t, d, |x| min_jerk((x - t0) / len));
        let search = |t0s: Vec<f64>, lens: Vec<f64>| {
            let mut best = (0.0, 1.0, f64::INFINITY);
            for &t0 in &t0s {
                for &len in &lens {
                    let c = cost(t0, len);
                    if c < best.2 {
                        best = (t0, len, c);
                    }
                }
            }
            best
        };
        let grid = |lo: f64, hi: f64, step: f64| {
            (0..=((hi - lo) / step).round() as usize)
                .map(|i| lo + i as f64 * step)
                .collect::<Vec<_>>()
        };
        let (t0, len, _) = search(
            grid(-0.3, 0.3 * duration, 0.01),
            grid(0.5 * duration, 2.0 * duration + 0.3, 0.01),
        );
        search(
            grid(t0 - 0.01, t0 + 0.01, 0.002),
            grid(len - 0.01, len + 0.01, 0.002),
        )
    }

    #[test]
    fn small_doc_movements_are_not_told_from_longer_minimum_jerk_ones_at_0_3_deg() {
        // Why the boundaries of small DOC movements are uncertain by tens of ms (the
        // ignored class tests of tests/segment_regression.rs): a DOC optimum of 2-5 deg
        // leaves rest like t^1.7, and a symmetric minimum-jerk movement that starts some
        // 60 ms earlier and ends some 60 ms later is within about one noise variance of it
        // over the whole movement at 0.3 deg, so the stream says little about which of the
        // two it saw. Over 10-40 deg (the baseline class) the two are tens of variances
        // apart. Measured (medians over the movements of 4 sessions): small 0.87 variances,
        // onset -58 ms, offset +58 ms; starts near the bar 1.34, -106 ms, +85 ms; baseline
        // 71 variances.
        let median = |mut v: Vec<f64>| {
            v.sort_by(f64::total_cmp);
            v[v.len() / 2]
        };
        let measure = |class| {
            let (mut chi, mut on, mut off) = (Vec::new(), Vec::new(), Vec::new());
            for (t, d, duration, var) in doc_progress(class, 1_000_001..1_000_005, 0.3) {
                let (t0, len, sse) = nearest_min_jerk(&t, &d, duration);
                chi.push(sse / var);
                on.push(t0);
                off.push(t0 + len - duration);
            }
            assert!(chi.len() >= 12, "{class:?}: {} movements", chi.len());
            let m = (median(chi), median(on), median(off));
            eprintln!("{class:?}: {m:?}");
            m
        };
        let (chi, on, off) = measure(ScenarioClass::SmallMovements);
        assert!(chi < 3.0, "small: {chi} noise variances apart");
        assert!(on < -0.045 && off > 0.045, "small: onset {on} offset {off}");
        let (chi, on, off) = measure(ScenarioClass::StartsNearTheBar);
        assert!(
            chi < 3.0,
            "starts near the bar: {chi} noise variances apart"
        );
        assert!(
            on < -0.045 && off > 0.045,
            "starts near: onset {on} offset {off}"
        );
        let (chi, ..) = measure(ScenarioClass::Baseline);
        assert!(chi > 10.0, "baseline: {chi} noise variances apart");
    }

    #[test]
    fn departures_in_noise_are_within_a_few_samples() {
        // Noise of 2 % of the travel (6 deg of travel at 0.12 deg), shapes and durations
        // varied: the median error stays within 4 samples at 100 Hz.
        let normal = Normal::new(0.0, 1.0).expect("valid");
        let mut errors = Vec::new();
        for seed in 0..30u64 {
            let mut rng = StdRng::seed_from_u64(seed);
            let duration = 0.3 + 0.09 * seed as f64;
            let beta = SHAPES[seed as usize % 3];
            let noise = 0.02;
            let t: Vec<f64> = (0..400).map(|i| i as f64 * 0.01).collect();
            let d: Vec<f64> = t
                .iter()
                .map(|&x| blend((x - 0.5) / duration, beta) + noise * rng.sample(normal))
                .collect();
            let Some(t0) =
                fit_departure(&t, &d, 3, noise * noise, true, BoundaryShape::MinimumJerk)
                    .map(|x| x.best)
            else {
                panic!("seed {seed}: no fit");
            };
            errors.push((t0 - 0.5).abs());
        }
        errors.sort_by(f64::total_cmp);
        eprintln!("{errors:?}");
        assert!(errors[15] < 0.04, "{errors:?}");
    }

    #[test]
    fn without_the_minimum_jerk_prior_a_minimum_acceleration_onset_is_found() {
        // Minimum-acceleration rises (a DOC optimum leaves rest with a finite acceleration)
        // of 0.6-1.4 s at 3 % noise (10 deg at 0.3 deg): with the prior, minimum jerk is
        // often kept and the onset comes out tens of ms early; when the whole movement has
        // said it is not minimum jerk ([`super::super::profile`]) the best fit is taken.
        let normal = Normal::new(0.0, 1.0).expect("valid");
        let (mut with, mut without) = (Vec::new(), Vec::new());
        for seed in 0..40u64 {
            let mut rng = StdRng::seed_from_u64(seed);
            let duration = 0.6 + 0.02 * seed as f64;
            let t: Vec<f64> = (0..300).map(|i| i as f64 * 0.01).collect();
            let d: Vec<f64> = t
                .iter()
                .map(|&x| blend((x - 0.5) / duration, 1.0) + 0.03 * rng.sample(normal))
                .collect();
            let fit = |explains| {
                fit_departure(&t, &d, 3, 9e-4, explains, BoundaryShape::MinimumJerk).expect("fit")
            };
            with.push((fit(true).best - 0.5).abs());
            without.push((fit(false).best - 0.5).abs());
        }
        for v in [&mut with, &mut without] {
            v.sort_by(f64::total_cmp);
        }
        assert!(
            without[20] < 0.5 * with[20],
            "{} vs {}",
            without[20],
            with[20]
        );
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
