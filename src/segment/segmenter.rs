//! The online segmenter: a state machine over the smoothed posture, in units of the noise.

use super::close::{Motion, Previous, STOP_RESOLUTION};
use super::input::{extract, DropReason, Extracted, JointInput};
use super::movement::{Segment, SegmenterStats};
use super::noise::{residual, NoiseEstimator};
use super::refine::Published;
use super::settings::{SegmenterSettings, SettingsError};
use super::speed::{line_fit, window_fit, window_speed, Fit, Sample};
use super::verdict::{posture_test, PointingCheck, PointingTarget, PointingTolerance};
use std::cell::RefCell;
use std::collections::VecDeque;

/// A movement still open this many times `max_duration` after its detection is rejected
/// without a close, so that a movement and the one after it, with a pause between that the
/// still test did not resolve, can still close as one and be split at that pause (bench
/// session 16000206: a slow pointing movement of 2.5 s and its return 0.16 s later were
/// given up at 4 s before).
const OPEN_DURATION_FACTOR: f64 = 2.0;

/// Early in the still run of a movement fast for the noise (peak speed above
/// `STOP_RESOLUTION` times the speed the still test resolves), before the run has held
/// `offset_hold`, a sample stays in the run while its slopes are within this many times
/// `still_sigmas`: a 3-sigma test on every sample of a pause lets some through, at 500 Hz
/// several in a row, which the one let-through non-still sample does not cover (bench
/// session 28000239, 0.05 deg: a return, a 0.21 s pause, a fast pointing movement, a 0.19 s
/// pause and the next return were one detection). Such a movement's own motion is far
/// beyond 1.5 times the resolution. Once the run has held `offset_hold` the test is
/// `still_sigmas` again, so the slow start of the next movement still ends it: over the
/// whole run, 3 of the 6000 sessions of seeds 1-30 lost a small slow pointing movement
/// after a fast return. On those seeds the early allowance mended 4 failing sessions
/// (5000124, 28000239, 30000252, 30000263) and broke 1 (2000089, a slow DOC end at 250 Hz
/// cut 1.9 cm from the bar).
const STILL_RUN_HYSTERESIS: f64 = 1.5;

/// What a long still run is ([`Segmenter::creep`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Creep {
    Rest,
    /// The movement's slow end: the still run starts again at `last_third`.
    SlowEnd {
        last_third: usize,
    },
    /// The next movement's slow start after a rest.
    NextStarted,
}

#[derive(Debug, Clone, Copy)]
pub(super) enum Phase {
    Rest,
    Moving(Motion),
}

/// Online segmentation of a joint stream into movements (sans-IO: samples in, segments out).
///
/// Each sample is seen by the state machine once its centred smoothing window is complete
/// (half a window later). At rest, the joint noise is measured ([`super::noise`]); an onset
/// is a smoothed posture `onset_sigmas` standard deviations away from the rest posture (the
/// mean of the latest `rest_window` of rest), or a speed above the `onset_speed` cap. A
/// movement ends when every joint has been still (slope within `still_sigmas` of its noise,
/// on the centred window and on a trailing window long enough for the movement's speed)
/// for `offset_hold`. Both ends are then refined ([`super::boundary`]) and the segment is
/// checked: rest before, duration, and the pointing test ([`super::verdict`]).
#[derive(Debug, Clone)]
pub struct Segmenter {
    pub(super) settings: SegmenterSettings,
    pub(super) target: PointingTarget,
    pub(super) buf: VecDeque<Sample>,
    /// Global index of `buf[0]`.
    pub(super) base: usize,
    /// Global index of the first sample the state machine has not seen.
    next_fit: usize,
    /// Nothing before this global index belongs to the current rest (previous segment's
    /// end, a gap, the stream start), and its time.
    pub(super) floor: usize,
    pub(super) floor_t: f64,
    pub(super) phase: Phase,
    last_t: Option<f64>,
    /// Running mean of the sampling interval (s).
    dt: Option<f64>,
    pub(super) next_id: u32,
    pub(super) stats: SegmenterStats,
    pub(super) noise: NoiseEstimator,
    /// The last movement closed at rest, which the next may continue.
    pub(super) previous: Option<Previous>,
    /// The published boundary of each fitted decision boundary ([`super::refine`]).
    pub(super) published: RefCell<Published>,
}

