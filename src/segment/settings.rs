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

/// Thresholds and durations of the segmenter (speeds in rad/s, times in s, lengths in m).
///
/// The joint speed is the Euclidean norm of the two joint velocities, estimated over a
/// centred window of `speed_window` seconds (a local least-squares slope of the angles, or
/// the mean of the reported velocities), so it lags the stream by half a window.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SegmenterSettings {
    /// Names of the shoulder and elbow joints in the `JointState` messages.
    pub joint_names: [String; 2],
    /// Width of the centred window over which the joint speed is estimated.
    pub speed_window: f64,
    /// A movement starts when the speed rises above this.
    pub onset_speed: f64,
    /// A movement ends when the speed stays below this for `offset_hold` (hysteresis:
    /// `offset_speed < onset_speed`).
    pub offset_speed: f64,
    /// Time the speed must stay below `offset_speed` before the movement is declared over.
    pub offset_hold: f64,
    /// "Near zero": onset and offset are moved to where the speed falls to
    /// `max(rest_speed, rest_fraction * peak speed)`.
    pub rest_speed: f64,
    /// See `rest_speed`.
    pub rest_fraction: f64,
    /// When the angles at rest spread less than this (3 standard deviations, rad), the
    /// onset and offset are then placed on the angles themselves: the last sample at the
    /// rest posture and the first at the final one (exact for clean data).
    pub precise_rest_noise: f64,
    /// Time at rest (speed below `offset_speed`) required before an onset counts.
    pub min_rest: f64,
    /// Shorter movements are reported as rejected.
    pub min_duration: f64,
    /// Longer movements are reported as rejected (and bound the memory used).
    pub max_duration: f64,
    /// A larger jump between two samples restarts the segmenter.
    pub max_gap: f64,
    /// A movement is a pointing movement when its final fingertip x is this close to the bar.
    pub bar_tolerance: f64,
}

impl Default for SegmenterSettings {
    fn default() -> Self {
        Self {
            joint_names: ["shoulder".to_string(), "elbow".to_string()],
            speed_window: 0.25,
            onset_speed: 0.3,
            offset_speed: 0.15,
            offset_hold: 0.15,
            rest_speed: 0.03,
            rest_fraction: 0.03,
            precise_rest_noise: 1e-3,
            min_rest: 0.2,
            min_duration: 0.4,
            max_duration: 4.0,
            max_gap: 0.25,
            bar_tolerance: 0.02,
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
            ("max_duration", self.max_duration),
            ("max_gap", self.max_gap),
            ("bar_tolerance", self.bar_tolerance),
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
