//! The functional core: configuration, geometry, the print plan, point-cloud decoding, the
//! transform buffer, the design model and the pipeline stages. Pure: it names no message, MCAP,
//! file, DDS or async type (`tests/layering.rs` enforces it), so everything here is tested
//! without a node or a recording, and the shells (replay, node, simulator, CLI) only convert.

pub mod cloud;
pub mod config;
pub mod design;
pub mod error;
pub mod geometry;
pub mod pipeline;
pub mod plan;
pub mod scan;
pub mod tf;
