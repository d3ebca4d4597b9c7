//! DDS topics whose caches keep no more samples than their history depth.
//!
//! RustDDS 0.15 (ros2-client 0.12) holds every received sample of a topic in the
//! participant's topic cache, taken or not, until the cache is over the topic's
//! `ResourceLimits::max_samples`, which is 64 when none is given: a reader's `KeepLast` depth
//! does not shorten it. A reliable writer with no matched reader likewise keeps every sample
//! it wrote, up to 8192. For 4 MB scans that is 250 MB of old scans in the node, and for the
//! node's outputs a few hundred kB more per scan while nobody listens (measured with
//! `bench soak`; BENCHMARKS.md "Soak"). ros2-client's `QosProfile` has no resource limits, so
//! the topic is created here, on the DDS participant, with `max_samples` = the history
//! depth: readers and writers created on it inherit the limit from the topic's QoS.

use super::error::RosError;
use super::node::{dds, name};
use ros2_client::dds::rustdds::{self, policy, QosPolicies, QosPolicyBuilder, TopicKind};
use ros2_client::qos::{History, QosProfile};
use ros2_client::{Context, MessageTypeName};

/// The DDS QoS of `qos` with `max_samples` = its `KeepLast` depth (`KeepAll`: no limit).
pub fn dds_qos(qos: &QosProfile) -> QosPolicies {
    let base = QosPolicies::from(qos);
    match qos.history {
        History::KeepLast { depth } => {
            let depth = i32::try_from(depth.max(1)).unwrap_or(i32::MAX);
            let limits =
                policy::ResourceLimits { max_samples: depth, max_instances: 1, max_samples_per_instance: depth };
            base.modify_by(&QosPolicyBuilder::new().resource_limits(limits).build())
        }
        History::KeepAll => base,
    }
}

/// Creates the DDS topic of the absolute ROS name `resolved` (as `names::resolve` gives it)
/// with the bounded QoS of `qos`; use it with `Node::create_subscription`/`create_publisher`.
pub fn topic(
    context: &Context,
    resolved: &str,
    ty: MessageTypeName,
    qos: &QosProfile,
) -> Result<rustdds::Topic, RosError> {
    // Validates the name; absolute ROS names map to "rt" + name on DDS (rmw's convention).
    name(resolved)?;
    if !resolved.starts_with('/') {
        return Err(RosError::BadName { name: resolved.to_string(), reason: "must be absolute (resolved)" });
    }
    context
        .domain_participant()
        .create_topic(format!("rt{resolved}"), ty.dds_msg_type(), &dds_qos(qos), TopicKind::NoKey)
        .map_err(dds(resolved))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ros::node::reliable;

    #[test]
    fn keep_last_depth_becomes_the_sample_limit() {
        let q = dds_qos(&reliable(2));
        let limits = q.resource_limits().expect("limits");
        assert_eq!((limits.max_samples, limits.max_samples_per_instance), (2, 2));
        assert_eq!(q.history(), Some(policy::History::KeepLast { depth: 2 }));
        assert!(matches!(q.reliability(), Some(policy::Reliability::Reliable { .. })));
        let all = QosProfile { history: History::KeepAll, ..reliable(1) };
        assert_eq!(dds_qos(&all).resource_limits(), None);
    }
}
