//! Refining a movement's boundaries once it has closed: where exactly it left its first
//! rest and reached its last one ([`super::boundary`] fits the departure), and where its
//! final rest ends when the next movement began early.
//!
//! Each fitted boundary has two times ([`Departure`]): the segmenter decides (rest before,
//! continuation, duration, pointing test) on the one its tests were measured on, and
//! publishes the best fit, which [`Published`] keeps for the segment.

use super::boundary::{fit_departure, last_at_rest, nearest, speed_offset, speed_onset, Departure};
use super::close::Motion;
use super::profile;
use super::segmenter::Segmenter;
use std::collections::BTreeMap;

/// Progress of the postures `q` (up to the farthest one, last) away from `from`: the
/// projection on the direction to the first posture at least half as far (noise-weighted)
/// as the last, scaled to be 0 at `from` and 1/2 at that posture; and the variance of one
/// sample's progress from joint noise `sigma`. The direction of the
/// departure, not of the whole movement: joint paths curve (an elbow may first move away
/// from its final angle), and a projection on the overall direction can sink at the start.
fn progress(q: &[[f64; 2]], from: [f64; 2], sigma: [f64; 2]) -> (Vec<f64>, f64) {
    let last = q.last().map_or(0.0, |p| dist2(*p, from, sigma));
    let half = q
        .iter()
        .position(|p| dist2(*p, from, sigma) >= 0.25 * last)
        .unwrap_or(q.len().saturating_sub(1));
    let (d, var) = projection(q, from, q[half], sigma);
    (d.into_iter().map(|x| 0.5 * x).collect(), 0.25 * var)
}

/// The postures `q` projected on the line from `from` to `toward`, noise-weighted (each
/// joint by `1 / sigma^2`) and scaled to be 0 at `from` and 1 at `toward`, and the
/// variance of one sample's projection from joint noise `sigma`: `1 / norm` with `norm` the
/// squared distance from `from` to `toward` in noise units (`Var(sum_j u_j e_j) / norm^2`
/// with `u_j = (toward_j - from_j) / sigma_j^2` and `Var(e_j) = sigma_j^2`).
fn projection(
    q: &[[f64; 2]],
    from: [f64; 2],
    toward: [f64; 2],
    sigma: [f64; 2],
) -> (Vec<f64>, f64) {
    let u = [
        (toward[0] - from[0]) / (sigma[0] * sigma[0]),
        (toward[1] - from[1]) / (sigma[1] * sigma[1]),
    ];
    let norm = (toward[0] - from[0]) * u[0] + (toward[1] - from[1]) * u[1];
    let d = q
        .iter()
        .map(|p| ((p[0] - from[0]) * u[0] + (p[1] - from[1]) * u[1]) / norm)
        .collect();
    (d, 1.0 / norm)
}

/// The progress of the departure `q` (up to the farthest posture, last) from `from`
/// ([`progress`]), with the index of the posture it runs to. A path that is not one
/// departure is cut to its first one, when its progress goes beyond its noise
/// ([`SINK_SIGMAS`]) the wrong way:
/// - below the start: the path first went the other way (a DOC optimum that swings back
///   before reaching out, an overshoot seen from the final rest), and the departure is
///   that first swing, up to its extreme;
/// - back down after a maximum: the path turned back (a return and the pointing movement
///   after it, seen from the final rest, whose start on the bar is farther in joint space
///   than the pause between them), and the departure runs to that maximum.
fn departure(q: &[[f64; 2]], from: [f64; 2], sigma: [f64; 2]) -> (usize, Vec<f64>, f64) {
    let mut far = q.len() - 1;
    loop {
        let (d, var) = progress(&q[..=far], from, sigma);
        let beyond = SINK_SIGMAS * var.sqrt();
        let by = |a: &(usize, &f64), b: &(usize, &f64)| a.1.total_cmp(b.1);
        let low = d
            .iter()
            .enumerate()
            .min_by(by)
            .map_or((0, 0.0), |(i, &v)| (i, v));
        let high = d
            .iter()
            .enumerate()
            .max_by(by)
            .map_or((0, 0.0), |(i, &v)| (i, v));
        if low.0 > 0 && low.0 < far && low.1 < -beyond {
            far = low.0;
        } else if high.0 > 0 && high.0 < far && high.1 - d[far] > beyond {
            far = high.0;
        } else {
            return (far, d, var);
        }
    }
}

