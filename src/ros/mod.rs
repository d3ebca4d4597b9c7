//! The live ROS 2 node `filament_qc`: the only module that touches ros2-client, RustDDS and
//! tokio. Everything it decides (arguments, names, parameters, queueing, transforms, messages)
//! lives in pure submodules; `node` wires them to DDS.

pub mod args;
pub mod bounded;
pub mod clock;
pub mod discovery;
pub mod error;
pub mod feeder;
pub mod launch;
pub mod logger;
pub mod names;
pub mod node;
#[cfg(test)]
mod outputs_tests;
pub mod padded;
pub mod params;
pub mod plan_input;
pub mod player;
pub mod qos_match;
pub mod queue;
pub mod status;
#[cfg(test)]
pub mod synthetic;
pub mod topics;
pub mod worker;

pub use error::RosError;

/// The DDS domain from a `ROS_DOMAIN_ID` value: unset or empty is domain 0, anything else must
/// be an integer in 0..=232 (the range rmw accepts for the default port mapping).
pub fn domain_id(env: Option<&str>) -> Result<u16, RosError> {
    match env.map(str::trim).filter(|s| !s.is_empty()) {
        None => Ok(0),
        Some(s) => s.parse::<u16>().ok().filter(|d| *d <= 232).ok_or_else(|| RosError::BadDomainId(s.to_string())),
    }
}

/// [`domain_id`] of this process's `ROS_DOMAIN_ID`.
pub fn domain_id_from_env() -> Result<u16, RosError> {
    domain_id(std::env::var("ROS_DOMAIN_ID").ok().as_deref())
}
