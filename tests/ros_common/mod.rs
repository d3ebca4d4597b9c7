//! Shared harness of the DDS interop tests: private network namespace, the peers (Cyclone DDS in
//! Python, Fast DDS in C++: tests/fastdds/) and the node binary as child processes, and the
//! offline replay's messages to compare with.
#![allow(dead_code)]

use filament_qc::core::config::Config;
use filament_qc::msgs::builtin_interfaces::Time;
use filament_qc::msgs::outputs::{self, ScanOutcome};
use filament_qc::msgs::std_msgs::Header;
use filament_qc::replay::{self, ReplayOptions};
use serde_json::Value;
use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};

pub const IN_NETNS: &str = "FQC_IN_NETNS";
/// Boundary points, heights and deviations: the live node must reproduce the replay to this.
pub const TOLERANCE: f64 = 1e-6;

pub fn required() -> bool {
    std::env::var("FQC_REQUIRE_INTEROP").is_ok_and(|v| v == "1")
}

pub fn skip(why: &str) {
    assert!(!required(), "interop test required (FQC_REQUIRE_INTEROP=1) but {why}");
    eprintln!("note: skipping the DDS interop test: {why}");
}

pub fn python() -> String {
    std::env::var("FQC_PYTHON").unwrap_or_else(|_| "python3".into())
}

pub fn manifest() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

pub fn shipped_params() -> PathBuf {
    manifest().join("launch-config/filament_qc.yaml")
}

pub fn shipped_config() -> Config {
    let path = shipped_params();
    let text = std::fs::read_to_string(&path).expect("params file");
    Config::from_ros_params_yaml(&text, &path.display().to_string(), "filament_qc").expect("params")
}

/// True inside the namespace (go on with the test). Outside, re-runs test `name` in a fresh
/// network namespace with only loopback up, checks it passed and returns false.
pub fn enter_netns(name: &str) -> bool {
    reenter(name, Multicast::On, true)
}

/// As [`enter_netns`] for tests that need no Python peer.
pub fn enter_loopback_netns(name: &str) -> bool {
    reenter(name, Multicast::On, false)
}

/// As [`enter_netns`], but loopback has no multicast flag and no multicast route: discovery
/// must go by unicast, as on a network whose switches drop multicast.
pub fn enter_netns_without_multicast(name: &str) -> bool {
    reenter(name, Multicast::Off, true)
}

#[derive(Clone, Copy, PartialEq, Eq)]
enum Multicast {
    On,
    Off,
}

/// Inside the namespace: true. Outside: runs test `name` again in a new network namespace
/// (`unshare -n`, loopback only), asserts it passed and printed "PEER OK", and returns false.
fn reenter(name: &str, multicast: Multicast, needs_python: bool) -> bool {
    reenter_with(name, multicast, needs_python, &[])
}

/// The environment variable carrying the Fast DDS peer's path into the namespace.
pub const FASTDDS_PEER: &str = "FQC_FASTDDS_PEER";

/// As [`enter_netns`] for the Fast DDS peer: outside the namespace builds it first
/// (tests/fastdds/build.sh, cached), skipping (or failing, when required) if Debian's Fast DDS
/// packages are missing; inside, the built peer is [`fastdds_peer`].
pub fn enter_fastdds_netns(name: &str) -> bool {
    if std::env::var(IN_NETNS).is_ok() {
        return true;
    }
    let build = Command::new("bash").arg(manifest().join("tests/fastdds/build.sh")).output();
    let peer = match build {
        Ok(out) if out.status.success() => String::from_utf8_lossy(&out.stdout).trim().to_string(),
        Ok(out) if out.status.code() == Some(3) => {
            skip(&format!(
                "the Fast DDS peer cannot be built: {} (tests/run_all.sh installs the packages as root)",
                String::from_utf8_lossy(&out.stderr).trim()
            ));
            return false;
        }
        Ok(out) => panic!(
            "building the Fast DDS peer failed:\n{}{}",
            String::from_utf8_lossy(&out.stdout),
            String::from_utf8_lossy(&out.stderr)
        ),
        Err(e) => {
            skip(&format!("cannot run bash tests/fastdds/build.sh: {e}"));
            return false;
        }
    };
    reenter_with(name, Multicast::On, false, &[(FASTDDS_PEER, peer)])
}

/// The Fast DDS peer executable (inside the namespace of [`enter_fastdds_netns`]).
pub fn fastdds_peer() -> PathBuf {
    PathBuf::from(std::env::var(FASTDDS_PEER).expect("FQC_FASTDDS_PEER is set by enter_fastdds_netns"))
}

