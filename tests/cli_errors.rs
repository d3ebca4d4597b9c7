//! The CLI's contract: exit 0 with a filament table on success; non-zero with a message that
//! names the problem otherwise.

use filament_qc::core::config::TopicsConfig;
use filament_qc::msgs::tf2_msgs::TFMessage;
use filament_qc::recording::read::{scans, summarize};
use filament_qc::recording::write::RecordingWriter;
use std::path::{Path, PathBuf};
use std::process::Command;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// Runs `filament-qc replay` and returns (success, stdout, stderr).
fn replay(recording: &Path, design: &Path, out: &Path) -> (bool, String, String) {
    replay_with(recording, design, out, &[])
}

fn replay_with(recording: &Path, design: &Path, out: &Path, extra: &[&str]) -> (bool, String, String) {
    let output = Command::new(env!("CARGO_BIN_EXE_filament-qc"))
        .arg("replay")
        .arg(recording)
        .arg("--design")
        .arg(design)
        .arg("--out")
        .arg(out)
        .arg("--params")
        .arg(root().join("launch-config/filament_qc.yaml"))
        .args(extra)
        .env("RUST_LOG", "error")
        .output()
        .expect("run filament-qc");
    let text = |b: &[u8]| String::from_utf8_lossy(b).to_string();
    (output.status.success(), text(&output.stdout), text(&output.stderr))
}

fn demo() -> (PathBuf, PathBuf) {
    (root().join("recordings/demo.mcap"), root().join("recordings/demo_design.stl"))
}

/// The demo recording with some topics left out or replaced.
fn demo_without(dir: &Path, keep_tf: bool, keep_path: bool) -> PathBuf {
    let topics = TopicsConfig::default();
    let bytes = std::fs::read(demo().0).expect("demo");
    let summary = summarize(&bytes, &topics).expect("summary");
    let mut w = RecordingWriter::for_topics(std::io::Cursor::new(Vec::new()), &topics).expect("writer");
    if keep_tf {
        w.write_tf(&topics.tf_static, 1, &TFMessage { transforms: summary.transforms.clone() }).expect("tf");
    }
    if keep_path {
        w.write_path(&topics.path, 2, summary.path.as_ref().expect("path")).expect("path");
    }
    for scan in scans(&bytes, &topics) {
        let scan = scan.expect("scan");
        w.write_cloud(&topics.scan, scan.log_time, &scan.clone().into_cloud()).expect("scan");
    }
    let path = dir.join("partial.mcap");
    std::fs::write(&path, w.finish().expect("finish").into_inner()).expect("write");
    path
}

#[test]
fn success_prints_the_filament_table() {
    let dir = tempfile::tempdir().expect("tempdir");
    let (rec, design) = demo();
    let (ok, stdout, stderr) = replay(&rec, &design, dir.path());
    assert!(ok, "{stderr}");
    assert!(stdout.contains("(10 filaments)") && stdout.contains("thickness"), "{stdout}");
    assert!(dir.path().join("filaments.json").exists());
}

#[test]
fn failures_name_the_problem() {
    let dir = tempfile::tempdir().expect("tempdir");
    let (rec, design) = demo();
    let missing = dir.path().join("nope.stl");
    let garbage = dir.path().join("garbage.mcap");
    std::fs::write(&garbage, b"this is not an MCAP file at all").expect("write");
    let millimetres = dir.path().join("mm.stl");
    let (v, t) = filament_qc::core::design::box_mesh([0.0, 0.0, 0.0], [430.0, 200.0, 581.0]);
    std::fs::write(&millimetres, filament_qc::core::design::to_binary_stl(&v, &t)).expect("write");
    let no_tf = demo_without(dir.path(), false, true);
    let cases: Vec<(PathBuf, PathBuf, &str)> = vec![
        (rec.clone(), missing, "nope.stl"),
        (garbage, design.clone(), "MCAP"),
        (rec.clone(), millimetres, "millimetres"),
        (no_tf, design.clone(), "no transform"),
    ];
    for (recording, design, needle) in cases {
        let (ok, _, stderr) = replay(&recording, &design, &dir.path().join("out"));
        assert!(!ok, "expected failure for {needle}");
        assert!(stderr.contains(needle), "expected {needle:?} in: {stderr}");
    }
    let dir2 = tempfile::tempdir().expect("tempdir");
    let no_path = demo_without(dir2.path(), true, false);
    let (ok, _, stderr) = replay(&no_path, &design, &dir2.path().join("out"));
    assert!(!ok && stderr.contains("/printing_path"), "{stderr}");
}

#[test]
fn every_unusable_topic_is_named_with_its_cause_in_one_run() {
    let dir = tempfile::tempdir().expect("tempdir");
    let (_, design) = demo();
    let no_path = demo_without(dir.path(), true, false);
    let out = dir.path().join("out");
    // The path topic points at the scans (wrong type), the scan topic at nothing: both named.
    let args = ["-p", "topics.path:=/scan", "-p", "topics.scan:=/nothing"];
    let (ok, _, stderr) = replay_with(&no_path, &design, &out, &args);
    assert!(!ok);
    assert!(
        stderr.contains(
            "/scan carries 1 message(s) of type sensor_msgs/msg/PointCloud2, not nav_msgs/msg/Path (set topics.path"
        ),
        "{stderr}"
    );
    assert!(stderr.contains("no messages on /nothing (parameter topics.scan)"), "{stderr}");
    assert!(
        stderr.contains("topics present: /scan (sensor_msgs/msg/PointCloud2), /tf_static (tf2_msgs/msg/TFMessage)"),
        "{stderr}"
    );
}

#[test]
fn a_cut_recording_says_that_it_is_truncated() {
    let dir = tempfile::tempdir().expect("tempdir");
    let (rec, design) = demo();
    let bytes = std::fs::read(rec).expect("demo");
    let cut = dir.path().join("cut.mcap");
    std::fs::write(&cut, &bytes[..bytes.len() * 9 / 10]).expect("write");
    let (ok, _, stderr) = replay(&cut, &design, &dir.path().join("out"));
    assert!(!ok);
    assert!(stderr.contains("no messages on /scan (parameter topics.scan)"), "{stderr}");
    assert!(stderr.contains("the recording is truncated"), "{stderr}");
}
