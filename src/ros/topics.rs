//! The node's topics: names (before namespace and remapping), message types, direction and
//! QoS. The node creates its readers and writers from this table and docs/node.md lists it
//! (tests/ros_docs.rs checks), so the documented QoS is the QoS used.

use crate::core::config::Config;
use crate::msgs::diagnostic_msgs::DiagnosticArray;
use crate::msgs::filament_qc::{FilamentArray, QualityReport};
use crate::msgs::nav_msgs::Path;
use crate::msgs::sensor_msgs::{Image, PointCloud2};
use crate::msgs::tf2_msgs::TFMessage;
use crate::msgs::visualization_msgs::MarkerArray;
use crate::msgs::RosMessage;
use ros2_client::qos::{Durability, History, QosProfile, Reliability, WhenFull};

pub const FILAMENTS: &str = "~/filaments";
pub const QUALITY: &str = "~/quality";
pub const MARKERS: &str = "~/markers";
pub const DEVIATION_MAP: &str = "~/deviation_map";
pub const FACE_POINTS: &str = "~/face_points";
pub const DIAGNOSTICS: &str = "/diagnostics";
pub const CLOCK: &str = "/clock";

#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum Direction {
    Subscribe,
    Publish,
}

/// The QoS of one topic.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Qos {
    /// Reliable (or best effort, for such scanner drivers), keep last `depth`.
    Scan { best_effort: bool, depth: usize },
    /// Reliable, transient local, keep last 1: map-like data (REP 2003), for late joiners.
    Latched,
    /// tf2_ros's static listener: reliable, transient local, keep last 100.
    TfStatic,
    /// tf2_ros's dynamic listener: reliable, volatile, keep last 100.
    Tf,
    /// rclcpp's ClockQoS: best effort, keep last 1 (built in `super::clock`).
    Clock,
    /// Reliable, volatile, keep last `depth`.
    Volatile { depth: usize },
}

impl Qos {
    /// As docs/node.md states it.
    pub fn describe(self) -> String {
        match self {
            Qos::Scan { best_effort, depth } => {
                format!("{}, keep last {depth}", if best_effort { "best effort" } else { "reliable" })
            }
            Qos::Latched => "reliable, transient local, keep last 1".into(),
            Qos::TfStatic => "reliable, transient local, keep last 100".into(),
            Qos::Tf => "reliable, keep last 100".into(),
            Qos::Clock => "best effort, keep last 1".into(),
            Qos::Volatile { depth } => format!("reliable, keep last {depth}"),
        }
    }

    /// The DDS profile the node creates the topic with.
    pub fn profile(self) -> QosProfile {
        let reliable = |depth: usize| {
            QosProfile::subscription_default()
                .reliability(Reliability::Reliable { when_full: WhenFull::DEFAULT })
                .history(History::KeepLast { depth })
        };
        match self {
            Qos::Scan { best_effort: true, depth } => reliable(depth).reliability(Reliability::BestEffort),
            Qos::Scan { best_effort: false, depth } | Qos::Volatile { depth } => reliable(depth),
            Qos::Latched => reliable(1).durability(Durability::TransientLocal),
            Qos::TfStatic => reliable(100).durability(Durability::TransientLocal),
            Qos::Tf => reliable(100),
            Qos::Clock => reliable(1).reliability(Reliability::BestEffort),
        }
    }
}

#[derive(Clone, Debug, PartialEq, Eq)]
pub struct TopicSpec {
    pub name: String,
    /// `package/msg/Type`.
    pub msg_type: &'static str,
    pub direction: Direction,
    pub qos: Qos,
}

fn spec<M: RosMessage>(name: &str, direction: Direction, qos: Qos) -> TopicSpec {
    TopicSpec { name: name.to_string(), msg_type: M::TYPE, direction, qos }
}

/// The scan reader's QoS from `qos.scan.*`.
pub fn scan_qos(config: &Config) -> Qos {
    Qos::Scan { best_effort: config.qos.scan.reliability == "best_effort", depth: config.qos.scan.depth as usize }
}

/// The path reader's QoS from `qos.path.durability`: latched unless the planner publishes it
/// volatile.
pub fn path_qos(config: &Config) -> Qos {
    if config.qos.path.durability == "volatile" {
        Qos::Volatile { depth: 1 }
    } else {
        Qos::Latched
    }
}

/// Every topic the node reads or writes with `config` (/clock only with use_sim_time).
pub fn topics(config: &Config) -> Vec<TopicSpec> {
    use Direction::{Publish, Subscribe};
    let t = &config.topics;
    let mut out = vec![
        spec::<PointCloud2>(&t.scan, Subscribe, scan_qos(config)),
        spec::<Path>(&t.path, Subscribe, path_qos(config)),
        spec::<TFMessage>(&t.tf_static, Subscribe, Qos::TfStatic),
        spec::<TFMessage>(&t.tf, Subscribe, Qos::Tf),
    ];
    if config.use_sim_time {
        out.push(TopicSpec {
            name: CLOCK.into(),
            msg_type: "rosgraph_msgs/msg/Clock",
            direction: Subscribe,
            qos: Qos::Clock,
        });
    }
    out.extend([
        spec::<FilamentArray>(FILAMENTS, Publish, Qos::Latched),
        spec::<QualityReport>(QUALITY, Publish, Qos::Latched),
        spec::<MarkerArray>(MARKERS, Publish, Qos::Latched),
        // Advertised always; silent when worker.publish_deviation_map is false.
        spec::<Image>(DEVIATION_MAP, Publish, Qos::Volatile { depth: 1 }),
        // Advertised always; silent when worker.publish_face_points is false.
        spec::<PointCloud2>(FACE_POINTS, Publish, Qos::Volatile { depth: 1 }),
        spec::<DiagnosticArray>(DIAGNOSTICS, Publish, Qos::Volatile { depth: 10 }),
    ]);
    out
}
