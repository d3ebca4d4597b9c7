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
    /// Every topic the replay needs and cannot use, each with why, in one error.
    #[error("recording cannot be replayed: {}; topics present: {present}{}", problems.join("; "), truncated.as_ref().map(|t| format!("; the recording is truncated ({t}), so the messages may have been in the part that was lost")).unwrap_or_default())]
    MissingTopics { problems: Vec<String>, present: String, truncated: Option<String> },
    #[error("message on {topic} at log time {log_time} is not a valid {type_name}: {reason}")]
    BadMessage { topic: String, log_time: u64, type_name: &'static str, reason: String },
    /// A rosbag2 bag directory whose metadata cannot be used.
    #[error("cannot read the rosbag2 bag: {0}")]
    Bag(String),
    #[error("cannot write recording: {0}")]
    Write(String),
}
