//! Writing MCAP recordings as rosbag2 does: ros2 profile, cdr messages, ros2msg schemas,
//! QoS metadata per channel, zstd chunks.

use crate::core::config::TopicsConfig;
use crate::msgs::cdr;
use crate::msgs::nav_msgs::Path;
use crate::msgs::schemas::{self, IMAGE, MESSAGE_ENCODING, PATH, POINT_CLOUD2, SCHEMA_ENCODING, TF_MESSAGE};
use crate::msgs::sensor_msgs::{Image, PointCloud2};
use crate::msgs::tf2_msgs::TFMessage;
use crate::recording::RecordingError;
use mcap::records::MessageHeader;
use mcap::{Compression, WriteOptions, Writer};
use serde::Serialize;
use std::collections::{BTreeMap, HashMap};
use std::io::{Seek, Write};

/// Channel metadata key under which rosbag2 stores the publishers' QoS (YAML list).
pub const QOS_KEY: &str = "offered_qos_profiles";

/// rosbag2's QoS YAML (rmw enum values: history 1 keep_last, reliability 1 reliable,
/// durability 1 transient_local / 2 volatile, liveliness 1 automatic; durations infinite).
fn qos_yaml(latched: bool) -> String {
    let (depth, durability) = if latched { (1, 1) } else { (10, 2) };
    let infinite = "\n    sec: 9223372036\n    nsec: 854775807";
    format!(
        "- history: 1\n  depth: {depth}\n  reliability: 1\n  durability: {durability}\n  deadline:{infinite}\n  \
         lifespan:{infinite}\n  liveliness: 1\n  liveliness_lease_duration:{infinite}\n  \
         avoid_ros_namespace_conventions: false"
    )
}

fn write_err(e: impl std::fmt::Display) -> RecordingError {
    RecordingError::Write(e.to_string())
}

/// An MCAP recording being written. Call [`finish`](Self::finish) to write the summary; a
/// writer dropped without it leaves a file that [`super::read`] still reads up to the
/// last complete chunk.
pub struct RecordingWriter<W: Write + Seek> {
    inner: Writer<W>,
    latched: Vec<String>,
    /// topic -> (channel id, next sequence number).
    channels: HashMap<String, (u16, u32)>,
    schema_ids: HashMap<String, u16>,
}

impl<W: Write + Seek> RecordingWriter<W> {
    /// `latched_topics` get transient_local durability (as /tf_static and the path have).
    pub fn new(w: W, latched_topics: &[&str]) -> Result<Self, RecordingError> {
        Self::with_chunk_size(w, latched_topics, WriteOptions::DEFAULT_CHUNK_SIZE)
    }

    /// Like [`new`](Self::new) with a target uncompressed chunk size: the unit lost when a
    /// recording is cut short.
    pub fn with_chunk_size(w: W, latched_topics: &[&str], chunk_size: u64) -> Result<Self, RecordingError> {
        Self::with_options(w, latched_topics, chunk_size, Some((0, 0)))
    }

    /// Like [`new`](Self::new), with uncompressed chunks (as `ros2 bag record` writes by
    /// default): for outputs written while the cell waits for them. On a large wall's
    /// results.mcap (3 M points, mostly two point clouds) zstd level 1 on two threads saved 22 %
    /// of the file (87.6 against 113.0 MB) for 0.3 s of the replay's 1.5 s and 25 MB of peak
    /// memory; point coordinates barely compress.
    pub fn uncompressed(w: W, latched_topics: &[&str]) -> Result<Self, RecordingError> {
        Self::with_options(w, latched_topics, 8 * WriteOptions::DEFAULT_CHUNK_SIZE, None)
    }

    /// `zstd`: (level, threads), or None for uncompressed chunks; level 0 is zstd's default
    /// level, threads 0 compresses on the calling thread.
    fn with_options(
        w: W,
        latched_topics: &[&str],
        chunk_size: u64,
        zstd: Option<(u32, u32)>,
    ) -> Result<Self, RecordingError> {
        let (level, threads) = zstd.unwrap_or((0, 0));
        let options = WriteOptions::new()
            .chunk_size(Some(chunk_size))
            .compression_level(level)
            .profile("ros2")
            .library(concat!("filament-qc/", env!("CARGO_PKG_VERSION")))
            .compression(zstd.map(|_| Compression::Zstd))
            .compression_threads(threads);
        let inner = options.create(w).map_err(write_err)?;
        Ok(Self {
            inner,
            latched: latched_topics.iter().map(|t| t.to_string()).collect(),
            channels: HashMap::new(),
            schema_ids: HashMap::new(),
        })
    }

