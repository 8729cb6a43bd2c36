//! One joint-state sample as the segmenter receives it, and why a sample is dropped.

use std::fmt;

/// A borrowed joint-state sample: time in seconds, joint names with their angles (rad) and,
/// optionally, velocities (rad/s; empty when the publisher sends none). Joint order is free
/// and joints other than the configured two are ignored.
#[derive(Debug, Clone, Copy)]
pub struct JointInput<'a, S: AsRef<str>> {
    pub t: f64,
    pub names: &'a [S],
    pub position: &'a [f64],
    pub velocity: &'a [f64],
}

/// Why a sample was dropped. The segmenter counts drops per kind ([`DropKind`]).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DropReason {
    #[error("time stamp {t} is not a finite number")]
    BadTime { t: f64 },
    #[error("time {t:.6} s is not after the previous sample's {last:.6} s")]
    TimeNotIncreasing { t: f64, last: f64 },
    #[error("{len} {field} values for {names} joint names")]
    LengthMismatch {
        field: &'static str,
        len: usize,
        names: usize,
    },
    #[error("joint '{name}' is missing (message has: {present})")]
    MissingJoint { name: String, present: String },
    #[error("joint '{name}' appears more than once")]
    DuplicateJoint { name: String },
    #[error("{field} of joint '{name}' is {value} (not finite)")]
    NonFinite {
        field: &'static str,
        name: String,
        value: f64,
    },
}

/// The kind of a [`DropReason`], for counting.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum DropKind {
    BadTime,
    TimeNotIncreasing,
    LengthMismatch,
    MissingJoint,
    DuplicateJoint,
    NonFinite,
}

impl DropKind {
    pub const ALL: [DropKind; 6] = [
        DropKind::BadTime,
        DropKind::TimeNotIncreasing,
        DropKind::LengthMismatch,
        DropKind::MissingJoint,
        DropKind::DuplicateJoint,
        DropKind::NonFinite,
    ];

    /// Short identifier, used as a diagnostics key.
    pub fn as_str(self) -> &'static str {
        match self {
            DropKind::BadTime => "bad_time",
            DropKind::TimeNotIncreasing => "time_not_increasing",
            DropKind::LengthMismatch => "length_mismatch",
            DropKind::MissingJoint => "missing_joint",
            DropKind::DuplicateJoint => "duplicate_joint",
            DropKind::NonFinite => "non_finite",
        }
    }
}

impl fmt::Display for DropKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

impl DropReason {
    pub fn kind(&self) -> DropKind {
        match self {
            DropReason::BadTime { .. } => DropKind::BadTime,
            DropReason::TimeNotIncreasing { .. } => DropKind::TimeNotIncreasing,
            DropReason::LengthMismatch { .. } => DropKind::LengthMismatch,
            DropReason::MissingJoint { .. } => DropKind::MissingJoint,
            DropReason::DuplicateJoint { .. } => DropKind::DuplicateJoint,
            DropReason::NonFinite { .. } => DropKind::NonFinite,
        }
    }
}

/// The two configured joints of a valid sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Extracted {
    pub q: [f64; 2],
    pub v: Option<[f64; 2]>,
}

/// Finds the configured joints by name and checks lengths and values (not the time).
pub(crate) fn extract<S: AsRef<str>>(
    joints: &[String; 2],
    input: &JointInput<'_, S>,
) -> Result<Extracted, DropReason> {
    let n = input.names.len();
    if input.position.len() != n {
        return Err(DropReason::LengthMismatch {
            field: "position",
            len: input.position.len(),
            names: n,
        });
    }
    if !input.velocity.is_empty() && input.velocity.len() != n {
        return Err(DropReason::LengthMismatch {
            field: "velocity",
            len: input.velocity.len(),
            names: n,
        });
    }
    let mut idx = [usize::MAX; 2];
    for (j, want) in joints.iter().enumerate() {
        for (i, name) in input.names.iter().enumerate() {
            if name.as_ref() == want {
                if idx[j] != usize::MAX {
                    return Err(DropReason::DuplicateJoint { name: want.clone() });
                }
                idx[j] = i;
            }
        }
        if idx[j] == usize::MAX {
            let present: Vec<&str> = input.names.iter().map(|s| s.as_ref()).collect();
            return Err(DropReason::MissingJoint {
                name: want.clone(),
                present: if present.is_empty() {
                    "no joints".to_string()
                } else {
                    present.join(", ")
                },
            });
        }
    }
    let check = |field: &'static str, j: usize, value: f64| {
        if value.is_finite() {
            Ok(value)
        } else {
            Err(DropReason::NonFinite {
                field,
                name: joints[j].clone(),
                value,
            })
        }
    };
    let q = [
        check("position", 0, input.position[idx[0]])?,
        check("position", 1, input.position[idx[1]])?,
    ];
    let v = if input.velocity.is_empty() {
        None
    } else {
        Some([
            check("velocity", 0, input.velocity[idx[0]])?,
            check("velocity", 1, input.velocity[idx[1]])?,
        ])
    };
    Ok(Extracted { q, v })
}
