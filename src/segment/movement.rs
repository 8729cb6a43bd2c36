//! What the segmenter hands out: one detected movement with the rests around it, and
//! counters.

use super::input::DropKind;
use super::verdict::{PointingCheck, Verdict};
use std::collections::BTreeMap;

/// Longest tail of the rest before the onset a [`Segment`] carries (s).
pub const REST_BEFORE_TAIL_S: f64 = 0.3;

/// The rest before a movement's onset.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct RestPosture {
    /// Mean angles (rad) over the rest samples: the prior of the start posture `q_0`.
    pub mean: [f64; 2],
    /// Number of rest samples averaged.
    pub samples: usize,
    /// Time at rest before the onset (s), since the previous movement or the stream start.
    pub duration: f64,
}

/// One detected movement: its samples from the refined onset to the refined offset.
#[derive(Debug, Clone, PartialEq)]
pub struct Segment {
    /// Sequential, from 0, over the segmenter's life.
    pub id: u32,
    /// Onset and offset times, in the stream's seconds: the boundary fits' times, within
    /// half a sampling interval of `t[0]` and of the last of `t` (the samples' own times
    /// where no fit placed them, e.g. on clean data).
    pub start: f64,
    pub end: f64,
    pub t: Vec<f64>,
    pub q: Vec<[f64; 2]>,
    /// Largest filtered joint speed (rad/s).
    pub peak_speed: f64,
    /// Fingertip x at the offset (m); the pointing test uses the final rest's mean instead
    /// (`pointing.x_end`).
    pub x_end: f64,
    pub verdict: Verdict,
    /// Measured noise per joint (deg, `joint_names` order) when the segment closed.
    pub noise_deg: [f64; 2],
    /// The rest before the onset (`None` when no rest sample was seen).
    pub rest_before: Option<RestPosture>,
    /// The last samples (at most [`REST_BEFORE_TAIL_S`]) of the rest before the onset
    /// (stream seconds, rad), for fitting the movement's timing; empty when none was seen.
    pub rest_before_t: Vec<f64>,
    pub rest_before_q: Vec<[f64; 2]>,
    /// Samples of the final rest after the offset (stream seconds, rad); empty when the
    /// movement did not come to rest.
    pub rest_after_t: Vec<f64>,
    pub rest_after_q: Vec<[f64; 2]>,
    /// The pointing test's numbers (`None` when the movement did not come to rest).
    pub pointing: Option<PointingCheck>,
    /// The id of the segment this one continues: the one emitted just before it (rejected:
    /// it had not come to rest on the bar), which was the first part of this movement and
    /// which this segment covers from its onset. `None` for a movement of its own.
    pub continues: Option<u32>,
}

impl Default for Segment {
    /// An empty rejected segment; for building segments field by field in tests.
    fn default() -> Self {
        Self {
            id: 0,
            start: 0.0,
            end: 0.0,
            t: Vec::new(),
            q: Vec::new(),
            peak_speed: 0.0,
            x_end: 0.0,
            verdict: Verdict::Rejected("empty segment".to_string()),
            noise_deg: [0.0; 2],
            rest_before: None,
            rest_before_t: Vec::new(),
            rest_before_q: Vec::new(),
            rest_after_t: Vec::new(),
            rest_after_q: Vec::new(),
            pointing: None,
            continues: None,
        }
    }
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
