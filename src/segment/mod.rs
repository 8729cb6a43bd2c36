//! Online segmentation of a joint-angle stream into pointing movements.
//!
//! Pure and sans-IO: [`Segmenter::push`] takes one [`JointInput`] (time, joint names,
//! angles, optional velocities) and returns the [`Segment`]s it completed, or a
//! [`DropReason`] for a sample it refuses (bad time, NaN, lengths that disagree, joints
//! missing). The node and the replay harness feed it the same way.
//!
//! The joint speed `|dq|` (rad/s) is estimated over a centred window. A movement starts
//! (after at least `min_rest` s at rest) when the speed exceeds `onset_speed`, and ends
//! when it has stayed below `offset_speed < onset_speed` for `offset_hold` s. Onset and
//! offset are then moved to where the speed is near zero, `max(rest_speed, rest_fraction *
//! peak)`. A movement is a pointing movement ([`Verdict::Pointing`]) when it lasts between
//! `min_duration` and `max_duration` and its final fingertip x is within `bar_tolerance` of
//! the bar; anything else (for example the return to the start posture) is
//! [`Verdict::Rejected`] with a reason.

mod input;
mod segmenter;
mod settings;
mod speed;

pub use input::{DropKind, DropReason, JointInput};
pub use segmenter::{PointingTarget, Segment, Segmenter, SegmenterStats, Verdict};
pub use settings::{SegmenterSettings, SettingsError};
