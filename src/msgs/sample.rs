//! [`JointSample`]: a validated `JointState`, what the segmenter and pipeline consume.

use super::{Header, JointState, Time, TimeError};

/// Why a `JointState` was not accepted as a sample (the node logs this and drops it).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SampleError {
    #[error("joint state has no joint names")]
    NoJoints,
    #[error("joint name {index} is empty")]
    EmptyName { index: usize },
    #[error("joint name '{name}' appears more than once")]
    DuplicateName { name: String },
    #[error("position has {len} values for {names} joint names")]
    PositionLength { names: usize, len: usize },
    #[error("velocity has {len} values for {names} joint names (must be 0 or {names})")]
    VelocityLength { names: usize, len: usize },
    #[error("{field} of joint '{joint}' is {value} (not finite)")]
    NonFinite {
        field: &'static str,
        joint: String,
        value: f64,
    },
    #[error("header stamp nanosec {nanosec} is not below 1e9")]
    BadStamp { nanosec: u32 },
    #[error("sample time {t} is not finite")]
    BadTime { t: f64 },
}

/// One joint-angle sample: time (seconds), joint names and matching positions (radians),
/// velocities (rad/s) when the publisher sent them. Invariants are checked on construction.
#[derive(Debug, Clone, PartialEq)]
pub struct JointSample {
    pub t: f64,
    pub names: Vec<String>,
    pub position: Vec<f64>,
    pub velocity: Option<Vec<f64>>,
}

impl JointSample {
    /// Validates a sample built from parts.
    pub fn new(
        t: f64,
        names: Vec<String>,
        position: Vec<f64>,
        velocity: Option<Vec<f64>>,
    ) -> Result<Self, SampleError> {
        if !t.is_finite() {
            return Err(SampleError::BadTime { t });
        }
        if names.is_empty() {
            return Err(SampleError::NoJoints);
        }
        for (index, name) in names.iter().enumerate() {
            if name.is_empty() {
                return Err(SampleError::EmptyName { index });
            }
            if names[..index].contains(name) {
                return Err(SampleError::DuplicateName { name: name.clone() });
            }
        }
        if position.len() != names.len() {
            return Err(SampleError::PositionLength {
                names: names.len(),
                len: position.len(),
            });
        }
        check_finite("position", &names, &position)?;
        if let Some(v) = &velocity {
            if v.len() != names.len() {
                return Err(SampleError::VelocityLength {
                    names: names.len(),
                    len: v.len(),
                });
            }
            check_finite("velocity", &names, v)?;
        }
        Ok(Self {
            t,
            names,
            position,
            velocity,
        })
    }

    /// From a `JointState`, timed by its header stamp. An empty velocity array means no
    /// velocities; `effort` is ignored.
    pub fn from_joint_state(msg: &JointState) -> Result<Self, SampleError> {
        let stamp = msg.header.stamp;
        if !stamp.is_normalized() {
            return Err(SampleError::BadStamp {
                nanosec: stamp.nanosec,
            });
        }
        Self::from_joint_state_at(msg, stamp.as_secs_f64())
    }

    /// From a `JointState` with the time given by the caller (e.g. the receive or log time
    /// when publishers leave the stamp at zero).
    pub fn from_joint_state_at(msg: &JointState, t: f64) -> Result<Self, SampleError> {
        let names = msg.name.clone();
        // Report a wrong velocity length before allocating anything else for it.
        let velocity = match msg.velocity.len() {
            0 => None,
            n if n == names.len() => Some(msg.velocity.clone()),
            len => {
                return Err(SampleError::VelocityLength {
                    names: names.len(),
                    len,
                })
            }
        };
        Self::new(t, names, msg.position.clone(), velocity)
    }

    /// Position and velocity (if any) of the joint called `name`.
    pub fn joint(&self, name: &str) -> Option<(f64, Option<f64>)> {
        let i = self.names.iter().position(|n| n == name)?;
        // `get`: the fields are public, so the length invariant is not guaranteed here.
        let p = *self.position.get(i)?;
        Some((p, self.velocity.as_ref().and_then(|v| v.get(i).copied())))
    }

