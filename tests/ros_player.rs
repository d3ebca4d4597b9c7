//! `filament-qc replay --publish` drives a live `filament-qc node`: the shipped recording played
//! onto DDS (loopback-only network namespace) is processed by the node into the same 10
//! filaments the offline replay finds; so is a rosbag2 bag directory whose first split file
//! holds only the transforms and the path and the next two one scan each (the latched inputs
//! of one file serve the scans of the others).

mod ros_common;

use filament_qc::core::config::TopicsConfig;
use filament_qc::msgs::builtin_interfaces::Time;
use filament_qc::msgs::tf2_msgs::TFMessage;
use filament_qc::recording::{self, RecordingWriter};
use ros_common::{drain, enter_netns, lines, manifest, run_with_deadline, shipped_params, stop};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

const DEMO_STAMP: i64 = 1_700_002_400_000_000_000;
const SEC: i64 = 1_000_000_000;

/// Starts the node, plays `rec` with `replay --publish`, waits until the node has published
/// every scan of `stamps`; returns the player's stdout and stderr.
fn play_to_node(rec: &Path, stamps: &[i64]) -> (String, String) {
    let exe = env!("CARGO_BIN_EXE_filament-qc");
    let mut node = Command::new(exe)
        .arg("node")
        .arg("--design")
        .arg(manifest().join("recordings/demo_design.stl"))
        .arg("--params")
        .arg(shipped_params())
        .args(["--ros-args", "-p", "worker.publish_deviation_map:=false"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start node");
    let (out, err) = (lines(node.stdout.take().expect("stdout")), lines(node.stderr.take().expect("stderr")));

    let mut player = Command::new(exe);
    player
        .arg("replay")
        .arg(rec)
        .args(["--publish", "--rate", "4", "--wait", "2"])
        .arg("--params")
        .arg(shipped_params());
    let played = run_with_deadline(player, Duration::from_secs(60));
    let mut log = String::new();
    let wants: Vec<String> = stamps.iter().map(|s| format!("scan {s}: 10 filaments published")).collect();
    let deadline = Instant::now() + Duration::from_secs(30);
    while !wants.iter().all(|w| log.contains(w)) && Instant::now() < deadline {
        drain(&out, &mut log);
        drain(&err, &mut log);
        std::thread::sleep(Duration::from_millis(50));
    }
    stop(&mut node);
    drain(&out, &mut log);
    drain(&err, &mut log);
    let played = played.expect("player finished");
    let (stdout, stderr) =
        (String::from_utf8_lossy(&played.stdout).to_string(), String::from_utf8_lossy(&played.stderr).to_string());
    assert!(played.status.success(), "player failed: {stderr}");
    for want in &wants {
        assert!(log.contains(want), "no {want:?} in the node log:\n{log}");
    }
    (stdout, stderr)
}

#[test]
fn recording_played_with_publish_drives_the_node() {
    const NAME: &str = "recording_played_with_publish_drives_the_node";
    if !enter_netns(NAME) {
        return;
    }
    let (out, _) = play_to_node(&manifest().join("recordings/demo.mcap"), &[DEMO_STAMP]);
    assert!(out.contains("published 1 scan(s)"), "{out}");
    println!("PEER OK: the player drove the node");
}

/// A bag as `ros2 bag record --max-bag-size` splits it: `bag_0.mcap` the transforms and the
/// path, `bag_1.mcap` and `bag_2.mcap` the demo scan, 1 s apart; `metadata.yaml` lists them.
fn write_bag(dir: &Path) -> PathBuf {
    let bytes = std::fs::read(manifest().join("recordings/demo.mcap")).expect("demo");
    let topics = TopicsConfig::default();
    let summary = recording::summarize(&bytes, &topics).expect("summary");
    let scan = recording::scans(&bytes, &topics).next().expect("a scan").expect("decodes");
    let bag = dir.join("bag");
    std::fs::create_dir_all(&bag).expect("mkdir");
    for k in 0..3 {
        let mut w = RecordingWriter::for_topics(std::io::Cursor::new(Vec::new()), &topics).expect("writer");
        if k == 0 {
            w.write_tf(&topics.tf_static, 1, &TFMessage { transforms: summary.transforms.clone() }).expect("tf");
            w.write_path(&topics.path, 2, summary.path.as_ref().expect("path")).expect("path");
        } else {
            let mut cloud = scan.clone().into_cloud();
            cloud.header.stamp = Time::from_ns(cloud.header.stamp.to_ns() + (k - 1) * SEC);
            w.write_cloud(&topics.scan, scan.log_time + (k - 1) as u64 * SEC as u64, &cloud).expect("scan");
        }
        std::fs::write(bag.join(format!("bag_{k}.mcap")), w.finish().expect("finish").into_inner()).expect("write");
    }
    let metadata = "rosbag2_bagfile_information:\n  version: 9\n  storage_identifier: mcap\n  \
        compression_format: ''\n  compression_mode: ''\n  relative_file_paths:\n  - bag_0.mcap\n  - bag_1.mcap\n  \
        - bag_2.mcap\n  ros_distro: jazzy\n";
    std::fs::write(bag.join("metadata.yaml"), metadata).expect("metadata");
    bag
}

#[test]
fn a_bag_directory_played_with_publish_drives_the_node() {
    const NAME: &str = "a_bag_directory_played_with_publish_drives_the_node";
    if !enter_netns(NAME) {
        return;
    }
    let dir = tempfile::tempdir().expect("tempdir");
    let bag = write_bag(dir.path());
    let (out, err) = play_to_node(&bag, &[DEMO_STAMP, DEMO_STAMP + SEC]);
    assert!(out.contains("published 2 scan(s), ") && out.contains(&bag.display().to_string()), "{out}");
    assert!(!err.contains("warning"), "{err}");
    println!("PEER OK: the player drove the node from a bag directory");
}
