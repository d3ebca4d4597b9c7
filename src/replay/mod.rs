//! replay (to be written).

pub mod recording;
pub mod writer;
