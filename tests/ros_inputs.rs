//! Printing path and transform problems on the live node, seen where an operator sees them:
//! on `/diagnostics`, received by the independent Cyclone DDS peer (tests/python/ros_peer.py)
//! in a private loopback-only network namespace (ROBUSTNESS.md, "Printing path and transforms
//! on the live node"):
//! - an empty path is ignored: the status names it and why, not "nothing on /printing_path";
//!   the next valid path is used, and an empty path between two scans leaves it in place (the
//!   newest *valid* path wins): both scans come out as the offline replay's;
//! - a scanner transform from the wrong parent (no chain to `frames.design`): the scan is held
//!   with a status naming the transform it waits for, then fails naming what is known;
//! - a path of one layer, one with unsorted and repeated heights, one in another frame, each
//!   republished between two scans: each logged once (console and /rosout) with
//!   `ros::plan_input`'s lines, before the next scan, which comes out as the replay's with that
//!   path (the newest valid path wins).

mod ros_common;

use filament_qc::core::config::TopicsConfig;
use filament_qc::msgs::builtin_interfaces::Time;
use filament_qc::msgs::geometry_msgs::PoseStamped;
use filament_qc::msgs::nav_msgs::Path as PathMsg;
use filament_qc::msgs::sensor_msgs::PointCloud2;
use filament_qc::msgs::tf2_msgs::TFMessage;
use filament_qc::recording::{self, RecordingWriter};
use filament_qc::ros::plan_input::{self, Line};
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
    w.write_cloud(&topics.scan, scan.log_time, &scan.clone().into_cloud()).expect("scan");
    let rec = dir.join("wrong_parent.mcap");
    std::fs::write(&rec, w.finish().expect("finish").into_inner()).expect("write");
    assert_eq!(scan.shell.header.frame_id, transforms[0].child_frame_id);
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

/// The demo's printing path (50 poses, 10 layers of 58.1 mm, frame "wall") turned into the
/// path problems of issue #12, in the order they are published: one layer (latched), the
/// same poses unsorted with repeated heights (republished mid-print: a different plan), and
/// the first 8 layers in another frame (republished again). With the lines the node must log
/// for each, at their level (checked against `ros::plan_input` too).
fn problem_paths(demo: &PathMsg) -> Vec<(PathMsg, Vec<Line>)> {
    assert_eq!((demo.poses.len(), demo.header.frame_id.as_str()), (50, "wall"));
    let z = |p: &PoseStamped| p.pose.position.z;
    let mut one = demo.clone();
    one.poses.retain(|p| z(p) < 0.06);
    let mut unsorted = demo.clone();
    unsorted.poses.reverse();
    unsorted.poses.extend(demo.poses[..10].iter().cloned());
    let mut other = demo.clone();
    other.poses.retain(|p| z(p) < 0.47);
    other.header.frame_id = "/tool0".into();
    let info = |s: &str| Line::Info(format!("printing path: {s}, nominal layer height 58.1 mm"));
    let frame = "printing path is in frame \"/tool0\", not the design frame \"wall\"; using it as is";
    vec![
        (one, vec![info("5 poses, 1 layers")]),
        (unsorted, vec![info("60 poses, 10 layers")]),
        (other, vec![Line::Warn(frame.into()), info("40 poses, 8 layers")]),
    ]
}

/// The demo's transforms, then for each (path, scan) the path, then the scan: the peer latches
/// the first path and publishes each later one just before its scan.
fn paths_recording(file: &Path, items: &[(&PathMsg, &PointCloud2)]) {
    let bytes = std::fs::read(demo().0).expect("demo");
    let topics = TopicsConfig::default();
    let summary = recording::summarize(&bytes, &topics).expect("summary");
    let mut w = RecordingWriter::for_topics(std::io::Cursor::new(Vec::new()), &topics).expect("writer");
    w.write_tf(&topics.tf_static, 1, &TFMessage { transforms: summary.transforms.clone() }).expect("tf");
    for (k, (path, scan)) in items.iter().enumerate() {
        w.write_path(&topics.path, 2 + 2 * k as u64, path).expect("path");
        w.write_cloud(&topics.scan, 3 + 2 * k as u64, scan).expect("scan");
    }
    std::fs::write(file, w.finish().expect("finish").into_inner()).expect("write");
}