/// [`reenter`] with `env` set for the test inside the namespace.
fn reenter_with(name: &str, multicast: Multicast, needs_python: bool, env: &[(&str, String)]) -> bool {
    if std::env::var(IN_NETNS).is_ok() {
        return true;
    }
    if needs_python {
        let probe = Command::new(python()).args(["-c", "import cyclonedds, numpy, mcap, mcap_ros2"]).output();
        if !probe.as_ref().is_ok_and(|o| o.status.success()) {
            skip(&format!(
                "{} cannot import cyclonedds, numpy, mcap and mcap_ros2 (tests/python/requirements.txt)",
                python()
            ));
            return false;
        }
    }
    let setup = match multicast {
        Multicast::On => "ip link set lo up multicast on && ip route add 224.0.0.0/4 dev lo && exec \"$0\" \"$@\"",
        Multicast::Off => "ip link set lo up multicast off && exec \"$0\" \"$@\"",
    };
    let exe = std::env::current_exe().expect("test binary");
    let mut cmd = Command::new("unshare");
    cmd.args(["-n", "--", "sh", "-c", setup])
        .arg(exe)
        .args(["--exact", name, "--nocapture", "--test-threads=1"])
        .env(IN_NETNS, "1");
    for (k, v) in env {
        cmd.env(k, v);
    }
    match run_with_deadline(cmd, Duration::from_secs(300)) {
        Ok(out) => {
            let text = format!("{}{}", String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
            if !out.status.success() && (text.contains("unshare failed") || text.contains("Operation not permitted")) {
                skip("unshare -n is not permitted here (needs root)");
                return false;
            }
            println!("{text}");
            assert!(out.status.success(), "{name} in the network namespace failed:\n{text}");
            assert!(text.contains("PEER OK"), "{name} did not report success:\n{text}");
        }
        Err(e) if e.contains("No such file") => skip("unshare is not installed"),
        Err(e) => panic!("{name} did not finish: {e}"),
    }
    false
}

/// Runs `cmd` with a deadline; kills it when the deadline passes.
pub fn run_with_deadline(mut cmd: Command, deadline: Duration) -> Result<std::process::Output, String> {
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

/// Lines of a child's pipe, read on a thread so waits can have deadlines.
pub fn lines(pipe: impl std::io::Read + Send + 'static) -> mpsc::Receiver<String> {
    let (tx, rx) = mpsc::channel();
    std::thread::spawn(move || {
        for line in BufReader::new(pipe).lines().map_while(Result::ok) {
            if tx.send(line).is_err() {
                break;
            }
        }
    });
    rx
}

pub fn drain(rx: &mpsc::Receiver<String>, into: &mut String) {
    while let Ok(l) = rx.try_recv() {
        into.push_str(&l);
        into.push('\n');
    }
}

pub fn stop(child: &mut Child) {
    // SIGTERM by pid, the way a launch system stops the node; SIGKILL if it does not stop.
    let _ = Command::new("kill").args(["-TERM", &child.id().to_string()]).status();
    let start = Instant::now();
    while start.elapsed() < Duration::from_secs(10) {
        if let Ok(Some(_)) = child.try_wait() {
            return;
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    let _ = child.kill();
    let _ = child.wait();
}

pub struct PeerRun {
    /// The peer's JSON: `scans[i].{filaments, quality, markers, diagnostics, latency_s}`.
    pub doc: Value,
    pub peer_log: String,
    pub node_log: String,
}

/// How a peer-and-node run differs from the plain one.
pub struct RunOptions<'a> {
    /// ROS arguments of the node after `--ros-args`.
    pub node_args: &'a [&'a str],
    /// Flags of tests/python/ros_peer.py (`--clock`, `--late-inputs`, ...).
    pub peer_flags: &'a [&'a str],
    pub peer_env: &'a [(&'a str, &'a str)],
    pub node_env: &'a [(&'a str, &'a str)],
    /// The node's RUST_LOG; None leaves it unset (the default logging a user gets).
    pub rust_log: Option<&'a str>,
    pub deadline: Duration,
}

impl Default for RunOptions<'_> {
    fn default() -> Self {
        Self {
            node_args: &[],
            peer_flags: &[],
            peer_env: &[],
            node_env: &[],
            rust_log: Some("info,rustdds=error"),
            deadline: Duration::from_secs(90),
        }
    }
}

