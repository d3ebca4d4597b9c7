//! Serde mirrors of the ROS 2 messages we read and write, in field order of their `.msg`
//! definitions (CDR is positional), plus CDR encapsulation and the `ros2msg` schema texts for MCAP.

pub mod builtin_interfaces;
pub mod cdr;
pub mod convert;
pub mod diagnostic_msgs;
pub mod error;
pub mod filament_qc;
pub mod geometry_msgs;
pub mod nav_msgs;
pub mod outputs;
pub mod schemas;
pub mod sensor_msgs;
pub mod std_msgs;
pub mod tf2_msgs;
pub mod visualization_msgs;

#[cfg(test)]
mod field_order_tests;

/// A ROS 2 message type, its name spelled once (`package/msg/Type`) for DDS topics, MCAP
/// schemas and documentation alike.
pub trait RosMessage {
    const TYPE: &'static str;

    /// The package part of [`RosMessage::TYPE`].
    fn package() -> &'static str {
        Self::TYPE.split('/').next().unwrap_or_default()
    }

    /// The type part of [`RosMessage::TYPE`].
    fn type_name() -> &'static str {
        Self::TYPE.rsplit('/').next().unwrap_or_default()
    }
}

macro_rules! ros_message {
    ($($t:ty => $name:literal),* $(,)?) => {
        $(impl RosMessage for $t {
            const TYPE: &'static str = $name;
        })*
    };
}

ros_message! {
    sensor_msgs::PointCloud2 => "sensor_msgs/msg/PointCloud2",
    sensor_msgs::Image => "sensor_msgs/msg/Image",
    nav_msgs::Path => "nav_msgs/msg/Path",
    tf2_msgs::TFMessage => "tf2_msgs/msg/TFMessage",
    visualization_msgs::MarkerArray => "visualization_msgs/msg/MarkerArray",
    diagnostic_msgs::DiagnosticArray => "diagnostic_msgs/msg/DiagnosticArray",
    filament_qc::FilamentArray => "filament_qc_msgs/msg/FilamentArray",
    filament_qc::QualityReport => "filament_qc_msgs/msg/QualityReport",
}
