//! Serde mirrors of the ROS 2 messages we read and write, in field order of their `.msg`
//! definitions, plus CDR encapsulation and the `ros2msg` schema texts for MCAP.

pub mod sensor_msgs;
