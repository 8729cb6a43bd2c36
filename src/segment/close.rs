//! Closing a movement: refined boundaries, the checks in order, and the emitted segment.

use super::movement::{RestPosture, Segment, REST_BEFORE_TAIL_S};
use super::refine::{mean, FinalRest};
use super::segmenter::{Phase, Segmenter};
use super::speed::line_fit;
use super::verdict::{pointing_test, PointingCheck, Verdict};

/// A movement in progress.
#[derive(Debug, Clone, Copy)]
pub(super) struct Motion {
    /// Global index of the detection.
    pub detect: usize,
    /// Rest posture before the detection: mean angles, count, first sample's global index.
    pub rest_mean: [f64; 2],
    pub rest_samples: usize,
    pub rest_first: usize,
    /// Largest smoothed speed (rad/s).
    pub peak: f64,
    /// Global index of the first sample of the current still run.
    pub still_since: Option<usize>,
    /// Global index of the one non-still sample the current still run has let through.
    pub flicker: Option<usize>,
}

impl Motion {
    /// Ends the current still run (and the non-still sample it let through).
    pub fn end_still_run(&mut self) {
        self.still_since = None;
        self.flicker = None;
    }
}

/// The last movement closed at rest: where it started and ended (global indices), its peak
/// speed and rest before, and whether it ended on the bar.
#[derive(Debug, Clone, Copy)]
pub(super) struct Previous {
    /// Its segment's id.
    pub id: u32,
    pub on: usize,
    pub off: usize,
    pub peak: f64,
    pub rest: RestPosture,
    pub at_bar: bool,
    /// Whether its rest before was on the bar (it left the bar: a return).
    pub from_bar: bool,
    /// How long it was seen still before it closed, up to where the next movement's slow
    /// start began (s): rest the next movement has before it, however early that one's
    /// refined onset lands.
    pub settled: f64,
    /// Samples of its final rest, from its offset to where it closed (one: it never came
    /// to rest, the offset is the last sample seen still).
    pub final_samples: usize,
    /// Its peak speed over the speed the still test resolves at its offset
    /// ([`Segmenter::speed_ratio`]; 0 without a noise estimate).
    pub speed_ratio: f64,
}

impl Previous {
    /// Whether it came to a stop before the next movement, which then never continues it:
    /// it was fast for the noise (`speed_ratio` above [`STOP_RESOLUTION`]), or the rest
    /// before the next one (`rest` s, as the rest test measures it) times `speed_ratio` is
    /// at least [`STOPPED_STILL`].
    fn stopped(&self, rest: f64) -> bool {
        self.speed_ratio > STOP_RESOLUTION || rest * self.speed_ratio >= STOPPED_STILL
    }
}

/// A movement starting less than this after the previous one's offset (s) continues it
/// when that one never settled and its final rest was its offset sample alone (see
/// [`Segmenter::conclude`]).
const CONTINUATION_GAP: f64 = 0.4;

/// A movement starting less than this after the previous one's offset (s) continues it
/// when that one never settled and the posture moved in between (the drift test: a line
/// through the gap beyond `still_sigmas`): the slow end of a slow movement that the still
/// test took for rest. On the scenario corpus (seeds 1-30, 200 sessions each, every noise
/// level) the 29 drifting gaps of 0.4-0.5 s that were not continued (the limit was 0.4 s)
/// were all inside one movement; from 0.52 s on, drifting gaps were also between two
/// movements.
const DRIFT_GAP: f64 = 0.5;

/// A movement starting less than this after the previous one's offset (s) continues it
/// when that one never settled: half the shortest pause between two movements the
/// segmenter must keep apart (150 ms), too short a gap for the drift test to measure.
const NEAR_STOP_GAP: f64 = 0.075;