impl Segmenter {
    pub fn new(settings: SegmenterSettings, target: PointingTarget) -> Result<Self, SettingsError> {
        settings.validate()?;
        for (field, value) in [("arm.l1", target.l1), ("arm.l2", target.l2)] {
            if !(value.is_finite() && value > 0.0) {
                return Err(SettingsError {
                    field,
                    value: value.to_string(),
                    problem: "link length must be a finite number > 0",
                });
            }
        }
        if !target.bar_x.is_finite() {
            return Err(SettingsError {
                field: "bar_x",
                value: target.bar_x.to_string(),
                problem: "must be finite",
            });
        }
        Ok(Self {
            settings,
            target,
            buf: VecDeque::new(),
            base: 0,
            next_fit: 0,
            floor: 0,
            floor_t: f64::NAN,
            phase: Phase::Rest,
            last_t: None,
            dt: None,
            next_id: 0,
            stats: SegmenterStats::default(),
            noise: NoiseEstimator::default(),
            previous: None,
            published: RefCell::default(),
        })
    }

    /// The same segmenter starting from a noise estimate (deg per joint, finite, >= 0),
    /// used until it has measured the noise at rest itself: for offline use on a short
    /// file whose rests are too short for the online estimate (`rioc identify`).
    pub fn with_noise_prior(mut self, noise_deg: [f64; 2]) -> Self {
        if noise_deg.iter().all(|v| v.is_finite() && *v >= 0.0) {
            self.noise.set_prior(noise_deg.map(f64::to_radians));
        }
        self
    }

    pub fn settings(&self) -> &SegmenterSettings {
        &self.settings
    }

    pub fn target(&self) -> &PointingTarget {
        &self.target
    }

    pub fn stats(&self) -> &SegmenterStats {
        &self.stats
    }

    /// True while a movement is in progress.
    pub fn is_moving(&self) -> bool {
        matches!(self.phase, Phase::Moving(_))
    }

    /// Current measured noise per joint (deg, `joint_names` order), once enough rest has
    /// been seen; not floored.
    pub fn noise_deg(&self) -> Option<[f64; 2]> {
        self.noise
            .sigma()
            .map(|s| [s[0].to_degrees(), s[1].to_degrees()])
    }

    /// Noise used by the tests (rad): the measured one floored at `noise_floor_deg`.
    pub(super) fn sigma(&self) -> Option<[f64; 2]> {
        let floor = self.settings.noise_floor_deg.to_radians();
        self.noise
            .sigma()
            .map(|s| [s[0].max(floor), s[1].max(floor)])
    }

    /// When 3 standard deviations of the measured noise are below `precise_rest_noise`
    /// (clean data, boundaries placed exactly on the angles): the deviation (rad) above
    /// which a posture has left its rest.
    pub(super) fn clean_eps(&self) -> Option<f64> {
        let raw = self.noise.sigma().unwrap_or([0.0; 2]);
        let three = 3.0 * raw[0].max(raw[1]);
        (three < self.settings.precise_rest_noise).then_some(three + 1e-9)
    }

    /// Tolerances of the pointing test, from the settings.
    pub(super) fn tolerance(&self) -> PointingTolerance {
        PointingTolerance {
            factor: self.settings.pointing_factor,
            floor: self.settings.pointing_floor,
            cap: self.settings.bar_tolerance,
        }
    }

