//! [`BagWriter`]: rosbag2-compatible MCAP output (what `ros2 bag record` with the mcap
//! storage writes): profile `ros2`, one `ros2msg` schema per type with its full definition,
//! `cdr` channels carrying `offered_qos_profiles`, zstd-compressed chunks, message indexes,
//! statistics and a summary section.

use super::{BagError, Qos};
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
        })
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
        let metadata = BTreeMap::from([(
            "offered_qos_profiles".to_string(),
            Qos::to_rosbag2_yaml(&[qos]),
        )]);
        let id = self
            .writer
            .add_channel(schema_id, topic, "cdr", &metadata)
            .map_err(|e| Self::fail(&self.path, e))?;
        self.topics.insert(topic.to_string(), (id, T::TYPE_NAME));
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

    /// Writes the summary and footer and flushes the file to disk.
    pub fn finish(mut self) -> Result<(), BagError> {
        self.writer
            .finish()
            .map_err(|e| Self::fail(&self.path, e))?;
        let path = self.path.clone();
        let buffered = self.writer.into_inner();
        let file = buffered
            .into_inner()
            .map_err(|e| Self::fail(&path, e.error()))?;
        file.sync_all().map_err(|e| BagError::io(&path, e))
    }
}
