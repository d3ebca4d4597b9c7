//! Simulation specs that cannot be simulated.

use thiserror::Error;

/// A simulation spec that cannot be simulated.
#[derive(Debug, Error, PartialEq)]
pub enum SimError {
    #[error("simulation parameter {name} = {value}: {reason}")]
    Invalid { name: &'static str, value: String, reason: &'static str },
}