    /// A writer latching the configured tf_static and path topics.
    pub fn for_topics(w: W, topics: &TopicsConfig) -> Result<Self, RecordingError> {
        Self::new(w, &[topics.tf_static.as_str(), topics.path.as_str()])
    }

    pub fn write_tf(&mut self, topic: &str, log_time: u64, msg: &TFMessage) -> Result<(), RecordingError> {
        self.write(topic, TF_MESSAGE, log_time, msg)
    }

    pub fn write_path(&mut self, topic: &str, log_time: u64, msg: &Path) -> Result<(), RecordingError> {
        self.write(topic, PATH, log_time, msg)
    }

    pub fn write_cloud(&mut self, topic: &str, log_time: u64, msg: &PointCloud2) -> Result<(), RecordingError> {
        let payload = msg.encode_with_data(msg.data.len(), |out| out.copy_from_slice(&msg.data)).map_err(write_err)?;
        self.write_raw(topic, POINT_CLOUD2, log_time, log_time, &payload)
    }

    pub fn write_image(&mut self, topic: &str, log_time: u64, msg: &Image) -> Result<(), RecordingError> {
        let payload = cdr::encode_with_capacity(msg, msg.data.len() + 256).map_err(write_err)?;
        self.write_raw(topic, IMAGE, log_time, log_time, &payload)
    }

    /// Writes any message of a type [`schemas::schema_text`] knows, publish time = log time.
    pub fn write<T: Serialize>(
        &mut self,
        topic: &str,
        schema_name: &str,
        log_time: u64,
        msg: &T,
    ) -> Result<(), RecordingError> {
        let payload = cdr::encode(msg).map_err(write_err)?;
        self.write_raw(topic, schema_name, log_time, log_time, &payload)
    }

    /// Writes an already serialized payload (CDR with encapsulation header) as is.
    pub fn write_raw(
        &mut self,
        topic: &str,
        schema_name: &str,
        log_time: u64,
        publish_time: u64,
        payload: &[u8],
    ) -> Result<(), RecordingError> {
        let channel_id = self.channel(topic, schema_name)?;
        let Some(entry) = self.channels.get_mut(topic) else {
            return Err(write_err(format!("channel for {topic} vanished")));
        };
        let sequence = entry.1;
        entry.1 = entry.1.wrapping_add(1);
        let header = MessageHeader { channel_id, sequence, log_time, publish_time };
        self.inner.write_to_known_channel(&header, payload).map_err(write_err)
    }

    fn channel(&mut self, topic: &str, schema_name: &str) -> Result<u16, RecordingError> {
        if let Some(&(id, _)) = self.channels.get(topic) {
            return Ok(id);
        }
        let schema_id = self.schema(schema_name)?;
        let latched = self.latched.iter().any(|t| t == topic);
        let metadata = BTreeMap::from([(QOS_KEY.to_string(), qos_yaml(latched))]);
        let id = self.inner.add_channel(schema_id, topic, MESSAGE_ENCODING, &metadata).map_err(write_err)?;
        self.channels.insert(topic.to_string(), (id, 0));
        Ok(id)
    }

    fn schema(&mut self, schema_name: &str) -> Result<u16, RecordingError> {
        let name = schemas::canonical_name(schema_name)
            .ok_or_else(|| write_err(format!("no ros2msg schema known for {schema_name:?}")))?;
        if let Some(&id) = self.schema_ids.get(&name) {
            return Ok(id);
        }
        let text = schemas::schema_text(&name).ok_or_else(|| write_err(format!("no schema text for {name}")))?;
        let id = self.inner.add_schema(&name, SCHEMA_ENCODING, text.as_bytes()).map_err(write_err)?;
        self.schema_ids.insert(name, id);
        Ok(id)
    }

    /// Closes the current chunk, so what was written so far can be read without decompressing
    /// what follows (the transforms and the path, ahead of the large scans).
    pub fn end_chunk(&mut self) -> Result<(), RecordingError> {
        self.inner.flush().map_err(write_err)
    }

    /// Writes the last chunk and the summary section; returns the underlying writer.
    pub fn finish(mut self) -> Result<W, RecordingError> {
        self.inner.finish().map_err(write_err)?;
        Ok(self.inner.into_inner())
    }
}
