//! Settings of the online segmenter.

use serde::{Deserialize, Serialize};

/// An invalid segmenter setting, naming the field.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("segmenter setting `{field}` = {value}: {problem}")]
pub struct SettingsError {
    pub field: &'static str,
    pub value: String,
    pub problem: &'static str,
}

/// Settings of the segmenter (speeds in rad/s, times in s, lengths in m).
///
/// Detection adapts to the stream: the per-joint noise is measured at rest (see
/// [`super::noise`]) and the tests are in units of it (`*_sigmas`). The absolute speeds,
/// durations and lengths below are only optional floors and caps on those tests; their
/// defaults admit movements of >= 2 deg joint travel, peak speeds >= 0.1 rad/s, durations
/// 0.3-3 s and pauses >= 150 ms at 100 Hz and 0.3 deg noise.
///
/// Angles are smoothed by a local least-squares line over a centred window of
/// `speed_window` seconds, widened to `min_window_samples` samples at low rates, so the
/// segmenter lags the stream by half a window.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SegmenterSettings {
    /// Names of the shoulder and elbow joints in the `JointState` messages.
    pub joint_names: [String; 2],
    /// Width of the centred smoothing window (s).
    pub speed_window: f64,
    /// The smoothing window holds at least this many samples (widens it at low rates).
    pub min_window_samples: usize,
    /// Onset: the smoothed posture is this many standard deviations (of the difference
    /// between smoothed posture and rest posture, from the measured noise) away from the
    /// rest posture, on some joint.
    pub onset_sigmas: f64,
    /// At rest: every joint's smoothed speed is below this many standard deviations of its
    /// noise (on the centred window and on the trailing `settle_window`).
    pub still_sigmas: f64,
    /// Trailing window over which the stillness at the end of a movement is also tested,
    /// so that slow movements are not taken as still (s).
    pub settle_window: f64,
    /// Rest posture before an onset: mean of the angles over at most this trailing time (s).
    pub rest_window: f64,
    /// Cap: a smoothed joint speed (norm) above this always counts as motion.
    pub onset_speed: f64,
    /// Cap: a movement is not at rest while its smoothed speed is above this.
    pub offset_speed: f64,
    /// A movement ends after this long at rest (s): the span of its still samples, plus
    /// one sampling interval for a movement fast for the noise (peak speed more than 12
    /// times the speed the still test resolves), which stops when it is seen still; such a
    /// movement's still run also outlasts one non-still sample, and keeps samples with slopes
    /// within 1.5 x `still_sigmas`, before it has held this long.
    pub offset_hold: f64,
    /// The final rest must not creep: the mean postures of the first and last thirds of the
    /// still run before closing differ by at most this many standard deviations on every
    /// joint. Else, if the creep slows down, the slow end of the movement is still going on;
    /// if it speeds up, the next movement has begun and the movement closes.
    pub creep_sigmas: f64,
    /// Fallback boundary refinement (when the shape fit fails): onset and offset go where
    /// the speed falls to `max(rest_speed, rest_fraction * peak speed, noise)`.
    pub rest_speed: f64,
    /// See `rest_speed`.
    pub rest_fraction: f64,
    /// When 3 standard deviations of the measured noise are below this (rad), the data are
    /// taken as clean and the boundaries are placed on the angles themselves: the last
    /// sample at the rest posture and the first at the final one (exact for clean data).
    pub precise_rest_noise: f64,
    /// Floor on the measured noise used in the tests (deg); also the noise of clean data.
    pub noise_floor_deg: f64,
    /// Floor: rest required before an onset (s): from the previous offset to the refined
    /// onset, or, after a movement that came to rest, at least how long that one was seen
    /// still. A movement with less rest before it, or, while the previous one was never seen
    /// still for `offset_hold + rest_window` (the slow end of a slow movement reads as
    /// still), starting within 75 ms of its offset, within 0.5 s with the posture moving in
    /// between, or within 0.4 s with a final rest of the offset sample alone (it never came
    /// to rest),
    /// continues the previous one when that one neither started nor ended on
    /// the bar and was slow for the noise (peak speed at most 12 times the speed the still
    /// test resolves: a fast movement seen still has stopped), a slow movement that nearly
    /// stopped on its way (the speed of a DOC optimum dips near zero where a joint
    /// reverses): the two are emitted again as one. A return
    /// (from the bar) is never continued; a movement after it with too little rest is
    /// rejected.
    pub min_rest: f64,
    /// Floor: shorter movements are rejected (s).
    pub min_duration: f64,
    /// Cap: longer movements are rejected (s). A movement still open after twice this is
    /// rejected without waiting for its end (which bounds the memory used); until then it
    /// may still close as two movements split at a pause, each tested against this cap.
    pub max_duration: f64,
    /// A larger jump between two samples restarts the segmenter (s).
    pub max_gap: f64,
    /// Pointing test: the final rest's mean fingertip x is within `pointing_factor` standard
    /// deviations of it (joint noise through the arm Jacobian) of the bar ...
    pub pointing_factor: f64,
    /// ... with at least this tolerance (floor, m) ...
    pub pointing_floor: f64,
    /// ... and at most this one (cap, m), less 2 standard deviations (a final rest too short
    /// or too noisy to tell the bar from the cap does not pass by chance).
    pub bar_tolerance: f64,
    /// The shape the published onset and offset prefer where the noise cannot tell the
    /// shapes apart (see [`BoundaryShape`]). The tests (rest before, continuation, duration)
    /// do not depend on it.
    pub boundary_shape: BoundaryShape,
}