/// A progress this many of its noise standard deviations below the start is a path that
/// first went the other way ([`departure`]).
const SINK_SIGMAS: f64 = 6.0;

/// Squared distance of the postures `p` and `from` in noise units.
fn dist2(p: [f64; 2], from: [f64; 2], sigma: [f64; 2]) -> f64 {
    ((p[0] - from[0]) / sigma[0]).powi(2) + ((p[1] - from[1]) / sigma[1]).powi(2)
}

/// Index of the posture farthest from `from` in noise units.
fn farthest(q: &[[f64; 2]], from: [f64; 2], sigma: [f64; 2]) -> usize {
    let dist = |i: usize| dist2(q[i], from, sigma);
    (0..q.len())
        .max_by(|&a, &b| dist(a).total_cmp(&dist(b)))
        .unwrap_or(0)
}

pub(super) fn mean(q: &[[f64; 2]]) -> [f64; 2] {
    let n = q.len().max(1) as f64;
    [
        q.iter().map(|p| p[0]).sum::<f64>() / n,
        q.iter().map(|p| p[1]).sum::<f64>() / n,
    ]
}

/// The final rest of a movement: from its first sample `from` (global index), its mean
/// posture over `samples` samples.
#[derive(Debug, Clone, Copy)]
pub(super) struct FinalRest {
    pub from: usize,
    pub mean: [f64; 2],
    pub samples: usize,
}

/// A refined boundary: the decided sample (global index), the published one, and the
/// published time when a fit placed it between samples (the departure fit's time, within
/// half a sampling interval of the published sample).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct Bound {
    pub decided: usize,
    pub published: usize,
    pub time: Option<f64>,
}

impl Bound {
    /// A boundary placed on the sample `g` (global index), decided and published alike.
    fn at(g: usize) -> Self {
        Self {
            decided: g,
            published: g,
            time: None,
        }
    }
}

/// The published boundary (global index, fitted time) of each fitted decision boundary,
/// onsets and offsets apart; a boundary not fitted (clean data, a fallback, a clamp) is
/// its own sample.
#[derive(Debug, Clone, Default)]
pub(crate) struct Published {
    onsets: BTreeMap<usize, (usize, Option<f64>)>,
    offsets: BTreeMap<usize, (usize, Option<f64>)>,
}

/// The published boundaries of a segment: samples (global indices) and, where a fit placed
/// them between samples, times.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct Bounds {
    pub on: usize,
    pub off: usize,
    pub on_time: Option<f64>,
    pub off_time: Option<f64>,
}

impl Published {
    /// The published boundaries of a segment decided as `on..=off`: the decided ones (on
    /// their samples) when the published would not keep the onset before the offset.
    pub fn bounds(&self, on: usize, off: usize) -> Bounds {
        let (p_on, on_time) = self.onsets.get(&on).copied().unwrap_or((on, None));
        let (p_off, off_time) = self.offsets.get(&off).copied().unwrap_or((off, None));
        if p_on < p_off {
            Bounds {
                on: p_on,
                off: p_off,
                on_time,
                off_time,
            }
        } else {
            Bounds {
                on,
                off,
                on_time: None,
                off_time: None,
            }
        }
    }

    /// Forgets boundaries before the global index `first` (samples no longer buffered).
    pub fn forget_before(&mut self, first: usize) {
        self.onsets = self.onsets.split_off(&first);
        self.offsets = self.offsets.split_off(&first);
    }
}

impl Segmenter {
    /// Notes the published boundary of the decided onset (or offset) `b.decided`, and
    /// returns that.
    fn note(&self, onset: bool, b: Bound) -> usize {
        let mut p = self.published.borrow_mut();
        let map = if onset { &mut p.onsets } else { &mut p.offsets };
        map.insert(b.decided, (b.published, b.time));
        b.decided
    }

