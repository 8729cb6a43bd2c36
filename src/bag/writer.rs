//! [`BagWriter`]: rosbag2-compatible MCAP output (what `ros2 bag record` with the mcap
//! storage writes): profile `ros2`, one `ros2msg` schema per type with its full definition,
//! `cdr` channels carrying `offered_qos_profiles`, zstd-compressed chunks, message indexes,
//! statistics and a summary section. Jazzy's additions are written too: each channel's
//! `topic_type_hash` (REP-2011) and the bag information as a `rosbag2` metadata record.
//!
//! [`BagWriter::create_bag`] picks the layout from the path: a path ending in `.mcap` is one
//! MCAP file; any other path is a rosbag2 folder holding `metadata.yaml` (version 9) and the
//! MCAP file `<folder name>_0.mcap`.

use super::metadata::{self, BagSummary, TopicRecord};
use super::{type_hash, BagError, Qos};
use crate::msgs::{encode, RosMessage};
use mcap::records::MessageHeader;
use mcap::{Compression, WriteOptions, Writer};
use std::collections::{BTreeMap, HashMap};
use std::fs::File;
use std::io::BufWriter;
use std::marker::PhantomData;
use std::path::{Path, PathBuf};

/// Chunk size rosbag2's mcap storage uses by default.
const CHUNK_SIZE: u64 = 768 * 1024;

/// A channel of a [`BagWriter`] carrying messages of type `T`.
#[derive(Debug)]
pub struct Channel<T> {
    id: u16,
    _type: PhantomData<fn(&T)>,
}

impl<T> Clone for Channel<T> {
    fn clone(&self) -> Self {
        *self
    }
}
impl<T> Copy for Channel<T> {}

impl<T> Channel<T> {
    /// The MCAP channel id.
    pub fn id(&self) -> u16 {
        self.id
    }
}

/// Writes a rosbag2-compatible `.mcap` file. Call [`BagWriter::finish`] to complete it (a
/// dropped writer also completes the file, but cannot report errors).
pub struct BagWriter {
    path: PathBuf,
    writer: Writer<BufWriter<File>>,
    schemas: HashMap<&'static str, u16>,
    topics: HashMap<String, (u16, &'static str)>,
    sequences: HashMap<u16, u32>,
    /// The bag folder, when writing one (see [`BagWriter::create_bag`]).
    folder: Option<PathBuf>,
    /// Per channel id: the topic as the metadata lists it.
    records: BTreeMap<u16, TopicRecord>,
    span: Option<(u64, u64)>,
}

impl BagWriter {
    /// Creates (or truncates) the file at `path`.
    pub fn create(path: &Path) -> Result<Self, BagError> {
        let file = File::create(path).map_err(|e| BagError::io(path, e))?;
        let options = WriteOptions::new()
            .profile("ros2")
            .library(concat!("rioc ", env!("CARGO_PKG_VERSION")))
            .compression(Some(Compression::Zstd))
            .compression_threads(0)
            .chunk_size(Some(CHUNK_SIZE));
        let writer = options
            .create(BufWriter::new(file))
            .map_err(|e| Self::fail(path, e))?;
        Ok(Self {
            path: path.to_path_buf(),
            writer,
            schemas: HashMap::new(),
            topics: HashMap::new(),
            sequences: HashMap::new(),
            folder: None,
            records: BTreeMap::new(),
            span: None,
        })
    }

    /// A recording at `path`: one MCAP file if the path ends in `.mcap`, otherwise a rosbag2
    /// folder (created; it must not exist yet, or be empty) with `metadata.yaml` and
    /// `<folder name>_0.mcap`.
    pub fn create_bag(path: &Path) -> Result<Self, BagError> {
        if is_mcap_path(path) {
            return Self::create(path);
        }
        check_bag_folder(path)?;
        std::fs::create_dir_all(path).map_err(|e| BagError::io(path, e))?;
        let mut writer = Self::create(&path.join(mcap_name(path)))?;
        writer.folder = Some(path.to_path_buf());
        Ok(writer)
    }

    fn fail(path: &Path, e: impl std::fmt::Display) -> BagError {
        BagError::Write {
            path: path.to_path_buf(),
            detail: e.to_string(),
        }
    }

    /// Adds `topic` for messages of type `T`, offered with the default QoS (reliable,
    /// volatile, keep last 10).
    pub fn add_channel<T: RosMessage>(&mut self, topic: &str) -> Result<Channel<T>, BagError> {
        self.add_channel_with_qos(topic, Qos::default())
    }