#[test]
fn path_problems_on_the_wire_are_logged_once_and_the_newest_valid_path_wins() {
    const NAME: &str = "path_problems_on_the_wire_are_logged_once_and_the_newest_valid_path_wins";
    if !enter_netns(NAME) {
        return;
    }
    let tmp = tempfile::tempdir().expect("tempdir");
    let (demo_rec, design) = demo();
    let bytes = std::fs::read(&demo_rec).expect("demo");
    let topics = TopicsConfig::default();
    let path = recording::summarize(&bytes, &topics).expect("summary").path.expect("path");
    let scan = recording::scans(&bytes, &topics).next().expect("a scan").expect("decodes").into_cloud();
    let config = shipped_config();
    let paths = problem_paths(&path);
    let scans: Vec<PointCloud2> = (0..paths.len())
        .map(|k| {
            let mut c = scan.clone();
            c.header.stamp = Time::from_ns(scan.header.stamp.to_ns() + k as i64 * 1_000_000_000);
            c
        })
        .collect();
    // What the replay makes of each scan with its own path alone: the reference.
    let mut expected = Vec::new();
    for (k, ((p, lines), s)) in paths.iter().zip(&scans).enumerate() {
        assert_eq!(&plan_input::path_update(p, &config, &topics.path).lines, lines, "path {k}");
        let file = tmp.path().join(format!("path{k}.mcap"));
        paths_recording(&file, &[(p, s)]);
        let (messages, failed) = expected_messages_and_failures(&file, &design, tmp.path(), &config);
        assert!(failed.is_empty(), "path {k}: {failed:?}");
        expected.extend(messages);
    }
    // Each path gives the scan other filaments than the path before it would: the test can
    // tell which path the node used.
    for k in 1..expected.len() {
        let heights = |e: &serde_json::Value| e["filaments"]["filaments"].to_string();
        assert_ne!(heights(&expected[k]), heights(&expected[k - 1]), "paths {k} and {} agree", k - 1);
    }
    let rec = tmp.path().join("paths.mcap");
    let items: Vec<(&PathMsg, &PointCloud2)> = paths.iter().map(|(p, _)| p).zip(&scans).collect();
    paths_recording(&rec, &items);
    let options = RunOptions { peer_flags: &["--rosout"], ..Default::default() };
    let run = run_peer_and_node_with(&rec, &design, tmp.path(), &options);
    compare_scans(&run.doc, &expected);

    let own: Vec<&str> = run.node_log.lines().filter(|l| l.contains("ros::logger:")).collect();
    let rosout = run.doc["rosout"].as_array().expect("rosout");
    let mut after = 0;
    for (k, (_, lines)) in paths.iter().enumerate() {
        let published = format!("scan {}: ", scans[k].header.stamp.to_ns());
        let done = own.iter().position(|l| l.contains(&published) && l.contains("filaments published"));
        for line in lines {
            let (text, level, rosout_level) = match line {
                Line::Info(t) => (t, " INFO ", 20),
                Line::Warn(t) => (t, " WARN ", 30),
            };
            let at: Vec<usize> = (0..own.len()).filter(|&i| own[i].contains(text.as_str())).collect();
            assert_eq!(at.len(), 1, "path {k}: {text:?} not logged once:\n{}", run.node_log);
            assert!(own[at[0]].contains(level), "path {k}: {:?} is not at{level}", own[at[0]]);
            let on_rosout: Vec<&serde_json::Value> = rosout.iter().filter(|l| l["msg"] == text.as_str()).collect();
            assert_eq!(on_rosout.len(), 1, "path {k}: {text:?} not on /rosout once");
            assert_eq!(on_rosout[0]["level"], rosout_level, "path {k}: {}", on_rosout[0]);
            // Logged after the scan before it was published, before its own scan was.
            assert!(after <= at[0] && Some(at[0]) < done, "path {k} out of order:\n{}", run.node_log);
        }
        after = done.unwrap_or(usize::MAX);
        let status = &run.doc["scans"][k]["diagnostics"]["status"][0];
        let count = status["values"].as_array().and_then(|v| v.iter().find(|kv| kv["key"] == "paths_received"));
        assert_eq!(count.map(|kv| &kv["value"]), Some(&(k + 1).to_string().into()), "scan {k}: {status}");
        // The plan in use stays on /diagnostics, the frame warning with it.
        let summary = plan_input::path_update(&paths[k].0, &config, &topics.path).summary.expect("a plan");
        let shown = status["values"].as_array().and_then(|v| v.iter().find(|kv| kv["key"] == "printing_path"));
        assert_eq!(shown.map(|kv| &kv["value"]), Some(&summary.clone().into()), "scan {k}: {status}");
        assert_eq!(summary.contains("not the design frame"), k == 2, "{summary}");
    }
    println!("PEER OK");
}