    /// [`fit_departure`] on the samples `t`, `q` up to `far` leaving the posture `from`
    /// (the stream reversed for an offset).
    fn departure_fit(
        &self,
        t: &[f64],
        q: &[[f64; 2]],
        far: usize,
        from: [f64; 2],
        sigma: [f64; 2],
        explains: bool,
    ) -> Option<Departure> {
        let (far, d, var) = departure(&q[..=far], from, sigma);
        fit_departure(
            &t[..=far],
            &d,
            self.smooth_samples(),
            var,
            explains,
            self.settings.boundary_shape,
        )
    }

    /// Half-width in samples of the smoothing used to locate the rise.
    fn smooth_samples(&self) -> usize {
        let dt = self.sampling_interval().unwrap_or(0.01);
        ((self.half() / dt).round() as usize).max(1)
    }

    /// Refined onset (global index) of a movement whose samples run to `until`; `end_rest`
    /// is the final rest's mean posture when it came to rest.
    pub(super) fn onset(&self, m: &Motion, until: usize, end_rest: Option<[f64; 2]>) -> usize {
        self.note(true, self.onsets(m, until, end_rest))
    }

    /// The decided and the published onset (see [`Self::onset`]).
    fn onsets(&self, m: &Motion, until: usize, end_rest: Option<[f64; 2]>) -> Bound {
        let lo = self.rest_start(m);
        let (t, q): (Vec<f64>, Vec<[f64; 2]>) = self
            .buf
            .range(lo - self.base..=until - self.base)
            .map(|s| (s.t, s.q))
            .unzip();
        let sigma = self.sigma().unwrap_or([1e-3; 2]);
        if let Some(eps) = self.clean_eps() {
            let dev: Vec<f64> = q
                .iter()
                .map(|p| {
                    (p[0] - m.rest_mean[0])
                        .abs()
                        .max((p[1] - m.rest_mean[1]).abs())
                })
                .collect();
            if let Some(k) = last_at_rest(&dev, eps) {
                return Bound::at(lo + k);
            }
        }
        let far = end_rest.map_or_else(
            || farthest(&q, m.rest_mean, sigma),
            |e| {
                // Up to the first sample closest to the end posture.
                farthest(&q, m.rest_mean, sigma).min(nearest_posture(&q, e, sigma))
            },
        );
        if far > 0 {
            let explains = end_rest.is_none_or(|e| self.min_jerk_explains(m, until, e));
            if let Some(dep) = self.departure_fit(&t, &q, far, m.rest_mean, sigma, explains) {
                return indices(dep, 1.0, |t0| lo + nearest(&t, t0));
            }
        }
        let speed: Vec<f64> = self
            .buf
            .range(lo - self.base..=m.detect - self.base)
            .map(|s| s.speed)
            .collect();
        let near = self
            .settings
            .rest_speed
            .max(self.settings.rest_fraction * m.peak);
        Bound::at(lo + speed_onset(&speed, speed.len() - 1, near))
    }

    /// Whether a symmetric minimum-jerk profile explains the whole movement `m`, from its
    /// rest before to `until` in its final rest of mean posture `end_rest`
    /// ([`profile::min_jerk_explains`] on the progress along the straight line between the
    /// two rests, noise-weighted): when it does not, the published boundaries take the
    /// departure fit's best shape with no preference for minimum jerk.
    fn min_jerk_explains(&self, m: &Motion, until: usize, end_rest: [f64; 2]) -> bool {
        let Some(sigma) = self.sigma() else {
            return true;
        };
        let (t, q): (Vec<f64>, Vec<[f64; 2]>) = self
            .buf
            .range(self.rest_start(m) - self.base..=until - self.base)
            .map(|s| (s.t, s.q))
            .unzip();
        let (d, var) = projection(&q, m.rest_mean, end_rest, sigma);
        if !var.is_finite() || var <= 0.0 {
            return true;
        }
        profile::min_jerk_explains(&t, &d, var)
    }

