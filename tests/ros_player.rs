//! `filament-qc replay --publish` drives a live `filament-qc node`: the shipped recording played
//! onto DDS (loopback-only network namespace) is processed by the node into the same 10
//! filaments the offline replay finds.

mod ros_common;

use ros_common::{drain, enter_netns, lines, manifest, run_with_deadline, shipped_params, stop};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

#[test]
fn recording_played_with_publish_drives_the_node() {
    const NAME: &str = "recording_played_with_publish_drives_the_node";
    if !enter_netns(NAME) {
        return;
    }
    let exe = env!("CARGO_BIN_EXE_filament-qc");
    let rec = manifest().join("recordings/demo.mcap");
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
        .arg(&rec)
        .args(["--publish", "--rate", "4", "--wait", "2"])
        .arg("--params")
        .arg(shipped_params());
    let played = run_with_deadline(player, Duration::from_secs(60));
    let mut log = String::new();
    let want = "scan 1700002400000000000: 10 filaments published";
    let deadline = Instant::now() + Duration::from_secs(30);
    while !log.contains(want) && Instant::now() < deadline {
        drain(&out, &mut log);
        drain(&err, &mut log);
        std::thread::sleep(Duration::from_millis(50));
    }
    stop(&mut node);
    drain(&out, &mut log);
    drain(&err, &mut log);
    let played = played.expect("player finished");
    let player_out = String::from_utf8_lossy(&played.stdout).to_string();
    assert!(played.status.success(), "player failed: {}", String::from_utf8_lossy(&played.stderr));
    assert!(player_out.contains("published 1 scan(s)"), "{player_out}");
    assert!(log.contains(want), "node log:\n{log}");
    println!("PEER OK: the player drove the node");
}
