//! The movement in an observation file: its rests found and trimmed, the noise measured on
//! them, and the tests a pointing movement must pass before it is identified.
//!
//! A CSV of `rioc identify` holds one movement, possibly with rest samples before and after
//! it (`rioc synth` writes 0.3 s of each). The file is run through the node's
//! [`Segmenter`] (started from a noise estimate of the whole file, so that short rests
//! suffice), which places the onset and the offset. Samples before the onset are the rest
//! before when they last at least `min_rest`; samples after the offset are the rest after
//! when the movement came to rest there for at least `min_rest`. Then:
//!
//! - noise: [`rest_noise_deg`] over the rest samples (before and after, each centred on its
//!   own mean); without enough rest samples, the caller's `--noise-deg`, else none (the fit
//!   residual gives it, with a warning);
//! - start posture: the mean of the rest before replaces the onset sample, so that `q_init`
//!   of the DOC carries `1 / n` of the noise variance instead of one sample's;
//! - at-rest test: with a rest after, the segmenter found the movement at rest; without,
//!   the final speed (endpoint slope of a local quadratic over the last `speed_window`)
//!   must be within `still_sigmas` of its noise or [`END_SPEED_FRACTION`] of the peak speed;
//! - duration test: `min_duration` and `max_duration` of the segmenter;
//! - pointing test: [`pointing_test`] on the rest after (or on the fitted final posture,
//!   with its own standard deviation), tolerance from the noise, floored and capped as in
//!   the node;
//! - start test: the start posture (the rest before, else the first sample) must not pass
//!   the same test: a movement that starts with the fingertip already on the bar is an
//!   adjustment on the bar, not a pointing movement.

use crate::ioc::Observation;
use crate::segment::verdict::posture_test;
use crate::segment::{
    pointing_test, rest_noise_deg, JointInput, PointingTarget, PointingTolerance, RestPosture,
    Segmenter, SegmenterSettings, SettingsError,
};
use nalgebra::{Matrix3, Vector3};

/// Without a rest after the movement, its final speed may be up to this fraction of its
/// peak speed and still count as coming to rest: the samples end with the movement, whose
/// last grid interval still moves (explicit Euler: `dq_{N-1} = -dt ddq_{N-1}`), and costs
/// dominated by joint velocity stop abruptly. Over 40 seeded DOC optima (random postures,
/// weights, 0.6-1.5 s, 50-200 Hz) complete movements end at 0.01-0.27 of their peak speed
/// and the same cut at half their duration at 0.74-1.05 (`tests`); the pointing test
/// catches the cuts closer to the end.
pub const END_SPEED_FRACTION: f64 = 0.5;

/// Fewest samples of a rest before the onset used as the start posture.
const MIN_REST_SAMPLES: usize = 3;

/// Joint names fed to the segmenter.
const JOINTS: [&str; 2] = ["shoulder", "elbow"];

/// Why a file could not be examined.
#[derive(Debug, thiserror::Error)]
pub enum RestError {
    #[error("segmenter settings: {0}")]
    Settings(#[from] SettingsError),
    #[error(
        "holds {count} movements ({spans}); identify takes one movement per file, with \
         optional rests before and after it"
    )]
    SeveralMovements { count: usize, spans: String },
}

/// Where the noise of a movement comes from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum NoiseOrigin {
    /// Measured on this many rest samples.
    Rests(usize),
    /// Given by the caller (`--noise-deg`).
    Given,
    /// Neither: the fit residual will estimate it.
    None,
}

/// One examined observation file.
#[derive(Debug, Clone, PartialEq)]
pub struct Examined {
    /// The samples to identify, onset to offset (times on the file's clock); with a rest
    /// before, its first sample is the rest's mean posture.
    pub movement: Observation,
    pub rest_before: Option<RestPosture>,
    /// Rest samples after the offset (0 without a rest after).
    pub rest_after_samples: usize,
    /// Noise per joint (deg) for the verdict: measured on the rests, else given, else none.
    pub noise_deg: Option<[f64; 2]>,
    pub noise_origin: NoiseOrigin,
    /// Why it is not a pointing movement (the failed test and its numbers), if it is not.
    pub rejection: Option<String>,
    /// What was found, for the report's reason: rests, noise, tests passed.
    pub notes: Vec<String>,
}

