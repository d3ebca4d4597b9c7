//! Reading rosbag2 MCAP recordings (profile ros2, cdr messages, ros2msg schemas) held in memory.
//!
//! Sans-IO: the shell reads or maps the file and hands us the bytes. A bad message is skipped
//! with a reason and the rest is still read; a file cut short (the recorder was killed) yields
//! every message stored before the cut.

use crate::core::config::TopicsConfig;
use crate::msgs::geometry_msgs::TransformStamped;
use crate::msgs::nav_msgs::Path;
use crate::msgs::schemas::{MESSAGE_ENCODING, PATH, POINT_CLOUD2, TF_MESSAGE};
use crate::msgs::sensor_msgs::PointCloud2;
use crate::msgs::tf2_msgs::TFMessage;
use crate::msgs::{cdr, schemas};
use crate::recording::stream::{Event, Stream};
use crate::recording::RecordingError;
use mcap::Message;
use serde::Deserialize;
use std::borrow::Cow;
use std::collections::{BTreeMap, BTreeSet};
use std::fmt;

/// What a recording holds besides the scans themselves.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RecordingSummary {
    /// Every transform on the tf_static topic, in file order.
    pub transforms: Vec<TransformStamped>,
    /// Every transform on the (dynamic) tf topic, in file order.
    pub dynamic_transforms: Vec<TransformStamped>,
    /// The last path on the path topic that decoded.
    pub path: Option<Path>,
    /// Messages on the scan topic; [`scans`] decodes them and skips (and counts) bad ones.
    pub scan_count: usize,
    /// (topic, schema name, message count), sorted.
    pub topics: Vec<(String, String, u64)>,
    pub skipped: Vec<SkippedMessage>,
    /// Why and where reading stopped before the end of the file, if it did.
    pub truncated: Option<String>,
    /// What was read although it is unusual (a schema encoding other than ros2msg), per channel.
    pub notes: Vec<String>,
}

/// A message left out, with enough context to find it in the recording.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct SkippedMessage {
    pub topic: String,
    pub log_time: u64,
    pub reason: String,
}

impl fmt::Display for SkippedMessage {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "skipped message on {} at log time {}: {}", self.topic, self.log_time, self.reason)
    }
}

/// One scan as recorded: the message's own bytes, and the cloud they hold. The point data is
/// read where it lies in the message (tens of MB per scan): neither copied out of it for
/// decoding nor copied back in when the message is stored again.
#[derive(Clone, Debug, PartialEq)]
pub struct ScanMessage {
    pub log_time: u64,
    pub publish_time: u64,
    /// The cloud without its point data (`data` empty): header, size, fields, steps. The
    /// points are [`Self::data`]; [`Self::into_cloud`] gives the whole cloud.
    pub shell: PointCloud2,
    /// The message as recorded: CDR, encapsulation header included.
    pub payload: Vec<u8>,
    /// Where the point data lies in `payload`.
    pub points: std::ops::Range<usize>,
}

impl ScanMessage {
    /// The point data.
    pub fn data(&self) -> &[u8] {
        &self.payload[self.points.clone()]
    }

    /// The whole cloud, its point data moved to the front of the message's buffer.
    pub fn into_cloud(self) -> PointCloud2 {
        self.shell.with_points_of(self.payload, self.points)
    }
}

/// Reads everything but the scans' point data: transforms, the path, counts, problems.
///
/// A complete file with a summary section is read through its chunk index: only the chunks
/// that hold transforms or the path are decompressed, and the scans are counted from the
/// statistics (they are decoded, and bad ones skipped and counted, by [`scans`]). Any other
/// file is streamed whole.
pub fn summarize(bytes: &[u8], topics: &TopicsConfig) -> Result<RecordingSummary, RecordingError> {
    match summarize_indexed(bytes, topics) {
        Some(summary) => Ok(summary),
        None => summarize_streamed(bytes, topics),
    }
}

/// The whole-file path of [`summarize`], for files without a summary section (cut short).
fn summarize_streamed(bytes: &[u8], topics: &TopicsConfig) -> Result<RecordingSummary, RecordingError> {
    let mut stream = open_stream(bytes)?;
    let mut summary = RecordingSummary::default();
    let mut counts: BTreeMap<(String, String), u64> = BTreeMap::new();
    let mut noted = BTreeSet::new();
    while let Some(event) = stream.next_event() {
        let msg = match event {
            Event::Message(msg) => msg,
            Event::Lost { topic, log_time, reason } => {
                if topic == topics.scan {
                    summary.scan_count += 1;
                } else if [&topics.tf_static, &topics.tf, &topics.path].contains(&&topic) {
                    summary.skipped.push(SkippedMessage { topic, log_time, reason });
                }
                continue;
            }
        };
        if noted.insert(msg.channel.id) {
            summary.note_channel(&msg.channel, topics);
        }
        let topic = msg.channel.topic.as_str();
        let schema = msg.channel.schema.as_ref().map(|s| s.name.clone()).unwrap_or_default();
        *counts.entry((topic.to_string(), schema.clone())).or_insert(0) += 1;
        if topic == topics.scan && schema_matches(&schema, POINT_CLOUD2) {
            summary.scan_count += 1;
        } else {
            summary.take_context(&msg, topics);
        }
    }
    summary.topics = counts.into_iter().map(|((t, s), n)| (t, s, n)).collect();
    summary.truncated = stream.stopped;
    Ok(summary)
}