/// The peer publishes the path and transform, prints READY; only then the node binary starts
/// (shipped params, `extra` ROS arguments); the peer publishes the scans and collects results.
pub fn run_peer_and_node(
    rec: &Path,
    design: &Path,
    dir: &Path,
    extra: &[&str],
    clock: bool,
    deadline: Duration,
) -> PeerRun {
    let flags: &[&str] = if clock { &["--clock"] } else { &[] };
    run_peer_and_node_with(
        rec,
        design,
        dir,
        &RunOptions { node_args: extra, peer_flags: flags, deadline, ..Default::default() },
    )
}

/// [`run_peer_and_node`] with every option.
pub fn run_peer_and_node_with(rec: &Path, design: &Path, dir: &Path, o: &RunOptions<'_>) -> PeerRun {
    let deadline = o.deadline;
    let out = dir.join("peer.json");
    let mut peer_cmd = Command::new(python());
    peer_cmd
        .arg(manifest().join("tests/python/ros_peer.py"))
        .arg("--recording")
        .arg(rec)
        .arg("--out")
        .arg(&out)
        .args(["--timeout", &deadline.as_secs().to_string()])
        .args(o.peer_flags)
        .envs(o.peer_env.iter().copied());
    run_with_peer(peer_cmd, &out, design, o)
}

/// [`run_peer_and_node_with`] with any peer: `peer_cmd` publishes the latched inputs, prints
/// READY, then (with the node running) writes its JSON to `out` and prints "PEER OK". Of `o`,
/// the node's arguments, environment, `rust_log` and the deadline apply.
pub fn run_with_peer(mut peer_cmd: Command, out: &Path, design: &Path, o: &RunOptions<'_>) -> PeerRun {
    let deadline = o.deadline;
    let mut peer = peer_cmd.stdout(Stdio::piped()).stderr(Stdio::piped()).spawn().expect("start the peer");
    let peer_out = lines(peer.stdout.take().expect("peer stdout"));
    let peer_err = lines(peer.stderr.take().expect("peer stderr"));
    let mut peer_log = String::new();
    let start = Instant::now();
    while !peer_log.contains("READY") {
        assert!(start.elapsed() < Duration::from_secs(60), "peer never got ready:\n{peer_log}");
        if let Ok(l) = peer_out.recv_timeout(Duration::from_millis(100)) {
            peer_log.push_str(&l);
            peer_log.push('\n');
        }
        drain(&peer_err, &mut peer_log);
        if let Ok(Some(status)) = peer.try_wait() {
            drain(&peer_out, &mut peer_log);
            panic!("peer exited ({status}) before READY:\n{peer_log}");
        }
    }

    let mut node_cmd = Command::new(env!("CARGO_BIN_EXE_filament-qc"));
    node_cmd
        .current_dir(manifest())
        .arg("node")
        .arg("--design")
        .arg(design)
        .arg("--params")
        .arg(shipped_params())
        .arg("--ros-args")
        .args(o.node_args)
        .env_remove("RUST_LOG")
        .envs(o.node_env.iter().copied());
    if let Some(filter) = o.rust_log {
        node_cmd.env("RUST_LOG", filter);
    }
    let mut node = node_cmd.stdout(Stdio::piped()).stderr(Stdio::piped()).spawn().expect("start filament-qc node");
    let node_out = lines(node.stdout.take().expect("node stdout"));
    let node_err = lines(node.stderr.take().expect("node stderr"));
    let mut node_log = String::new();
    let status = loop {
        drain(&peer_out, &mut peer_log);
        drain(&peer_err, &mut peer_log);
        drain(&node_out, &mut node_log);
        drain(&node_err, &mut node_log);
        if let Ok(Some(status)) = peer.try_wait() {
            break status;
        }
        if let Ok(Some(s)) = node.try_wait() {
            let _ = peer.kill();
            panic!("node exited early ({s}):\n{node_log}\npeer:\n{peer_log}");
        }
        if start.elapsed() > deadline + Duration::from_secs(60) {
            let _ = peer.kill();
            stop(&mut node);
            panic!("peer did not finish:\n{peer_log}\nnode:\n{node_log}");
        }
        std::thread::sleep(Duration::from_millis(50));
    };
    stop(&mut node);
    std::thread::sleep(Duration::from_millis(100));
    drain(&peer_out, &mut peer_log);
    drain(&peer_err, &mut peer_log);
    drain(&node_out, &mut node_log);
    drain(&node_err, &mut node_log);
    println!("peer:\n{peer_log}");
    assert!(status.success(), "peer failed:\n{peer_log}\nnode:\n{node_log}");
    assert!(peer_log.contains("PEER OK"), "{peer_log}");
    assert!(!node_log.contains("Inconsistent topic"), "node log:\n{node_log}");
    let text = std::fs::read_to_string(out).expect("peer JSON");
    PeerRun { doc: serde_json::from_str(&text).expect("peer JSON parses"), peer_log, node_log }
}

