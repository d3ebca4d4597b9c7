//! The live ROS 2 node `filament_qc`: the only module that touches ros2-client, RustDDS and
//! tokio. Everything it decides (arguments, names, parameters, queueing, transforms, messages)
//! lives in pure submodules; `node` wires them to DDS.

pub mod args;
pub mod bounded;
pub mod clock;
pub mod error;
pub mod feeder;
pub mod names;
pub mod params;
pub mod queue;

pub mod topics;

pub use error::RosError;
pub mod launch;
pub mod malloc;
pub mod node;
pub mod outputs;
pub mod padded;
pub mod player;
#[cfg(test)]
pub mod synthetic;
pub mod worker;
