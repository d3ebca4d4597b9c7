//! Errors of the live node: bad command lines, names and parameters, and DDS set-up failures.

use thiserror::Error;

#[derive(Debug, Error)]
pub enum RosError {
    #[error("--ros-args: {flag} needs a value")]
    MissingValue { flag: String },
    #[error("--ros-args: {flag} {value:?} is not of the form NAME:=VALUE")]
    NotAssignment { flag: String, value: String },
    #[error("--ros-args: unknown argument {0:?}")]
    UnknownArgument(String),
    #[error("invalid ROS name {name:?}: {reason}")]
    BadName { name: String, reason: &'static str },
    #[error("ROS_DOMAIN_ID={0:?} is not an integer in 0..=232")]
    BadDomainId(String),
    #[error(transparent)]
    Config(#[from] crate::core::error::ConfigError),
    #[error(transparent)]
    Recording(#[from] crate::recording::RecordingError),
    #[error("DDS: {0}")]
    Dds(String),
}

impl RosError {
    /// Wraps a DDS library error with what was being set up (`map_err(RosError::dds("..."))`).
    pub fn dds<E: std::fmt::Display>(what: &str) -> impl FnOnce(E) -> RosError + '_ {
        move |e| RosError::Dds(format!("{what}: {e}"))
    }
}
