//! `sensor_msgs/msg/JointState`.

use super::{merge_dependencies, Header, RosMessage};
use serde::{Deserialize, Serialize};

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
