//! Offline replay of MCAP recordings through the pipeline.

pub mod outputs;
pub mod recording;
pub mod run;
pub mod writer;

pub use run::{run, ReplayOptions, ReplayReport};