/// A movement whose peak speed was more than this many times the speed the still test
/// resolves (see [`Segmenter::resolution`]) came to a stop when it was seen still: the
/// speed of a single movement dips into a still run only when the movement is slow for the
/// noise. On the scenario corpus (seeds 1-22, 200 sessions each) every continued movement
/// that was one movement peaked at most 10.5 times the resolution, while 11 of the 80
/// continued that were two movements peaked at 12.8-76 times it. Such a movement is never
/// continued, and its still run holds one sampling interval longer
/// ([`Segmenter::fast`]).
pub(super) const STOP_RESOLUTION: f64 = 12.0;

/// A movement whose peak speed was `ratio` times the speed the still test resolves came to
/// a stop when the rest before the next one (as the rest test measures it: the gap to the
/// next refined onset, or how long it was seen still, if longer) times `ratio` is at least
/// this (s): the slower a movement is for the noise, the longer its speed can stay under
/// the resolution (at the ratio [`STOP_RESOLUTION`], about 100 ms: `offset_hold` and a
/// sample). On the scenario corpus (seeds 1-24, 200 sessions each, every noise level) the
/// continued movements that were one movement had at most 1.18 s (456 cases), while 14 of
/// the 79 continued that were two had 1.27-3.47 s (an "other" movement resting 0.23-0.5 s,
/// or a gap of 0.23-0.38 s, then a pointing movement); the threshold is midway.
pub(super) const STOPPED_STILL: f64 = 1.22;

impl Segmenter {
    /// Whether the posture moved between the samples `from` and `to` (global indices):
    /// the slope of a line through them is beyond `still_sigmas` of the noise on some
    /// joint, so the stretch was no rest (false with fewer than 4 samples).
    fn drifts(&self, from: usize, to: usize) -> bool {
        let Some(sigma) = self.sigma() else {
            return false;
        };
        if to < from + 3 {
            return false;
        }
        let (lo, hi) = (from - self.base, to - self.base);
        let mid = 0.5 * (self.buf[lo].t + self.buf[hi].t);
        line_fit(&self.buf, lo, hi, mid).slope_sigmas(sigma) > self.settings.still_sigmas
    }

    pub(super) fn close(&mut self, m: Motion, until: usize, out: &mut Vec<Segment>) {
        let still = m.still_since.unwrap_or(until);
        // Seen still up to where the next movement's slow start began.
        let until = self.settled_end(still, until);
        let settled = self.buf[until - self.base].t - self.buf[still - self.base].t;
        let tail = self.postures(still, until);
        let end_rest = mean(&tail);
        let on = self.onset(&m, until, Some(end_rest));
        let rest = FinalRest {
            from: still.max(on),
            mean: end_rest,
            samples: tail.len(),
        };
        let mut off = self.offset(&m, on, until, &rest);
        if off <= on {
            off = still.max(on + 1).min(until);
        }
        match self.pause_split(&m, off, until, end_rest) {
            Some(p) => {
                self.conclude(m, p.first_on, p.off, p.last, p.settled, out);
                self.conclude(p.next, p.on, off, until, settled, out);
            }
            None => self.conclude(m, on, off, until, settled, out),
        }
    }

