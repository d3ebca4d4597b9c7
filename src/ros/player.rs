//! `filament-qc replay --publish`: plays a recording onto ROS 2 topics at its recorded pace
//! (like `ros2 bag play`, with a rate factor), so a live node can be tested from a recording.
//! The transforms and the printing path go out first, latched (transient local) as a print
//! cell publishes them; then each scan at its log time.

use super::error::RosError;
use super::node::{dds, reliable};
use super::padded::Padded;
use crate::config::TopicsConfig;
use crate::msgs::nav_msgs::Path;
use crate::msgs::sensor_msgs::PointCloud2;
use crate::msgs::tf2_msgs::TFMessage;
use crate::replay::recording::{self, SkippedMessage};
use ros2_client::dds::rustdds::DomainParticipantBuilder;
use ros2_client::qos::Durability;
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
}

pub fn play(bytes: &[u8], options: &PlayOptions) -> Result<PlayReport, RosError> {
    let topics = &options.topics;
    let summary = recording::summarize(bytes, topics).map_err(|e| RosError::Dds(e.to_string()))?;
    let participant = DomainParticipantBuilder::new(options.domain_id)
        .socket_receive_buffer_size(options.socket_receive_buffer)
        .build()
        .map_err(dds("cannot create the DDS participant"))?;
    let context = Context::from_domain_participant(participant).map_err(dds("cannot create the ROS context"))?;
    let node_name = NodeName::new("/", "filament_qc_player")
        .map_err(|e| RosError::BadName { name: format!("filament_qc_player ({e})"), reason: "rejected" })?;
    let mut node = context.new_node(node_name, NodeOptions::new()).map_err(dds("cannot create the node"))?;
    let latched = reliable(1).durability(Durability::TransientLocal);
    let tf_qos = reliable(100).durability(Durability::TransientLocal);
    // Bounded caches (see super::bounded): with no node listening yet, an unbounded reliable
    // writer would keep every scan it played.
    let topic = |_: &mut ros2_client::Node, n: &str, pkg: &str, ty: &str, q: &ros2_client::qos::QosProfile| {
        let resolved = super::names::resolve(n, "/", "filament_qc_player", std::iter::empty())?;
        super::bounded::topic(&context, &resolved, MessageTypeName::new(pkg, ty), q)
    };
    let tf_topic = topic(&mut node, &topics.tf_static, "tf2_msgs", "TFMessage", &tf_qos)?;
    let path_topic = topic(&mut node, &topics.path, "nav_msgs", "Path", &latched)?;
    let scan_qos = reliable(2);
    let scan_topic = topic(&mut node, &topics.scan, "sensor_msgs", "PointCloud2", &scan_qos)?;
    let tf_pub = node.create_publisher::<TFMessage>(&tf_topic, Some(tf_qos)).map_err(dds(&topics.tf_static))?;
    let path_pub = node.create_publisher::<Path>(&path_topic, Some(latched)).map_err(dds(&topics.path))?;
    let scan_pub =
        node.create_publisher::<Padded<PointCloud2>>(&scan_topic, Some(scan_qos)).map_err(dds(&topics.scan))?;

    let mut report = PlayReport { skipped: summary.skipped.clone(), ..PlayReport::default() };
    std::thread::sleep(options.wait);
    if !summary.transforms.is_empty() {
        report.transforms = summary.transforms.len();
        tf_pub.publish(TFMessage { transforms: summary.transforms.clone() }).map_err(dds(&topics.tf_static))?;
    }
    if let Some(path) = &summary.path {
        report.path_poses = path.poses.len();
        path_pub.publish(path.clone()).map_err(dds(&topics.path))?;
    }
    let rate = if options.rate > 0.0 { options.rate } else { 1.0 };
    let started = Instant::now();
    let mut first_log_time = None;
    for item in recording::scans(bytes, topics) {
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
        scan_pub.publish(Padded::new(scan.cloud)).map_err(dds(&topics.scan))?;
        report.scans += 1;
    }
    // Reliable samples are acknowledged asynchronously: give the last one time to arrive.
    std::thread::sleep(options.wait);
    Ok(report)
}
