//! Standard ROS 2 messages the node uses: `sensor_msgs/JointState`,
//! `trajectory_msgs/JointTrajectory` and `diagnostic_msgs/DiagnosticArray` (with their parts).

use super::{merge_dependencies, Duration, Header, RosMessage};
use serde::{Deserialize, Serialize};

// ---- `sensor_msgs/msg/JointState`.

/// `sensor_msgs/msg/JointState`: named joints with optional position, velocity and effort
/// arrays (each either empty or as long as `name`).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct JointState {
    pub header: Header,
    pub name: Vec<String>,
    pub position: Vec<f64>,
    pub velocity: Vec<f64>,
    pub effort: Vec<f64>,
}

impl RosMessage for JointState {
    const TYPE_NAME: &'static str = "sensor_msgs/msg/JointState";
    const MSG_TEXT: &'static str = "std_msgs/Header header\n\
string[] name\n\
float64[] position\n\
float64[] velocity\n\
float64[] effort\n";
    fn dependencies() -> Vec<(&'static str, &'static str)> {
        merge_dependencies(&[
            vec![(Header::TYPE_NAME, Header::MSG_TEXT)],
            Header::dependencies(),
        ])
    }
}
impl ros2_client::Message for JointState {}

// ---- `trajectory_msgs/msg/JointTrajectory` and its points.

/// `trajectory_msgs/msg/JointTrajectoryPoint`: one waypoint, arrays indexed like
/// `JointTrajectory::joint_names` (or empty).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct JointTrajectoryPoint {
    pub positions: Vec<f64>,
    pub velocities: Vec<f64>,
    pub accelerations: Vec<f64>,
    pub effort: Vec<f64>,
    /// Time of this point from `header.stamp`.
    pub time_from_start: Duration,
}

impl RosMessage for JointTrajectoryPoint {
    const TYPE_NAME: &'static str = "trajectory_msgs/msg/JointTrajectoryPoint";
    const MSG_TEXT: &'static str = "float64[] positions\n\
float64[] velocities\n\
float64[] accelerations\n\
float64[] effort\n\
builtin_interfaces/Duration time_from_start\n";
    fn dependencies() -> Vec<(&'static str, &'static str)> {
        vec![(Duration::TYPE_NAME, Duration::MSG_TEXT)]
    }
}
impl ros2_client::Message for JointTrajectoryPoint {}

/// `trajectory_msgs/msg/JointTrajectory`: the node publishes its reconstructed movement so.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct JointTrajectory {
    pub header: Header,
    pub joint_names: Vec<String>,
    pub points: Vec<JointTrajectoryPoint>,
}

impl RosMessage for JointTrajectory {
    const TYPE_NAME: &'static str = "trajectory_msgs/msg/JointTrajectory";
    const MSG_TEXT: &'static str = "std_msgs/Header header\n\
string[] joint_names\n\
JointTrajectoryPoint[] points\n";
    fn dependencies() -> Vec<(&'static str, &'static str)> {
        merge_dependencies(&[
            vec![(Header::TYPE_NAME, Header::MSG_TEXT)],
            Header::dependencies(),
            vec![(
                JointTrajectoryPoint::TYPE_NAME,
                JointTrajectoryPoint::MSG_TEXT,
            )],
            JointTrajectoryPoint::dependencies(),
        ])
    }
}
impl ros2_client::Message for JointTrajectory {}

// ---- `diagnostic_msgs/msg/DiagnosticArray` and its parts.

/// `diagnostic_msgs/msg/KeyValue`.
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct KeyValue {
    pub key: String,
    pub value: String,
}

impl KeyValue {
    pub fn new(key: impl Into<String>, value: impl ToString) -> Self {
        Self {
            key: key.into(),
            value: value.to_string(),
        }
    }
}

impl RosMessage for KeyValue {
    const TYPE_NAME: &'static str = "diagnostic_msgs/msg/KeyValue";
    const MSG_TEXT: &'static str = "string key\nstring value\n";
    fn dependencies() -> Vec<(&'static str, &'static str)> {
        Vec::new()
    }
}
impl ros2_client::Message for KeyValue {}

/// `diagnostic_msgs/msg/DiagnosticStatus`: the state of one component.
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct DiagnosticStatus {
    /// One of [`DiagnosticStatus::OK`], `WARN`, `ERROR`, `STALE`.
    pub level: u8,
    pub name: String,
    pub message: String,
    pub hardware_id: String,
    pub values: Vec<KeyValue>,
}

impl DiagnosticStatus {
    pub const OK: u8 = 0;
    pub const WARN: u8 = 1;
    pub const ERROR: u8 = 2;
    pub const STALE: u8 = 3;
}

impl RosMessage for DiagnosticStatus {
    const TYPE_NAME: &'static str = "diagnostic_msgs/msg/DiagnosticStatus";
    const MSG_TEXT: &'static str = "byte OK=0\n\
byte WARN=1\n\
byte ERROR=2\n\
byte STALE=3\n\
byte level\n\
string name\n\
string message\n\
string hardware_id\n\
KeyValue[] values\n";
    fn dependencies() -> Vec<(&'static str, &'static str)> {
        vec![(KeyValue::TYPE_NAME, KeyValue::MSG_TEXT)]
    }
}
impl ros2_client::Message for DiagnosticStatus {}

/// `diagnostic_msgs/msg/DiagnosticArray`: what the node publishes on `/diagnostics`.
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct DiagnosticArray {
    pub header: Header,
    pub status: Vec<DiagnosticStatus>,
}

impl RosMessage for DiagnosticArray {
    const TYPE_NAME: &'static str = "diagnostic_msgs/msg/DiagnosticArray";
    const MSG_TEXT: &'static str = "std_msgs/Header header\nDiagnosticStatus[] status\n";
    fn dependencies() -> Vec<(&'static str, &'static str)> {
        merge_dependencies(&[
            vec![(Header::TYPE_NAME, Header::MSG_TEXT)],
            Header::dependencies(),
            vec![(DiagnosticStatus::TYPE_NAME, DiagnosticStatus::MSG_TEXT)],
            DiagnosticStatus::dependencies(),
        ])
    }
}
impl ros2_client::Message for DiagnosticArray {}
