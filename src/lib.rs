//! filament-qc: filament extraction and print-quality inspection of shotcrete 3D-printed walls
//! from terrestrial laser scans.
//!
//! The crate is a functional core with thin shells: [`pipeline`] is pure (no ROS, no files, no
//! async) and turns a scan, a design model and a print plan into filaments and a quality
//! report; [`replay`], [`sim`] and the binary are adapters that feed it and write its results.

pub mod bench;
pub mod cloud;
pub mod config;
pub mod design;
pub mod error;
pub mod eval;
pub mod geometry;
pub mod msgs;
pub mod pipeline;
pub mod plan;
pub mod render;
pub mod replay;
pub mod report;
pub mod ros;
pub mod sim;
pub mod tf;

pub use config::Config;
pub use design::DesignModel;
pub use error::{CdrError, CloudError, ConfigError, DesignError, PipelineError, RecordingError, SimError};
pub use geometry::Face;
pub use pipeline::{process_scan, ScanInput, ScanResult};
pub use plan::PrintPlan;