    /// First sample (global index) of the rest before the movement `m`: from the floor (the
    /// previous movement's offset) or the rest reference on, after the last sample before
    /// the detection whose smoothed posture is more than `still_sigmas` from the rest
    /// posture, so that the tail of a previous movement (an offset placed early, a short
    /// pause) is not taken for the start of this one.
    fn rest_start(&self, m: &Motion) -> usize {
        let lo = m.rest_first.max(self.floor).max(self.base);
        let Some(sigma) = self.sigma() else {
            return lo;
        };
        let z = |g: usize| {
            self.buf[g - self.base]
                .fit
                .level_sigmas(m.rest_mean, m.rest_samples, sigma)
        };
        let limit = self.settings.still_sigmas;
        // Back from the detection into the rest, then on to the previous tail, if any.
        let mut g = m.detect;
        while g > lo && z(g) > limit {
            g -= 1;
        }
        while g > lo && z(g) <= limit {
            g -= 1;
        }
        if g > lo {
            g + 1
        } else {
            lo
        }
    }

    /// Refined offset (global index) between the onset `on` and the end of rest `until`,
    /// with the final rest `rest`: never before the last posture clearly away from the
    /// final rest ([`Self::last_away`]).
    pub(super) fn offset(&self, m: &Motion, on: usize, until: usize, rest: &FinalRest) -> usize {
        let away = self.last_away(on, rest.from, rest.mean, rest.samples);
        let b = self.fitted_offsets(m, on, until, rest.mean);
        let published = b.published.max(away);
        self.note(
            false,
            Bound {
                decided: b.decided.max(away),
                published,
                time: b.time.filter(|_| published == b.published),
            },
        )
    }

    /// The decided and the published offset from the posture alone (see [`Self::offset`]).
    fn fitted_offsets(&self, m: &Motion, on: usize, until: usize, end_rest: [f64; 2]) -> Bound {
        let (t, q): (Vec<f64>, Vec<[f64; 2]>) = self
            .buf
            .range(on - self.base..=until - self.base)
            .map(|s| (s.t, s.q))
            .unzip();
        let sigma = self.sigma().unwrap_or([1e-3; 2]);
        let rt: Vec<f64> = t.iter().rev().map(|x| -x).collect();
        let rq: Vec<[f64; 2]> = q.iter().rev().copied().collect();
        if let Some(eps) = self.clean_eps() {
            let dev: Vec<f64> = rq
                .iter()
                .map(|p| (p[0] - end_rest[0]).abs().max((p[1] - end_rest[1]).abs()))
                .collect();
            if let Some(k) = last_at_rest(&dev, eps) {
                return Bound::at(until - k);
            }
        }
        let far = farthest(&rq, end_rest, sigma);
        if far > 0 {
            let explains = self.min_jerk_explains(m, until, end_rest);
            if let Some(dep) = self.departure_fit(&rt, &rq, far, end_rest, sigma, explains) {
                return indices(dep, -1.0, |t0| until - nearest(&rt, t0));
            }
        }
        let from = m
            .still_since
            .unwrap_or(until)
            .saturating_sub(on)
            .min(t.len() - 1);
        let speed: Vec<f64> = self
            .buf
            .range(on - self.base..=until - self.base)
            .map(|s| s.speed)
            .collect();
        let near = self
            .settings
            .rest_speed
            .max(self.settings.rest_fraction * m.peak);
        let back = speed_offset(&speed, from.saturating_sub(self.smooth_samples()), near);
        Bound::at(on + back)
    }

    /// The last sample (global index) in `on..=until` (up to the start of the still run
    /// that closed the movement: later samples may belong to the next one) whose smoothed
    /// posture is more than `onset_sigmas` from the final rest's mean `end_rest` (over
    /// `rest_samples` samples): the movement cannot have ended before it (`on` when there
    /// is none, or for clean data, whose boundaries are exact).
    fn last_away(&self, on: usize, until: usize, end_rest: [f64; 2], rest_samples: usize) -> usize {
        let Some(sigma) = self.sigma().filter(|_| self.clean_eps().is_none()) else {
            return on;
        };
        (on..=until)
            .rev()
            .find(|&g| {
                self.buf[g - self.base]
                    .fit
                    .level_sigmas(end_rest, rest_samples, sigma)
                    > self.settings.onset_sigmas
            })
            .unwrap_or(on)
    }

