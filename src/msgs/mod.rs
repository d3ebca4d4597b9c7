//! Serde mirrors of the ROS 2 messages we read and write, in field order of their `.msg`
//! definitions (CDR is positional), plus CDR encapsulation and the `ros2msg` schema texts for MCAP.

pub mod builtin_interfaces;
pub mod cdr;
pub mod diagnostic_msgs;
pub mod filament_qc;
pub mod geometry_msgs;
pub mod nav_msgs;
pub mod schemas;
pub mod sensor_msgs;
pub mod std_msgs;
pub mod tf2_msgs;
pub mod visualization_msgs;

#[cfg(test)]
mod field_order_tests;
