//! rosbag2 MCAP reading and writing.
//!
//! Reading ([`read_messages`], [`read_joint_states`], [`read_raw`], [`list_topics`]) takes a
//! `.mcap` file or a rosbag2 folder (files listed in its `metadata.yaml`), chunked or not,
//! zstd or lz4 compressed, and returns one topic's messages in log-time order. It checks the
//! channel's message encoding (`cdr`) and schema type (with or without `/msg/` in the name).
//! A damaged file yields the messages readable before the damage together with a
//! description of where it broke ([`BagRead::damage`]); the core ([`scan::scan`]) works on
//! bytes and does no I/O.
//!
//! Writing ([`BagWriter`]) produces what rosbag2 writes: profile `ros2`, `ros2msg` schemas
//! with the full definition text, `cdr` channels with `offered_qos_profiles`, zstd chunks,
//! statistics and summary.

pub mod metadata;
pub mod qos;
pub mod read;
pub mod scan;
pub mod source;
pub mod type_hash;
pub mod writer;

pub use qos::Qos;
pub use read::{list_topics, read_joint_states, read_messages, read_raw, BagRead, RawMessage};
pub use scan::{Damage, DamageKind};
pub use type_hash::{type_hash, TypeHashError};
pub use writer::{check_bag_folder, is_mcap_path, BagWriter, Channel};

use std::path::{Path, PathBuf};

/// One topic of a bag (merged over its channels and files).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TopicInfo {
    pub topic: String,
    /// Schema name as stored (e.g. `sensor_msgs/msg/JointState` or `sensor_msgs/JointState`).
    pub schema_name: String,
    /// Schema encoding (`ros2msg` for rosbag2).
    pub schema_encoding: String,
    pub message_encoding: String,
    /// Messages on the topic that were readable.
    pub message_count: u64,
    /// The channel's `offered_qos_profiles` metadata, if any (see [`Qos::from_rosbag2_yaml`]).
    pub offered_qos_profiles: Option<String>,
}

impl TopicInfo {
    /// The recorded QoS profiles; empty when none were stored.
    pub fn offered_qos(&self) -> Result<Vec<Qos>, String> {
        Qos::from_rosbag2_yaml(self.offered_qos_profiles.as_deref().unwrap_or(""))
    }
}

/// Why a bag could not be read or written.
#[derive(Debug, thiserror::Error)]
pub enum BagError {
    #[error("{}: {source}", path.display())]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{}: not an MCAP file (no MCAP magic at the start)", path.display())]
    NotMcap { path: PathBuf },
    #[error(
        "{}: folder has no metadata.yaml{}", path.display(),
        if mcap_files.is_empty() { String::new() } else {
            format!(" (pass one of its MCAP files instead: {})", mcap_files.join(", "))
        }
    )]
    NoMetadata {
        path: PathBuf,
        mcap_files: Vec<String>,
    },
    #[error("{}: {detail}", path.display())]
    BadMetadata { path: PathBuf, detail: String },
    #[error("{}: unsupported bag: {detail}", path.display())]
    Unsupported { path: PathBuf, detail: String },
    #[error("{}: the bag holds no messages", path.display())]
    Empty { path: PathBuf },
    #[error("{}: no readable message before the damage: {detail}", path.display())]
    Damaged { path: PathBuf, detail: String },
    #[error(
        "{}: topic '{topic}' not found; topics present: {}", path.display(),
        if available.is_empty() { "none".to_string() } else { available.join(", ") }
    )]
    TopicNotFound {
        path: PathBuf,
        topic: String,
        available: Vec<String>,
    },
    #[error("{}: topic '{topic}' has schema '{found}', expected '{expected}'", path.display())]
    WrongSchema {
        path: PathBuf,
        topic: String,
        expected: String,
        found: String,
    },
    #[error(
        "{}: topic '{topic}' has message encoding '{found}', expected 'cdr'", path.display()
    )]
    WrongEncoding {
        path: PathBuf,
        topic: String,
        found: String,
    },
    #[error("{}: cannot write: {detail}", path.display())]
    Write { path: PathBuf, detail: String },
}

impl BagError {
    pub(crate) fn io(path: &Path, source: std::io::Error) -> Self {
        BagError::Io {
            path: path.to_path_buf(),
            source,
        }
    }
}
