//! Faults a print cell sees over hours, against the independent Cyclone DDS peer
//! (tests/python/ros_peer.py) in private loopback-only network namespaces:
//! - the scanner's publisher disappears and comes back (a new participant): rediscovered,
//!   its next scan processed;
//! - the node is restarted mid-print: the new node picks the latched path and transform up
//!   again and processes the next scan;
//! - a scan cut short in transport, or one without a z field: reported on /diagnostics with
//!   what is wrong with it, logged once, and the next scan is processed.
//!
//! Results must equal the offline replay of the same recording, scan by scan.

mod ros_common;

use ros_common::*;
use serde_json::Value;
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::sync::mpsc::Receiver;
use std::time::{Duration, Instant};

const DEADLINE: Duration = Duration::from_secs(90);

/// A child process with its output gathered as it comes.
struct Proc {
    child: Child,
    out: Receiver<String>,
    err: Receiver<String>,
    log: String,
}

impl Proc {
    fn spawn(mut cmd: Command) -> Self {
        let mut child = cmd.stdout(Stdio::piped()).stderr(Stdio::piped()).spawn().expect("spawn");
        let out = lines(child.stdout.take().expect("stdout"));
        let err = lines(child.stderr.take().expect("stderr"));
        Self { child, out, err, log: String::new() }
    }

    fn pump(&mut self) {
        drain(&self.out, &mut self.log);
        drain(&self.err, &mut self.log);
    }

    /// Waits until the log contains `marker` (or the process ends: then panics).
    fn wait_for(&mut self, marker: &str) {
        let start = Instant::now();
        while !self.log.contains(marker) {
            self.pump();
            if let Ok(Some(status)) = self.child.try_wait() {
                self.pump();
                panic!("exited ({status}) before {marker:?}:\n{}", self.log);
            }
            assert!(start.elapsed() < DEADLINE, "no {marker:?} within {DEADLINE:?}:\n{}", self.log);
            std::thread::sleep(Duration::from_millis(20));
        }
    }

    /// Waits for the process to end successfully (the peer), or panics with both logs.
    fn finish(&mut self, other: &mut Proc) {
        let start = Instant::now();
        loop {
            self.pump();
            other.pump();
            if let Ok(Some(status)) = self.child.try_wait() {
                self.pump();
                assert!(status.success(), "peer failed:\n{}\nnode:\n{}", self.log, other.log);
                return;
            }
            if start.elapsed() > DEADLINE + Duration::from_secs(30) {
                let _ = self.child.kill();
                panic!("peer did not finish:\n{}\nnode:\n{}", self.log, other.log);
            }
            std::thread::sleep(Duration::from_millis(50));
        }
    }

    fn stop(&mut self) {
        stop(&mut self.child);
        std::thread::sleep(Duration::from_millis(100));
        self.pump();
    }
}

fn peer(rec: &Path, out: &Path, flags: &[&str]) -> Proc {
    let mut cmd = Command::new(python());
    cmd.arg(manifest().join("tests/python/ros_peer.py"))
        .arg("--recording")
        .arg(rec)
        .arg("--out")
        .arg(out)
        .args(["--timeout", &DEADLINE.as_secs().to_string()])
        .args(flags);
    Proc::spawn(cmd)
}

fn node(design: &Path) -> Proc {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_filament-qc"));
    cmd.current_dir(manifest())
        .arg("node")
        .arg("--design")
        .arg(design)
        .arg("--params")
        .arg(shipped_params())
        .env("RUST_LOG", "info,rustdds=error");
    Proc::spawn(cmd)
}

fn read_doc(path: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(path).expect("peer JSON")).expect("peer JSON parses")
}

#[test]
fn a_scanner_publisher_that_leaves_and_returns_is_rediscovered() {
    const NAME: &str = "a_scanner_publisher_that_leaves_and_returns_is_rediscovered";
    if !enter_netns(NAME) {
        return;
    }
    let tmp = tempfile::tempdir().expect("tempdir");
    let (rec, design) = two_scan_case(tmp.path());
    let expected = expected_messages(&rec, &design, tmp.path(), &shipped_config());
    let (first, second) = (tmp.path().join("first.json"), tmp.path().join("second.json"));
    let mut p1 = peer(&rec, &first, &["--only-scan", "0"]);
    p1.wait_for("READY");
    let mut n = node(&design);
    p1.finish(&mut n);
    // The first peer's participant is gone; a new one (new GUIDs) publishes the next scan.
    let mut p2 = peer(&rec, &second, &["--only-scan", "1", "--rejoin"]);
    p2.finish(&mut n);
    n.stop();
    println!("first peer:\n{}\nsecond peer:\n{}\nnode:\n{}", p1.log, p2.log, n.log);
    let (a, b) = (read_doc(&first), read_doc(&second));
    compare_scans(&serde_json::json!({ "scans": [a["scans"][0], b["scans"][0]] }), &expected);
    println!("PEER OK");
}

