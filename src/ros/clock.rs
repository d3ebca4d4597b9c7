//! `/clock` for `use_sim_time`: `rosgraph_msgs/msg/Clock` read on a small DDS participant of its
//! own, since ros2-client's spinner already declares `/clock` with another type
//! (`builtin_interfaces/Time`) on the node's participant, which rmw's Clock publishers do not
//! match and which a second declaration there would contradict ("Inconsistent topic update").

use super::error::RosError;
use crate::msgs::builtin_interfaces::Time;
use futures::{Stream, StreamExt};
use ros2_client::dds::rustdds::{
    policy, CDRDeserializerAdapter, DomainParticipant, DomainParticipantBuilder, QosPolicyBuilder, TopicKind,
};
use serde::Deserialize;

/// `rosgraph_msgs/msg/Clock`.
#[derive(Clone, Copy, Debug, Default, Deserialize)]
pub struct Clock {
    pub clock: Time,
}

pub const CLOCK_TYPE: &str = "rosgraph_msgs::msg::dds_::Clock_";

/// Keeps the clock participant alive while its stream is read.
pub struct SimClock {
    _participant: DomainParticipant,
}

/// Subscribes to `/clock` on domain `domain_id`; the stream yields nanoseconds of sim time.
pub fn subscribe(domain_id: u16) -> Result<(SimClock, impl Stream<Item = i64> + Unpin), RosError> {
    let participant = DomainParticipantBuilder::new(domain_id).build().map_err(RosError::dds("/clock participant"))?;
    // Best effort and volatile: matches rclcpp's clock publishers and reliable ones alike.
    let qos = QosPolicyBuilder::new()
        .reliability(policy::Reliability::BestEffort)
        .durability(policy::Durability::Volatile)
        .history(policy::History::KeepLast { depth: 1 })
        .build();
    let topic = participant
        .create_topic("rt/clock".into(), CLOCK_TYPE.into(), &qos, TopicKind::NoKey)
        .map_err(RosError::dds("/clock topic"))?;
    let subscriber = participant.create_subscriber(&qos).map_err(RosError::dds("/clock subscriber"))?;
    let reader = subscriber
        .create_datareader_no_key::<Clock, CDRDeserializerAdapter<Clock>>(&topic, Some(qos))
        .map_err(RosError::dds("/clock reader"))?;
    let stream =
        reader.async_sample_stream().filter_map(|s| async move { s.ok().map(|s| s.into_value().clock.to_ns()) });
    Ok((SimClock { _participant: participant }, Box::pin(stream)))
}