/// The point-to-point shape the published boundaries prefer where the noise cannot tell
/// them apart: small or slow movements for the noise (2-5 deg at 0.3 deg), whose minimum-jerk
/// and DOC-like fits are within a few noise variances of each other but 40-60 ms apart in
/// onset. Either choice meets a 30 ms median error for the movements that have its shape and
/// misses it for the others (README, "Segmentation"). Where the whole movement says it is no
/// minimum-jerk movement, the best fit is taken either way.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum BoundaryShape {
    /// The symmetric minimum jerk, unless a front-loaded shape (a DOC optimum's: its speed
    /// peaks early) lowers the squared residuals by more than 2 noise variances of a sample.
    #[default]
    MinimumJerk,
    /// A front-loaded shape, unless minimum jerk lowers the squared residuals by more than 2
    /// noise variances: for people who move like the arm model's DOC optima (the premise of
    /// the identification). Small DOC movements at 0.3 deg then come to a median onset /
    /// offset error of 18 / 19 ms instead of 45 / 51 ms, and joint-space minimum-jerk ones of
    /// 2-30 deg to 48 / 59 ms instead of 15 / 15 ms.
    Doc,
}

impl Default for SegmenterSettings {
    fn default() -> Self {
        Self {
            joint_names: ["shoulder".to_string(), "elbow".to_string()],
            speed_window: 0.1,
            min_window_samples: 5,
            onset_sigmas: 6.0,
            still_sigmas: 3.0,
            settle_window: 0.4,
            rest_window: 0.5,
            onset_speed: 2.0,
            offset_speed: 0.45,
            offset_hold: 0.075,
            creep_sigmas: 4.0,
            rest_speed: 0.03,
            rest_fraction: 0.03,
            precise_rest_noise: 1e-3,
            noise_floor_deg: 0.01,
            min_rest: 0.05,
            min_duration: 0.2,
            max_duration: 4.0,
            max_gap: 0.25,
            pointing_factor: 4.0,
            pointing_floor: 0.003,
            bar_tolerance: 0.015,
            boundary_shape: BoundaryShape::MinimumJerk,
        }
    }
}

impl SegmenterSettings {
    /// Checks every field; the error names the first bad one.
    pub fn validate(&self) -> Result<(), SettingsError> {
        let bad = |field: &'static str, value: f64, problem: &'static str| SettingsError {
            field,
            value: value.to_string(),
            problem,
        };
        for (i, name) in self.joint_names.iter().enumerate() {
            if name.trim().is_empty() {
                return Err(SettingsError {
                    field: if i == 0 {
                        "joint_names[0]"
                    } else {
                        "joint_names[1]"
                    },
                    value: format!("{name:?}"),
                    problem: "must not be empty",
                });
            }
        }
        if self.joint_names[0] == self.joint_names[1] {
            return Err(SettingsError {
                field: "joint_names",
                value: format!("{:?}", self.joint_names),
                problem: "the two joints must have different names",
            });
        }
        let positive = [
            ("speed_window", self.speed_window),
            ("onset_speed", self.onset_speed),
            ("offset_speed", self.offset_speed),
            ("offset_hold", self.offset_hold),
            ("creep_sigmas", self.creep_sigmas),
            ("max_duration", self.max_duration),
            ("max_gap", self.max_gap),
            ("bar_tolerance", self.bar_tolerance),
            ("onset_sigmas", self.onset_sigmas),
            ("still_sigmas", self.still_sigmas),
            ("settle_window", self.settle_window),
            ("rest_window", self.rest_window),
            ("noise_floor_deg", self.noise_floor_deg),
            ("pointing_factor", self.pointing_factor),
        ];
        for (field, value) in positive {
            if !(value.is_finite() && value > 0.0) {
                return Err(bad(field, value, "must be a finite number > 0"));
            }
        }
        let non_negative = [
            ("rest_speed", self.rest_speed),
            ("min_rest", self.min_rest),
            ("min_duration", self.min_duration),
            ("precise_rest_noise", self.precise_rest_noise),
            ("pointing_floor", self.pointing_floor),
        ];
        for (field, value) in non_negative {
            if !(value.is_finite() && value >= 0.0) {
                return Err(bad(field, value, "must be a finite number >= 0"));
            }
        }
        if !(self.rest_fraction.is_finite() && (0.0..1.0).contains(&self.rest_fraction)) {
            return Err(bad(
                "rest_fraction",
                self.rest_fraction,
                "must be in [0, 1)",
            ));
        }
        if self.min_window_samples < 3 {
            return Err(SettingsError {
                field: "min_window_samples",
                value: self.min_window_samples.to_string(),
                problem: "must be at least 3",
            });
        }
        if self.pointing_floor > self.bar_tolerance {
            return Err(bad(
                "pointing_floor",
                self.pointing_floor,
                "must not exceed bar_tolerance",
            ));
        }
        if self.offset_speed >= self.onset_speed {
            return Err(bad(
                "offset_speed",
                self.offset_speed,
                "must be below onset_speed (hysteresis)",
            ));
        }
        if self.rest_speed > self.offset_speed {
            return Err(bad(
                "rest_speed",
                self.rest_speed,
                "must not exceed offset_speed",
            ));
        }
        if self.min_duration >= self.max_duration {
            return Err(bad(
                "min_duration",
                self.min_duration,
                "must be below max_duration",
            ));
        }
        Ok(())
    }
}
