//! A seeded corpus of varied joint-state sessions with labelled movements: the
//! specification the segmenter is measured against (`rioc bench segment`).
//!
//! A session is one person at the bar experiment, as another tool would record it:
//!
//! ```text
//!   rest | pointing P_1 -> bar | pause on the bar | return -> S_2 | pause
//!        | [other movement S_2 -> P_2 | pause] | pointing P_2 -> bar | ... | return | rest
//! ```
//!
//! Each part is one idea, one file:
//! - [`posture`]: postures on the bar and start postures at a chosen joint travel, before or
//!   beyond the bar, far from it or 1-3 cm from it;
//! - [`movement`]: how a movement is made: the DOC of our arm, the DOC of another person's
//!   arm (other masses, centres of mass and inertias), or a joint-space minimum-jerk profile;
//! - [`layout`]: drawing a session (postures, movements, pauses, drift) from its seed;
//! - `session`: the [`Session`], its phases laid end to end and its labels;
//! - [`sensor`]: what the recording tool makes of it (rate, timestamp jitter, dropped
//!   samples, noise, reported velocities or none, joint order, extra joints);
//! - [`label`]: the truth of every movement (pointing / return / other, ambiguous endings,
//!   onset and offset times, travel, peak speed);
//! - [`score`]: matching detections to labels and the tallies the benchmark prints.
//!
//! Everything is drawn from one seed per session: the same settings and seed give the same
//! session, sample for sample.

pub mod label;
pub mod layout;
pub mod movement;
pub mod posture;
pub mod score;
pub mod sensor;
mod session;
mod settings;

pub use label::{Label, LabelKind, Source};
pub use layout::{generate, rest_session, Generator};
pub use score::{match_session, Detection, Outcome, SessionScore, Tally};
pub use sensor::{SensorModel, Stream};
pub use session::Session;
pub use settings::{ScenarioClass, ScenarioSettings};

use crate::ioc::synth::SynthError;

/// Why a scenario could not be generated.
#[derive(Debug, thiserror::Error)]
pub enum ScenarioError {
    #[error("scenario setting `{field}`: {reason}")]
    BadSetting { field: String, reason: String },
    #[error("arm of the scenario: {0}")]
    Arm(#[from] crate::arm::ConfigError),
    #[error(
        "session {seed}: no valid movement found in {attempts} attempts ({last}); \
         the ranges of the scenario may be contradictory"
    )]
    NoMovement {
        seed: u64,
        attempts: usize,
        last: String,
    },
    #[error("noise: {0}")]
    Noise(#[source] SynthError),
}
