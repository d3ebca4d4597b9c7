//! Offline replay of MCAP recordings through the pipeline.

pub mod error;
pub mod outputs;
pub mod results_mcap;
pub mod run;
pub mod source;

pub use error::ReplayError;
pub use run::{
    run, run_full, run_with, Extras, FailedScan, OnScan, ProcessedScan, Progress, ReplayOptions, ReplayReport,
};
