//! `filament-qc replay --publish`: plays a recording onto ROS 2 topics at its recorded pace
//! (like `ros2 bag play`, with a rate factor), so a live node can be tested from a recording.
//! The transforms and the printing path go out first, latched (transient local) as a print
//! cell publishes them; then each scan at its log time. The recording is a file or a rosbag2
//! bag directory, read as the replay reads it ([`crate::replay::source`]): split files one at
//! a time, each scan's pages handed back once it is published.

use super::error::RosError;
use super::padded::Padded;
use super::topics::Qos;
use crate::core::config::TopicsConfig;
use crate::msgs::nav_msgs::Path;
use crate::msgs::sensor_msgs::PointCloud2;
use crate::msgs::tf2_msgs::TFMessage;
use crate::msgs::RosMessage;
use crate::recording::{self, SkippedMessage};
use crate::replay::source;
use ros2_client::dds::rustdds::DomainParticipantBuilder;
use ros2_client::{Context, MessageTypeName, NodeName, NodeOptions};
use std::time::{Duration, Instant};

#[derive(Clone, Debug)]
pub struct PlayOptions {
    pub topics: TopicsConfig,
    /// Playback speed: 2.0 plays twice as fast as recorded.
    pub rate: f64,
    /// Time given to discovery before the first message, so subscribers already exist.
    pub wait: Duration,
    pub domain_id: u16,
    pub socket_receive_buffer: usize,
}

#[derive(Clone, Debug, Default)]
pub struct PlayReport {
    pub scans: usize,
    pub transforms: usize,
    pub path_poses: usize,
    pub skipped: Vec<SkippedMessage>,
    /// How the recording was found (a bag without metadata.yaml, a missing split file) and
    /// where it was cut short, each said once.
    pub notes: Vec<String>,
}

/// Plays `recording` (an MCAP file or a rosbag2 bag directory).
pub fn play(recording: &std::path::Path, options: &PlayOptions) -> Result<PlayReport, RosError> {
    let topics = &options.topics;
    let source = source::recording_files(recording)?;
    let summary = source::summarize(&source, topics)?;
    let participant = DomainParticipantBuilder::new(options.domain_id)
        .socket_receive_buffer_size(options.socket_receive_buffer)
        .build()
        .map_err(RosError::dds("cannot create the DDS participant"))?;
    let context =
        Context::from_domain_participant(participant).map_err(RosError::dds("cannot create the ROS context"))?;
    let node_name = NodeName::new("/", "filament_qc_player")
        .map_err(|e| RosError::BadName { name: format!("filament_qc_player ({e})"), reason: "rejected" })?;
    let mut node = context.new_node(node_name, NodeOptions::new()).map_err(RosError::dds("cannot create the node"))?;
    // Bounded caches (see super::bounded): with no node listening yet, an unbounded reliable
    // writer would keep every scan it played.
    let topic = |n: &str, ty: (&str, &str), q: Qos| {
        let resolved = super::names::resolve(n, "/", "filament_qc_player", std::iter::empty())?;
        super::bounded::topic(&context, &resolved, MessageTypeName::new(ty.0, ty.1), &q.profile())
    };
    let (tf_qos, latched, scan_qos) = (Qos::TfStatic, Qos::Latched, Qos::Scan { best_effort: false, depth: 2 });
    let tf_topic = topic(&topics.tf_static, (TFMessage::package(), TFMessage::type_name()), tf_qos)?;
    let path_topic = topic(&topics.path, (Path::package(), Path::type_name()), latched)?;
    let scan_topic = topic(&topics.scan, (PointCloud2::package(), PointCloud2::type_name()), scan_qos)?;
    let tf_pub = node
        .create_publisher::<TFMessage>(&tf_topic, Some(tf_qos.profile()))
        .map_err(RosError::dds(&topics.tf_static))?;
    let dynamic_tf_topic = topic(&topics.tf, (TFMessage::package(), TFMessage::type_name()), Qos::Tf)?;
    let dynamic_tf_pub = node
        .create_publisher::<TFMessage>(&dynamic_tf_topic, Some(Qos::Tf.profile()))
        .map_err(RosError::dds(&topics.tf))?;
    let path_pub =
        node.create_publisher::<Path>(&path_topic, Some(latched.profile())).map_err(RosError::dds(&topics.path))?;
    let scan_pub = node
        .create_publisher::<Padded<PointCloud2>>(&scan_topic, Some(scan_qos.profile()))
        .map_err(RosError::dds(&topics.scan))?;

    // Bad scan messages are counted once, by the scan streams below.
    let skipped = summary.skipped.iter().filter(|m| m.topic != topics.scan).cloned().collect();
    let notes = source.notes.iter().chain(&summary.notes).chain(&summary.truncated).cloned().collect();
    let mut report = PlayReport { skipped, notes, ..PlayReport::default() };
    std::thread::sleep(options.wait);
    if !summary.transforms.is_empty() {
        tf_pub
            .publish(TFMessage { transforms: summary.transforms.clone() })
            .map_err(RosError::dds(&topics.tf_static))?;
    }
    if !summary.dynamic_transforms.is_empty() {
        // Ahead of the scans, each with its own stamp: the node interpolates at the scans'.
        dynamic_tf_pub
            .publish(TFMessage { transforms: summary.dynamic_transforms.clone() })
            .map_err(RosError::dds(&topics.tf))?;
    }
    report.transforms = summary.transforms.len() + summary.dynamic_transforms.len();
    if let Some(path) = &summary.path {
        report.path_poses = path.poses.len();
        path_pub.publish(path.clone()).map_err(RosError::dds(&topics.path))?;
    }
    let rate = if options.rate > 0.0 { options.rate } else { 1.0 };
    let started = Instant::now();
    let mut first_log_time = None;
    for file in &source.files {
        let bytes = source::read(file)?;
        let mut stream = recording::scans(&bytes, topics);
        while let Some(item) = stream.next() {
            bytes.release_before(stream.consumed());
            let scan = match item {
                Ok(scan) => scan,
                Err(skipped) => {
                    report.skipped.push(skipped);
                    continue;
                }
            };
            let t0 = *first_log_time.get_or_insert(scan.log_time);
            let due = Duration::from_nanos(((scan.log_time.saturating_sub(t0)) as f64 / rate) as u64);
            if let Some(wait) = due.checked_sub(started.elapsed()) {
                std::thread::sleep(wait);
            }
            scan_pub.publish(Padded::new(scan.into_cloud())).map_err(RosError::dds(&topics.scan))?;
            report.scans += 1;
        }
    }
    // Reliable samples are acknowledged asynchronously: give the last one time to arrive.
    std::thread::sleep(options.wait);
    Ok(report)
}
