//! Online segmentation of a joint-angle stream into pointing movements.
//!
//! Pure and sans-IO: [`Segmenter::push`] takes one [`JointInput`] (time, joint names,
//! angles, optional velocities) and returns the [`Segment`]s it completed, or a
//! [`DropReason`] for a sample it refuses (bad time, NaN, lengths that disagree, joints
//! missing). The node and the replay harness feed it the same way.
//!
//! A movement is what separates two rests, and every test is in units of the measured
//! noise, so that the same settings hold from 30 to 500 Hz and from clean to 1 deg noise:
//!
//! - [`noise`]: each joint's noise, measured online at rest (MAD of the residual of a local
//!   line; blind to slow drift), on every [`Segment`] as `noise_deg`, and
//!   [`rest_noise_deg`] for a slice of rest samples (e.g. the rests of a CSV).
//! - `segmenter`: the state machine. An onset is a smoothed posture several noise
//!   standard deviations away from the rest posture; the movement ends after a hold at
//!   rest (every joint's slope within the noise).
//! - `boundary`: the departure fit (the first half of a point-to-point profile) that
//!   `refine` uses to place the onset and the offset on the posture; `refine` also bounds
//!   the offset by the last posture clearly away from the final rest and ends the final
//!   rest where the next movement's slow start begins.
//! - `profile`: whether a symmetric minimum-jerk profile explains the whole movement; when
//!   it does not, the published boundaries take the departure fit's best shape with no
//!   preference for minimum jerk.
//! - `pause`: a detection that is two movements with a brief pause between (a pointing
//!   movement and its return, paused on the bar; a return and the next pointing movement,
//!   paused off it) is split there.
//! - `approach`: a movement that comes to rest short of the bar (less than
//!   `bar_tolerance` from it, not having paused nearer it) on its way there is not closed
//!   at that stop: a slow movement sliding along the bar goes on to it.
//! - [`verdict`]: the pointing test: the final rest's mean fingertip x on the bar within
//!   `pointing_factor` standard deviations (joint noise through the arm Jacobian), floored
//!   at `pointing_floor` and capped by `bar_tolerance` less 2 sigma_x; [`pointing_test`] is
//!   pure.
//! - `close`: continuation of a movement that nearly stopped on its way, the checks in
//!   order (rest before, duration floors and caps, pointing, and the start test: a
//!   movement that starts with the fingertip already on the bar is an adjustment on the
//!   bar, not a pointing movement) and the emitted [`Segment`],
//!   which carries the rests around the movement.
//!
//! The absolute speeds and durations of [`SegmenterSettings`] are only floors and caps.

mod approach;
mod boundary;
mod close;
mod input;
mod movement;
pub mod noise;
mod pause;
mod profile;
mod refine;
mod segmenter;
mod settings;
mod speed;
pub mod verdict;

pub use input::{DropKind, DropReason, JointInput};
pub use movement::{RestPosture, Segment, SegmenterStats};
pub use noise::{rest_noise_deg, RestSliceError};
pub use segmenter::Segmenter;
pub use settings::{BoundaryShape, SegmenterSettings, SettingsError};
pub use verdict::{pointing_test, PointingCheck, PointingTarget, PointingTolerance, Verdict};