/// What the node should publish for each scan of `rec`: the replay's results turned into
/// messages by the node's own message builders, as JSON like the peer's.
pub fn expected_messages(rec: &Path, design: &Path, dir: &Path, config: &Config) -> Vec<Value> {
    expected_messages_and_failures(rec, design, dir, config).0
}

/// [`expected_messages`], and the scans the replay could not process: (stamp, reason), in order.
pub fn expected_messages_and_failures(
    rec: &Path,
    design: &Path,
    dir: &Path,
    config: &Config,
) -> (Vec<Value>, Vec<(i64, String)>) {
    let options = ReplayOptions {
        recording: rec.to_path_buf(),
        design: Some(design.to_path_buf()),
        out: dir.join("replay"),
        config: config.clone(),
    };
    let mut expected = Vec::new();
    let report = replay::run_with(&options, &mut |scan, result| {
        let stamp_ns = scan.stamp_ns;
        let stamp =
            Time { sec: stamp_ns.div_euclid(1_000_000_000) as i32, nanosec: stamp_ns.rem_euclid(1_000_000_000) as u32 };
        let header = Header::new(stamp, config.frames.design.clone());
        let outcome = ScanOutcome::from(result.clone());
        let quality = outputs::quality_report(&outcome, &config.quality, &header);
        let markers = outputs::markers(&outcome, &header);
        let filaments = outputs::filament_array(&outcome, &header);
        expected.push(serde_json::json!({
            "filaments": serde_json::to_value(&filaments).expect("json"),
            "quality": serde_json::to_value(&quality).expect("json"),
            "markers": serde_json::to_value(&markers).expect("json"),
            "points_kept": outcome.points_kept,
        }));
    })
    .expect("replay");
    (expected, report.failed.iter().map(|f| (f.stamp_ns, f.reason.clone())).collect())
}

pub fn compare_scans(doc: &Value, expected: &[Value]) {
    let got = doc["scans"].as_array().expect("scans");
    assert_eq!(got.len(), expected.len(), "scans answered vs replayed");
    assert!(!expected.is_empty());
    for (g, e) in got.iter().zip(expected) {
        let n = e["filaments"]["filaments"].as_array().map_or(0, Vec::len);
        assert!(n > 0, "the replay found no filaments");
        for part in ["filaments", "quality", "markers"] {
            let mut diffs = Vec::new();
            diff(part, &g[part], &e[part], &mut diffs);
            assert!(
                diffs.is_empty(),
                "{part} differ from the replay ({} differences):\n{}",
                diffs.len(),
                diffs[..diffs.len().min(20)].join("\n")
            );
        }
        let status = &g["diagnostics"]["status"][0];
        let kept = status["values"].as_array().and_then(|v| v.iter().find(|kv| kv["key"] == "points_kept"));
        assert_eq!(kept.and_then(|kv| kv["value"].as_str()), Some(e["points_kept"].to_string().as_str()), "{status}");
    }
}

/// Collects the differences between two JSON trees; numbers match within [`TOLERANCE`].
pub fn diff(path: &str, got: &Value, want: &Value, out: &mut Vec<String>) {
    match (got, want) {
        (Value::Number(a), Value::Number(b)) => {
            let (a, b) = (a.as_f64().unwrap_or(f64::NAN), b.as_f64().unwrap_or(f64::NAN));
            if !((a - b).abs() <= TOLERANCE || (a.is_nan() && b.is_nan())) {
                out.push(format!("{path}: {a} != {b}"));
            }
        }
        (Value::Array(a), Value::Array(b)) => {
            if a.len() != b.len() {
                out.push(format!("{path}: {} items != {}", a.len(), b.len()));
                return;
            }
            for (i, (x, y)) in a.iter().zip(b).enumerate() {
                diff(&format!("{path}[{i}]"), x, y, out);
            }
        }
        (Value::Object(a), Value::Object(b)) => {
            for (k, y) in b {
                match a.get(k) {
                    Some(x) => diff(&format!("{path}.{k}"), x, y, out),
                    None => out.push(format!("{path}.{k}: missing")),
                }
            }
        }
        (a, b) if a == b => {}
        (a, b) => out.push(format!("{path}: {a} != {b}")),
    }
}

