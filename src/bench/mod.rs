//! Benchmarks that print figures: accuracy on the simulated walls (the named presets and the
//! randomised suite) and speed. Targets are checked here by people reading tables, never by
//! timed assertions in tests.

pub mod accuracy;
pub mod suite;
