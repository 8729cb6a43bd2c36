//! rosbag2's `metadata.yaml` (version 9, as ROS 2 Jazzy writes it) for a bag folder
//! written by [`super::BagWriter`], and the same text stored inside the MCAP file (metadata
//! record `rosbag2`, key `serialized_metadata`), as Jazzy's MCAP storage plugin does.
//!
//! Version 9 stores `offered_qos_profiles` as a YAML list with policy names (`reliable`,
//! `transient_local`) and a `type_description_hash` (REP-2011) per topic.

use super::Qos;
use serde::Serialize;

/// The metadata format version written (ROS 2 Jazzy).
pub const VERSION: u32 = 9;

/// One recorded topic.
#[derive(Debug, Clone, PartialEq)]
pub struct TopicRecord {
    pub name: String,
    pub type_name: String,
    pub qos: Qos,
    pub type_hash: String,
    pub message_count: u64,
}

/// What a finished bag holds.
#[derive(Debug, Clone, PartialEq)]
pub struct BagSummary {
    /// The storage file, relative to the bag folder.
    pub file_name: String,
    pub topics: Vec<TopicRecord>,
    /// First and last log time (ns); `None` for a bag without messages.
    pub span: Option<(u64, u64)>,
}

#[derive(Serialize)]
struct Nanoseconds {
    nanoseconds: u64,
}

#[derive(Serialize)]
struct SinceEpoch {
    nanoseconds_since_epoch: u64,
}

#[derive(Serialize)]
struct RmwTime {
    sec: u64,
    nsec: u64,
}

/// rmw's "infinite" duration, as rosbag2 writes it.
const INFINITE: RmwTime = RmwTime {
    sec: 9_223_372_036,
    nsec: 854_775_807,
};

#[derive(Serialize)]
struct QosYaml {
    history: &'static str,
    depth: u32,
    reliability: &'static str,
    durability: &'static str,
    deadline: RmwTime,
    lifespan: RmwTime,
    liveliness: &'static str,
    liveliness_lease_duration: RmwTime,
    avoid_ros_namespace_conventions: bool,
}

impl From<&Qos> for QosYaml {
    fn from(q: &Qos) -> Self {
        Self {
            history: if q.depth == 0 {
                "keep_all"
            } else {
                "keep_last"
            },
            depth: q.depth,
            reliability: if q.reliable {
                "reliable"
            } else {
                "best_effort"
            },
            durability: if q.transient_local {
                "transient_local"
            } else {
                "volatile"
            },
            deadline: INFINITE,
            lifespan: INFINITE,
            liveliness: "automatic",
            liveliness_lease_duration: INFINITE,
            avoid_ros_namespace_conventions: false,
        }
    }
}

#[derive(Serialize)]
struct TopicMetadata<'a> {
    name: &'a str,
    #[serde(rename = "type")]
    type_name: &'a str,
    serialization_format: &'static str,
    offered_qos_profiles: Vec<QosYaml>,
    type_description_hash: &'a str,
}

#[derive(Serialize)]
struct TopicWithCount<'a> {
    topic_metadata: TopicMetadata<'a>,
    message_count: u64,
}

#[derive(Serialize)]
struct FileInfo<'a> {
    path: &'a str,
    starting_time: SinceEpoch,
    duration: Nanoseconds,
    message_count: u64,
}

#[derive(Serialize)]
struct BagInfo<'a> {
    version: u32,
    storage_identifier: &'static str,
    duration: Nanoseconds,
    starting_time: SinceEpoch,
    message_count: u64,
    topics_with_message_count: Vec<TopicWithCount<'a>>,
    compression_format: &'static str,
    compression_mode: &'static str,
    relative_file_paths: Vec<&'a str>,
    files: Vec<FileInfo<'a>>,
    custom_data: std::collections::BTreeMap<&'static str, String>,
    ros_distro: &'static str,
}

#[derive(Serialize)]
struct MetadataFile<'a> {
    rosbag2_bagfile_information: BagInfo<'a>,
}

