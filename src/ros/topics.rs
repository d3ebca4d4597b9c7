//! The node's topics: names (before namespace and remapping), message types, direction and
//! QoS, as `node::run` creates them and docs/node.md lists them (tests/ros_docs.rs checks).

use crate::config::Config;

pub const FILAMENTS: &str = "~/filaments";
pub const QUALITY: &str = "~/quality";
pub const MARKERS: &str = "~/markers";
pub const DEVIATION_MAP: &str = "~/deviation_map";
pub const DIAGNOSTICS: &str = "/diagnostics";
pub const CLOCK: &str = "/clock";

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Direction {
    Subscribe,
    Publish,
}

#[derive(Clone, Debug, PartialEq, Eq)]
pub struct TopicSpec {
    pub name: String,
    /// `package/msg/Type`.
    pub msg_type: String,
    pub direction: Direction,
    /// Human-readable QoS, as documented.
    pub qos: String,
}

fn spec(name: &str, msg_type: &str, direction: Direction, qos: String) -> TopicSpec {
    TopicSpec { name: name.to_string(), msg_type: msg_type.to_string(), direction, qos }
}

/// Every topic the node reads or writes with `config` (/clock only with use_sim_time).
pub fn topics(config: &Config) -> Vec<TopicSpec> {
    use Direction::{Publish, Subscribe};
    let t = &config.topics;
    let scan_qos = format!("{}, keep last {}", config.qos.scan.reliability.replace('_', " "), config.qos.scan.depth);
    let latched = || "reliable, transient local, keep last 1".to_string();
    let mut out = vec![
        spec(&t.scan, "sensor_msgs/msg/PointCloud2", Subscribe, scan_qos),
        spec(&t.path, "nav_msgs/msg/Path", Subscribe, latched()),
        spec(&t.tf_static, "tf2_msgs/msg/TFMessage", Subscribe, "reliable, transient local, keep last 100".into()),
        spec(&t.tf, "tf2_msgs/msg/TFMessage", Subscribe, "reliable, keep last 100".into()),
    ];
    if config.use_sim_time {
        out.push(spec(CLOCK, "rosgraph_msgs/msg/Clock", Subscribe, "best effort, keep last 1".into()));
    }
    out.extend([
        spec(FILAMENTS, "filament_qc_msgs/msg/FilamentArray", Publish, latched()),
        spec(QUALITY, "filament_qc_msgs/msg/QualityReport", Publish, latched()),
        spec(MARKERS, "visualization_msgs/msg/MarkerArray", Publish, latched()),
    ]);
    // Advertised always; silent when worker.publish_deviation_map is false.
    out.push(spec(DEVIATION_MAP, "sensor_msgs/msg/Image", Publish, "reliable, keep last 1".into()));
    out.push(spec(DIAGNOSTICS, "diagnostic_msgs/msg/DiagnosticArray", Publish, "reliable, keep last 10".into()));
    out
}
