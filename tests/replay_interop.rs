//! The shipped recording re-encoded by an independent writer (Python mcap + mcap-ros2-support)
//! replays to exactly the same filaments as the original.

mod common;

use filament_qc::core::config::Config;
use filament_qc::replay::ReplayOptions;
use std::path::Path;

fn replay(recording: &Path, out: &Path) -> filament_qc::document::FilamentsDocument {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let options = ReplayOptions {
        recording: recording.to_path_buf(),
        design: Some(root.join("recordings/demo_design.stl")),
        out: out.to_path_buf(),
        config: Config::default(),
    };
    let report = common::replay(&options);
    assert!(report.skipped.is_empty() && report.failed.is_empty(), "{:?} {:?}", report.skipped, report.failed);
    report.document
}

#[test]
fn recording_rewritten_by_python_replays_identically() {
    let Some(python) = common::python() else { return };
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let dir = tempfile::tempdir().expect("tempdir");
    let original = root.join("recordings/demo.mcap");
    let rewritten = dir.path().join("rewritten.mcap");
    common::run(&python, "rewrite_recording.py", &[&original, &rewritten]);
    assert_ne!(std::fs::read(&original).expect("read"), std::fs::read(&rewritten).expect("read"), "not re-encoded");
    let a = replay(&original, &dir.path().join("a"));
    let b = replay(&rewritten, &dir.path().join("b"));
    assert!(!a.scans.is_empty() && !a.scans[0].filaments.is_empty());
    assert_eq!(a, b);
}
