//! Sans-IO scan of one MCAP byte buffer: channels, messages and where the file broke.
//!
//! The scan streams through the data section with `mcap`'s sans-IO reader, feeding it only
//! the bytes it asks for, so the position of a failure is known. On any failure a second,
//! stricter pass yields only messages from chunks whose CRC checked out, so corrupted bytes
//! (bad chunk CRC, undecompressable chunk, garbled record) never reach the decoders. A file
//! that simply ends early (a recorder that was killed) keeps every complete message,
//! including those of a partly written last chunk.

use mcap::records::Record;
use mcap::sans_io::{LinearReadEvent, LinearReader, LinearReaderOptions};
use mcap::McapError;
use std::collections::BTreeMap;
use std::fmt;

/// A schema record as found in the file.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ScannedSchema {
    pub name: String,
    pub encoding: String,
    pub data: Vec<u8>,
}

/// A channel record with its schema and the number of messages seen on it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ScannedChannel {
    pub id: u16,
    pub topic: String,
    pub message_encoding: String,
    pub schema: Option<ScannedSchema>,
    pub metadata: BTreeMap<String, String>,
    pub message_count: u64,
}

/// One message kept by the scan.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ScannedMessage {
    pub channel_id: u16,
    pub sequence: u32,
    pub log_time: u64,
    pub publish_time: u64,
    pub data: Vec<u8>,
}

/// How a file is damaged.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DamageKind {
    /// The file ends inside a record or before its end magic.
    Truncated,
    /// A record, chunk or CRC is wrong.
    Corrupt,
}

/// Where and how a file broke. Messages before this point were kept.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Damage {
    pub kind: DamageKind,
    /// Bytes of the file read when the failure was detected.
    pub offset: u64,
    /// File length.
    pub len: u64,
    /// Messages (all topics) kept before the failure.
    pub messages_before: u64,
    pub detail: String,
}

impl fmt::Display for Damage {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let what = match self.kind {
            DamageKind::Truncated => "truncated",
            DamageKind::Corrupt => "corrupt",
        };
        write!(
            f,
            "{what}: {} near byte {} of {}; {} messages (all topics) before it were kept",
            self.detail, self.offset, self.len, self.messages_before
        )
    }
}

/// Result of scanning one MCAP buffer.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Scan {
    /// Profile of the header record (`ros2` for rosbag2).
    pub profile: Option<String>,
    /// Channels by id, in the file's id space.
    pub channels: BTreeMap<u16, ScannedChannel>,
    /// Kept messages in file order (only those of the selected topics).
    pub messages: Vec<ScannedMessage>,
    pub damage: Option<Damage>,
}

/// The buffer does not start with the MCAP magic.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("not an MCAP file (no MCAP magic at the start)")]
pub struct NotMcap;

/// Whether a requested topic name denotes a channel's topic (`joint_states` matches
/// `/joint_states`: ROS resolves relative names against the root namespace).
pub fn topic_matches(wanted: &str, actual: &str) -> bool {
    wanted == actual || wanted.trim_start_matches('/') == actual.trim_start_matches('/')
}

/// Largest decompressed chunk accepted by the strict pass (rosbag2 writes 768 KiB chunks).
const MAX_CHUNK_BYTES: usize = 256 << 20;

const MAGIC: &[u8] = &[0x89, b'M', b'C', b'A', b'P', 0x30, b'\r', b'\n'];

/// Scans `bytes`; `keep(topic)` selects whose messages are kept, all are counted.
pub fn scan(bytes: &[u8], keep: &dyn Fn(&str) -> bool) -> Result<Scan, NotMcap> {
    if !bytes.starts_with(MAGIC) {
        return Err(NotMcap);
    }
    let first = scan_pass(bytes, keep, false);
    if first.damage.is_none() {
        return Ok(first);
    }
    // The strict pass yields only chunks whose CRC checked out. If it also stops because
    // the file ends, the streaming pass's extra messages (from the partly written last
    // chunk) are intact bytes and are kept; if it found corruption (a damaged length can
    // look like a truncation to the streaming pass), only verified chunks are kept.
    let second = scan_pass(bytes, keep, true);
    let truncated = second
        .damage
        .as_ref()
        .is_some_and(|d| d.kind == DamageKind::Truncated);
    if truncated && first.messages.starts_with(&second.messages) {
        Ok(first)
    } else {
        Ok(second)
    }
}

fn classify(e: &McapError) -> (DamageKind, String) {
    match e {
        McapError::UnexpectedEof => (
            DamageKind::Truncated,
            "the file ends inside a record".into(),
        ),
        // The limit is the file length, so the record cannot fit in the file.
        McapError::RecordTooLarge { opcode, len } => (
            DamageKind::Truncated,
            format!("a record (opcode {opcode:#04x}) of {len} bytes runs past the end of the file"),
        ),
        _ => (DamageKind::Corrupt, e.to_string()),
    }
}

