//! CDR encoding with the 4-byte encapsulation header used by DDS and rosbag2.
//!
//! A serialized ROS 2 message is `00 01 00 00` (CDR, little endian; `00 00` is big endian)
//! followed by the plain CDR body, aligned relative to the start of the body. DDS
//! implementations pad the body to a multiple of 4 bytes, so up to 3 trailing bytes are
//! accepted; more mean the bytes are not this type.

use byteorder::{BigEndian, LittleEndian};
use serde::{de::DeserializeOwned, Serialize};

/// Encapsulation header of little-endian plain CDR.
pub const CDR_LE_HEADER: [u8; 4] = [0x00, 0x01, 0x00, 0x00];

/// Why bytes could not be decoded as (or a value encoded to) a message.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MsgError {
    #[error("{type_name}: {len} bytes is too short for the 4-byte CDR encapsulation header")]
    NoHeader { type_name: &'static str, len: usize },
    #[error(
        "{type_name}: unsupported encapsulation {:02x} {:02x} (expected 00 01 = CDR little \
         endian, or 00 00 = CDR big endian)", kind[0], kind[1]
    )]
    BadEncapsulation {
        type_name: &'static str,
        kind: [u8; 2],
    },
    #[error("{type_name}: truncated, the data ends inside the message ({len} bytes)")]
    Truncated { type_name: &'static str, len: usize },
    #[error("{type_name}: {count} unexpected bytes after the message (wrong type?)")]
    TrailingBytes {
        type_name: &'static str,
        count: usize,
    },
    #[error("{type_name}: malformed CDR: {detail}")]
    Malformed {
        type_name: &'static str,
        detail: String,
    },
    #[error("{type_name}: cannot encode: {detail}")]
    Encode {
        type_name: &'static str,
        detail: String,
    },
}

fn short_type_name<T>() -> &'static str {
    let full = std::any::type_name::<T>();
    // Keep the last path segment of the outer type for readable messages.
    let outer = full.split('<').next().unwrap_or(full);
    outer.rsplit("::").next().unwrap_or(outer)
}

/// Serializes a message with the little-endian CDR encapsulation header.
///
/// Fails only for values CDR cannot represent (sequences longer than `u32::MAX`).
pub fn encode<T: Serialize>(value: &T) -> Result<Vec<u8>, MsgError> {
    let mut out = Vec::with_capacity(64);
    out.extend_from_slice(&CDR_LE_HEADER);
    cdr_encoding::to_writer::<T, LittleEndian, _>(&mut out, value).map_err(|e| {
        MsgError::Encode {
            type_name: short_type_name::<T>(),
            detail: e.to_string(),
        }
    })?;
    Ok(out)
}

/// Deserializes a message from encapsulated CDR bytes (as found in MCAP and DDS samples).
pub fn decode<T: DeserializeOwned>(bytes: &[u8]) -> Result<T, MsgError> {
    let type_name = short_type_name::<T>();
    if bytes.len() < 4 {
        return Err(MsgError::NoHeader {
            type_name,
            len: bytes.len(),
        });
    }
    let body = &bytes[4..];
    let result = match [bytes[0], bytes[1]] {
        [0x00, 0x01] => cdr_encoding::from_bytes::<T, LittleEndian>(body),
        [0x00, 0x00] => cdr_encoding::from_bytes::<T, BigEndian>(body),
        kind => return Err(MsgError::BadEncapsulation { type_name, kind }),
    };
    match result {
        Ok((value, used)) => {
            let count = body.len().saturating_sub(used);
            if count > 3 {
                Err(MsgError::TrailingBytes { type_name, count })
            } else {
                Ok(value)
            }
        }
        Err(cdr_encoding::Error::Eof) => Err(MsgError::Truncated {
            type_name,
            len: bytes.len(),
        }),
        Err(e) => Err(MsgError::Malformed {
            type_name,
            detail: e.to_string(),
        }),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::msgs::{Header, Time};

    #[test]
    fn header_bytes_match_the_cdr_layout() {
        let h = Header::new(Time { sec: 1, nanosec: 2 }, "ab");
        let bytes = encode(&h).expect("encodable");
        // header | sec | nanosec | len 3 | 'a' 'b' 0
        let expected = [
            0, 1, 0, 0, 1, 0, 0, 0, 2, 0, 0, 0, 3, 0, 0, 0, b'a', b'b', 0,
        ];
        assert_eq!(bytes, expected);
        assert_eq!(decode::<Header>(&bytes).expect("decodes"), h);
    }

    #[test]
    fn big_endian_and_padding_are_accepted() {
        let be = [0, 0, 0, 0, 0, 0, 0, 1, 0, 0, 0, 2, 0, 0, 0, 1, 0, 0, 0, 0];
        let h: Header = decode(&be).expect("big endian decodes");
        assert_eq!(h.stamp, Time { sec: 1, nanosec: 2 });
        assert_eq!(h.frame_id, "");
    }

    #[test]
    fn errors_name_the_problem() {
        assert!(matches!(
            decode::<Header>(&[0, 1]),
            Err(MsgError::NoHeader { len: 2, .. })
        ));
        assert!(matches!(
            decode::<Header>(&[0, 3, 0, 0, 1, 0, 0, 0]),
            Err(MsgError::BadEncapsulation { kind: [0, 3], .. })
        ));
        let bytes = encode(&Header::default()).expect("encodable");
        let err = decode::<Header>(&bytes[..bytes.len() - 1]).expect_err("truncated");
        assert!(
            matches!(
                err,
                MsgError::Truncated {
                    type_name: "Header",
                    ..
                }
            ),
            "{err}"
        );
        let mut long = bytes.clone();
        long.extend_from_slice(&[0; 8]);
        assert!(matches!(
            decode::<Header>(&long),
            Err(MsgError::TrailingBytes { count: 8, .. })
        ));
        let mut bad_utf8 = encode(&Header::new(Time::default(), "a")).expect("encodable");
        let n = bad_utf8.len();
        bad_utf8[n - 2] = 0xff;
        assert!(matches!(
            decode::<Header>(&bad_utf8),
            Err(MsgError::Malformed { .. })
        ));
    }
}