impl RecordingSummary {
    /// Why `topic` (the value of parameter `param`) gives nothing usable of type `type_name`:
    /// no messages at all, or messages of another type. `None` when it does.
    pub fn unusable_topic(&self, topic: &str, param: &str, type_name: &str) -> Option<String> {
        let on_topic: Vec<&(String, String, u64)> = self.topics.iter().filter(|t| t.0 == topic).collect();
        if on_topic.iter().any(|t| schema_matches(&t.1, type_name)) {
            return None;
        }
        match on_topic.first() {
            None => Some(format!("no messages on {topic} (parameter {param})")),
            Some((_, schema, n)) => Some(format!(
                "{topic} carries {n} message(s) of type {schema}, not {type_name} (set {param} to the topic of the {})",
                type_name.rsplit('/').next().unwrap_or(type_name)
            )),
        }
    }

    /// Notes a channel of a topic we read whose schema encoding is not ros2msg.
    fn note_channel(&mut self, channel: &mcap::Channel<'_>, topics: &TopicsConfig) {
        let wanted = [&topics.scan, &topics.path, &topics.tf_static, &topics.tf];
        let Some(schema) = channel.schema.as_ref().filter(|s| s.encoding != schemas::SCHEMA_ENCODING) else {
            return;
        };
        if wanted.contains(&&channel.topic) {
            self.notes.push(format!(
                "{} declares schema encoding {:?}, not {:?}; its messages are decoded as {} by the schema name",
                channel.topic,
                schema.encoding,
                schemas::SCHEMA_ENCODING,
                schema.name
            ));
        }
    }

    /// Keeps a transform or path message (skipping and counting a bad one); other topics are
    /// left alone.
    fn take_context(&mut self, msg: &Message<'_>, topics: &TopicsConfig) {
        let topic = msg.channel.topic.as_str();
        let result = if topic == topics.tf_static {
            typed::<TFMessage>(msg, TF_MESSAGE).map(|tf| self.transforms.extend(tf.transforms))
        } else if topic == topics.tf {
            typed::<TFMessage>(msg, TF_MESSAGE).map(|tf| self.dynamic_transforms.extend(tf.transforms))
        } else if topic == topics.path {
            typed::<Path>(msg, PATH).map(|path| self.path = Some(path))
        } else {
            Ok(())
        };
        if let Err(reason) = result {
            self.skipped.push(SkippedMessage { topic: topic.to_string(), log_time: msg.log_time, reason });
        }
    }
}

/// The chunk-index path of [`summarize`]; None when the file has no usable summary section.
fn summarize_indexed(bytes: &[u8], topics: &TopicsConfig) -> Option<RecordingSummary> {
    if !bytes.starts_with(mcap::MAGIC) {
        return None;
    }
    let index = crate::recording::stream::summary(bytes)?;
    let stats = index.stats.as_ref()?;
    if index.chunk_indexes.is_empty() {
        return None;
    }
    let context = |t: &str| t == topics.tf_static || t == topics.tf || t == topics.path;
    let wanted: Vec<u16> = index.channels.iter().filter(|(_, c)| context(&c.topic)).map(|(id, _)| *id).collect();
    let mut summary = RecordingSummary::default();
    let mut counts: BTreeMap<(String, String), u64> = BTreeMap::new();
    for channel in index.channels.values() {
        summary.note_channel(channel, topics);
    }
    for (id, n) in &stats.channel_message_counts {
        let channel = index.channels.get(id)?;
        let schema = channel.schema.as_ref().map(|s| s.name.clone()).unwrap_or_default();
        *counts.entry((channel.topic.clone(), schema.clone())).or_insert(0) += n;
        if channel.topic == topics.scan && schema_matches(&schema, POINT_CLOUD2) {
            summary.scan_count += *n as usize;
        }
    }
    for chunk in &index.chunk_indexes {
        if !chunk.message_index_offsets.keys().any(|id| wanted.contains(id)) {
            continue;
        }
        // Our own stream, not the crate's `stream_chunk`: that one reserves the chunk's
        // declared uncompressed size up front, which a damaged index can make exabytes.
        let start = usize::try_from(chunk.chunk_start_offset).ok()?;
        let end = start.checked_add(usize::try_from(chunk.chunk_length).ok()?)?;
        let mut stream = Stream::records(bytes, start, end, &index)?;
        while let Some(event) = stream.next_event() {
            match event {
                Event::Message(msg) if wanted.contains(&msg.channel.id) => summary.take_context(&msg, topics),
                Event::Lost { topic, log_time, reason } if context(&topic) => {
                    summary.skipped.push(SkippedMessage { topic, log_time, reason })
                }
                _ => {}
            }
        }
    }
    summary.topics = counts.into_iter().map(|((t, s), n)| (t, s, n)).collect();
    summary.notes.sort();
    Some(summary)
}