    /// The pointing test on the rest before the movement `m`: passed when it starts with the
    /// fingertip on the bar (a return, or an adjustment on the bar).
    pub(super) fn start_check(&self, m: &Motion, sigma: [f64; 2]) -> PointingCheck {
        posture_test(
            &self.target,
            m.rest_mean,
            m.rest_samples,
            sigma,
            &self.tolerance(),
        )
    }

    /// The smallest speed (rad/s) the still test tells from rest at the sample `g` (global
    /// index): `still_sigmas` standard deviations of the slope of its centred window, on
    /// the noisier joint.
    pub(super) fn resolution(&self, g: usize, sigma: [f64; 2]) -> f64 {
        let fit = &self.buf[g - self.base].fit;
        self.settings.still_sigmas * sigma[0].max(sigma[1]) / fit.sxx.sqrt()
    }

    /// Whether a movement of peak speed `peak` (rad/s) is fast for the noise at the sample
    /// `g` (global index): more than [`STOP_RESOLUTION`] times the speed the still test
    /// resolves there. Such a movement has stopped when it is seen still.
    pub(super) fn fast(&self, peak: f64, g: usize) -> bool {
        self.speed_ratio(peak, g) > STOP_RESOLUTION
    }

    /// A peak speed `peak` (rad/s) over the speed the still test resolves at the sample `g`
    /// (global index); 0 without a noise estimate.
    pub(super) fn speed_ratio(&self, peak: f64, g: usize) -> f64 {
        self.sigma().map_or(0.0, |s| peak / self.resolution(g, s))
    }

    /// Angles of the samples `from..=to` (global indices).
    pub(super) fn postures(&self, from: usize, to: usize) -> Vec<[f64; 2]> {
        self.buf
            .range(from - self.base..=to - self.base)
            .map(|s| s.q)
            .collect()
    }

    /// Mean angles of the samples `from..=to` (global indices), without collecting them.
    pub(super) fn mean_posture(&self, from: usize, to: usize) -> [f64; 2] {
        let sum = self
            .buf
            .range(from - self.base..=to - self.base)
            .fold([0.0; 2], |acc, s| [acc[0] + s.q[0], acc[1] + s.q[1]]);
        let n = (to + 1 - from) as f64;
        [sum[0] / n, sum[1] / n]
    }

    /// Mean sampling interval so far (s), once two samples have been seen.
    pub(super) fn sampling_interval(&self) -> Option<f64> {
        self.dt.filter(|dt| dt.is_finite() && *dt > 0.0)
    }

    /// Half-width of the smoothing window (s): `speed_window / 2`, widened to hold
    /// `min_window_samples` at the measured sampling interval.
    pub(super) fn half(&self) -> f64 {
        let by_count =
            0.5 * (self.settings.min_window_samples as f64 - 1.0) * self.dt.unwrap_or(0.0);
        (0.5 * self.settings.speed_window).max(by_count)
    }

    /// Feeds one sample; returns the segments it completed, or why it was dropped (a drop
    /// changes nothing but the counters).
    pub fn push<S: AsRef<str>>(
        &mut self,
        input: &JointInput<'_, S>,
    ) -> Result<Vec<Segment>, DropReason> {
        let (x, t) = match self.check(input) {
            Ok(ok) => ok,
            Err(reason) => {
                *self.stats.dropped.entry(reason.kind()).or_insert(0) += 1;
                return Err(reason);
            }
        };
        let mut out = Vec::new();
        if let Some(last) = self.last_t {
            let step = t - last;
            if step > self.settings.max_gap {
                self.stats.gaps += 1;
                let reason = format!(
                    "stream gap of {:.3} s (max_gap {:.3} s) before the movement came to rest",
                    step, self.settings.max_gap
                );
                self.flush(&reason, &mut out);
                self.base += self.buf.len();
                self.buf.clear();
                self.next_fit = self.base;
                self.floor = self.base;
                self.floor_t = f64::NAN;
                self.previous = None;
            } else {
                self.dt = Some(match self.dt {
                    Some(dt) => 0.95 * dt + 0.05 * step,
                    None => step,
                });
            }
        }
        if self.floor_t.is_nan() {
            self.floor_t = t;
        }
        self.last_t = Some(t);
        self.stats.accepted += 1;
        self.buf.push_back(Sample {
            t,
            q: x.q,
            v: x.v,
            speed: f64::NAN,
            fit: Fit::default(),
        });
        let half = self.half();
        while self.next_fit < self.base + self.buf.len() {
            let j = self.next_fit - self.base;
            if t < self.buf[j].t + half {
                break;
            }
            self.fit_and_step(j, &mut out);
        }
        self.trim();
        Ok(out)
    }

