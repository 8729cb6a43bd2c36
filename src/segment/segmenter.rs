//! The online segmenter: a state machine over the filtered joint speed.

use super::input::{extract, DropKind, DropReason, JointInput};
use super::settings::{SegmenterSettings, SettingsError};
use super::speed::{window_speed, Sample};
use std::collections::{BTreeMap, VecDeque};

/// Where a pointing movement must end: the vertical bar at `bar_x`, reached by a fingertip
/// on links of lengths `l1`, `l2` (m).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PointingTarget {
    pub l1: f64,
    pub l2: f64,
    pub bar_x: f64,
}

impl PointingTarget {
    /// Fingertip x (m) at joint angles `q` (rad): `l1 cos q1 + l2 cos(q1 + q2)`.
    pub fn fingertip_x(&self, q: [f64; 2]) -> f64 {
        self.l1 * q[0].cos() + self.l2 * (q[0] + q[1]).cos()
    }
}

/// Whether a segment is to be identified.
#[derive(Debug, Clone, PartialEq)]
pub enum Verdict {
    /// Ends on the bar: identify it.
    Pointing,
    /// Not a pointing movement, or unusable; the reason says why.
    Rejected(String),
}

/// One detected movement: its samples from the refined onset to the refined offset.
#[derive(Debug, Clone, PartialEq)]
pub struct Segment {
    /// Sequential, from 0, over the segmenter's life.
    pub id: u32,
    /// Onset and offset times, in the stream's seconds.
    pub start: f64,
    pub end: f64,
    pub t: Vec<f64>,
    pub q: Vec<[f64; 2]>,
    /// Largest filtered joint speed (rad/s).
    pub peak_speed: f64,
    /// Fingertip x at the offset (m).
    pub x_end: f64,
    pub verdict: Verdict,
}

/// Counters over the segmenter's life.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct SegmenterStats {
    pub accepted: u64,
    pub dropped: BTreeMap<DropKind, u64>,
    pub segments: u32,
    pub pointing: u32,
    pub rejected: u32,
    /// Restarts caused by a time gap longer than `max_gap`.
    pub gaps: u32,
}

impl SegmenterStats {
    pub fn dropped_total(&self) -> u64 {
        self.dropped.values().sum()
    }
}

#[derive(Debug, Clone, Copy)]
struct Motion {
    detect: usize,
    rest_before: f64,
    /// Median speed during the rest before (the speed noise floor).
    noise: f64,
    /// Start time of the rest run before the onset.
    rest_from: Option<f64>,
    peak: f64,
    peak_at: usize,
    last_fast: usize,
    below_since: Option<f64>,
}

#[derive(Debug, Clone, Copy)]
enum Phase {
    /// `run`: first and last time of the latest run of samples slower than `offset_speed`;
    /// `in_run`: the latest sample belongs to it.
    Rest {
        run: Option<(f64, f64)>,
        in_run: bool,
    },
    Moving(Motion),
}

