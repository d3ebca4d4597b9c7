//! The node's readers: scan, printing path, /tf_static and /tf, with the QoS of
//! [`crate::ros::topics`].

use super::NodeSetup;
use crate::msgs::nav_msgs::Path;
use crate::msgs::sensor_msgs::PointCloud2;
use crate::msgs::tf2_msgs::TFMessage;
use crate::msgs::RosMessage;
use crate::ros::bounded;
use crate::ros::error::RosError;
use crate::ros::topics::{self, Qos};
use ros2_client::{Context, MessageTypeName, Node, Subscription};
use serde::de::DeserializeOwned;

pub struct Subscriptions {
    pub scan: Subscription<PointCloud2>,
    pub path: Subscription<Path>,
    pub tf_static: Subscription<TFMessage>,
    pub tf: Subscription<TFMessage>,
    /// Resolved topic names.
    pub scan_topic: String,
    pub path_topic: String,
    pub tf_static_topic: String,
    pub tf_topic: String,
    /// What the start-up log lists: each resolved name with its QoS.
    pub names: Vec<String>,
}

fn subscribe<M: RosMessage + DeserializeOwned + 'static>(
    context: &Context,
    node: &mut Node,
    topic: &str,
    qos: Qos,
) -> Result<Subscription<M>, RosError> {
    let profile = qos.profile();
    // Caches bounded to the history depth: see crate::ros::bounded.
    let t = bounded::topic(context, topic, MessageTypeName::new(M::package(), M::type_name()), &profile)?;
    node.create_subscription::<M>(&t, Some(profile)).map_err(RosError::dds(topic))
}

impl Subscriptions {
    pub fn create(context: &Context, node: &mut Node, setup: &NodeSetup) -> Result<Self, RosError> {
        let t = &setup.config.topics;
        let (scan_topic, path_topic) = (setup.resolve(&t.scan)?, setup.resolve(&t.path)?);
        let (tf_static_topic, tf_topic) = (setup.resolve(&t.tf_static)?, setup.resolve(&t.tf)?);
        let (scan_qos, path_qos) = (topics::scan_qos(&setup.config), topics::path_qos(&setup.config));
        let names = vec![
            format!("{scan_topic} ({})", scan_qos.describe()),
            format!("{path_topic} ({})", path_qos.describe()),
            format!("{tf_static_topic} ({})", Qos::TfStatic.describe()),
            format!("{tf_topic} ({})", Qos::Tf.describe()),
        ];
        Ok(Self {
            scan: subscribe(context, node, &scan_topic, scan_qos)?,
            path: subscribe(context, node, &path_topic, path_qos)?,
            tf_static: subscribe(context, node, &tf_static_topic, Qos::TfStatic)?,
            tf: subscribe(context, node, &tf_topic, Qos::Tf)?,
            scan_topic,
            path_topic,
            tf_static_topic,
            tf_topic,
            names,
        })
    }
}