    /// Ends the stream: completes pending samples, then closes a movement in progress (as a
    /// normal segment if it had come to rest, else rejected).
    pub fn finish(&mut self) -> Vec<Segment> {
        let mut out = Vec::new();
        self.flush("stream ended before the movement came to rest", &mut out);
        out
    }

    fn check<S: AsRef<str>>(
        &self,
        input: &JointInput<'_, S>,
    ) -> Result<(Extracted, f64), DropReason> {
        let t = input.t;
        if !t.is_finite() {
            return Err(DropReason::BadTime { t });
        }
        let x = extract(&self.settings.joint_names, input)?;
        if let Some(last) = self.last_t {
            if t <= last {
                return Err(DropReason::TimeNotIncreasing { t, last });
            }
        }
        Ok((x, t))
    }

    fn flush(&mut self, reason: &str, out: &mut Vec<Segment>) {
        while self.next_fit < self.base + self.buf.len() {
            let j = self.next_fit - self.base;
            self.fit_and_step(j, out);
        }
        if let Phase::Moving(m) = self.phase {
            let last = self.base + self.buf.len() - 1;
            match m.still_since {
                Some(s) if s < last => self.close(m, last, out),
                _ => self.reject_open(m, last, reason.to_string(), out),
            }
        }
        self.phase = Phase::Rest;
    }

    fn fit_and_step(&mut self, j: usize, out: &mut Vec<Segment>) {
        let half = self.half();
        self.buf[j].fit = window_fit(&self.buf, j, half);
        self.buf[j].speed = window_speed(&self.buf, j, half);
        self.next_fit += 1;
        self.step(self.base + j, out);
    }

    /// Mean angles over the rest samples in `[t_j - half - rest_window, t_j - half)` from
    /// the floor on, with their count and the first one's global index.
    fn rest_reference(&self, j: usize) -> Option<([f64; 2], usize, usize)> {
        let half = self.half();
        let tj = self.buf[j].t;
        let (from, to) = (tj - half - self.settings.rest_window, tj - half);
        let lo = self.floor.max(self.base) - self.base;
        let mut sum = [0.0; 2];
        let (mut n, mut first) = (0, None);
        for (i, s) in self.buf.range(lo..j).enumerate() {
            if s.t >= from && s.t < to {
                first.get_or_insert(lo + i);
                sum[0] += s.q[0];
                sum[1] += s.q[1];
                n += 1;
            }
        }
        let first = first?;
        (n >= 3).then(|| ([sum[0] / n as f64, sum[1] / n as f64], n, self.base + first))
    }

