//! `diagnostic_msgs/msg/DiagnosticArray` and its parts.

use super::{merge_dependencies, Header, RosMessage};
use serde::{Deserialize, Serialize};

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