fn bag_info(summary: &BagSummary) -> BagInfo<'_> {
    let (start, end) = summary.span.unwrap_or((0, 0));
    let count: u64 = summary.topics.iter().map(|t| t.message_count).sum();
    BagInfo {
        version: VERSION,
        storage_identifier: "mcap",
        duration: Nanoseconds {
            nanoseconds: end - start,
        },
        starting_time: SinceEpoch {
            nanoseconds_since_epoch: start,
        },
        message_count: count,
        topics_with_message_count: summary
            .topics
            .iter()
            .map(|t| TopicWithCount {
                topic_metadata: TopicMetadata {
                    name: &t.name,
                    type_name: &t.type_name,
                    serialization_format: "cdr",
                    offered_qos_profiles: vec![QosYaml::from(&t.qos)],
                    type_description_hash: &t.type_hash,
                },
                message_count: t.message_count,
            })
            .collect(),
        // Chunk compression (zstd) is inside the MCAP file; rosbag2 leaves these empty.
        compression_format: "",
        compression_mode: "",
        relative_file_paths: vec![&summary.file_name],
        files: vec![FileInfo {
            path: &summary.file_name,
            starting_time: SinceEpoch {
                nanoseconds_since_epoch: start,
            },
            duration: Nanoseconds {
                nanoseconds: end - start,
            },
            message_count: count,
        }],
        custom_data: [(
            "recorded_by",
            concat!("rioc ", env!("CARGO_PKG_VERSION")).into(),
        )]
        .into(),
        // The message definitions and type hashes are those of ROS 2 Jazzy.
        ros_distro: "jazzy",
    }
}

/// The `metadata.yaml` text of a bag folder.
pub fn metadata_yaml(summary: &BagSummary) -> Result<String, String> {
    serde_yaml::to_string(&MetadataFile {
        rosbag2_bagfile_information: bag_info(summary),
    })
    .map_err(|e| e.to_string())
}

/// The `serialized_metadata` text stored in the MCAP file (the bag information without the
/// top-level key, as Jazzy's MCAP storage writes it).
pub fn serialized_metadata(summary: &BagSummary) -> Result<String, String> {
    serde_yaml::to_string(&bag_info(summary)).map_err(|e| e.to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn metadata_reads_back_through_the_bag_reader() {
        let summary = BagSummary {
            file_name: "out_0.mcap".into(),
            topics: vec![TopicRecord {
                name: "/joint_states".into(),
                type_name: "sensor_msgs/msg/JointState".into(),
                qos: Qos::sensor_data(10),
                type_hash: "RIHS01_00".into(),
                message_count: 3,
            }],
            span: Some((5, 25)),
        };
        let text = metadata_yaml(&summary).expect("yaml");
        let value: serde_yaml::Value = serde_yaml::from_str(&text).expect("parse");
        let info = &value["rosbag2_bagfile_information"];
        assert_eq!(info["version"].as_u64(), Some(9));
        assert_eq!(info["duration"]["nanoseconds"].as_u64(), Some(20));
        let topic = &info["topics_with_message_count"][0]["topic_metadata"];
        assert_eq!(topic["type_description_hash"].as_str(), Some("RIHS01_00"));
        assert_eq!(
            topic["offered_qos_profiles"][0]["reliability"].as_str(),
            Some("best_effort")
        );
        let qos_text = serde_yaml::to_string(&topic["offered_qos_profiles"]).expect("qos");
        assert_eq!(
            Qos::from_rosbag2_yaml(&qos_text),
            Ok(vec![Qos::sensor_data(10)])
        );
        let dir = std::env::temp_dir().join(format!("rioc_meta_{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("dir");
        std::fs::write(dir.join("out_0.mcap"), b"").expect("file");
        let files = super::super::source::files_from_metadata(&dir, &text).expect("files");
        assert_eq!(files, vec![dir.join("out_0.mcap")]);
        let _ = std::fs::remove_dir_all(&dir);
    }
}
