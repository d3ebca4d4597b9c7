//! MCAP recordings as rosbag2 writes them: a sans-IO reader (summary through the chunk index,
//! then a stream of scans) and a writer. Shared by the replay, the player, the simulator and
//! the tests; it knows message layouts (`msgs`) but nothing of the pipeline.

pub mod bag;
pub mod error;
mod lengths;
pub mod read;
mod stream;
pub mod write;

pub use error::RecordingError;
pub use read::{scans, summarize, RecordingSummary, ScanMessage, Scans, SkippedMessage};
pub use write::RecordingWriter;