/// Examines `obs` for a pointing movement to `target`. `given_noise_deg` (per joint, deg)
/// is used when the rests are too short to measure the noise.
pub fn examine(
    obs: &Observation,
    target: PointingTarget,
    settings: &SegmenterSettings,
    given_noise_deg: Option<[f64; 2]>,
) -> Result<Examined, RestError> {
    let floor = settings.noise_floor_deg;
    let whole = rest_noise_deg(&obs.t, &obs.q).ok();
    let prior = given_noise_deg
        .or(whole)
        .unwrap_or([floor; 2])
        .map(|v| v.max(floor));
    let mut segmenter = Segmenter::new(settings.clone(), target)?.with_noise_prior(prior);
    let mut segments = Vec::new();
    for (&t, q) in obs.t.iter().zip(&obs.q) {
        let input = JointInput {
            t,
            names: &JOINTS,
            position: q,
            velocity: &[],
        };
        // Samples of a validated observation are never dropped (finite, increasing).
        if let Ok(done) = segmenter.push(&input) {
            segments.extend(done);
        }
    }
    segments.extend(segmenter.finish());
    if segments.len() > 1 {
        let spans: Vec<String> = segments
            .iter()
            .map(|s| format!("{:.3}-{:.3} s", s.start, s.end))
            .collect();
        return Err(RestError::SeveralMovements {
            count: segments.len(),
            spans: spans.join(", "),
        });
    }
    let mut notes = Vec::new();
    let last = obs.t.len() - 1;
    let (mut on, mut off) = (0, last);
    let mut came_to_rest = false;
    match segments.first() {
        None => notes.push(
            "no onset found (the posture never leaves its rest by onset_sigmas): the whole \
             file is the movement"
                .to_string(),
        ),
        Some(s) => {
            let start = obs.t.partition_point(|&t| t < s.start);
            if s.start - obs.t[0] >= settings.min_rest && start >= MIN_REST_SAMPLES {
                on = start;
            }
            let end = obs.t.partition_point(|&t| t <= s.end).saturating_sub(1);
            if s.pointing.is_some() && obs.t[last] - s.end >= settings.min_rest {
                off = end.max(on + 1).min(last);
                came_to_rest = true;
            }
        }
    }
    let rest_before = (on > 0).then(|| RestPosture {
        mean: mean(&obs.q[..on]),
        samples: on,
        duration: obs.t[on] - obs.t[0],
    });
    let rest_after = off + 1..obs.t.len();
    let rest_after_samples = rest_after.len();
    let mut movement = Observation {
        t: obs.t[on..=off].to_vec(),
        q: obs.q[on..=off].to_vec(),
    };
    match &rest_before {
        Some(r) => {
            movement.q[0] = r.mean;
            notes.push(format!(
                "rest before: {} samples over {:.3} s (their mean is the start posture)",
                r.samples, r.duration
            ));
        }
        None => notes.push("no rest before the onset".to_string()),
    }
    if came_to_rest {
        notes.push(format!(
            "rest after: {rest_after_samples} samples over {:.3} s",
            obs.t[last] - obs.t[off]
        ));
    } else {
        notes.push("no rest after the movement".to_string());
    }

    // Noise: the rests, else the caller's, else none.
    let measured = rest_noise(obs, on, rest_after.clone());
    let (noise_deg, noise_origin) = match (measured, given_noise_deg) {
        (Some((n, samples)), given) => {
            let mut note = format!(
                "noise {:.3}, {:.3} deg measured on {samples} rest samples",
                n[0], n[1]
            );
            if given.is_some() {
                note.push_str(" (--noise-deg not used)");
            }
            notes.push(note);
            (Some(n), NoiseOrigin::Rests(samples))
        }
        (None, Some(n)) => {
            notes.push(format!(
                "noise {:.3}, {:.3} deg from --noise-deg",
                n[0], n[1]
            ));
            (Some(n), NoiseOrigin::Given)
        }
        (None, None) => (None, NoiseOrigin::None),
    };
    // The tests' noise: as for the verdict, else the whole file's local-line residual.
    let test_noise = noise_deg
        .or(whole)
        .unwrap_or([floor; 2])
        .map(|v| v.max(floor).to_radians());

    let tol = PointingTolerance {
        factor: settings.pointing_factor,
        floor: settings.pointing_floor,
        cap: settings.bar_tolerance,
    };
    let duration = movement.t[movement.t.len() - 1] - movement.t[0];
    let mut rejection = None;
    let check = if came_to_rest {
        pointing_test(&target, &obs.q[rest_after], test_noise, &tol)
    } else {
        let end = end_fit(&movement, settings);
        let peak = peak_speed(&movement, settings);
        let speed = end.velocity[0].hypot(end.velocity[1]);
        let speed_sd = end.velocity_factor * test_noise[0].hypot(test_noise[1]);
        let allowed = (settings.still_sigmas * speed_sd).max(END_SPEED_FRACTION * peak);
        let numbers = format!(
            "final speed {speed:.3} rad/s (local quadratic over the last {:.3} s), allowed \
             {allowed:.3} rad/s = max({:.1} x its noise {speed_sd:.3}, {END_SPEED_FRACTION} x \
             peak speed {peak:.3})",
            end.window, settings.still_sigmas
        );
        if speed > allowed {
            rejection = Some(format!(
                "at-rest test: the movement does not end at rest: {numbers}; the file may be \
                 cut off before the movement ended"
            ));
        } else {
            notes.push(format!("at-rest test passed: {numbers}"));
        }
        let noise = test_noise.map(|s| s * end.level_factor);
        pointing_test(&target, &[end.level], noise, &tol)
    };
    if rejection.is_none() && duration < settings.min_duration {
        rejection = Some(format!(
            "duration test: duration {duration:.3} s is below min_duration {:.3} s",
            settings.min_duration
        ));
    }
    if rejection.is_none() && duration > settings.max_duration {
        rejection = Some(format!(
            "duration test: duration {duration:.3} s is above max_duration {:.2} s",
            settings.max_duration
        ));
    }
    if let Some(c) = check {
        match c.failure(target.bar_x) {
            Some(why) if rejection.is_none() => rejection = Some(why),
            Some(_) => {}
            None => notes.push(format!(
                "pointing test passed: fingertip {:.4} m from the bar (tolerance {:.4} m)",
                c.miss, c.tolerance
            )),
        }
    }
    // Start test: a movement that starts with the fingertip already on the bar.
    let (start, start_samples) = rest_before
        .as_ref()
        .map_or((movement.q[0], 1), |r| (r.mean, r.samples));
    let start_check = posture_test(&target, start, start_samples, test_noise, &tol);
    if let Some(why) = start_check.start_failure(target.bar_x) {
        if rejection.is_none() {
            rejection = Some(why);
        }
    }
    Ok(Examined {
        movement,
        rest_before,
        rest_after_samples,
        noise_deg,
        noise_origin,
        rejection,
        notes,
    })
}

