//! Incompatible QoS between the node's endpoints and the ones it discovers. DDS never matches
//! such a pair and says nothing on the wire: a best-effort scanner driver or a volatile path
//! planner would simply never be heard. rclcpp warns "incompatible QoS"; ros2-client 0.12
//! consumes RustDDS's incompatibility events itself and drops them, so the node compares the
//! discovered endpoints' QoS with its own once a second ([`QosWatch::check`]) and warns once
//! per topic, naming the policy, both sides and what to change.
//!
//! Only reliability and durability are compared: they are the two policies in which ROS 2
//! publishers and subscribers differ in practice (sensor-data vs default vs latched
//! profiles); the node sets no deadline, liveliness lease or ownership that could conflict.

use super::topics::{Direction, Qos, TopicSpec};
use std::collections::BTreeSet;

/// The two policies that decide matching here, as one endpoint declares them.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct EndpointQos {
    pub reliable: bool,
    pub transient_local: bool,
}

impl EndpointQos {
    fn describe(self) -> String {
        let r = if self.reliable { "reliable" } else { "best effort" };
        let d = if self.transient_local { "transient local" } else { "volatile" };
        format!("{r}, {d}")
    }
}

impl From<Qos> for EndpointQos {
    fn from(q: Qos) -> Self {
        match q {
            Qos::Scan { best_effort, .. } => Self { reliable: !best_effort, transient_local: false },
            Qos::Latched | Qos::TfStatic => Self { reliable: true, transient_local: true },
            Qos::Tf | Qos::Volatile { .. } => Self { reliable: true, transient_local: false },
            Qos::Clock => Self { reliable: false, transient_local: false },
        }
    }
}

/// The policy that keeps a writer and a reader apart, if any (DDS request/offered rules: the
/// writer must offer at least the reader's reliability and durability).
pub fn incompatible(writer: EndpointQos, reader: EndpointQos) -> Option<&'static str> {
    if reader.reliable && !writer.reliable {
        Some("reliability")
    } else if reader.transient_local && !writer.transient_local {
        Some("durability")
    } else {
        None
    }
}

/// A discovered endpoint of another participant: its DDS topic name (`rt/...`) and QoS.
#[derive(Clone, Debug)]
pub struct Remote {
    pub dds_topic: String,
    pub qos: EndpointQos,
}

/// What to change when `spec` (with its resolved name) cannot match, by the policy at fault.
fn fix(spec: &TopicSpec, policy: &str) -> String {
    match (spec.direction, spec.qos, policy) {
        (Direction::Subscribe, Qos::Scan { .. }, "reliability") => "set qos.scan.reliability:=best_effort".into(),
        // The only latched reader is the printing path's.
        (Direction::Subscribe, Qos::Latched, "durability") => {
            "set qos.path.durability:=volatile (the path is then received only when published after start-up)".into()
        }
        (Direction::Subscribe, Qos::TfStatic, _) => {
            "publish it as tf2_ros's StaticTransformBroadcaster does (reliable, transient local)".into()
        }
        (Direction::Subscribe, Qos::Tf, _) => "publish it reliably, as tf2_ros's TransformBroadcaster does".into(),
        (Direction::Subscribe, _, p) => format!("publish it with the {p} this node requests"),
        (Direction::Publish, _, _) => "subscribe with volatile durability (this topic is not latched)".into(),
    }
}

/// Warns once per topic about discovered endpoints that can never match the node's.
#[derive(Debug, Default)]
pub struct QosWatch {
    /// Each of the node's topics with its resolved name.
    ours: Vec<(TopicSpec, String)>,
    warned: BTreeSet<(String, Direction)>,
}

impl QosWatch {
    /// `resolved` pairs each of the node's topics (as [`super::topics::topics`] lists them)
    /// with its resolved name.
    pub fn new(ours: Vec<(TopicSpec, String)>) -> Self {
        Self { ours, warned: BTreeSet::new() }
    }