    /// The `JointState` carrying this sample (stamp from `t`; empty effort).
    pub fn to_joint_state(&self, frame_id: &str) -> Result<JointState, TimeError> {
        Ok(JointState {
            header: Header::new(Time::from_secs_f64(self.t)?, frame_id),
            name: self.names.clone(),
            position: self.position.clone(),
            velocity: self.velocity.clone().unwrap_or_default(),
            effort: Vec::new(),
        })
    }
}

impl TryFrom<&JointState> for JointSample {
    type Error = SampleError;
    fn try_from(msg: &JointState) -> Result<Self, SampleError> {
        Self::from_joint_state(msg)
    }
}

fn check_finite(field: &'static str, names: &[String], values: &[f64]) -> Result<(), SampleError> {
    match values.iter().position(|v| !v.is_finite()) {
        Some(i) => Err(SampleError::NonFinite {
            field,
            joint: names[i].clone(),
            value: values[i],
        }),
        None => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn state(names: &[&str], position: &[f64], velocity: &[f64]) -> JointState {
        JointState {
            header: Header::new(
                Time {
                    sec: 3,
                    nanosec: 500_000_000,
                },
                "base",
            ),
            name: names.iter().map(|s| s.to_string()).collect(),
            position: position.to_vec(),
            velocity: velocity.to_vec(),
            effort: vec![1.0],
        }
    }

    #[test]
    fn accepts_valid_states_with_and_without_velocity() {
        let s =
            JointSample::try_from(&state(&["elbow", "shoulder"], &[0.5, 0.1], &[])).expect("valid");
        assert_eq!(s.t, 3.5);
        assert_eq!(s.velocity, None);
        assert_eq!(s.joint("shoulder"), Some((0.1, None)));
        assert_eq!(s.joint("wrist"), None);
        let s =
            JointSample::try_from(&state(&["a", "b"], &[1.0, 2.0], &[3.0, 4.0])).expect("valid");
        assert_eq!(s.joint("b"), Some((2.0, Some(4.0))));
        let back = s.to_joint_state("base").expect("time in range");
        assert_eq!(JointSample::try_from(&back).expect("valid"), s);
    }

    #[test]
    fn rejects_bad_states_naming_the_problem() {
        let cases = [
            (state(&[], &[], &[]), SampleError::NoJoints),
            (
                state(&["a", ""], &[1.0, 2.0], &[]),
                SampleError::EmptyName { index: 1 },
            ),
            (
                state(&["a", "a"], &[1.0, 2.0], &[]),
                SampleError::DuplicateName { name: "a".into() },
            ),
            (
                state(&["a", "b"], &[1.0], &[]),
                SampleError::PositionLength { names: 2, len: 1 },
            ),
            (
                state(&["a", "b"], &[1.0, 2.0], &[0.0]),
                SampleError::VelocityLength { names: 2, len: 1 },
            ),
        ];
        for (msg, expected) in cases {
            assert_eq!(JointSample::try_from(&msg), Err(expected));
        }
        let err =
            JointSample::try_from(&state(&["a", "b"], &[1.0, f64::NAN], &[])).expect_err("NaN");
        assert!(
            matches!(&err, SampleError::NonFinite { field: "position", joint, .. } if joint == "b")
        );
        let err = JointSample::try_from(&state(&["a"], &[1.0], &[f64::INFINITY])).expect_err("inf");
        assert_eq!(err.to_string(), "velocity of joint 'a' is inf (not finite)");
        let mut msg = state(&["a"], &[1.0], &[]);
        msg.header.stamp.nanosec = 1_000_000_000;
        assert_eq!(
            JointSample::try_from(&msg),
            Err(SampleError::BadStamp {
                nanosec: 1_000_000_000
            })
        );
        assert_eq!(
            JointSample::from_joint_state_at(&msg, f64::NAN).map_err(|e| e.to_string()),
            Err("sample time NaN is not finite".to_string())
        );
    }
}
