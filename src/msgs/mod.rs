//! ROS 2 message mirrors, their CDR encoding and the joint samples the pipeline consumes.
//!
//! Each message is a plain serde struct whose field order is the CDR field order, so
//! [`cdr::encode`] / [`cdr::decode`] (and `ros2-client`, which uses the same serde
//! serialisation) produce exactly the bytes a C++ or Python ROS 2 node produces.
//! Every type implements [`RosMessage`]: its ROS type name (`sensor_msgs/msg/JointState`) and
//! its `.msg` definition, from which [`RosMessage::schema_text`] builds the full, dependency
//! resolved `ros2msg` text that rosbag2 stores as the MCAP schema.
//!
//! Decoding is total: bad bytes give a [`MsgError`], never a panic. [`JointSample`] is the
//! validated form of a `JointState` (finite values, array lengths that agree with the names).

pub mod builtin;
pub mod cdr;
pub mod cost_weights;
pub mod sample;
pub mod standard;
pub mod subject_weights;

pub use builtin::{Duration, Header, Time, TimeError};
pub use cdr::{decode, encode, MsgError};
pub use cost_weights::CostWeights;
pub use sample::{JointSample, SampleError};
pub use standard::{
    DiagnosticArray, DiagnosticStatus, JointState, JointTrajectory, JointTrajectoryPoint, KeyValue,
};
pub use subject_weights::SubjectWeights;

use serde::{de::DeserializeOwned, Serialize};

/// The line rosbag2 puts between a message definition and each of its dependencies.
pub const SCHEMA_SEPARATOR: &str =
    "================================================================================";

/// A ROS 2 message type: serde mirror plus the names and definition text ROS tools need.
pub trait RosMessage: Serialize + DeserializeOwned {
    /// Full ROS 2 type name, `package/msg/Type`.
    const TYPE_NAME: &'static str;
    /// The type's own `.msg` definition (fields and constants, no dependencies).
    const MSG_TEXT: &'static str;

    /// `(type name, own .msg text)` of every message type this one uses, transitively, each
    /// once, in the order rosbag2 appends them (depth first, first use first).
    fn dependencies() -> Vec<(&'static str, &'static str)>;

    /// The complete `ros2msg` schema text: own definition, then for each dependency the
    /// separator line, `MSG: package/msg/Type` and its definition.
    fn schema_text() -> String {
        let mut text = String::from(Self::MSG_TEXT);
        for (name, dep_text) in Self::dependencies() {
            if !text.ends_with('\n') {
                text.push('\n');
            }
            text.push_str(SCHEMA_SEPARATOR);
            text.push_str("\nMSG: ");
            text.push_str(name);
            text.push('\n');
            text.push_str(dep_text);
        }
        text
    }

    /// The `ros2-client` type name (package and type, the `msg` namespace implied).
    fn ros2_type_name() -> ros2_client::MessageTypeName {
        let (package, rest) = Self::TYPE_NAME
            .split_once('/')
            .unwrap_or(("", Self::TYPE_NAME));
        let type_name = rest.rsplit('/').next().unwrap_or(rest);
        ros2_client::MessageTypeName::new(package, type_name)
    }
}

/// Merges dependency lists keeping the first occurrence of each type (helper for impls).
pub(crate) fn merge_dependencies(
    lists: &[Vec<(&'static str, &'static str)>],
) -> Vec<(&'static str, &'static str)> {
    let mut out: Vec<(&'static str, &'static str)> = Vec::new();
    for list in lists {
        for dep in list {
            if !out.iter().any(|(name, _)| *name == dep.0) {
                out.push(*dep);
            }
        }
    }
    out
}

/// Normalises a ROS type name to `package/msg/Type`: accepts `package/Type` (ROS 1 and
/// rosbag2 Humble style) and `package/msg/Type`. Returns `None` for anything else.
pub fn normalize_type_name(name: &str) -> Option<String> {
    let parts: Vec<&str> = name.trim().split('/').collect();
    let valid = |s: &str| !s.is_empty() && s.chars().all(|c| c.is_ascii_alphanumeric() || c == '_');
    match parts.as_slice() {
        [pkg, ty] if valid(pkg) && valid(ty) => Some(format!("{pkg}/msg/{ty}")),
        [pkg, "msg", ty] if valid(pkg) && valid(ty) => Some(format!("{pkg}/msg/{ty}")),
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn schema_text_lists_each_dependency_once() {
        let text = JointTrajectory::schema_text();
        assert!(text.starts_with("std_msgs/Header header\n"));
        assert_eq!(
            text.matches("MSG: builtin_interfaces/msg/Time\n").count(),
            1
        );
        assert_eq!(text.matches("MSG: std_msgs/msg/Header\n").count(), 1);
        assert_eq!(
            text.matches("MSG: trajectory_msgs/msg/JointTrajectoryPoint\n")
                .count(),
            1
        );
        assert_eq!(
            text.matches("MSG: builtin_interfaces/msg/Duration\n")
                .count(),
            1
        );
        assert_eq!(text.matches(SCHEMA_SEPARATOR).count(), 4);
    }

    #[test]
    fn type_names_normalise() {
        assert_eq!(
            normalize_type_name("sensor_msgs/JointState").as_deref(),
            Some("sensor_msgs/msg/JointState")
        );
        assert_eq!(
            normalize_type_name("sensor_msgs/msg/JointState").as_deref(),
            Some("sensor_msgs/msg/JointState")
        );
        assert_eq!(normalize_type_name("JointState"), None);
        assert_eq!(normalize_type_name("a/srv/B"), None);
        assert_eq!(normalize_type_name("a//B"), None);
    }

    #[test]
    fn ros2_type_name_splits_package() {
        let name = CostWeights::ros2_type_name();
        assert_eq!(name.package_name(), "rioc_msgs");
        assert_eq!(name.type_name(), "CostWeights");
    }
}
