//! The node under a print cell's conditions, against the independent Cyclone DDS peer
//! (tests/python/ros_peer.py) in private loopback-only network namespaces:
//! - a network without multicast, a minute of running, endpoints whose QoS can never match:
//!   results equal the replay, each mismatch is logged once with what to change, and the console
//!   stays short with no line printed twice;
//! - scans that arrive before their printing path and transform are held, then processed;
//! - a scanner that moves between scans (its pose on /tf): each scan is placed with the pose at
//!   its own stamp, as the replay does.

mod ros_common;

use filament_qc::core::config::Config;
use filament_qc::core::geometry::Pose;
use filament_qc::sim::{self, WallSpec};
use nalgebra::{Translation3, UnitQuaternion};
use ros_common::*;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::Duration;

/// Cyclone DDS without multicast: unicast discovery to the localhost participant ports. The
/// 4 MB receive buffer holds a whole `~/face_points` sample of the demo scan (3.4 MB): with
/// Cyclone's default buffer RustDDS's fragments of it overflow the socket and the sample never
/// completes (docs/node.md, "Socket buffers").
const CYCLONE_UNICAST: &str = "<CycloneDDS><Domain id=\"any\"><General><Interfaces><NetworkInterface name=\"lo\"/>\
    </Interfaces><AllowMulticast>false</AllowMulticast></General><Discovery><ParticipantIndex>auto</ParticipantIndex>\
    <MaxAutoParticipantIndex>20</MaxAutoParticipantIndex><Peers><Peer address=\"127.0.0.1\"/></Peers></Discovery>\
    <Internal><SocketReceiveBufferSize min=\"4MB\"/></Internal></Domain></CycloneDDS>";

/// What a minute of the node's console may hold with one scan: start-up (about 5 lines), the
/// scan's report and warnings, three QoS warnings, shutdown. The flood this guards against was
/// about 2,900 lines in 90 s.
const MAX_CONSOLE_LINES: usize = 40;

fn demo() -> (PathBuf, PathBuf) {
    (manifest().join("recordings/demo.mcap"), manifest().join("recordings/demo_design.stl"))
}

/// The console line without its timestamp, level and target, for finding repeats: a line and
/// ros2-client's "[rosout] (node) ..." echo of it have the same body.
fn body(line: &str) -> &str {
    if let Some(i) = line.find("[rosout] (") {
        let rest = &line[i..];
        return rest.split_once(") ").map_or(rest, |(_, msg)| msg).trim();
    }
    line.split_once(": ").map_or(line, |(_, rest)| rest).trim()
}

#[test]
fn no_multicast_a_quiet_minute_and_qos_mismatches_named_once() {
    const NAME: &str = "no_multicast_a_quiet_minute_and_qos_mismatches_named_once";
    if !enter_netns_without_multicast(NAME) {
        return;
    }
    let (rec, design) = demo();
    let tmp = tempfile::tempdir().expect("tempdir");
    let run = run_peer_and_node_with(
        &rec,
        &design,
        tmp.path(),
        &RunOptions {
            peer_flags: &["--incompatible", "--face-points", "--linger", "60"],
            peer_env: &[("CYCLONEDDS_URI", CYCLONE_UNICAST)],
            // The logging a user gets: no RUST_LOG.
            rust_log: None,
            deadline: Duration::from_secs(120),
            ..Default::default()
        },
    );
    let expected = expected_messages(&rec, &design, tmp.path(), &shipped_config());
    compare_scans(&run.doc, &expected);

    let face = &run.doc["scans"][0]["face_points"];
    assert_eq!(face["frame_id"], "wall", "{face}");
    let fields: Vec<&str> = face["fields"].as_array().expect("fields").iter().filter_map(|f| f.as_str()).collect();
    assert_eq!(fields, ["x", "y", "z", "deviation", "filament"], "{face}");
    assert_eq!(face["width"].as_u64(), expected[0]["points_kept"].as_u64(), "one face point per point kept: {face}");

    let log = &run.node_log;
    for (topic, fix) in [
        ("/scan", "set qos.scan.reliability:=best_effort"),
        ("/printing_path", "set qos.path.durability:=volatile"),
        ("/filament_qc/face_points", "subscribe with volatile durability"),
    ] {
        let lines: Vec<&str> = log.lines().filter(|l| l.contains(&format!("incompatible QoS on {topic}:"))).collect();
        assert_eq!(lines.len(), 1, "the {topic} mismatch must be logged once:\n{log}");
        assert!(lines[0].contains(fix), "{}", lines[0]);
    }
    let lines: Vec<&str> = log.lines().filter(|l| !l.trim().is_empty()).collect();
    println!("node console over the run ({} lines):\n{log}", lines.len());
    assert!(lines.len() <= MAX_CONSOLE_LINES, "{} console lines (at most {MAX_CONSOLE_LINES}):\n{log}", lines.len());
    let mut seen: BTreeMap<&str, usize> = BTreeMap::new();
    for l in &lines {
        *seen.entry(body(l)).or_default() += 1;
    }
    let repeated: Vec<_> = seen.iter().filter(|(_, n)| **n > 1).collect();
    assert!(repeated.is_empty(), "lines printed more than once: {repeated:?}\n{log}");
    assert!(!log.contains("\u{1b}["), "ANSI escape codes in a console that is not a terminal");
    assert!(!log.contains("raster.pixel_size ="), "the parameter listing belongs at debug level:\n{log}");
}

