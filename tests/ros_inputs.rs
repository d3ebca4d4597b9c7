//! Printing path and transform problems on the live node, seen where an operator sees them:
//! on `/diagnostics`, received by the independent Cyclone DDS peer (tests/python/ros_peer.py)
//! in a private loopback-only network namespace (ROBUSTNESS.md, "Printing path and transforms
//! on the live node"):
//! - an empty path is ignored: the status names it and why, not "nothing on /printing_path";
//!   the next valid path is used, and an empty path between two scans leaves it in place (the
//!   newest *valid* path wins): both scans come out as the offline replay's;
//! - a scanner transform from the wrong parent (no chain to `frames.design`): the scan is held
//!   with a status naming the transform it waits for, then fails naming what is known.

mod ros_common;

use filament_qc::core::config::TopicsConfig;
use filament_qc::msgs::tf2_msgs::TFMessage;
use filament_qc::recording::{self, RecordingWriter};
use ros_common::*;
use std::path::{Path, PathBuf};

fn demo() -> (PathBuf, PathBuf) {
    (manifest().join("recordings/demo.mcap"), manifest().join("recordings/demo_design.stl"))
}

#[test]
fn an_empty_path_is_named_on_diagnostics_and_the_valid_path_kept() {
    const NAME: &str = "an_empty_path_is_named_on_diagnostics_and_the_valid_path_kept";
    if !enter_netns(NAME) {
        return;
    }
    let tmp = tempfile::tempdir().expect("tempdir");
    let (rec, design) = two_scan_case(tmp.path());
    let options = RunOptions { peer_flags: &["--empty-path-first", "--empty-path-between"], ..Default::default() };
    let run = run_peer_and_node_with(&rec, &design, tmp.path(), &options);
    let status = &run.doc["empty_path"];
    let message = status["message"].as_str().expect("a status about the empty path");
    assert_eq!(status["level"], 1, "a missing plan is a WARN: {status}");
    let why = "ignored (0 poses): print plan has no layers: no pose of the printing path is above the bed \
               (finite z > 0)";
    let want = format!("waiting for printing path (the last one on /printing_path was {why})");
    assert!(message.starts_with(&want), "{message:?} does not start with {want:?}");
    assert!(message.ends_with("first scan (nothing on /scan)"), "{message:?}");
    let logged = format!("printing path on /printing_path {why}; the previous path stays");
    // Once per empty path by the node's logger (its /rosout copy is echoed on a line of its
    // own), the second before the second scan was processed.
    let lines: Vec<&str> = run.node_log.lines().filter(|l| l.contains("ros::logger:")).collect();
    let ignored: Vec<usize> = (0..lines.len()).filter(|&i| lines[i].contains(&logged)).collect();
    let published: Vec<usize> = (0..lines.len()).filter(|&i| lines[i].contains("filaments published")).collect();
    assert_eq!((ignored.len(), published.len()), (2, 2), "{logged:?} not logged twice:\n{}", run.node_log);
    assert!(published[0] < ignored[1] && ignored[1] < published[1], "{}", run.node_log);
    compare_scans(&run.doc, &expected_messages(&rec, &design, tmp.path(), &shipped_config()));
}

/// The demo recording with its scanner transform hung from `parent` instead of the design
/// frame: the transforms, the path and the scan, in `dir`. Returns it and the scanner frame.
fn wrong_parent_recording(dir: &Path, parent: &str) -> (PathBuf, String) {
    let bytes = std::fs::read(demo().0).expect("demo");
    let topics = TopicsConfig::default();
    let summary = recording::summarize(&bytes, &topics).expect("summary");
    let scan = recording::scans(&bytes, &topics).next().expect("a scan").expect("decodes");
    let mut transforms = summary.transforms.clone();
    assert_eq!(transforms.len(), 1, "{transforms:?}");
    transforms[0].header.frame_id = parent.into();
    let mut w = RecordingWriter::for_topics(std::io::Cursor::new(Vec::new()), &topics).expect("writer");
    w.write_tf(&topics.tf_static, 1, &TFMessage { transforms: transforms.clone() }).expect("tf");
    w.write_path(&topics.path, 2, summary.path.as_ref().expect("path")).expect("path");
    w.write_cloud(&topics.scan, scan.log_time, &scan.cloud).expect("scan");
    let rec = dir.join("wrong_parent.mcap");
    std::fs::write(&rec, w.finish().expect("finish").into_inner()).expect("write");
    assert_eq!(scan.cloud.header.frame_id, transforms[0].child_frame_id);
    (rec, transforms[0].child_frame_id.clone())
}

#[test]
fn a_transform_from_the_wrong_parent_holds_the_scan_then_fails_it_naming_what_is_known() {
    const NAME: &str = "a_transform_from_the_wrong_parent_holds_the_scan_then_fails_it_naming_what_is_known";
    if !enter_netns(NAME) {
        return;
    }
    let tmp = tempfile::tempdir().expect("tempdir");
    let (rec, scanner) = wrong_parent_recording(tmp.path(), "world");
    let design = demo().1;
    let options = RunOptions {
        node_args: &["-p", "waiting.timeout:=2"],
        peer_flags: &["--expect-failure"],
        ..Default::default()
    };
    let run = run_peer_and_node_with(&rec, &design, tmp.path(), &options);
    let failure = &run.doc["failures"][0];
    let held: Vec<(u64, &str)> = failure["held"]
        .as_array()
        .expect("held statuses")
        .iter()
        .map(|s| (s["level"].as_u64().unwrap_or(9), s["message"].as_str().unwrap_or("")))
        .collect();
    let waiting = format!("waiting for transform from the scanner frame {scanner:?} to \"wall\" on /tf_static or /tf");
    assert!(held.contains(&(1, waiting.as_str())), "no WARN {waiting:?} while held: {held:?}");
    assert_eq!(failure["level"], 2, "a failed scan is an ERROR: {failure}");
    let message = failure["message"].as_str().expect("message");
    let want = format!(
        "scan not processed: no transform from {scanner:?} to \"wall\" on /tf_static or /tf and \
         frames.static_scanner_pose is empty (transforms known: world->{scanner}) (held "
    );
    assert!(message.starts_with(&want), "{message:?} does not start with {want:?}");
    assert!(message.ends_with(" s, waiting.timeout = 2 s)"), "{message:?}");
    assert!(run.node_log.contains(&want["scan not processed: ".len()..]), "{}", run.node_log);
}
