//! `trajectory_msgs/msg/JointTrajectory` and its points.

use super::{merge_dependencies, Duration, Header, RosMessage};
use serde::{Deserialize, Serialize};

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
