//! Fuzz harness bodies: each takes arbitrary bytes and runs one decoder the way a shell does,
//! on input from files or the network. Written once here so that the `cargo fuzz` crate
//! (`fuzz/`, nightly) and the stable regression test (`tests/fuzz_regressions.rs`, which replays
//! the committed seeds and every input a fuzz run found) run the same code. A harness never
//! panics and never allocates much more than its input: a malformed input is an `Err` the
//! harness drops. See ROBUSTNESS.md for the runs and what they found.

mod cloud;
mod inputs;

pub use cloud::point_cloud_layout;
pub use inputs::{cdr_messages, mcap_recording, mesh_obj, mesh_ply, mesh_stl, params_yaml, rosbag2_metadata};

/// A harness: bytes in, nothing out but a panic on a bug.
pub type Harness = fn(&[u8]);

/// Every harness by its target name (the `fuzz/fuzz_targets/<name>.rs` file and the corpus
/// folders `fuzz/seeds/<name>/` and `fuzz/regressions/<name>/`).
pub const TARGETS: &[(&str, Harness)] = &[
    ("point_cloud_layout", point_cloud_layout),
    ("cdr_messages", cdr_messages),
    ("mcap_recording", mcap_recording),
    ("rosbag2_metadata", rosbag2_metadata),
    ("mesh_stl", mesh_stl),
    ("mesh_obj", mesh_obj),
    ("mesh_ply", mesh_ply),
    ("params_yaml", params_yaml),
];