    fn step(&mut self, g: usize, out: &mut Vec<Segment>) {
        let j = g - self.base;
        let Sample { t, speed, fit, .. } = self.buf[j];
        match self.phase {
            Phase::Rest => {
                if j > 0 && j + 1 < self.buf.len() {
                    let b = &self.buf;
                    self.noise.push(residual(
                        [b[j - 1].t, b[j].t, b[j + 1].t],
                        [b[j - 1].q, b[j].q, b[j + 1].q],
                    ));
                }
                let (Some(sigma), Some((mean, n, first))) = (self.sigma(), self.rest_reference(j))
                else {
                    return;
                };
                let z = fit.level_sigmas(mean, n, sigma);
                if z > self.settings.onset_sigmas || speed > self.settings.onset_speed {
                    self.phase = Phase::Moving(Motion {
                        detect: g,
                        rest_mean: mean,
                        rest_samples: n,
                        rest_first: first,
                        peak: speed,
                        still_since: None,
                        flicker: None,
                    });
                }
            }
            Phase::Moving(mut m) => {
                m.peak = m.peak.max(speed);
                // How long the still run has held: its samples' span, and for a movement fast
                // for the noise (which stops when it is seen still) one sampling interval
                // more, the time its samples stand for (at 30 Hz, 3 still samples hold a
                // 75 ms stop: a 150 ms pause between two movements shows no more).
                let held = |since: usize, at: f64| {
                    let span = at - self.buf[since - self.base].t;
                    match self.fast(m.peak, g) {
                        true => span + self.sampling_interval().unwrap_or(0.0),
                        false => span,
                    }
                };
                // How long the current still run had held at the previous sample.
                let held_before = m.still_since.map(|since| held(since, self.buf[j - 1].t));
                // Early in the still run of a movement fast for the noise (before the run has
                // held `offset_hold`): the still test allows STILL_RUN_HYSTERESIS times
                // `still_sigmas`, and one non-still sample does not end the run.
                let early = self.fast(m.peak, g)
                    && held_before.is_some_and(|h| h < self.settings.offset_hold);
                let sigmas = match early {
                    true => STILL_RUN_HYSTERESIS * self.settings.still_sigmas,
                    false => self.settings.still_sigmas,
                };
                let still = self.is_still(j, &fit, speed, m.peak, sigmas);
                match (still, m.still_since) {
                    // Came to rest and has stayed long enough for the final rest to be
                    // measured (`offset_hold + rest_window`): close.
                    (true, Some(since))
                        if held(since, t)
                            >= self.settings.offset_hold + self.settings.rest_window =>
                    {
                        // A rest that still creeps (its first and last thirds differ
                        // beyond the noise) and slows down is the movement's slow end, not
                        // the final rest yet: start the still run again from its last
                        // third. One that speeds up is the next movement's slow start:
                        // close (the final rest ends where that one begins).
                        match self.creep(since, g) {
                            Creep::SlowEnd { last_third } => {
                                m.still_since = Some(last_third);
                                m.flicker = m.flicker.filter(|&f| f > last_third)
                            }
                            Creep::NextStarted if self.stopped_short(&m, since, g) => {
                                m.end_still_run()
                            }
                            Creep::Rest | Creep::NextStarted => {
                                self.close(m, g, out);
                                return;
                            }
                        }
                    }
                    (true, since) => m.still_since = Some(since.unwrap_or(g)),
                    // The sample after a let-through non-still one is not still either:
                    // the rest ended before that one, too short to close on.
                    (false, Some(_)) if m.flicker.is_some_and(|f| f + 1 == g) => m.end_still_run(),
                    // The rest ends: close on it if it lasted `offset_hold` and did not
                    // stop short of the bar on its way there, else the movement goes on.
                    (false, Some(since))
                        if held_before.is_some_and(|h| h >= self.settings.offset_hold)
                            && !self.stopped_short(&m, since, g - 1) =>
                    {
                        self.close(m, g - 1, out);
                        return;
                    }
                    // One non-still sample in the still run of a fast movement (which has
                    // stopped when it is seen still) before the run has held `offset_hold`
                    // is noise (a 3-sigma test on every sample of a pause lets some through):
                    // the run goes on. A second one in a row ends it (arm above).
                    (false, Some(_)) if m.flicker.is_none() && early => m.flicker = Some(g),
                    (false, _) => m.end_still_run(),
                }
                self.phase = Phase::Moving(m);
                // Closed segments are held to max_duration by the duration test.
                let t_detect = self.buf[m.detect - self.base].t;
                if t - t_detect > OPEN_DURATION_FACTOR * self.settings.max_duration {
                    let reason = format!(
                        "duration test: movement still going after {:.2} s ({OPEN_DURATION_FACTOR} x max_duration {:.2} s)",
                        t - t_detect,
                        self.settings.max_duration
                    );
                    self.reject_open(m, g, reason, out);
                }
            }
        }
    }

