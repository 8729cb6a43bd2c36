//! A session as phases laid end to end (rests with slow drift, movements), the labels of
//! its movements, and the stream its sensor records.

use super::label::{Label, LabelKind};
use super::movement::Made;
use super::posture::Reach;
use super::sensor::{SensorModel, Stream};
use super::settings::ScenarioSettings;
use super::ScenarioError;
use crate::recording::timeline::{Motion, Phase};
use rand::rngs::StdRng;

/// A rest of `duration` s drifting from `from` to `to` (equal for a still rest).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct Rest {
    pub duration: f64,
    pub from: [f64; 2],
    pub to: [f64; 2],
}

/// One generated session: what happened (phases, labels) and what was recorded (stream).
#[derive(Debug, Clone, PartialEq)]
pub struct Session {
    pub seed: u64,
    pub sensor: SensorModel,
    /// Drift speed at rest (deg/min, largest joint); 0 for none.
    pub drift_deg_per_min: f64,
    /// Phases from time 0 (add `sensor.t0` for stream time).
    pub phases: Vec<Phase>,
    /// Movements in time order, times in stream time.
    pub labels: Vec<Label>,
    pub stream: Stream,
    /// Length of the session (s).
    pub duration: f64,
    /// Time at rest, all rests and pauses together (s).
    pub rest_s: f64,
}

impl Session {
    /// The noise-free angles and velocities at stream time `t` (clamped to the session).
    pub fn truth_at(&self, t: f64) -> ([f64; 2], [f64; 2]) {
        let s = t - self.sensor.t0;
        let k = self
            .phases
            .partition_point(|p| p.start <= s)
            .saturating_sub(1);
        match self.phases.get(k) {
            Some(p) => p.state(s),
            None => ([f64::NAN; 2], [f64::NAN; 2]),
        }
    }
}

/// Share of a movement's duration at either end left out of [`slowest_inside`]: a
/// point-to-point movement slows to rest there.
const INSIDE_MARGIN: f64 = 0.15;

/// Smallest joint speed |dq| (rad/s) of the phase `p` over the middle of its movement
/// `start..end` (session time; [`INSIDE_MARGIN`] of the duration left out at either end),
/// sampled every millisecond.
fn slowest_inside(p: &Phase, start: f64, end: f64) -> f64 {
    let (a, b) = (
        start + INSIDE_MARGIN * (end - start),
        end - INSIDE_MARGIN * (end - start),
    );
    let n = ((b - a) / 1e-3).ceil().max(1.0) as usize;
    (0..=n)
        .map(|i| {
            let (_, v) = p.state(a + (b - a) * i as f64 / n as f64);
            v[0].hypot(v[1])
        })
        .fold(f64::INFINITY, f64::min)
}

/// Lays phases end to end and labels the movements.
pub(super) struct Lay<'a> {
    reach: &'a Reach,
    settings: &'a ScenarioSettings,
    t0: f64,
    pub(super) t: f64,
    phases: Vec<Phase>,
    labels: Vec<Label>,
    rest_s: f64,
    last_rest: f64,
}

impl<'a> Lay<'a> {
    pub(super) fn new(reach: &'a Reach, settings: &'a ScenarioSettings, t0: f64) -> Self {
        Self {
            reach,
            settings,
            t0,
            t: 0.0,
            phases: Vec::new(),
            labels: Vec::new(),
            rest_s: 0.0,
            last_rest: 0.0,
        }
    }

    fn push(&mut self, duration: f64, motion: Motion) {
        // Whole nanoseconds, so that sums of durations do not accumulate rounding.
        let end = ((self.t + duration) * 1e9).round() / 1e9;
        self.phases.push(Phase {
            start: self.t,
            end,
            motion,
        });
        self.t = end;
    }

    pub(super) fn rest(&mut self, Rest { duration, from, to }: Rest) {
        let motion = if from == to {
            Motion::Hold(from)
        } else {
            Motion::Drift { from, to }
        };
        self.push(duration, motion);
        self.rest_s += duration;
        self.last_rest += duration;
    }

    pub(super) fn movement(&mut self, kind: LabelKind, m: Made) {
        let start = self.t + m.idle[0];
        self.push(m.duration, m.motion);
        let end = self.t - m.idle[1];
        let slowest_inside = self
            .phases
            .last()
            .map_or(0.0, |p| slowest_inside(p, start, end));
        let end_offset_m = self.reach.offset(m.q_end);
        let [lo, hi] = self.settings.ambiguous_m;
        let ambiguous =
            kind != LabelKind::Pointing && end_offset_m.abs() >= lo && end_offset_m.abs() < hi;
        self.labels.push(Label {
            id: self.labels.len(),
            kind,
            source: m.source,
            ambiguous,
            start: self.t0 + start,
            end: self.t0 + end,
            q_start: m.q_start,
            q_end: m.q_end,
            travel_deg: m.travel.to_degrees(),
            peak_speed: m.peak_speed,
            start_offset_m: self.reach.offset(m.q_start),
            end_offset_m,
            rest_before: self.last_rest,
            slowest_inside: slowest_inside / m.peak_speed.max(f64::MIN_POSITIVE),
        });
        self.last_rest = 0.0;
    }

    pub(super) fn finish(
        self,
        seed: u64,
        sensor: SensorModel,
        drift_deg_per_min: f64,
        rng: &mut StdRng,
    ) -> Result<Session, ScenarioError> {
        let stream = sensor.sample(&self.phases, self.t, rng)?;
        Ok(Session {
            seed,
            sensor,
            drift_deg_per_min,
            phases: self.phases,
            labels: self.labels,
            stream,
            duration: self.t,
            rest_s: self.rest_s,
        })
    }
}