    /// One warning per topic not warned about before: remote writers on topics the node reads,
    /// remote readers on topics it writes, whose QoS can never match.
    pub fn check(&mut self, writers: &[Remote], readers: &[Remote]) -> Vec<String> {
        let mut out = Vec::new();
        for (spec, topic) in &self.ours {
            let qos = EndpointQos::from(spec.qos);
            let (remotes, side) = match spec.direction {
                Direction::Subscribe => (writers, "publisher"),
                Direction::Publish => (readers, "subscriber"),
            };
            let dds = format!("rt{topic}");
            for remote in remotes.iter().filter(|r| r.dds_topic == dds) {
                let (w, r) = match spec.direction {
                    Direction::Subscribe => (remote.qos, qos),
                    Direction::Publish => (qos, remote.qos),
                };
                let Some(policy) = incompatible(w, r) else { continue };
                if !self.warned.insert((topic.clone(), spec.direction)) {
                    break;
                }
                let (verb, no) = match spec.direction {
                    Direction::Subscribe => ("offers", "no messages will be received from it"),
                    Direction::Publish => ("requests", "it will receive nothing from this node"),
                };
                let remedy = fix(spec, policy);
                out.push(format!(
                    "incompatible QoS on {}: a {side} {verb} {} where this node {} {} ({policy} differs); {no}: {remedy}",
                    topic,
                    remote.qos.describe(),
                    if spec.direction == Direction::Subscribe { "requests" } else { "offers" },
                    qos.describe(),
                ));
                break;
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::core::config::Config;
    use crate::ros::topics::topics;

    const RELIABLE: EndpointQos = EndpointQos { reliable: true, transient_local: false };
    const BEST_EFFORT: EndpointQos = EndpointQos { reliable: false, transient_local: false };
    const LATCHED: EndpointQos = EndpointQos { reliable: true, transient_local: true };

    fn watch(config: &Config) -> QosWatch {
        QosWatch::new(topics(config).into_iter().map(|s| (s.clone(), s.name.replace('~', "/filament_qc"))).collect())
    }

    fn remote(topic: &str, qos: EndpointQos) -> Remote {
        Remote { dds_topic: format!("rt{topic}"), qos }
    }

    #[test]
    fn the_dds_request_offered_rules() {
        assert_eq!(incompatible(BEST_EFFORT, RELIABLE), Some("reliability"));
        assert_eq!(incompatible(RELIABLE, BEST_EFFORT), None);
        assert_eq!(incompatible(RELIABLE, LATCHED), Some("durability"));
        assert_eq!(incompatible(LATCHED, RELIABLE), None);
        assert_eq!(incompatible(BEST_EFFORT, LATCHED), Some("reliability"));
        assert_eq!(incompatible(LATCHED, LATCHED), None);
    }

    #[test]
    fn a_best_effort_scanner_driver_is_reported_once_with_the_parameter() {
        let mut w = watch(&Config::default());
        let writers = [remote("/scan", BEST_EFFORT), remote("/scan", BEST_EFFORT)];
        let got = w.check(&writers, &[]);
        assert_eq!(
            got,
            vec!["incompatible QoS on /scan: a publisher offers best effort, volatile where this node requests \
                 reliable, volatile (reliability differs); no messages will be received from it: set \
                 qos.scan.reliability:=best_effort"
                .to_string()]
        );
        assert!(w.check(&writers, &[]).is_empty(), "warned twice");
    }

    #[test]
    fn a_volatile_path_planner_names_the_path_durability() {
        let mut w = watch(&Config::default());
        let got = w.check(&[remote("/printing_path", RELIABLE)], &[]);
        assert_eq!(got.len(), 1, "{got:?}");
        assert!(got[0].starts_with("incompatible QoS on /printing_path:"), "{}", got[0]);
        assert!(
            got[0].contains("(durability differs)") && got[0].contains("qos.path.durability:=volatile"),
            "{}",
            got[0]
        );
    }

    #[test]
    fn matching_endpoints_and_other_topics_are_quiet() {
        let mut w = watch(&Config::default());
        let writers = [remote("/scan", RELIABLE), remote("/printing_path", LATCHED), remote("/other", BEST_EFFORT)];
        let readers = [remote("/filament_qc/filaments", LATCHED), remote("/diagnostics", RELIABLE)];
        assert!(w.check(&writers, &readers).is_empty());
        // A best-effort node reading a reliable writer of ours is compatible too.
        assert!(w.check(&[], &[remote("/filament_qc/markers", BEST_EFFORT)]).is_empty());
    }

    #[test]
    fn a_latched_subscriber_to_a_volatile_output_is_reported() {
        let mut w = watch(&Config::default());
        let got = w.check(&[], &[remote("/filament_qc/deviation_map", LATCHED)]);
        assert_eq!(got.len(), 1, "{got:?}");
        assert!(got[0].contains("a subscriber requests reliable, transient local"), "{}", got[0]);
        assert!(got[0].contains("subscribe with volatile durability"), "{}", got[0]);
    }

    #[test]
    fn a_best_effort_scan_reader_accepts_a_best_effort_driver() {
        let mut config = Config::default();
        config.qos.scan.reliability = "best_effort".into();
        let mut w = watch(&config);
        assert!(w.check(&[remote("/scan", BEST_EFFORT)], &[]).is_empty());
    }
}
