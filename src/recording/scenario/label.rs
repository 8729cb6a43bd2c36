//! The truth of every movement of a session.

use serde::{Deserialize, Serialize};

/// What a movement is, for the score.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum LabelKind {
    /// Ends at rest with the fingertip on the bar: must be detected and accepted.
    Pointing,
    /// From the bar back to a start posture: must not be accepted.
    Return,
    /// Between two postures off the bar: must not be accepted.
    Other,
}

impl LabelKind {
    pub const ALL: [LabelKind; 3] = [LabelKind::Pointing, LabelKind::Return, LabelKind::Other];

    pub fn as_str(self) -> &'static str {
        match self {
            LabelKind::Pointing => "pointing",
            LabelKind::Return => "return",
            LabelKind::Other => "other",
        }
    }
}

/// How a movement was made.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Source {
    /// The DOC optimum of the configured arm (the identification's model).
    Doc,
    /// The DOC optimum of another person's arm (other masses, centres of mass, inertias).
    DocOtherArm,
    /// A joint-space minimum-jerk profile (returns and other movements are all of this kind).
    MinJerk,
}

impl Source {
    pub const ALL: [Source; 3] = [Source::Doc, Source::DocOtherArm, Source::MinJerk];

    pub fn as_str(self) -> &'static str {
        match self {
            Source::Doc => "doc",
            Source::DocOtherArm => "doc_other_arm",
            Source::MinJerk => "min_jerk",
        }
    }
}

/// One movement of a session, as generated (noise-free).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Label {
    /// Index among the session's movements, in time order.
    pub id: usize,
    pub kind: LabelKind,
    pub source: Source,
    /// Ending 1-1.5 cm from the bar (by default): neither accepting nor rejecting it is an
    /// error, so it is left out of the score.
    pub ambiguous: bool,
    /// True onset and offset (s, in the stream's time): the movement is at rest, exactly,
    /// before `start` and after `end`.
    pub start: f64,
    pub end: f64,
    /// Joint angles (shoulder, elbow) at the onset and the offset (rad).
    pub q_start: [f64; 2],
    pub q_end: [f64; 2],
    /// Largest joint change (deg).
    pub travel_deg: f64,
    /// Largest joint speed |dq| (rad/s).
    pub peak_speed: f64,
    /// Signed fingertip distance from the bar at the onset and at the offset (m; > 0
    /// beyond the bar).
    pub start_offset_m: f64,
    pub end_offset_m: f64,
    /// Time at rest before the onset (s): the pause since the previous movement.
    pub rest_before: f64,
    /// Smallest joint speed over the middle 70 % of the movement's duration, as a share of
    /// its peak speed: about 0.26 for a single-peaked minimum-jerk profile, near 0 for a DOC
    /// optimum that nearly stops on its way (where a joint reverses) or creeps into its
    /// final posture.
    pub slowest_inside: f64,
}

impl Label {
    pub fn duration(&self) -> f64 {
        self.end - self.start
    }
}
