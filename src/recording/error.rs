//! Why a recording cannot be read or written as a whole.

use thiserror::Error;

/// A recording that cannot be replayed as a whole (single bad messages are skipped, counted and
/// reported instead).
#[derive(Debug, Error)]
pub enum RecordingError {
    #[error("cannot read recording {path}: {source}")]
    Io { path: String, source: std::io::Error },
    #[error("recording is not a readable MCAP file: {0}")]
    Mcap(String),
    #[error("recording has no messages on topic {topic} (topics present: {present})")]
    MissingTopic { topic: String, present: String },
    #[error("message on {topic} at log time {log_time} is not a valid {type_name}: {reason}")]
    BadMessage { topic: String, log_time: u64, type_name: &'static str, reason: String },
    #[error("cannot write recording: {0}")]
    Write(String),
}
