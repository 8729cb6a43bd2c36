//! Reading one topic of a bag: raw bytes or decoded messages, in log-time order.

use super::scan::{scan, topic_matches, Scan, ScannedChannel};
use super::{source, BagError, TopicInfo};
use crate::msgs::{decode, normalize_type_name, JointState, MsgError, RosMessage};
use std::path::{Path, PathBuf};

/// One message as stored: timestamps (ns) and its serialized (CDR) bytes.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RawMessage {
    pub log_time: u64,
    pub publish_time: u64,
    pub sequence: u32,
    pub data: Vec<u8>,
}

/// The messages of one topic.
#[derive(Debug, Clone, PartialEq)]
pub struct BagRead<M> {
    pub topic: TopicInfo,
    /// `(log_time_ns, message)`, sorted by log time (stable: file order among equal times).
    pub messages: Vec<(u64, M)>,
    /// Where and how the bag is damaged, if it is (per damaged file); the messages before
    /// the damage are in `messages`.
    pub damage: Option<String>,
    /// Messages whose bytes did not decode as the topic's type, with their log time; they
    /// are left out of `messages`.
    pub undecodable: Vec<(u64, MsgError)>,
}

struct FileScan {
    path: PathBuf,
    scan: Scan,
}

fn scan_bag(path: &Path, keep: &dyn Fn(&str) -> bool) -> Result<Vec<FileScan>, BagError> {
    let mut scans = Vec::new();
    for file in source::resolve(path)? {
        let bytes = std::fs::read(&file).map_err(|e| BagError::io(&file, e))?;
        let scan = scan(&bytes, keep).map_err(|_| BagError::NotMcap { path: file.clone() })?;
        scans.push(FileScan { path: file, scan });
    }
    Ok(scans)
}

fn damage_text(scans: &[FileScan]) -> Option<String> {
    let parts: Vec<String> = scans
        .iter()
        .filter_map(|f| {
            f.scan
                .damage
                .as_ref()
                .map(|d| format!("{}: {d}", f.path.display()))
        })
        .collect();
    (!parts.is_empty()).then(|| parts.join("; "))
}

fn channels(scans: &[FileScan]) -> impl Iterator<Item = &ScannedChannel> {
    scans.iter().flat_map(|f| f.scan.channels.values())
}

/// Topics merged over channels and files, in order of first appearance.
fn topics(scans: &[FileScan]) -> Vec<TopicInfo> {
    let mut out: Vec<TopicInfo> = Vec::new();
    for c in channels(scans) {
        if let Some(t) = out.iter_mut().find(|t| t.topic == c.topic) {
            t.message_count += c.message_count;
            continue;
        }
        let (schema_name, schema_encoding) = match &c.schema {
            Some(s) => (s.name.clone(), s.encoding.clone()),
            None => (String::new(), String::new()),
        };
        out.push(TopicInfo {
            topic: c.topic.clone(),
            schema_name,
            schema_encoding,
            message_encoding: c.message_encoding.clone(),
            message_count: c.message_count,
            offered_qos_profiles: c.metadata.get("offered_qos_profiles").cloned(),
        });
    }
    out
}

/// Errors for a bag without messages at all: damaged (nothing readable) or empty.
fn check_not_empty(path: &Path, scans: &[FileScan]) -> Result<(), BagError> {
    if channels(scans).any(|c| c.message_count > 0) {
        return Ok(());
    }
    match damage_text(scans) {
        Some(detail) => Err(BagError::Damaged {
            path: path.to_path_buf(),
            detail,
        }),
        None => Err(BagError::Empty {
            path: path.to_path_buf(),
        }),
    }
}

/// The topics of a bag with their types and message counts.
pub fn list_topics(path: &Path) -> Result<Vec<TopicInfo>, BagError> {
    let scans = scan_bag(path, &|_| false)?;
    check_not_empty(path, &scans)?;
    Ok(topics(&scans))
}

fn select(path: &Path, topic: &str) -> Result<(Vec<FileScan>, TopicInfo), BagError> {
    let scans = scan_bag(path, &|t| topic_matches(topic, t))?;
    check_not_empty(path, &scans)?;
    let all = topics(&scans);
    match all.iter().find(|t| topic_matches(topic, &t.topic)) {
        Some(info) => Ok((scans, info.clone())),
        None => Err(BagError::TopicNotFound {
            path: path.to_path_buf(),
            topic: topic.to_string(),
            available: all
                .iter()
                .map(|t| {
                    format!(
                        "{} ({}, {} messages)",
                        t.topic, t.schema_name, t.message_count
                    )
                })
                .collect(),
        }),
    }
}

fn raw_of(scans: Vec<FileScan>) -> Vec<(u64, RawMessage)> {
    let mut out: Vec<(u64, RawMessage)> = scans
        .into_iter()
        .flat_map(|f| f.scan.messages.into_iter())
        .map(|m| {
            let raw = RawMessage {
                log_time: m.log_time,
                publish_time: m.publish_time,
                sequence: m.sequence,
                data: m.data,
            };
            (m.log_time, raw)
        })
        .collect();
    out.sort_by_key(|(t, _)| *t);
    out
}

/// The raw messages of `topic` (no type checks; see [`BagRead::topic`] for the type).
pub fn read_raw(path: &Path, topic: &str) -> Result<BagRead<RawMessage>, BagError> {
    let (scans, info) = select(path, topic)?;
    let damage = damage_text(&scans);
    Ok(BagRead {
        topic: info,
        messages: raw_of(scans),
        damage,
        undecodable: Vec::new(),
    })
}

/// The messages of `topic` decoded as `T`, after checking every channel of the topic has
/// message encoding `cdr` and a `ros2msg`/`ros2idl` schema of type `T`.
pub fn read_messages<T: RosMessage>(path: &Path, topic: &str) -> Result<BagRead<T>, BagError> {
    let (scans, info) = select(path, topic)?;
    for c in channels(&scans).filter(|c| topic_matches(topic, &c.topic)) {
        if c.message_encoding != "cdr" {
            return Err(BagError::WrongEncoding {
                path: path.to_path_buf(),
                topic: c.topic.clone(),
                found: c.message_encoding.clone(),
            });
        }
        let wrong = |found: String| BagError::WrongSchema {
            path: path.to_path_buf(),
            topic: c.topic.clone(),
            expected: T::TYPE_NAME.to_string(),
            found,
        };
        let Some(schema) = &c.schema else {
            return Err(wrong("(no schema)".into()));
        };
        if schema.encoding != "ros2msg" && schema.encoding != "ros2idl" {
            return Err(wrong(format!(
                "{} (schema encoding '{}')",
                schema.name, schema.encoding
            )));
        }
        if normalize_type_name(&schema.name).as_deref() != Some(T::TYPE_NAME) {
            return Err(wrong(schema.name.clone()));
        }
    }
    let damage = damage_text(&scans);
    let mut messages = Vec::new();
    let mut undecodable = Vec::new();
    for (t, raw) in raw_of(scans) {
        match decode::<T>(&raw.data) {
            Ok(msg) => messages.push((t, msg)),
            Err(e) => undecodable.push((t, e)),
        }
    }
    Ok(BagRead {
        topic: info,
        messages,
        damage,
        undecodable,
    })
}

/// The `sensor_msgs/msg/JointState` messages of `topic`.
pub fn read_joint_states(path: &Path, topic: &str) -> Result<BagRead<JointState>, BagError> {
    read_messages::<JointState>(path, topic)
}