    /// Still: below the `offset_speed` cap and, on every joint, a slope within `sigmas`
    /// standard deviations of the noise (`still_sigmas`, or more early in a still run) on
    /// the centred window and on a trailing window whose length makes the slope's noise a
    /// tenth of the movement's peak speed (capped by `settle_window`), so that the slow end
    /// of a slow movement is not taken as rest.
    fn is_still(&self, j: usize, fit: &Fit, speed: f64, peak: f64, sigmas: f64) -> bool {
        let Some(sigma) = self.sigma() else {
            return false;
        };
        let st = &self.settings;
        if speed >= st.offset_speed || fit.slope_sigmas(sigma) >= sigmas {
            return false;
        }
        let dt = self.dt.unwrap_or(0.01);
        let s = sigma[0].max(sigma[1]);
        let w = (s * (12.0 * dt).sqrt() * 10.0 / peak.max(1e-9)).powf(2.0 / 3.0);
        let w = w.clamp(2.0 * self.half(), st.settle_window.max(2.0 * self.half()));
        let tj = self.buf[j].t;
        let lo_bound = self.floor.max(self.base) - self.base;
        let mut lo = j;
        while lo > lo_bound && tj - self.buf[lo - 1].t <= w {
            lo -= 1;
        }
        if j - lo < 2 {
            return true;
        }
        line_fit(&self.buf, lo, j, tj).slope_sigmas(sigma) < sigmas
    }

    /// Whether the still run `from..=to` is a rest: it creeps when the means of its first
    /// and last thirds differ by more than `creep_sigmas` standard deviations on some
    /// joint. Creeping that slows down (the first step, first to middle third, is the
    /// larger) is the slow end of the movement; creeping that speeds up is the slow start
    /// of the next movement after a rest.
    fn creep(&self, from: usize, to: usize) -> Creep {
        let Some(sigma) = self.sigma() else {
            return Creep::Rest;
        };
        let n = to + 1 - from;
        let third = n / 3;
        if third < 2 {
            return Creep::Rest;
        }
        let mean = |a: usize| self.mean_posture(a, a + third - 1);
        let (first, middle, last) = (mean(from), mean(from + third), mean(to + 1 - third));
        let sd = (2.0 / third as f64).sqrt();
        let z = |a: [f64; 2], b: [f64; 2]| {
            (0..2)
                .map(|k| (b[k] - a[k]).abs() / (sigma[k] * sd))
                .fold(0.0, f64::max)
        };
        if z(first, last) <= self.settings.creep_sigmas {
            Creep::Rest
        } else if z(middle, last) > z(first, middle) {
            Creep::NextStarted
        } else {
            Creep::SlowEnd {
                last_third: to + 1 - third,
            }
        }
    }

    /// Drops samples nobody can need any more: at rest, those older than the longest
    /// movement plus the windows (refinement looks back at most that far).
    fn trim(&mut self) {
        if !matches!(self.phase, Phase::Rest) {
            return;
        }
        let Some(newest) = self.buf.back().map(|s| s.t) else {
            return;
        };
        let st = &self.settings;
        let keep = st.max_duration + st.settle_window + st.rest_window + 4.0 * self.half();
        while self.buf.len() > 2
            && newest - self.buf[0].t > keep
            && self.base + 1 < self.next_fit.saturating_sub(1)
        {
            self.buf.pop_front();
            self.base += 1;
        }
    }
}