    /// Adds `topic` for messages of type `T` with the QoS its publisher offers. Adding the
    /// same topic again with the same type returns the existing channel.
    pub fn add_channel_with_qos<T: RosMessage>(
        &mut self,
        topic: &str,
        qos: Qos,
    ) -> Result<Channel<T>, BagError> {
        if topic.is_empty() {
            return Err(Self::fail(&self.path, "empty topic name"));
        }
        if let Some(&(id, type_name)) = self.topics.get(topic) {
            if type_name != T::TYPE_NAME {
                return Err(Self::fail(
                    &self.path,
                    format!(
                        "topic '{topic}' already has type {type_name}, not {}",
                        T::TYPE_NAME
                    ),
                ));
            }
            return Ok(Channel {
                id,
                _type: PhantomData,
            });
        }
        let schema_id = match self.schemas.get(T::TYPE_NAME) {
            Some(&id) => id,
            None => {
                let text = T::schema_text();
                let id = self
                    .writer
                    .add_schema(T::TYPE_NAME, "ros2msg", text.as_bytes())
                    .map_err(|e| Self::fail(&self.path, e))?;
                self.schemas.insert(T::TYPE_NAME, id);
                id
            }
        };
        let hash = type_hash::<T>().map_err(|e| Self::fail(&self.path, e))?;
        let metadata = BTreeMap::from([
            (
                "offered_qos_profiles".to_string(),
                Qos::to_rosbag2_yaml(&[qos]),
            ),
            ("topic_type_hash".to_string(), hash.clone()),
        ]);
        let id = self
            .writer
            .add_channel(schema_id, topic, "cdr", &metadata)
            .map_err(|e| Self::fail(&self.path, e))?;
        self.topics.insert(topic.to_string(), (id, T::TYPE_NAME));
        self.records.insert(
            id,
            TopicRecord {
                name: topic.to_string(),
                type_name: T::TYPE_NAME.to_string(),
                qos,
                type_hash: hash,
                message_count: 0,
            },
        );
        Ok(Channel {
            id,
            _type: PhantomData,
        })
    }

    /// Writes `msg` on `channel` at `log_time_ns` (also used as publish time).
    pub fn write<T: RosMessage>(
        &mut self,
        channel: Channel<T>,
        log_time_ns: u64,
        msg: &T,
    ) -> Result<(), BagError> {
        let data = encode(msg).map_err(|e| Self::fail(&self.path, e))?;
        self.write_raw(channel.id, log_time_ns, &data)
    }

    /// Writes already serialized (encapsulated CDR) bytes on the channel with id `channel_id`.
    pub fn write_raw(
        &mut self,
        channel_id: u16,
        log_time_ns: u64,
        data: &[u8],
    ) -> Result<(), BagError> {
        let Some(record) = self.records.get_mut(&channel_id) else {
            return Err(Self::fail(
                &self.path,
                format!("no channel with id {channel_id}"),
            ));
        };
        record.message_count += 1;
        self.span = Some(match self.span {
            None => (log_time_ns, log_time_ns),
            Some((a, b)) => (a.min(log_time_ns), b.max(log_time_ns)),
        });
        let sequence = self.sequences.entry(channel_id).or_insert(0);
        *sequence = sequence.wrapping_add(1);
        let header = MessageHeader {
            channel_id,
            sequence: *sequence,
            log_time: log_time_ns,
            publish_time: log_time_ns,
        };
        self.writer
            .write_to_known_channel(&header, data)
            .map_err(|e| Self::fail(&self.path, e))
    }

    /// What the bag holds so far (as its metadata lists it).
    pub fn summary(&self) -> BagSummary {
        BagSummary {
            file_name: self
                .path
                .file_name()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_default(),
            topics: self.records.values().cloned().collect(),
            span: self.span,
        }
    }

    /// Writes the bag information record, the summary and footer, flushes the file to disk
    /// and, for a bag folder, writes its `metadata.yaml`.
    pub fn finish(mut self) -> Result<(), BagError> {
        let summary = self.summary();
        let serialized =
            metadata::serialized_metadata(&summary).map_err(|e| Self::fail(&self.path, e))?;
        let record = mcap::records::Metadata {
            name: "rosbag2".into(),
            metadata: BTreeMap::from([("serialized_metadata".to_string(), serialized)]),
        };
        self.writer
            .write_metadata(&record)
            .map_err(|e| Self::fail(&self.path, e))?;
        self.writer
            .finish()
            .map_err(|e| Self::fail(&self.path, e))?;
        let path = self.path.clone();
        let buffered = self.writer.into_inner();
        let file = buffered
            .into_inner()
            .map_err(|e| Self::fail(&path, e.error()))?;
        file.sync_all().map_err(|e| BagError::io(&path, e))?;
        if let Some(dir) = &self.folder {
            let yaml = metadata::metadata_yaml(&summary).map_err(|e| Self::fail(dir, e))?;
            let yaml_path = dir.join("metadata.yaml");
            std::fs::write(&yaml_path, yaml).map_err(|e| BagError::io(&yaml_path, e))?;
        }
        Ok(())
    }
}

/// Whether a recording path names one MCAP file (ends in `.mcap`) rather than a bag folder.
pub fn is_mcap_path(path: &Path) -> bool {
    path.extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("mcap"))
}

fn mcap_name(folder: &Path) -> String {
    let stem = folder
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .filter(|n| !n.is_empty() && n != "." && n != "..")
        .unwrap_or_else(|| "rosbag2".into());
    format!("{stem}_0.mcap")
}

/// Checks that a bag folder can be created at `path` (as `ros2 bag record` does, an existing
/// folder is refused unless it is empty), before any work.
pub fn check_bag_folder(path: &Path) -> Result<(), BagError> {
    let fail = |detail: &str| BagError::Write {
        path: path.to_path_buf(),
        detail: detail.to_string(),
    };
    if path.is_file() {
        return Err(fail(
            "exists and is a file (a bag folder is written at a path not ending in .mcap)",
        ));
    }
    if path.is_dir() {
        let mut entries = std::fs::read_dir(path).map_err(|e| BagError::io(path, e))?;
        if entries.next().is_some() {
            return Err(fail("the bag folder exists and is not empty"));
        }
        return Ok(());
    }
    let parent = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    if !parent.is_dir() {
        return Err(fail(&format!(
            "its parent folder {} does not exist",
            parent.display()
        )));
    }
    Ok(())
}
