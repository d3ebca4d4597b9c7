//! `filament-qc bench soak`: many scans through the live node over DDS (or through `replay`),
//! printing the node's resident memory every few scans and how many scans it processed,
//! failed and dropped. Runs in a private loopback-only network namespace (see [`super::netns`]).
//!
//! The scan is one simulated wall (the demo wall at the spacing that gives `--points` points),
//! published again and again with a new stamp each time, so any memory growth is retention,
//! not bigger inputs.

use super::netns::{self, Netns};
use crate::core::config::TopicsConfig;
use crate::core::design::to_binary_stl;
use crate::msgs::builtin_interfaces::Time;
use crate::msgs::convert::decode_cloud;
use crate::msgs::nav_msgs::Path;
use crate::msgs::sensor_msgs::PointCloud2;
use crate::msgs::tf2_msgs::TFMessage;
use crate::recording::{self, RecordingWriter};
use crate::ros::feeder::{Feeder, NodeCounts};
use crate::sim::{self, WallSpec};
use std::path::{Path as FsPath, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Through {
    /// `filament-qc node`, fed over DDS.
    Node,
    /// `filament-qc replay` of a recording holding the scans.
    Replay,
}

#[derive(Clone, Debug)]
pub struct SoakOptions {
    pub scans: usize,
    /// Approximate points per scan.
    pub points: usize,
    /// Scans per second (the node); 0 or less: as fast as the publisher can.
    pub rate: f64,
    /// A memory reading after this many scans.
    pub every: usize,
    pub seed: u64,
    pub through: Through,
    /// Passed to the node after `--ros-args` (e.g. `-p worker.queue_policy:=oldest`).
    pub node_args: Vec<String>,
    /// A program (and its arguments) the node runs under, e.g. `heaptrack`; its RSS is then the
    /// wrapper's process, so readings are for profiling runs only.
    pub node_wrapper: Vec<String>,
    /// Time given to DDS discovery before the first scan.
    pub wait: Duration,
    /// Longest wait, at a reading, for the node to finish the scans sent so far.
    pub settle: Duration,
}

impl Default for SoakOptions {
    fn default() -> Self {
        Self {
            scans: 500,
            points: 229_000,
            rate: 2.0,
            every: 50,
            seed: 1,
            through: Through::Node,
            node_args: Vec::new(),
            node_wrapper: Vec::new(),
            wait: Duration::from_secs(3),
            settle: Duration::from_secs(120),
        }
    }
}

/// Memory of a process from `/proc/<pid>/status`, in bytes.
#[derive(Clone, Copy, Debug, Default)]
pub struct Memory {
    pub rss: u64,
    pub anon: u64,
    pub peak: u64,
}

impl Memory {
    pub fn of(pid: u32) -> Option<Self> {
        let status = std::fs::read_to_string(format!("/proc/{pid}/status")).ok()?;
        let kb = |key: &str| -> Option<u64> {
            let line = status.lines().find(|l| l.starts_with(key))?;
            Some(line.split_whitespace().nth(1)?.parse::<u64>().ok()? * 1024)
        };
        Some(Self { rss: kb("VmRSS:")?, anon: kb("RssAnon:").unwrap_or(0), peak: kb("VmHWM:").unwrap_or(0) })
    }
}

fn mb(bytes: u64) -> f64 {
    bytes as f64 / 1e6
}

/// The scanner pose, path, design and the one scan every message copies, in a temporary
/// folder (the design file; recordings written there). Also used by tests/replay_memory.rs.
pub struct Fixture {
    pub dir: tempfile::TempDir,
    pub design: PathBuf,
    tf: TFMessage,
    path: Path,
    cloud: PointCloud2,
    pub points: usize,
}

impl Fixture {
    /// The demo wall (simulated with `seed`) scanned at the spacing that gives about `points`.
    pub fn build(points: usize, seed: u64) -> Result<Self, String> {
        let mut spec = WallSpec::demo();
        // Points go as 1 / spacing^2: one trial scan at the shipped spacing tells the scale.
        let trial = sim::simulate(&spec, seed).map_err(|e| e.to_string())?;
        let trial_points = trial.scans.last().map_or(0, |s| s.points.len()).max(1);
        spec.scanner.spacing *= (trial_points as f64 / points.max(1) as f64).sqrt();
        let case = sim::simulate(&spec, seed).map_err(|e| e.to_string())?;
        let dir = tempfile::tempdir().map_err(|e| format!("cannot create a temporary folder: {e}"))?;
        let design = dir.path().join("soak_design.stl");
        let (v, t) = case.design_mesh();
        std::fs::write(&design, to_binary_stl(&v, &t))
            .map_err(|e| format!("cannot write {}: {e}", design.display()))?;
        let topics = TopicsConfig::default();
        let bytes = sim::recording::case_recording(&case, &topics).map_err(|e| e.to_string())?;
        let summary = recording::summarize(&bytes, &topics).map_err(|e| e.to_string())?;
        let path = summary.path.ok_or("the simulated recording has no path")?;
        let cloud = recording::scans(&bytes, &topics)
            .filter_map(Result::ok)
            .last()
            .ok_or("the simulated recording has no scan")?
            .into_cloud();
        let points = decode_cloud(&cloud).map(|c| c.points.len()).unwrap_or(0);
        Ok(Self { dir, design, tf: TFMessage { transforms: summary.transforms }, path, cloud, points })
    }

    /// Copy `i` of the scan: its own stamp, `period_ns` after the previous one.
    fn scan(&self, i: usize, period_ns: i64) -> PointCloud2 {
        let mut cloud = self.cloud.clone();
        cloud.header.stamp = Time::from_ns(self.cloud.header.stamp.to_ns() + i as i64 * period_ns);
        cloud
    }
}

/// Runs the soak (re-running itself in a private network namespace first); returns the exit
/// code for the process.
pub fn run(o: &SoakOptions) -> Result<i32, String> {
    if let Netns::Ran(code) = netns::enter()? {
        return Ok(code);
    }
    let started = Instant::now();
    let fixture = Fixture::build(o.points, o.seed)?;
    println!(
        "scan: {} points ({:.1} MB of PointCloud2 data), demo wall seed {}; simulated in {:.1} s",
        fixture.points,
        mb(fixture.cloud.data.len() as u64),
        o.seed,
        started.elapsed().as_secs_f64()
    );
    match o.through {
        Through::Node => soak_node(o, &fixture),
        Through::Replay => soak_replay(o, &fixture),
    }
}

fn exe() -> Result<PathBuf, String> {
    std::env::current_exe().map_err(|e| format!("cannot find the filament-qc program: {e}"))
}

fn log_tail(path: &FsPath) -> String {
    let text = std::fs::read_to_string(path).unwrap_or_default();
    let lines: Vec<&str> = text.lines().collect();
    lines[lines.len().saturating_sub(20)..].join("\n")
}

/// Stops a child we started: SIGTERM to its process group (how a launch system stops the
/// node; the group also reaches a node under `--node-wrapper`), then SIGKILL.
fn stop(child: &mut Child) {
    let _ = Command::new("kill").args(["-TERM", "--", &format!("-{}", child.id())]).status();
    let deadline = Instant::now() + Duration::from_secs(10);
    while Instant::now() < deadline {
        if let Ok(Some(_)) = child.try_wait() {
            return;
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    let _ = child.kill();
    let _ = child.wait();
}

fn spawn_node(o: &SoakOptions, f: &Fixture, log: &FsPath) -> Result<Child, String> {
    let out = std::fs::File::create(log).map_err(|e| format!("cannot create {}: {e}", log.display()))?;
    let err = out.try_clone().map_err(|e| e.to_string())?;
    let mut cmd = match o.node_wrapper.split_first() {
        Some((program, args)) => {
            let mut c = Command::new(program);
            c.args(args).arg(exe()?);
            c
        }
        None => Command::new(exe()?),
    };
    // A process group of its own, so that stop() reaches the node under a wrapper too.
    std::os::unix::process::CommandExt::process_group(&mut cmd, 0);
    cmd
        // In the temporary folder no launch-config/filament_qc.yaml is found: built-in defaults.
        .current_dir(f.dir.path())
        .arg("node")
        .arg("--design")
        .arg(&f.design)
        // Warnings and errors only (DDS library warnings once per kind); `node_args` may say
        // otherwise, the last --log-level wins.
        .args(["--ros-args", "--log-level", "warn"])
        .args(&o.node_args)
        .env_remove("RUST_LOG")
        .stdout(Stdio::from(out))
        .stderr(Stdio::from(err))
        .spawn()
        .map_err(|e| format!("cannot start filament-qc node: {e}"))
}

/// Waits until the node has settled `sent` scans (processed, failed or dropped), at most
/// `o.settle`. `Ok(false)` if it had not by then. Scans lost on the way (reliable keep-last
/// writers drop unacknowledged samples when published faster than the link carries them)
/// never arrive: the node counts as settled when it has settled all it received and its
/// counters stayed still for `QUIET`.
fn settle(o: &SoakOptions, feeder: &mut Feeder, node: &mut Child, sent: u64, log: &FsPath) -> Result<bool, String> {
    /// Far longer than the node takes per scan (0.1-0.5 s for 0.2 M points).
    const QUIET: Duration = Duration::from_secs(3);
    let deadline = Instant::now() + o.settle;
    let (mut last, mut since) = (feeder.poll(), Instant::now());
    loop {
        let c = feeder.poll();
        if c.settled() >= sent {
            return Ok(true);
        }
        if c != last {
            (last, since) = (c, Instant::now());
        } else if c.settled() == c.received && c.received > 0 && since.elapsed() > QUIET {
            return Ok(true);
        }
        if let Ok(Some(status)) = node.try_wait() {
            return Err(format!("the node exited ({status}); its log ends:\n{}", log_tail(log)));
        }
        if Instant::now() > deadline {
            return Ok(false);
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

fn soak_node(o: &SoakOptions, f: &Fixture) -> Result<i32, String> {
    let log = f.dir.path().join("node.log");
    let mut node = spawn_node(o, f, &log)?;
    let result = feed(o, f, &mut node, &log);
    stop(&mut node);
    let rows = result?;
    summarize(o, &rows);
    Ok(0)
}

/// One reading: scans sent so far, the node's counters, its memory.
struct Row {
    sent: u64,
    counts: NodeCounts,
    memory: Memory,
    /// Highest RSS sampled since the previous reading.
    window: u64,
}

fn feed(o: &SoakOptions, f: &Fixture, node: &mut Child, log: &FsPath) -> Result<Vec<Row>, String> {
    let mut feeder = Feeder::new(0, &TopicsConfig::default(), 32 * 1024 * 1024).map_err(|e| format!("feeder: {e}"))?;
    std::thread::sleep(o.wait);
    let baseline = Memory::of(node.id()).ok_or("the node is not running")?;
    feeder.latch(f.tf.clone(), f.path.clone()).map_err(|e| e.to_string())?;
    // Latched inputs go first, as in a print cell; they must be in before the first scan.
    std::thread::sleep(Duration::from_millis(500));
    println!("node RSS before the first scan: {:.1} MB", mb(baseline.rss));
    println!(
        "| scans sent | received | processed | failed | dropped | node RSS MB | max RSS of the last {} scans MB | anon MB | peak MB |",
        o.every
    );
    println!("|---:|---:|---:|---:|---:|---:|---:|---:|---:|");
    let period = if o.rate > 0.0 { Duration::from_secs_f64(1.0 / o.rate) } else { Duration::ZERO };
    let period_ns = if o.rate > 0.0 { (1e9 / o.rate) as i64 } else { 100_000_000 };
    let mut next = Instant::now();
    let mut rows = Vec::new();
    let mut window_max = 0;
    let mut refused = 0;
    for i in 0..o.scans {
        if let Some(wait) = next.checked_duration_since(Instant::now()) {
            std::thread::sleep(wait);
        }
        next += period;
        // A full send window (reliable writer, readers behind) refuses the scan: a scanner
        // driver would drop it too. Counted, not fatal.
        if let Err(e) = feeder.publish_scan(f.scan(i, period_ns)) {
            refused += 1;
            if refused == 1 {
                eprintln!("scan {i} not published: {e}");
            }
        }
        // Sampled once per scan (just after it is sent): the highest of a window shows growth
        // that one reading at a random moment of the node's cycle may miss or exaggerate.
        window_max = window_max.max(Memory::of(node.id()).map_or(0, |m| m.rss));
        let sent = i as u64 + 1;
        if sent.is_multiple_of(o.every.max(1) as u64) || i + 1 == o.scans {
            let settled = settle(o, &mut feeder, node, sent - refused, log)?;
            let memory = Memory::of(node.id()).unwrap_or_default();
            let window = window_max.max(memory.rss);
            window_max = 0;
            let c = feeder.poll();
            println!(
                "| {} | {} | {} | {} | {} | {:.1} | {:.1} | {:.1} | {:.1} |{}",
                sent - refused,
                c.received,
                c.processed,
                c.failed,
                c.dropped,
                mb(memory.rss),
                mb(window),
                mb(memory.anon),
                mb(memory.peak),
                if settled { "" } else { " (node not done yet)" }
            );
            rows.push(Row { sent: sent - refused, counts: c, memory, window });
            // Waiting for the node is not the scanner's fault: keep the pace from here.
            next = next.max(Instant::now());
        }
    }
    if refused > 0 {
        println!("{refused} scan(s) refused by the publisher (send window full): not counted as sent");
    }
    Ok(rows)
}

fn summarize(o: &SoakOptions, rows: &[Row]) {
    let (Some(first), Some(last)) = (rows.first(), rows.last()) else { return };
    let c = last.counts;
    println!(
        "sent {}, received {}, processed {}, failed {}, dropped by the queue {}, lost on the way {} (rate {} Hz)",
        last.sent,
        c.received,
        c.processed,
        c.failed,
        c.dropped,
        last.sent.saturating_sub(c.received),
        o.rate
    );
    let growth = |a: u64, b: u64| 100.0 * (b as f64 / a.max(1) as f64 - 1.0);
    println!(
        "node RSS after {} scans {:.1} MB, after {} scans {:.1} MB ({:+.1} %); window maxima {:.1} -> {:.1} MB ({:+.1} %); peak {:.1} MB",
        first.sent,
        mb(first.memory.rss),
        last.sent,
        mb(last.memory.rss),
        growth(first.memory.rss, last.memory.rss),
        mb(first.window),
        mb(last.window),
        growth(first.window, last.window),
        mb(rows.iter().map(|r| r.memory.peak).max().unwrap_or(0))
    );
}

/// Writes a recording of `n` copies of the scan, streamed to disk.
pub fn write_recording(f: &Fixture, n: usize, file: &FsPath) -> Result<(), String> {
    let topics = TopicsConfig::default();
    let out = std::fs::File::create(file).map_err(|e| format!("cannot create {}: {e}", file.display()))?;
    let mut w = RecordingWriter::for_topics(std::io::BufWriter::new(out), &topics).map_err(|e| e.to_string())?;
    let t0 = f.cloud.header.stamp.to_ns() as u64 - 1_000_000_000;
    w.write_tf(&topics.tf_static, t0, &f.tf).map_err(|e| e.to_string())?;
    w.write_path(&topics.path, t0 + 1, &f.path).map_err(|e| e.to_string())?;
    w.end_chunk().map_err(|e| e.to_string())?;
    for i in 0..n {
        let cloud = f.scan(i, 500_000_000);
        w.write_cloud(&topics.scan, cloud.header.stamp.to_ns() as u64, &cloud).map_err(|e| e.to_string())?;
    }
    w.finish().map_err(|e| e.to_string())?;
    Ok(())
}

/// Replays recordings of `every` and of `scans` copies of the scan in child processes and
/// prints each one's peak RSS (VmHWM) and the highest anonymous RSS sampled from /proc every
/// 50 ms while it runs: the heap and stacks, without the mapped recording's file pages.
fn soak_replay(o: &SoakOptions, f: &Fixture) -> Result<i32, String> {
    let mut counts = vec![o.every.max(1).min(o.scans), o.scans];
    counts.dedup();
    println!("| scans in the recording | MCAP MB | replay s | peak RSS MB | max anonymous RSS MB |");
    println!("|---:|---:|---:|---:|---:|");
    for n in counts {
        let rec = f.dir.path().join(format!("soak_{n}.mcap"));
        write_recording(f, n, &rec)?;
        let size = std::fs::metadata(&rec).map(|m| m.len()).unwrap_or(0);
        let log = f.dir.path().join(format!("replay_{n}.log"));
        let out = std::fs::File::create(&log).map_err(|e| e.to_string())?;
        let t0 = Instant::now();
        let mut child = Command::new(exe()?)
            .current_dir(f.dir.path())
            .arg("replay")
            .arg(&rec)
            .arg("--design")
            .arg(&f.design)
            .arg("--out")
            .arg(f.dir.path().join(format!("out_{n}")))
            .stdout(Stdio::from(out.try_clone().map_err(|e| e.to_string())?))
            .stderr(Stdio::from(out))
            .spawn()
            .map_err(|e| format!("cannot start filament-qc replay: {e}"))?;
        let (mut peak, mut anon) = (0, 0);
        let status = loop {
            if let Some(m) = Memory::of(child.id()) {
                peak = peak.max(m.peak);
                anon = anon.max(m.anon);
            }
            match child.try_wait() {
                Ok(Some(status)) => break status,
                Ok(None) => std::thread::sleep(Duration::from_millis(50)),
                Err(e) => return Err(e.to_string()),
            }
        };
        if !status.success() {
            return Err(format!("replay of {n} scans failed ({status}):\n{}", log_tail(&log)));
        }
        println!("| {n} | {:.0} | {:.1} | {:.1} | {:.1} |", mb(size), t0.elapsed().as_secs_f64(), mb(peak), mb(anon));
        let _ = std::fs::remove_file(&rec);
    }
    Ok(0)
}