fn scan_pass(bytes: &[u8], keep: &dyn Fn(&str) -> bool, prevalidate: bool) -> Scan {
    // Bounds what a damaged length field can make the reader allocate. Records cannot be
    // longer than the file; a prevalidated chunk is checked against this limit also for its
    // decompressed size, which compression lets exceed the file size.
    let limit = if prevalidate {
        bytes.len().max(MAX_CHUNK_BYTES)
    } else {
        bytes.len()
    };
    let options = LinearReaderOptions::default()
        .with_validate_chunk_crcs(true)
        .with_validate_data_section_crc(true)
        .with_prevalidate_chunk_crcs(prevalidate)
        .with_record_length_limit(limit);
    let mut reader = LinearReader::new_with_options(options);
    let mut out = Scan::default();
    let mut schemas: BTreeMap<u16, ScannedSchema> = BTreeMap::new();
    let mut total: u64 = 0;
    let mut fed = 0usize;
    // After the data end record only the statistics are of interest; damage there loses
    // no message and is ignored.
    let mut in_summary = false;
    let mut counted: Option<u64> = None;
    let fail = |out: &mut Scan, kind, fed: usize, total, detail: String| {
        out.damage = Some(Damage {
            kind,
            offset: fed as u64,
            len: bytes.len() as u64,
            messages_before: total,
            detail,
        });
    };
    while let Some(event) = reader.next_event() {
        let (opcode, data) = match event {
            Err(_) if in_summary => break,
            Err(e) => {
                let (kind, detail) = classify(&e);
                fail(&mut out, kind, fed, total, detail);
                break;
            }
            Ok(LinearReadEvent::ReadRequest(need)) => {
                let n = need.min(bytes.len() - fed);
                reader.insert(n).copy_from_slice(&bytes[fed..fed + n]);
                reader.notify_read(n);
                fed += n;
                continue;
            }
            Ok(LinearReadEvent::Record { opcode, data }) => (opcode, data),
        };
        let record = match mcap::parse_record(opcode, data) {
            Ok(r) => r,
            Err(_) if in_summary => break,
            Err(e) => {
                let detail = format!("unreadable record (opcode {opcode:#04x}): {e}");
                fail(&mut out, DamageKind::Corrupt, fed, total, detail);
                break;
            }
        };
        if in_summary {
            if let Record::Statistics(stats) = record {
                counted = Some(stats.message_count);
            }
            continue;
        }
        match record {
            Record::Header(h) => out.profile = Some(h.profile),
            Record::Schema { header, data } => {
                let schema = ScannedSchema {
                    name: header.name,
                    encoding: header.encoding,
                    data: data.into_owned(),
                };
                schemas.insert(header.id, schema);
            }
            Record::Channel(c) => {
                if out.channels.contains_key(&c.id) {
                    continue; // repeated (e.g. in a later chunk); the first one stands
                }
                let schema = if c.schema_id == 0 {
                    None
                } else {
                    match schemas.get(&c.schema_id) {
                        Some(s) => Some(s.clone()),
                        None => {
                            let detail = format!(
                                "channel {} ('{}') refers to unknown schema {}",
                                c.id, c.topic, c.schema_id
                            );
                            fail(&mut out, DamageKind::Corrupt, fed, total, detail);
                            break;
                        }
                    }
                };
                let channel = ScannedChannel {
                    id: c.id,
                    topic: c.topic,
                    message_encoding: c.message_encoding,
                    schema,
                    metadata: c.metadata,
                    message_count: 0,
                };
                out.channels.insert(c.id, channel);
            }
            Record::Message { header, data } => {
                let Some(channel) = out.channels.get_mut(&header.channel_id) else {
                    let detail = format!(
                        "message {} refers to unknown channel {}",
                        header.sequence, header.channel_id
                    );
                    fail(&mut out, DamageKind::Corrupt, fed, total, detail);
                    break;
                };
                channel.message_count += 1;
                total += 1;
                if keep(&channel.topic) {
                    out.messages.push(ScannedMessage {
                        channel_id: header.channel_id,
                        sequence: header.sequence,
                        log_time: header.log_time,
                        publish_time: header.publish_time,
                        data: data.into_owned(),
                    });
                }
            }
            // The messages are complete here; the summary repeats schemas and channels.
            Record::DataEnd(_) => in_summary = true,
            _ => {}
        }
    }
    // A record whose opcode was damaged into an unknown one is skipped by the reader; the
    // statistics of an intact summary reveal the loss.
    match counted {
        Some(n) if out.damage.is_none() && n != total => {
            let detail = format!(
                "the summary counts {n} messages but {total} are readable (a damaged record \
                 was skipped)"
            );
            fail(&mut out, DamageKind::Corrupt, fed, total, detail);
        }
        _ => {}
    }
    out
}