#[test]
fn a_restarted_node_picks_up_the_latched_inputs_again() {
    const NAME: &str = "a_restarted_node_picks_up_the_latched_inputs_again";
    if !enter_netns(NAME) {
        return;
    }
    let tmp = tempfile::tempdir().expect("tempdir");
    let (rec, design) = two_scan_case(tmp.path());
    let expected = expected_messages(&rec, &design, tmp.path(), &shipped_config());
    let out = tmp.path().join("peer.json");
    let mut p = peer(&rec, &out, &["--restart"]);
    p.wait_for("READY");
    let mut first = node(&design);
    p.wait_for("RESTART");
    first.stop();
    let mut second = node(&design);
    p.finish(&mut second);
    second.stop();
    println!("peer:\n{}\nfirst node:\n{}\nsecond node:\n{}", p.log, first.log, second.log);
    assert!(second.log.contains("printing path: "), "the new node never got the latched path:\n{}", second.log);
    compare_scans(&read_doc(&out), &expected);
    println!("PEER OK");
}

#[test]
fn a_scan_cut_short_in_transport_is_reported_and_the_next_one_processed() {
    const NAME: &str = "a_scan_cut_short_in_transport_is_reported_and_the_next_one_processed";
    if !enter_netns(NAME) {
        return;
    }
    let rec = manifest().join("recordings/demo.mcap");
    let design = manifest().join("recordings/demo_design.stl");
    let tmp = tempfile::tempdir().expect("tempdir");
    let run = run_peer_and_node_with(
        &rec,
        &design,
        tmp.path(),
        &RunOptions { peer_flags: &["--cut-first"], ..Default::default() },
    );
    let cut = &run.doc["cut"];
    let message = cut["message"].as_str().expect("cut scan diagnostics");
    assert_eq!(cut["level"], 2, "the cut scan is an ERROR: {cut}");
    let want = format!(
        "PointCloud2 data has {} bytes, but height 1 x row_step",
        cut["data_bytes"].as_u64().expect("data_bytes")
    );
    assert!(message.contains(&want), "{message:?} does not say {want:?}");
    assert!(message.contains(&format!("is {}", cut["declared_bytes"].as_u64().expect("declared_bytes"))), "{message}");
    compare_scans(&run.doc, &expected_messages(&rec, &design, tmp.path(), &shipped_config()));
    let failed = run.node_log.lines().filter(|l| l.contains("ros::logger:") && l.contains("not processed")).count();
    assert_eq!(failed, 1, "{}", run.node_log);
}

#[test]
fn a_scan_without_a_z_field_is_named_on_diagnostics_and_the_next_one_processed() {
    const NAME: &str = "a_scan_without_a_z_field_is_named_on_diagnostics_and_the_next_one_processed";
    if !enter_netns(NAME) {
        return;
    }
    let rec = manifest().join("recordings/demo.mcap");
    let design = manifest().join("recordings/demo_design.stl");
    let tmp = tempfile::tempdir().expect("tempdir");
    let options = RunOptions { peer_flags: &["--rename-field-first", "z:q"], ..Default::default() };
    let run = run_peer_and_node_with(&rec, &design, tmp.path(), &options);
    let renamed = &run.doc["renamed"];
    let want = "scan not processed: PointCloud2 has no field named \"z\" (fields: [x, y, q, intensity])";
    assert_eq!((renamed["level"].as_u64(), renamed["message"].as_str()), (Some(2), Some(want)), "{renamed}");
    compare_scans(&run.doc, &expected_messages(&rec, &design, tmp.path(), &shipped_config()));
    let logged = &want["scan not processed: ".len()..];
    let lines = run.node_log.lines().filter(|l| l.contains("ros::logger:") && l.contains(logged)).count();
    assert_eq!(lines, 1, "not logged once:\n{}", run.node_log);
}