    /// The checks of a movement `m` refined to `on..=off` whose final rest runs to `until`
    /// (seen still for `settled` s before it closed), and its segment.
    pub(super) fn conclude(
        &mut self,
        m: Motion,
        on: usize,
        off: usize,
        until: usize,
        settled: f64,
        out: &mut Vec<Segment>,
    ) {
        // A movement continues the previous one (that one nearly stopped on its way: the
        // two are one movement, emitted again from the previous onset) when that one neither
        // ended nor started on the bar and there was no rest between them: less than
        // `min_rest` as the rest test measures it (the gap to the refined onset, or how long
        // the previous one was seen still if longer); or, when the previous one did not come
        // to a stop (`Previous::stopped`: fast for the noise, or a rest too long for how slow
        // it was), the refined onset is the previous offset (or the sample after) or less
        // than `min_rest` after it, or the previous one was never seen still for
        // `offset_hold + rest_window` (the slow end of a slow movement reads as still) and
        // the onset is less than NEAR_STOP_GAP after it, less than CONTINUATION_GAP after it
        // and the previous one's final rest was its offset sample alone, or less than
        // DRIFT_GAP after it and the posture moved in the gap. A return (from the bar) is
        // never continued.
        let gap = self.buf[on - self.base].t - self.floor_t;
        let sigma = self.sigma().unwrap_or([0.0; 2]);
        let st = &self.settings;
        // The rest before the onset as the rest test measures it: the gap from the previous
        // offset, or how long the previous movement was seen still, if longer.
        let measured_rest = match self.previous {
            Some(p) if p.off == self.floor => gap.max(p.settled),
            _ => gap,
        };
        let continued = self
            .previous
            .filter(|p| p.off == self.floor && p.on >= self.base && !p.at_bar && !p.from_bar)
            .filter(|p| {
                let touching = on <= self.floor + 1 || gap < st.min_rest;
                let near_stop = || {
                    p.settled < st.offset_hold + st.rest_window
                        && (gap < NEAR_STOP_GAP
                            || (gap < CONTINUATION_GAP && p.final_samples < 2)
                            || (gap < DRIFT_GAP && self.drifts(self.floor, on)))
                };
                measured_rest < st.min_rest
                    || (!p.stopped(measured_rest) && (touching || near_stop()))
            })
            // Together no longer than any movement (bench session 27000206: a slow
            // movement between two postures off the bar and the slow pointing movement
            // after a 0.22 s pause were one detection of 4.4 s, rejected).
            .filter(|p| {
                self.buf[off - self.base].t - self.buf[p.on - self.base].t <= st.max_duration
            });
        let (on, m) = match continued {
            Some(p) => (
                p.on,
                Motion {
                    peak: m.peak.max(p.peak),
                    rest_mean: p.rest.mean,
                    rest_samples: p.rest.samples,
                    ..m
                },
            ),
            None => (on, m),
        };
        let (t_on, t_off) = (self.buf[on - self.base].t, self.buf[off - self.base].t);
        let duration = t_off - t_on;
        let rest_before = continued.map_or(measured_rest, |p| p.rest.duration);
        let rest_q = self.postures(off, until);
        let tol = self.tolerance();
        let check = pointing_test(&self.target, &rest_q, sigma, &tol);
        let start = self.start_check(&m, sigma);
        let from_bar = start.passed();
        let failure = check.and_then(|c| c.failure(self.target.bar_x));
        let verdict = if rest_before < st.min_rest {
            Verdict::Rejected(format!(
                "rest test: only {:.3} s of rest before the onset (min_rest {:.3} s)",
                rest_before, st.min_rest
            ))
        } else if duration > st.max_duration {
            Verdict::Rejected(format!(
                "duration test: movement longer than max_duration {:.2} s",
                st.max_duration
            ))
        } else if duration < st.min_duration {
            Verdict::Rejected(format!(
                "duration test: duration {:.3} s is below min_duration {:.3} s",
                duration, st.min_duration
            ))
        } else if let Some(why) = failure.clone() {
            Verdict::Rejected(why)
        } else if let Some(why) = start.start_failure(self.target.bar_x) {
            Verdict::Rejected(why)
        } else {
            Verdict::Pointing
        };
        let rest_before = RestPosture {
            mean: m.rest_mean,
            samples: m.rest_samples,
            duration: rest_before.max(0.0),
        };
        self.previous = Some(Previous {
            id: self.next_id,
            on,
            off,
            peak: m.peak,
            rest: rest_before,
            at_bar: check.is_some() && failure.is_none(),
            from_bar,
            settled,
            final_samples: rest_q.len(),
            speed_ratio: self.speed_ratio(m.peak, off),
        });
        self.emit(
            on,
            off,
            &m,
            verdict,
            Some(rest_before),
            Some(until),
            check,
            continued.map(|p| p.id),
            out,
        );
        self.floor = off;
        self.floor_t = t_off;
        self.phase = Phase::Rest;
    }

