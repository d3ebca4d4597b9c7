//! Offline replay of MCAP recordings through the pipeline.

pub mod error;
pub mod outputs;
pub mod run;

pub use error::ReplayError;
pub use run::{run, run_with, FailedScan, ProcessedScan, ReplayOptions, ReplayReport};