    /// End (global index) of the final rest `still..=until`: when the movement closed
    /// because the next one began, the still run's last samples may already belong to
    /// that one (its slow start reads as still): the rest ends at the last sample whose
    /// smoothed posture is within `still_sigmas` of the mean of the run's first half.
    pub(super) fn settled_end(&self, still: usize, until: usize) -> usize {
        let n = until + 1 - still;
        let Some(sigma) = self.sigma().filter(|_| self.clean_eps().is_none()) else {
            return until;
        };
        if n < 6 {
            return until;
        }
        let half = n / 2;
        let first = mean(&self.postures(still, still + half - 1));
        let mut g = until;
        while g > still + half
            && self.buf[g - self.base].fit.level_sigmas(first, half, sigma)
                > self.settings.still_sigmas
        {
            g -= 1;
        }
        g
    }
}

/// The boundary of a departure fitted on times `sign` times the stream's (`-1`: fitted
/// backwards from the final rest); `index` maps a fitted time to a global index.
fn indices(dep: Departure, sign: f64, index: impl Fn(f64) -> usize) -> Bound {
    Bound {
        decided: index(dep.kept),
        published: index(dep.best),
        time: Some(sign * dep.best),
    }
}

/// Index of the posture nearest to `p` in noise units.
fn nearest_posture(q: &[[f64; 2]], p: [f64; 2], sigma: [f64; 2]) -> usize {
    let dist = |i: usize| dist2(q[i], p, sigma);
    (0..q.len())
        .min_by(|&a, &b| dist(a).total_cmp(&dist(b)))
        .unwrap_or(0)
}

#[cfg(test)]
mod tests {
    use super::super::boundary::min_jerk;
    use super::*;

    /// Postures along `path(s)` for `s` = minimum-jerk progress over 101 samples.
    fn along(path: impl Fn(f64) -> [f64; 2]) -> Vec<[f64; 2]> {
        (0..=100)
            .map(|i| path(min_jerk(i as f64 / 100.0)))
            .collect()
    }

    const SIGMA: [f64; 2] = [1e-3; 2];

    #[test]
    fn a_straight_departure_runs_to_its_farthest_posture() {
        let q = along(|s| [0.2 * s, -0.1 * s]);
        let (far, d, _) = departure(&q, [0.0, 0.0], SIGMA);
        assert_eq!(far, 100);
        assert!(d.windows(2).all(|w| w[1] >= w[0] - 1e-12), "{d:?}");
    }

    #[test]
    fn a_countermovement_is_cut_at_the_extreme_of_its_first_swing() {
        // The elbow first swings back by 0.04 rad (to s = 0.2), then on to -0.16 rad (the
        // shape of bench session 18000250): the departure is the first swing.
        let q = along(|s| {
            let elbow = if s < 0.2 {
                0.2 * s
            } else {
                0.04 - 0.25 * (s - 0.2)
            };
            [0.05 * s, elbow]
        });
        let (far, d, var) = departure(&q, [0.0, 0.0], SIGMA);
        let swing = (0..q.len())
            .max_by(|&a, &b| q[a][1].total_cmp(&q[b][1]))
            .expect("the swing's extreme");
        assert!(far.abs_diff(swing) <= 1, "far {far}, swing extreme {swing}");
        let low = d.iter().copied().fold(f64::INFINITY, f64::min);
        assert!(low > -6.0 * var.sqrt(), "still sinks: {low}");
    }

    #[test]
    fn a_path_that_turns_back_is_cut_at_its_turn() {
        // Out to (0.1, 0.1) and back towards the start, ending at (0.15, -0.15): farther
        // from the start in joint space than the turn, as the start of a return is from
        // the end of the pointing movement after it.
        let q = along(|s| {
            if s < 0.5 {
                [0.2 * s, 0.2 * s]
            } else {
                [0.1 + 0.1 * (s - 0.5), 0.1 - 0.5 * (s - 0.5)]
            }
        });
        let (far, _, _) = departure(&q, [0.0, 0.0], SIGMA);
        let turn = (0..q.len())
            .max_by(|&a, &b| q[a][1].total_cmp(&q[b][1]))
            .expect("turn");
        assert!(far.abs_diff(turn) <= 2, "far {far}, turn {turn}");
    }
}