fn mean(q: &[[f64; 2]]) -> [f64; 2] {
    let n = q.len().max(1) as f64;
    [
        q.iter().map(|p| p[0]).sum::<f64>() / n,
        q.iter().map(|p| p[1]).sum::<f64>() / n,
    ]
}

/// Noise (deg) and sample count of the rests `obs[..before]` and `obs[after]`: each rest
/// centred on its own mean and the rest after moved in time to follow the rest before, so
/// that the local-line residuals across the junction are noise too. `None` below the
/// estimator's minimum.
fn rest_noise(
    obs: &Observation,
    before: usize,
    after: std::ops::Range<usize>,
) -> Option<([f64; 2], usize)> {
    let step = median_step(obs);
    let mut t: Vec<f64> = Vec::new();
    let mut q = Vec::new();
    for range in [0..before, after] {
        if range.is_empty() {
            continue;
        }
        let m = mean(&obs.q[range.clone()]);
        let shift = t
            .last()
            .map_or(0.0, |&prev| prev + step - obs.t[range.start]);
        for i in range {
            t.push(obs.t[i] + shift);
            q.push([obs.q[i][0] - m[0], obs.q[i][1] - m[1]]);
        }
    }
    let samples = t.len();
    rest_noise_deg(&t, &q).ok().map(|n| (n, samples))
}

/// A local quadratic fitted to the end of a movement, evaluated at its last sample.
#[derive(Debug, Clone, Copy, PartialEq)]
struct EndFit {
    level: [f64; 2],
    velocity: [f64; 2],
    /// Standard deviations of the level and the velocity per unit of white noise.
    level_factor: f64,
    velocity_factor: f64,
    /// Length of the window (s).
    window: f64,
}

/// Median sampling interval of `obs` (s).
fn median_step(obs: &Observation) -> f64 {
    let mut dt: Vec<f64> = obs.t.windows(2).map(|w| w[1] - w[0]).collect();
    if dt.is_empty() {
        return 0.0;
    }
    let mid = dt.len() / 2;
    *dt.select_nth_unstable_by(mid, f64::total_cmp).1
}

/// Window of the speed estimates: `speed_window`, widened to `min_window_samples`.
fn window_length(obs: &Observation, settings: &SegmenterSettings) -> f64 {
    let by_count = (settings.min_window_samples as f64 - 1.0) * median_step(obs);
    settings.speed_window.max(by_count)
}

