//! The live node against an independent DDS implementation: Eclipse Cyclone DDS (Python,
//! tests/python/ros_peer.py) sends a path, a transform and two scans and checks what the node
//! publishes. The test re-runs itself inside a private network namespace (`unshare -n`, loopback
//! only), so no DDS traffic leaves the process tree. Without root, `unshare` or the Python
//! modules it prints a note and passes, unless FQC_REQUIRE_INTEROP=1.

use filament_qc::ros::args::split_ros_args;
use filament_qc::ros::node::{self, NodeSetup};
use filament_qc::ros::worker::SyntheticProcessor;
use std::path::PathBuf;
use std::process::{Command, Stdio};
use std::sync::Arc;
use std::time::{Duration, Instant};

const TEST_NAME: &str = "cyclone_peer_exchanges_scans_and_results";
const IN_NETNS: &str = "FQC_IN_NETNS";
const PEER_TIMEOUT: Duration = Duration::from_secs(120);

fn required() -> bool {
    std::env::var("FQC_REQUIRE_INTEROP").is_ok_and(|v| v == "1")
}

fn skip(why: &str) {
    assert!(!required(), "interop test required (FQC_REQUIRE_INTEROP=1) but {why}");
    eprintln!("note: skipping the Cyclone DDS interop test: {why}");
}

fn python() -> String {
    std::env::var("FQC_PYTHON").unwrap_or_else(|_| "python3".into())
}

fn peer_script() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/python/ros_peer.py")
}

/// Runs `cmd` with a deadline; kills it when the deadline passes.
fn run_with_deadline(mut cmd: Command, deadline: Duration) -> Result<std::process::Output, String> {
    let mut child = cmd.stdout(Stdio::piped()).stderr(Stdio::piped()).spawn().map_err(|e| e.to_string())?;
    let start = Instant::now();
    loop {
        match child.try_wait() {
            Ok(Some(_)) => return child.wait_with_output().map_err(|e| e.to_string()),
            Ok(None) if start.elapsed() > deadline => {
                let _ = child.kill();
                let out = child.wait_with_output().map_err(|e| e.to_string())?;
                return Err(format!(
                    "timed out after {deadline:?}\nstdout:\n{}\nstderr:\n{}",
                    String::from_utf8_lossy(&out.stdout),
                    String::from_utf8_lossy(&out.stderr)
                ));
            }
            Ok(None) => std::thread::sleep(Duration::from_millis(50)),
            Err(e) => return Err(e.to_string()),
        }
    }
}

#[test]
fn cyclone_peer_exchanges_scans_and_results() {
    let probe = Command::new(python()).args(["-c", "import cyclonedds, numpy"]).output();
    if !probe.as_ref().is_ok_and(|o| o.status.success()) {
        return skip(&format!(
            "{} cannot import cyclonedds and numpy (pip install cyclonedds==11.0.1 numpy)",
            python()
        ));
    }
    if std::env::var(IN_NETNS).is_err() {
        // Re-run just this test in a fresh network namespace with only loopback up.
        let exe = std::env::current_exe().expect("test binary");
        let mut cmd = Command::new("unshare");
        cmd.args(["-n", "--", "sh", "-c", "ip link set lo up && exec \"$0\" \"$@\""])
            .arg(exe)
            .args(["--exact", TEST_NAME, "--nocapture", "--test-threads=1"])
            .env(IN_NETNS, "1");
        match run_with_deadline(cmd, PEER_TIMEOUT + Duration::from_secs(30)) {
            Ok(out) => {
                let text = format!("{}{}", String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
                if !out.status.success()
                    && (text.contains("unshare failed") || text.contains("Operation not permitted"))
                {
                    return skip("unshare -n is not permitted here (needs root)");
                }
                assert!(out.status.success(), "interop test in the network namespace failed:\n{text}");
                assert!(text.contains("PEER OK"), "peer did not report success:\n{text}");
            }
            Err(e) if e.contains("No such file") => skip("unshare is not installed"),
            Err(e) => panic!("interop test did not finish: {e}"),
        }
        return;
    }

    // Inside the namespace: the node in this process, the peer as a child.
    let (_, ros) =
        split_ros_args(&["--ros-args".to_string(), "-p".into(), "worker.queue_length:=2".into()]).expect("ros args");
    let setup = NodeSetup::new(ros, None, None).expect("setup");
    let (stop_tx, stop_rx) = tokio::sync::oneshot::channel::<()>();
    let node_thread = std::thread::spawn(move || {
        let runtime = tokio::runtime::Builder::new_current_thread().enable_all().build().expect("runtime");
        runtime.block_on(node::run(&setup, Arc::new(SyntheticProcessor), async {
            let _ = stop_rx.await;
        }))
    });
    let mut peer = Command::new(python());
    peer.arg(peer_script());
    let outcome = run_with_deadline(peer, PEER_TIMEOUT);
    let _ = stop_tx.send(());
    let summary = node_thread.join().expect("node thread").expect("node ran");
    let out = outcome.expect("peer finished");
    let stdout = String::from_utf8_lossy(&out.stdout);
    println!("{stdout}");
    eprintln!("{}", String::from_utf8_lossy(&out.stderr));
    assert!(out.status.success(), "peer failed: {}", String::from_utf8_lossy(&out.stderr));
    assert!(summary.counters.scans_received >= 2, "{:?}", summary.counters);
    assert!(summary.counters.scans_processed >= 2, "{:?}", summary.counters);
    assert!(summary.counters.paths_received >= 1, "{:?}", summary.counters);
}
