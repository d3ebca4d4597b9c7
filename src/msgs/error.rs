//! CDR payloads that cannot be decoded or encoded.

use thiserror::Error;

/// A CDR payload (one ROS 2 serialized message) that cannot be decoded or encoded.
#[derive(Debug, Error, PartialEq)]
pub enum CdrError {
    #[error("CDR payload has {len} bytes, fewer than the 4-byte encapsulation header")]
    TooShort { len: usize },
    #[error("CDR encapsulation {0:#04x} {1:#04x} is not plain CDR (00 00 big endian or 00 01 little endian)")]
    Encapsulation(u8, u8),
    #[error("CDR payload of {len} bytes does not decode: {reason}")]
    Decode { len: usize, reason: String },
    #[error("cannot encode as CDR: {0}")]
    Encode(String),
}