    pub(super) fn reject_open(
        &mut self,
        m: Motion,
        until: usize,
        reason: String,
        out: &mut Vec<Segment>,
    ) {
        let on = self.onset(&m, until, None);
        let rest_before = RestPosture {
            mean: m.rest_mean,
            samples: m.rest_samples,
            duration: (self.buf[on - self.base].t - self.floor_t).max(0.0),
        };
        self.emit(
            on,
            until,
            &m,
            Verdict::Rejected(reason),
            Some(rest_before),
            None,
            None,
            None,
            out,
        );
        self.floor = until;
        self.floor_t = self.buf[until - self.base].t;
        self.previous = None;
        self.phase = Phase::Rest;
    }

    /// The time of a boundary on the sample `g` (global index): its fitted `time`, clamped
    /// to within half the interval to the neighbouring sample on each side (the sample's
    /// own time without a fitted one).
    fn boundary_time(&self, g: usize, time: Option<f64>) -> f64 {
        let j = g - self.base;
        let tg = self.buf[j].t;
        let half_step = |k: Option<usize>| {
            k.and_then(|k| self.buf.get(k))
                .map_or(0.0, |s| 0.5 * (s.t - tg).abs())
        };
        let (before, after) = (half_step(j.checked_sub(1)), half_step(Some(j + 1)));
        time.map_or(tg, |x| x.clamp(tg - before, tg + after))
    }

    #[allow(clippy::too_many_arguments)]
    fn emit(
        &mut self,
        on: usize,
        off: usize,
        m: &Motion,
        verdict: Verdict,
        rest_before: Option<RestPosture>,
        rest_until: Option<usize>,
        pointing: Option<PointingCheck>,
        continues: Option<u32>,
        out: &mut Vec<Segment>,
    ) {
        // Published at the best-fitting boundaries (decided at `on..=off`); the final rest,
        // when it came to rest (up to `rest_until`), runs on from the published offset.
        let bounds = self.published.borrow().bounds(on, off);
        let (on, off) = (bounds.on, bounds.off);
        let (rest_after_t, rest_after_q): (Vec<f64>, Vec<[f64; 2]>) = match rest_until {
            Some(until) => self
                .buf
                .range(off - self.base..=until - self.base)
                .map(|s| (s.t, s.q))
                .unzip(),
            None => Default::default(),
        };
        // The tail of the rest before the onset: from the previous offset on (from the
        // buffer's start when the movement continues an earlier one).
        let lo = if on >= self.floor {
            self.floor.max(self.base)
        } else {
            self.base
        };
        let t_on = self.buf[on - self.base].t;
        let (rest_before_t, rest_before_q): (Vec<f64>, Vec<[f64; 2]>) = self
            .buf
            .range(lo - self.base..on - self.base)
            .filter(|s| s.t >= t_on - REST_BEFORE_TAIL_S)
            .map(|s| (s.t, s.q))
            .unzip();
        let samples = self.buf.range(on - self.base..=off - self.base);
        let t: Vec<f64> = samples.clone().map(|s| s.t).collect();
        let q: Vec<[f64; 2]> = samples.map(|s| s.q).collect();
        let x_end = self.target.fingertip_x(q[q.len() - 1]);
        self.stats.segments += 1;
        match verdict {
            Verdict::Pointing => self.stats.pointing += 1,
            Verdict::Rejected(_) => self.stats.rejected += 1,
        }
        out.push(Segment {
            id: self.next_id,
            start: self.boundary_time(on, bounds.on_time),
            end: self.boundary_time(off, bounds.off_time),
            t,
            q,
            peak_speed: m.peak,
            x_end,
            verdict,
            noise_deg: self.noise_deg().unwrap_or([0.0; 2]),
            rest_before,
            rest_before_t,
            rest_before_q,
            rest_after_t,
            rest_after_q,
            pointing,
            continues,
        });
        self.next_id += 1;
        self.published.borrow_mut().forget_before(self.base);
    }
}