/// Least-squares `q ~ a + b x + c x^2` with `x = t - t_last` over the last window (at least
/// four samples, at most the whole movement): the level `a`, the velocity `b` and their
/// noise factors `sqrt((X'X)^-1)` on the diagonal.
fn end_fit(obs: &Observation, settings: &SegmenterSettings) -> EndFit {
    let last = obs.t.len() - 1;
    let t_last = obs.t[last];
    let w = window_length(obs, settings);
    let mut first = obs.t.partition_point(|&t| t < t_last - w * (1.0 + 1e-9));
    first = first.min(last.saturating_sub(3));
    let mut xtx = Matrix3::zeros();
    let mut xty = [Vector3::zeros(), Vector3::zeros()];
    for i in first..=last {
        let x = obs.t[i] - t_last;
        let phi = Vector3::new(1.0, x, x * x);
        xtx += phi * phi.transpose();
        for (acc, q) in xty.iter_mut().zip(obs.q[i]) {
            *acc += phi * q;
        }
    }
    match xtx.try_inverse() {
        Some(inv) => {
            let coef = [inv * xty[0], inv * xty[1]];
            EndFit {
                level: [coef[0][0], coef[1][0]],
                velocity: [coef[0][1], coef[1][1]],
                level_factor: inv[(0, 0)].max(0.0).sqrt(),
                velocity_factor: inv[(1, 1)].max(0.0).sqrt(),
                window: t_last - obs.t[first],
            }
        }
        // Fewer than three distinct times: the last sample, and no speed information.
        None => EndFit {
            level: obs.q[last],
            velocity: [0.0; 2],
            level_factor: 1.0,
            velocity_factor: f64::INFINITY,
            window: t_last - obs.t[first],
        },
    }
}

