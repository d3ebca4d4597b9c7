//! Benchmarks that print figures: accuracy on the simulated suite (and later speed). Targets are
//! checked here by people reading tables, never by timed assertions in tests.

pub mod accuracy;
pub mod netns;
pub mod soak;
