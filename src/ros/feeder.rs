//! A scanner stand-in for the soak benchmark: latches a scanner pose and a printing path, then
//! publishes scans one call at a time, and reads the node's `/diagnostics` to learn how many it
//! processed, failed and dropped. Same topics and QoS as `replay --publish` (see `player`).

use super::error::RosError;
use super::padded::Padded;
use super::topics::{Qos, DIAGNOSTICS};
use crate::core::config::TopicsConfig;
use crate::msgs::diagnostic_msgs::DiagnosticArray;
use crate::msgs::nav_msgs::Path;
use crate::msgs::sensor_msgs::PointCloud2;
use crate::msgs::tf2_msgs::TFMessage;
use ros2_client::dds::rustdds::DomainParticipantBuilder;
use ros2_client::{Context, MessageTypeName, Node, NodeName, NodeOptions, Publisher, Subscription};

/// The node's counters as its latest `/diagnostics` message reported them.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct NodeCounts {
    pub received: u64,
    pub processed: u64,
    pub failed: u64,
    pub dropped: u64,
}

impl NodeCounts {
    /// Scans the node has finished with, one way or another.
    pub fn settled(&self) -> u64 {
        self.processed + self.failed + self.dropped
    }

    /// Reads the counters from a diagnostics message of the node (`None` if it has none).
    pub fn from_diagnostics(msg: &DiagnosticArray) -> Option<Self> {
        let status = msg.status.iter().find(|s| s.values.iter().any(|kv| kv.key == "scans_processed"))?;
        let get = |key: &str| {
            status.values.iter().find(|kv| kv.key == key).and_then(|kv| kv.value.parse::<u64>().ok()).unwrap_or(0)
        };
        Some(Self {
            received: get("scans_received"),
            processed: get("scans_processed"),
            failed: get("scans_failed"),
            dropped: get("queue_drops"),
        })
    }
}

pub struct Feeder {
    // Kept alive: dropping the node tears down its DDS entities.
    _node: Node,
    tf: Publisher<TFMessage>,
    path: Publisher<Path>,
    scan: Publisher<Padded<PointCloud2>>,
    diagnostics: Subscription<DiagnosticArray>,
    latest: NodeCounts,
    scan_topic: String,
}

impl Feeder {
    pub fn new(domain_id: u16, topics: &TopicsConfig, socket_receive_buffer: usize) -> Result<Self, RosError> {
        let participant = DomainParticipantBuilder::new(domain_id)
            .socket_receive_buffer_size(socket_receive_buffer)
            .build()
            .map_err(RosError::dds("cannot create the DDS participant"))?;
        let context =
            Context::from_domain_participant(participant).map_err(RosError::dds("cannot create the ROS context"))?;
        let node_name = NodeName::new("/", "filament_qc_feeder")
            .map_err(|e| RosError::BadName { name: format!("filament_qc_feeder ({e})"), reason: "rejected" })?;
        let mut node =
            context.new_node(node_name, NodeOptions::new()).map_err(RosError::dds("cannot create the node"))?;
        // As the player's (`replay --publish`) and the node's diagnostics.
        let latched = Qos::Latched.profile();
        let tf_qos = Qos::TfStatic.profile();
        let scan_qos = Qos::Scan { best_effort: false, depth: 2 }.profile();
        let diag_qos = Qos::Volatile { depth: 10 }.profile();
        // Bounded caches, as the node's (see super::bounded).
        let topic = |n: &str, pkg: &str, ty: &str, q: &ros2_client::qos::QosProfile| {
            let resolved = super::names::resolve(n, "/", "filament_qc_feeder", std::iter::empty())?;
            super::bounded::topic(&context, &resolved, MessageTypeName::new(pkg, ty), q)
        };
        let tf_topic = topic(&topics.tf_static, "tf2_msgs", "TFMessage", &tf_qos)?;
        let path_topic = topic(&topics.path, "nav_msgs", "Path", &latched)?;
        let scan_topic = topic(&topics.scan, "sensor_msgs", "PointCloud2", &scan_qos)?;
        let diag_topic = topic(DIAGNOSTICS, "diagnostic_msgs", "DiagnosticArray", &diag_qos)?;
        let tf = node.create_publisher(&tf_topic, Some(tf_qos)).map_err(RosError::dds(&topics.tf_static))?;
        let path = node.create_publisher(&path_topic, Some(latched)).map_err(RosError::dds(&topics.path))?;
        let scan = node.create_publisher(&scan_topic, Some(scan_qos)).map_err(RosError::dds(&topics.scan))?;
        let diagnostics = node.create_subscription(&diag_topic, Some(diag_qos)).map_err(RosError::dds(DIAGNOSTICS))?;
        Ok(Self {
            _node: node,
            tf,
            path,
            scan,
            diagnostics,
            latest: NodeCounts::default(),
            scan_topic: topics.scan.clone(),
        })
    }

    /// Publishes the scanner pose and the printing path, latched (transient local).
    pub fn latch(&self, tf: TFMessage, path: Path) -> Result<(), RosError> {
        self.tf.publish(tf).map_err(RosError::dds("/tf_static"))?;
        self.path.publish(path).map_err(RosError::dds("printing path"))
    }

    pub fn publish_scan(&self, cloud: PointCloud2) -> Result<(), RosError> {
        self.scan.publish(Padded::new(cloud)).map_err(RosError::dds(&self.scan_topic))
    }

    /// Reads every diagnostics message that arrived; returns the counters of the newest.
    pub fn poll(&mut self) -> NodeCounts {
        while let Ok(Some((msg, _))) = self.diagnostics.take() {
            if let Some(c) = NodeCounts::from_diagnostics(&msg) {
                // Counters only grow; a reordered older message must not move them back.
                if c.settled() >= self.latest.settled() {
                    self.latest = c;
                }
            }
        }
        self.latest
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::msgs::diagnostic_msgs::{DiagnosticStatus, KeyValue};

    #[test]
    fn counters_are_read_from_the_diagnostics_values() {
        let status = DiagnosticStatus {
            values: vec![
                KeyValue::new("scans_received", 7),
                KeyValue::new("scans_processed", 5),
                KeyValue::new("scans_failed", 1),
                KeyValue::new("queue_drops", 1),
            ],
            ..DiagnosticStatus::default()
        };
        let msg = DiagnosticArray { status: vec![status], ..DiagnosticArray::default() };
        let c = NodeCounts::from_diagnostics(&msg).expect("counters");
        assert_eq!(c, NodeCounts { received: 7, processed: 5, failed: 1, dropped: 1 });
        assert_eq!(c.settled(), 7);
        assert_eq!(NodeCounts::from_diagnostics(&DiagnosticArray::default()), None);
    }
}