/// Largest joint speed (norm, rad/s) of the least-squares line through a centred window.
fn peak_speed(obs: &Observation, settings: &SegmenterSettings) -> f64 {
    let half = 0.5 * window_length(obs, settings) * (1.0 + 1e-9);
    let n = obs.t.len();
    let mut peak: f64 = 0.0;
    let (mut lo, mut hi) = (0, 0);
    for j in 0..n {
        while obs.t[j] - obs.t[lo] > half {
            lo += 1;
        }
        while hi + 1 < n && obs.t[hi + 1] - obs.t[j] <= half {
            hi += 1;
        }
        let (a, b) = (lo.min(j.saturating_sub(1)), hi.max((j + 1).min(n - 1)));
        let count = (b - a + 1) as f64;
        let tm = obs.t[a..=b].iter().sum::<f64>() / count;
        let qm = mean(&obs.q[a..=b]);
        let (mut stt, mut s0, mut s1) = (0.0, 0.0, 0.0);
        for i in a..=b {
            let dt = obs.t[i] - tm;
            stt += dt * dt;
            s0 += dt * (obs.q[i][0] - qm[0]);
            s1 += dt * (obs.q[i][1] - qm[1]);
        }
        if stt > 0.0 {
            peak = peak.max((s0 / stt).hypot(s1 / stt));
        }
    }
    peak
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::arm::{ArmConfig, DocSpec};
    use crate::ioc::synth;
    use rand::rngs::StdRng;
    use rand::{RngExt, SeedableRng};

    fn target(cfg: &ArmConfig) -> PointingTarget {
        PointingTarget {
            l1: cfg.arm.l1,
            l2: cfg.arm.l2,
            bar_x: 0.55,
        }
    }

    /// Seeded DOC movements without rests, noise-free: complete ones pass the at-rest test
    /// (final speed below `END_SPEED_FRACTION` of the peak), ones cut at half their
    /// duration fail it or the pointing test.
    #[test]
    fn complete_movements_end_at_rest_and_cut_ones_do_not() {
        let cfg = ArmConfig::default();
        let settings = SegmenterSettings::default();
        let mut rng = StdRng::seed_from_u64(11);
        let mut tried = 0;
        let mut worst: f64 = 0.0;
        while tried < 24 {
            let spec = DocSpec {
                q_init: synth::random_posture(&mut rng),
                bar_x: 0.55,
                duration: 0.6 + 0.9 * rng.random::<f64>(),
                nodes: 50,
                weights: synth::random_weights(&mut rng, 0.01),
                final_rest: true,
            };
            let rate = [50.0, 100.0, 200.0][tried % 3];
            let Ok(m) = synth::movement(&cfg, &spec, &Default::default(), rate) else {
                continue;
            };
            tried += 1;
            let obs = Observation { t: m.t, q: m.q };
            let end = end_fit(&obs, &settings);
            let ratio = end.velocity[0].hypot(end.velocity[1]) / peak_speed(&obs, &settings);
            worst = worst.max(ratio);
            let e = examine(&obs, target(&cfg), &settings, None).expect("one movement");
            assert!(e.rejection.is_none(), "{spec:?}: {:?}", e.rejection);
            let half = obs.t.len() / 2;
            let cut = Observation {
                t: obs.t[..half].to_vec(),
                q: obs.q[..half].to_vec(),
            };
            let e = examine(&cut, target(&cfg), &settings, None).expect("one movement");
            let why = e.rejection.unwrap_or_default();
            assert!(
                why.starts_with("at-rest test") || why.starts_with("pointing test"),
                "{spec:?}: {why}"
            );
        }
        assert!(worst < 0.35, "final / peak speed up to {worst}");
    }

    #[test]
    fn rests_give_the_noise_and_the_start_posture() {
        let cfg = ArmConfig::default();
        let spec = DocSpec::default();
        let m = synth::movement(&cfg, &spec, &Default::default(), 100.0).expect("movement");
        let mut obs = crate::cli::synth::with_rests(&m, 0.5, 100.0).expect("rests");
        let sigma = 0.4f64.to_radians();
        synth::add_noise(&mut obs.q, sigma, 5).expect("noise");
        let e = examine(
            &obs,
            target(&cfg),
            &SegmenterSettings::default(),
            Some([9.0; 2]),
        )
        .expect("one movement");
        assert!(e.rejection.is_none(), "{:?}", e.rejection);
        let noise = e.noise_deg.expect("measured");
        assert!(matches!(e.noise_origin, NoiseOrigin::Rests(n) if n >= 60));
        assert!(
            noise.iter().all(|v| (v / 0.4 - 1.0).abs() < 0.25),
            "{noise:?}"
        );
        let rest = e.rest_before.expect("rest before");
        assert!(rest.samples >= 30, "{rest:?}");
        assert_eq!(e.movement.q[0], rest.mean);
        // Within a few noise standard errors of the true start posture.
        let err = (0..2)
            .map(|j| (rest.mean[j] - spec.q_init[j]).abs())
            .fold(0.0, f64::max);
        assert!(err < 4.0 * sigma / (rest.samples as f64).sqrt(), "{err}");
        assert!(e.rest_after_samples >= 30);
    }

    /// A movement from one posture with the fingertip on the bar to another (along the bar,
    /// 0.8 s of joint-space minimum jerk between 0.5 s rests, 100 Hz, 0.1 deg noise) is an
    /// adjustment on the bar: rejected by the start test, with the numbers.
    #[test]
    fn a_movement_starting_on_the_bar_is_rejected() {
        let cfg = ArmConfig::default();
        let target = target(&cfg);
        // The elbow angle near `guess` that puts the fingertip on the bar.
        let on_bar = |q1: f64, guess: f64| {
            let (mut lo, mut hi) = (guess - 0.3, guess + 0.3);
            let f = |q2: f64| target.fingertip_x([q1, q2]) - target.bar_x;
            assert!(f(lo) * f(hi) < 0.0, "no elbow angle near {guess} for {q1}");
            for _ in 0..60 {
                let mid = 0.5 * (lo + hi);
                if f(lo) * f(mid) <= 0.0 {
                    hi = mid;
                } else {
                    lo = mid;
                }
            }
            [q1, 0.5 * (lo + hi)]
        };
        let (a, b) = (on_bar(-0.82, 0.30), on_bar(-1.02, 0.85));
        let mut obs = Observation {
            t: Vec::new(),
            q: Vec::new(),
        };
        for k in 0..180 {
            let t = k as f64 / 100.0;
            let s = ((t - 0.5) / 0.8).clamp(0.0, 1.0);
            let h = s * s * s * (10.0 - 15.0 * s + 6.0 * s * s);
            obs.t.push(t);
            obs.q
                .push([a[0] + h * (b[0] - a[0]), a[1] + h * (b[1] - a[1])]);
        }
        synth::add_noise(&mut obs.q, 0.1f64.to_radians(), 3).expect("noise");
        let e = examine(&obs, target, &SegmenterSettings::default(), None).expect("one movement");
        let why = e.rejection.unwrap_or_default();
        assert!(why.starts_with("start test"), "{why}");
        assert!(why.contains("already on the bar"), "{why}");
    }
}