/// The paper-size wall (`simulate --preset paper`, seed 1: about 1.2 M points, 19 MB of
/// PointCloud2) as a recording and its design mesh in `dir`.
pub fn write_paper_case(dir: &Path) -> (PathBuf, PathBuf) {
    use filament_qc::sim::{self, WallSpec};
    let case = sim::simulate(&WallSpec::paper(), 1).expect("simulate paper wall");
    let points: usize = case.scans.iter().map(|s| s.points.len()).sum();
    assert!(points >= 900_000, "paper preset has {points} points");
    println!("paper wall: {points} points");
    let bytes = sim::recording::case_recording(&case, &Config::default().topics).expect("recording");
    write_case(dir, "paper", &case, &bytes)
}

/// A simulated case's recording (`bytes`) and design mesh as `dir/<stem>.mcap` and
/// `dir/<stem>_design.stl`.
pub fn write_case(dir: &Path, stem: &str, case: &filament_qc::sim::SimCase, bytes: &[u8]) -> (PathBuf, PathBuf) {
    let (vertices, triangles) = case.design_mesh();
    let (rec, design) = (dir.join(format!("{stem}.mcap")), dir.join(format!("{stem}_design.stl")));
    std::fs::write(&rec, bytes).expect("write recording");
    std::fs::write(&design, filament_qc::core::design::to_binary_stl(&vertices, &triangles)).expect("write design");
    (rec, design)
}

/// Two scans of the demo wall, one layer apart (240 s apart), the scanner pose on /tf_static,
/// as `dir/two.mcap` and its design: the fault and input tests' case.
pub fn two_scan_case(dir: &Path) -> (PathBuf, PathBuf) {
    let mut spec = filament_qc::sim::WallSpec::demo();
    spec.scans = vec![spec.layers - 1, spec.layers];
    let case = filament_qc::sim::simulate(&spec, 2).expect("simulate");
    let topics = filament_qc::core::config::Config::default().topics;
    let bytes = filament_qc::sim::recording::case_recording(&case, &topics).expect("recording");
    write_case(dir, "two", &case, &bytes)
}

/// The recorded messages of `rec` as they are on the wire (CDR with its encapsulation header),
/// by topic (the shipped params' topic names), in log order.
pub fn recorded_cdr(rec: &Path) -> std::collections::BTreeMap<String, Vec<Vec<u8>>> {
    let bytes = std::fs::read(rec).expect("read recording");
    let mut out = std::collections::BTreeMap::<String, Vec<Vec<u8>>>::new();
    for msg in mcap::MessageStream::new(&bytes).expect("mcap") {
        let msg = msg.expect("mcap message");
        out.entry(msg.channel.topic.clone()).or_default().push(msg.data.to_vec());
    }
    out
}

/// Writes what the Fast DDS peer's `scans` mode publishes into `dir`: `tf_static.N.cdr`, the
/// last `path.cdr` and `scan.N.cdr`, the recorded CDR of `rec` as is. Returns the scan count.
pub fn write_peer_inputs(rec: &Path, dir: &Path) -> usize {
    let topics = shipped_config().topics;
    let recorded = recorded_cdr(rec);
    let get = |t: &str| recorded.get(t).cloned().unwrap_or_default();
    std::fs::create_dir_all(dir).expect("input dir");
    let (statics, paths, scans) = (get(&topics.tf_static), get(&topics.path), get(&topics.scan));
    assert!(
        !statics.is_empty() && !paths.is_empty() && !scans.is_empty(),
        "{} lacks tf_static, path or scans",
        rec.display()
    );
    for (i, m) in statics.iter().enumerate() {
        std::fs::write(dir.join(format!("tf_static.{i:04}.cdr")), m).expect("write");
    }
    std::fs::write(dir.join("path.cdr"), paths.last().expect("path")).expect("write");
    for (i, m) in scans.iter().enumerate() {
        std::fs::write(dir.join(format!("scan.{i:04}.cdr")), m).expect("write");
    }
    scans.len()
}

/// The node's warning (and error) lines in a console log (tracing's `WARN`/`ERROR` level field).
pub fn warning_lines(log: &str) -> Vec<&str> {
    log.lines().filter(|l| l.contains(" WARN ") || l.contains(" ERROR ")).collect()
}

/// FNV-1a, 64 bit, as the Fast DDS peer hashes the point data it received.
pub fn fnv1a(data: &[u8]) -> u64 {
    data.iter().fold(0xcbf2_9ce4_8422_2325_u64, |h, &b| (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3))
}
