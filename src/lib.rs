//! filament-qc: filament extraction and print-quality inspection of shotcrete 3D-printed walls
//! from terrestrial laser scans.
//!
//! A functional core with thin shells (see ARCHITECTURE.md): [`core`] is pure and turns a
//! scan, a design model and a print plan into filaments and a quality report. [`msgs`] mirrors
//! the ROS messages and converts them to core types; [`recording`] reads and writes MCAP;
//! [`replay`], [`ros`], [`sim`], [`eval`] and the binary are adapters around the core.

// One ROS distribution's message layouts at a time: `--features humble` alone would also keep
// the default `jazzy`, giving a Jazzy ros2-client with Humble's Marker layout.
#[cfg(all(feature = "jazzy", feature = "humble"))]
compile_error!(
    "features `jazzy` and `humble` exclude each other: build Humble with --no-default-features --features humble"
);
#[cfg(not(any(feature = "jazzy", feature = "humble")))]
compile_error!("choose a ROS distribution: feature `jazzy` (the default) or `humble`");

pub mod bench;
pub mod core;
pub mod document;
pub mod eval;
pub mod files;
pub mod fuzz;
pub mod malloc;
pub mod msgs;
pub mod recording;
pub mod render;
pub mod replay;
pub mod report;
pub mod ros;
pub mod sim;

pub use crate::core::config::Config;
pub use crate::core::design::DesignModel;
pub use crate::core::geometry::Face;
pub use crate::core::pipeline::{process_scan, ScanInput, ScanResult};
pub use crate::core::plan::PrintPlan;