#[test]
fn scans_before_their_path_and_transform_are_held_then_processed() {
    const NAME: &str = "scans_before_their_path_and_transform_are_held_then_processed";
    if !enter_netns(NAME) {
        return;
    }
    let (rec, design) = demo();
    let tmp = tempfile::tempdir().expect("tempdir");
    let run = run_peer_and_node_with(
        &rec,
        &design,
        tmp.path(),
        &RunOptions { peer_flags: &["--late-inputs"], ..Default::default() },
    );
    assert!(run.peer_log.contains("late inputs: path and transforms published"), "{}", run.peer_log);
    compare_scans(&run.doc, &expected_messages(&rec, &design, tmp.path(), &shipped_config()));
    assert!(!run.node_log.contains("not processed"), "a held scan failed:\n{}", run.node_log);
}

/// Two scans of one wall from two scanner poses, 240 s apart, each pose on /tf at its scan's
/// stamp. A node that used the latest transform (or the first) would place one of the scans
/// 0.4 m and 8 degrees away from the wall and find nothing like the replay.
#[test]
fn a_scanner_that_moves_between_scans_is_placed_per_scan() {
    const NAME: &str = "a_scanner_that_moves_between_scans_is_placed_per_scan";
    if !enter_netns(NAME) {
        return;
    }
    let tmp = tempfile::tempdir().expect("tempdir");
    let (rec, design) = moving_scanner_case(tmp.path());
    // Also: `--log-level debug` (with no RUST_LOG) lists every parameter at start-up.
    let options = RunOptions { node_args: &["--log-level", "debug"], rust_log: None, ..Default::default() };
    let run = run_peer_and_node_with(&rec, &design, tmp.path(), &options);
    let expected = expected_messages(&rec, &design, tmp.path(), &shipped_config());
    assert_eq!(expected.len(), 2, "the replay processes both scans");
    compare_scans(&run.doc, &expected);
    assert!(run.node_log.contains("raster.pixel_size = 0.001"), "no parameter listing at debug:\n{}", run.node_log);
}

fn moving_scanner_case(dir: &Path) -> (PathBuf, PathBuf) {
    let mut spec = WallSpec::demo();
    spec.scans = vec![spec.layers - 1, spec.layers];
    let case = sim::simulate(&spec, 1).expect("simulate");
    let moved = Pose::from_parts(
        Translation3::new(0.4, 0.0, 0.0),
        UnitQuaternion::from_euler_angles(0.0, 0.0, 8f64.to_radians()),
    );
    let bytes = sim::recording::moving_scanner_recording(&case, &Config::default().topics, &[Pose::identity(), moved])
        .expect("recording");
    write_case(dir, "moving", &case, &bytes)
}