/// The scans on the scan topic, in file order; bad ones come as `Err` with the reason.
/// Not-an-MCAP and truncation are [`summarize`]'s to report; here they end the iteration
/// (see [`Scans::stopped`]).
pub fn scans<'a>(bytes: &'a [u8], topics: &TopicsConfig) -> Scans<'a> {
    let stream = open_stream(bytes).unwrap_or_else(|e| Stream::failed(e.to_string()));
    Scans { stream, topic: topics.scan.clone() }
}

/// Iterator over a recording's scans.
pub struct Scans<'a> {
    stream: Stream<'a>,
    topic: String,
}

impl Scans<'_> {
    /// Why the iteration ended before the end of the file, once it has.
    pub fn stopped(&self) -> Option<&str> {
        self.stream.stopped.as_deref()
    }

    /// File offset up to which the recording has been read: the bytes before it are not
    /// needed again by this iteration.
    pub fn consumed(&self) -> usize {
        self.stream.consumed()
    }
}

impl Iterator for Scans<'_> {
    type Item = Result<ScanMessage, SkippedMessage>;

    fn next(&mut self) -> Option<Self::Item> {
        loop {
            let msg = match self.stream.next_event()? {
                Event::Message(msg) => msg,
                Event::Lost { topic, log_time, reason } if topic == self.topic => {
                    return Some(Err(SkippedMessage { topic, log_time, reason }));
                }
                Event::Lost { .. } => continue,
            };
            if msg.channel.topic != self.topic {
                continue;
            }
            let (log_time, publish_time) = (msg.log_time, msg.publish_time);
            return Some(scan(msg, log_time, publish_time).map_err(|reason| SkippedMessage {
                topic: self.topic.clone(),
                log_time,
                reason,
            }));
        }
    }
}

/// A channel schema name is the type: `pkg/msg/Type`, or the older `pkg/Type`.
fn schema_matches(actual: &str, type_name: &str) -> bool {
    actual == type_name || actual == type_name.replacen("/msg/", "/", 1)
}

/// Decodes a message after checking its channel is what the topic should carry: the type by
/// the schema's name and CDR as the message encoding. The schema's own encoding and text do not
/// matter (our message mirrors are fixed), so a channel with another schema encoding (`ros2idl`,
/// or one we do not know) is still read; [`RecordingSummary::notes`] says so.
fn typed<'m, T: Deserialize<'m>>(msg: &'m Message<'_>, schema_name: &str) -> Result<T, String> {
    check_type(msg, schema_name)?;
    cdr::decode_borrowed(&msg.data).map_err(|e| e.to_string())
}

/// The channel of `msg` carries `schema_name` in CDR.
fn check_type(msg: &Message<'_>, schema_name: &str) -> Result<(), String> {
    let channel = &msg.channel;
    let actual = channel.schema.as_ref().map(|s| s.name.as_str()).unwrap_or("<none>");
    if !schema_matches(actual, schema_name) {
        return Err(format!("channel schema is {actual:?}, expected {schema_name:?}"));
    }
    if channel.message_encoding != MESSAGE_ENCODING {
        return Err(format!("message encoding is {:?}, expected {MESSAGE_ENCODING:?}", channel.message_encoding));
    }
    Ok(())
}

/// A scan message, decoded in place; an owned message (one that ends its chunk) keeps its
/// buffer, a borrowed one is copied once.
fn scan(msg: Message<'static>, log_time: u64, publish_time: u64) -> Result<ScanMessage, String> {
    check_type(&msg, POINT_CLOUD2)?;
    let (shell, points) = PointCloud2::decode_in_place(&msg.data).map_err(|e| e.to_string())?;
    let payload = match msg.data {
        Cow::Owned(data) => data,
        Cow::Borrowed(data) => data.to_vec(),
    };
    Ok(ScanMessage { log_time, publish_time, shell, payload, points })
}

/// The message stream of a recording after checking its magic: a file cut inside the magic is
/// a stream that read nothing, anything else without the magic is not an MCAP file.
fn open_stream(bytes: &[u8]) -> Result<Stream<'_>, RecordingError> {
    let magic = mcap::MAGIC;
    if bytes.len() < magic.len() && magic.starts_with(bytes) {
        return Ok(Stream::failed(format!("recording is {} bytes, cut inside the MCAP magic", bytes.len())));
    }
    if !bytes.starts_with(magic) {
        let head: Vec<String> = bytes.iter().take(8).map(|b| format!("{b:02x}")).collect();
        return Err(RecordingError::Mcap(format!("file starts with [{}], not the MCAP magic", head.join(" "))));
    }
    Ok(Stream::new(bytes))
}

#[cfg(test)]
mod tests;
