//! Benchmarks that print figures: accuracy on the simulated walls (the named presets and the
//! randomised suite), speed, and the node's memory over many scans (soak). Targets are checked
//! here by people reading tables, never by timed assertions in tests.

pub mod accuracy;
pub mod netns;
pub mod soak;
pub mod speed;
pub mod suite;