/// Online segmentation of a joint stream into movements (sans-IO: samples in, segments out).
///
/// Each accepted sample's speed is known half a speed window later; the state machine then
/// sees it: at rest, an onset is a speed above `onset_speed`; a movement ends when the speed
/// has stayed below `offset_speed` for `offset_hold`. Both ends are then moved to where the
/// speed is near zero, and the segment is checked (rest before it, duration, end on the bar).
#[derive(Debug, Clone)]
pub struct Segmenter {
    settings: SegmenterSettings,
    target: PointingTarget,
    buf: VecDeque<Sample>,
    /// Global index of `buf[0]`.
    base: usize,
    /// Global index of the first sample whose speed is not computed yet.
    next_speed: usize,
    /// Refinement never reaches before this global index (the previous segment's end).
    floor: usize,
    phase: Phase,
    last_t: Option<f64>,
    next_id: u32,
    stats: SegmenterStats,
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
            next_speed: 0,
            floor: 0,
            phase: Phase::Rest {
                run: None,
                in_run: false,
            },
            last_t: None,
            next_id: 0,
            stats: SegmenterStats::default(),
        })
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

    /// Feeds one sample; returns the segments it completed, or why it was dropped (a drop
    /// changes nothing but the counters).
    pub fn push<S: AsRef<str>>(
        &mut self,
        input: &JointInput<'_, S>,
    ) -> Result<Vec<Segment>, DropReason> {
        let checked = self.check(input);
        let (x, t) = match checked {
            Ok(ok) => ok,
            Err(reason) => {
                *self.stats.dropped.entry(reason.kind()).or_insert(0) += 1;
                return Err(reason);
            }
        };
        let mut out = Vec::new();
        if let Some(last) = self.last_t {
            if t - last > self.settings.max_gap {
                self.stats.gaps += 1;
                let reason = format!(
                    "stream gap of {:.3} s (max_gap {:.3} s) before the movement came to rest",
                    t - last,
                    self.settings.max_gap
                );
                self.flush(&reason, &mut out);
                self.base += self.buf.len();
                self.buf.clear();
                self.next_speed = self.base;
                self.floor = self.base;
            }
        }
        self.last_t = Some(t);
        self.stats.accepted += 1;
        self.buf.push_back(Sample {
            t,
            q: x.q,
            v: x.v,
            speed: f64::NAN,
        });
        let half = 0.5 * self.settings.speed_window;
        while self.next_speed < self.base + self.buf.len() {
            let j = self.next_speed - self.base;
            if t < self.buf[j].t + half {
                break;
            }
            self.compute_and_step(j, &mut out);
        }
        self.trim();
        Ok(out)
    }

    /// Ends the stream: completes pending speeds, then closes a movement in progress (as a
    /// normal segment if it was already slowing down, else rejected).
    pub fn finish(&mut self) -> Vec<Segment> {
        let mut out = Vec::new();
        self.flush("stream ended before the movement came to rest", &mut out);
        out
    }

    fn check<S: AsRef<str>>(
        &self,
        input: &JointInput<'_, S>,
    ) -> Result<(super::input::Extracted, f64), DropReason> {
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
        while self.next_speed < self.base + self.buf.len() {
            let j = self.next_speed - self.base;
            self.compute_and_step(j, out);
        }
        if let Phase::Moving(m) = self.phase {
            let last = self.base + self.buf.len() - 1;
            if m.below_since.is_some() && m.last_fast < last {
                self.close(m, last, out);
            } else {
                self.reject_open(m, last, reason.to_string(), out);
            }
        }
        self.phase = Phase::Rest {
            run: None,
            in_run: false,
        };
    }

    fn compute_and_step(&mut self, j: usize, out: &mut Vec<Segment>) {
        let half = 0.5 * self.settings.speed_window;
        let s = window_speed(&self.buf, j, half);
        self.buf[j].speed = s;
        self.next_speed += 1;
        self.step(self.base + j, out);
    }

    fn step(&mut self, g: usize, out: &mut Vec<Segment>) {
        let st = &self.settings;
        let Sample { t, speed: s, .. } = self.buf[g - self.base];
        match &mut self.phase {
            Phase::Rest { run, in_run } => {
                if s >= st.onset_speed {
                    let run = *run;
                    let rest_before = run.map_or(0.0, |(a, b)| b - a);
                    let noise = run.map_or(0.0, |r| self.rest_level(r));
                    let rest_from = run.map(|r| r.0);
                    self.phase = Phase::Moving(Motion {
                        detect: g,
                        rest_before,
                        noise,
                        rest_from,
                        peak: s,
                        peak_at: g,
                        last_fast: g,
                        below_since: None,
                    });
                } else if s < st.offset_speed {
                    match run {
                        Some((_, last)) if *in_run => *last = t,
                        _ => *run = Some((t, t)),
                    }
                    *in_run = true;
                } else {
                    // Between the thresholds: the quiet run ends, but it still counts as
                    // the rest before an onset that follows directly.
                    *in_run = false;
                }
            }
            Phase::Moving(m) => {
                if s > m.peak {
                    m.peak = s;
                    m.peak_at = g;
                }
                if s >= st.offset_speed {
                    m.last_fast = g;
                    m.below_since = None;
                } else {
                    let since = *m.below_since.get_or_insert(t);
                    if t - since >= st.offset_hold {
                        let m = *m;
                        self.close(m, g, out);
                        return;
                    }
                }
                let m = *m;
                let t_detect = self.buf[m.detect - self.base].t;
                if t - t_detect > st.max_duration {
                    let reason =
                        format!("movement longer than max_duration {:.2} s", st.max_duration);
                    self.reject_open(m, g, reason, out);
                }
            }
        }
    }

    /// The "near zero" speed of a movement: `max(rest_speed, rest_fraction * peak)`, and at
    /// least twice the median speed at rest before it, so that noise does not hide it
    /// (the speed of pure noise stays below twice its median ~95 % of the time).
    fn near_zero(&self, m: &Motion) -> f64 {
        self.settings
            .rest_speed
            .max(self.settings.rest_fraction * m.peak)
            .max(2.0 * m.noise)
    }

    /// Median speed over the buffered samples of the rest run `(first, last)` (times).
    fn rest_level(&self, (first, last): (f64, f64)) -> f64 {
        let lo = self.floor.max(self.base) - self.base;
        let mut v: Vec<f64> = self
            .buf
            .range(lo..)
            .filter(|x| x.t >= first && x.t <= last && x.speed.is_finite())
            .map(|x| x.speed)
            .collect();
        if v.is_empty() {
            return 0.0;
        }
        let mid = v.len() / 2;
        *v.select_nth_unstable_by(mid, f64::total_cmp).1
    }

    /// Global index of the refined onset: the last near-zero speed before the detection, or
    /// the slowest sample before it when the speed never gets that low. (Searching back from
    /// the detection, not from the peak, keeps a movement made of sub-movements whole.)
    fn refine_onset(&self, m: &Motion) -> usize {
        let near = self.near_zero(m);
        let lo = self.floor.max(self.base);
        let mut best = m.detect;
        let speed = |g: usize| self.buf[g - self.base].speed;
        for g in (lo..=m.detect).rev() {
            let s = speed(g);
            // Two slow samples in a row, so that one noisy dip does not stop the search.
            if s <= near && (g == lo || speed(g - 1) <= near) {
                return g;
            }
            if s < speed(best) {
                best = g;
            }
        }
        best
    }

    /// Global index of the refined offset: the first near-zero speed after the last fast
    /// sample, or the slowest sample up to `until`.
    fn refine_offset(&self, m: &Motion, until: usize) -> usize {
        let near = self.near_zero(m);
        let mut best = until;
        let speed = |g: usize| self.buf[g - self.base].speed;
        for g in (m.last_fast + 1).min(until)..=until {
            let s = speed(g);
            if s <= near && (g == until || speed(g + 1) <= near) {
                return g;
            }
            if s < speed(best) {
                best = g;
            }
        }
        best
    }

    /// Mean and 3-sigma spread (largest over the joints) of the angles at rest from time
    /// `first` up to half a speed window before the global index `to` (the speed-refined
    /// onset, which may lie a little inside the movement).
    fn rest_posture(&self, first: f64, to: usize) -> Option<([f64; 2], f64)> {
        let lo = self.floor.max(self.base) - self.base;
        let until = self.buf[to - self.base].t - 0.5 * self.settings.speed_window;
        let q: Vec<[f64; 2]> = self
            .buf
            .range(lo..=to - self.base)
            .filter(|x| x.t >= first && x.t <= until)
            .map(|x| x.q)
            .collect();
        if q.len() < 3 {
            return None;
        }
        let n = q.len() as f64;
        let mean = [
            q.iter().map(|v| v[0]).sum::<f64>() / n,
            q.iter().map(|v| v[1]).sum::<f64>() / n,
        ];
        let var = |j: usize| q.iter().map(|v| (v[j] - mean[j]).powi(2)).sum::<f64>() / (n - 1.0);
        Some((mean, 3.0 * var(0).max(var(1)).sqrt()))
    }

    /// With clean angles (rest spread below `precise_rest_noise`), moves the onset to the
    /// last sample still at the rest posture and the offset to the first sample at the final
    /// posture: exact to the sample, where the speed threshold is only near.
    fn refine_on_angles(&self, m: &Motion, on: usize, off: usize, until: usize) -> (usize, usize) {
        let Some((q_rest, spread)) = m.rest_from.and_then(|f| self.rest_posture(f, on)) else {
            return (on, off);
        };
        if spread > self.settings.precise_rest_noise {
            return (on, off);
        }
        let delta = spread + 1e-9;
        let q = |g: usize| self.buf[g - self.base].q;
        let dist = |g: usize, r: [f64; 2]| (q(g)[0] - r[0]).abs().max((q(g)[1] - r[1]).abs());
        let lo = self.floor.max(self.base);
        let mut a = on;
        if dist(a, q_rest) > delta {
            while a > lo && dist(a, q_rest) > delta {
                a -= 1;
            }
        } else {
            while a < m.peak_at && dist(a + 1, q_rest) <= delta {
                a += 1;
            }
        }
        let q_end = q(until);
        let mut b = off;
        if dist(b, q_end) > delta {
            while b < until && dist(b, q_end) > delta {
                b += 1;
            }
        } else {
            while b > m.last_fast + 1 && dist(b - 1, q_end) <= delta {
                b -= 1;
            }
        }
        if a < b {
            (a, b)
        } else {
            (on, off)
        }
    }

    fn close(&mut self, m: Motion, until: usize, out: &mut Vec<Segment>) {
        let on = self.refine_onset(&m);
        let off = self.refine_offset(&m, until);
        let (on, off) = self.refine_on_angles(&m, on, off, until);
        let st = &self.settings;
        let (t_on, t_off) = (self.buf[on - self.base].t, self.buf[off - self.base].t);
        let duration = t_off - t_on;
        let q_end = self.buf[off - self.base].q;
        let x_end = self.target.fingertip_x(q_end);
        let miss = (x_end - self.target.bar_x).abs();
        let verdict = if m.rest_before < st.min_rest {
            Verdict::Rejected(format!(
                "only {:.3} s of rest before the onset (min_rest {:.3} s)",
                m.rest_before, st.min_rest
            ))
        } else if duration > st.max_duration {
            Verdict::Rejected(format!(
                "movement longer than max_duration {:.2} s",
                st.max_duration
            ))
        } else if duration < st.min_duration {
            Verdict::Rejected(format!(
                "duration {:.3} s is below min_duration {:.3} s",
                duration, st.min_duration
            ))
        } else if miss >= st.bar_tolerance {
            Verdict::Rejected(format!(
                "ends with the fingertip at x = {:.3} m, {:.3} m from the bar at {:.3} m \
                 (tolerance {:.3} m): not a pointing movement",
                x_end, miss, self.target.bar_x, st.bar_tolerance
            ))
        } else {
            Verdict::Pointing
        };
        self.emit(on, off, m.peak, verdict, out);
        self.phase = Phase::Rest {
            run: Some((t_off, t_off)),
            in_run: true,
        };
    }

    fn reject_open(&mut self, m: Motion, until: usize, reason: String, out: &mut Vec<Segment>) {
        let on = self.refine_onset(&m);
        self.emit(on, until, m.peak, Verdict::Rejected(reason), out);
        self.phase = Phase::Rest {
            run: None,
            in_run: false,
        };
    }

    fn emit(&mut self, on: usize, off: usize, peak: f64, verdict: Verdict, out: &mut Vec<Segment>) {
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
            start: t[0],
            end: t[t.len() - 1],
            t,
            q,
            peak_speed: peak,
            x_end,
            verdict,
        });
        self.next_id += 1;
        self.floor = off;
    }

    /// Drops samples nobody can need any more: at rest, those older than the longest
    /// movement plus a window (onset refinement looks back at most that far).
    fn trim(&mut self) {
        if !matches!(self.phase, Phase::Rest { .. }) {
            return;
        }
        let Some(newest) = self.buf.back().map(|s| s.t) else {
            return;
        };
        let keep = self.settings.max_duration + self.settings.speed_window;
        while self.buf.len() > 1
            && newest - self.buf[0].t > keep
            && self.base < self.next_speed.saturating_sub(1)
        {
            self.buf.pop_front();
            self.base += 1;
        }
    }
}
