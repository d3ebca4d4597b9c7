//! `filament-qc bench speed`: one large simulated scan end to end — MCAP file read to
//! filaments.json and PNG written — with per-stage times and peak memory against the raw cloud.

use anyhow::{Context, Result};
use filament_qc::core::config::{Config, TopicsConfig};
use filament_qc::core::design::to_binary_stl;
use filament_qc::replay::{self, ReplayOptions};
use filament_qc::sim::{self, presets};
use std::time::Instant;

#[derive(clap::Args)]
pub struct SpeedArgs {
    /// Approximate number of points in the scan.
    #[arg(long, default_value_t = 4_800_000)]
    points: usize,
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Replays of the same file (the first warms the page cache).
    #[arg(long, default_value_t = 3)]
    repeat: usize,
    #[command(flatten)]
    params: crate::params::ParamsArgs,
}

/// Peak resident set size of this process (VmHWM), in bytes.
fn peak_rss() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024)
}

/// Resets VmHWM to the current RSS (Linux: "5" to clear_refs), so the next peak is the replay's.
fn reset_peak_rss() -> bool {
    std::fs::write("/proc/self/clear_refs", "5").is_ok()
}

pub fn run(args: &SpeedArgs) -> Result<()> {
    let config: Config = args.params.load()?;
    let mut spec = presets::large_wall();
    // The wall face gets most of the rays; floor, sides and clutter add about a quarter.
    let area = spec.length * spec.layers as f64 * spec.layer_height;
    spec.scanner.spacing = (area * 1.25 / args.points as f64).sqrt();
    let started = Instant::now();
    let case = sim::simulate(&spec, args.seed)?;
    let n = case.scans[0].points.len();
    let dir = tempfile::tempdir()?;
    let recording = dir.path().join("speed.mcap");
    let design = dir.path().join("speed_design.stl");
    let (v, t) = case.design_mesh();
    std::fs::write(&design, to_binary_stl(&v, &t))?;
    std::fs::write(&recording, sim::recording::case_recording(&case, &TopicsConfig::default())?)?;
    let mcap_size = std::fs::metadata(&recording)?.len();
    drop(case);
    println!(
        "scan: {} points ({:.1} MB raw at 16 B/point), spacing {:.2} mm, MCAP {:.1} MB; simulated in {:.1} s",
        n,
        n as f64 * 16.0 / 1e6,
        spec.scanner.spacing * 1e3,
        mcap_size as f64 / 1e6,
        started.elapsed().as_secs_f64()
    );
    let options = ReplayOptions { recording, design: Some(design), out: dir.path().join("out"), config };
    for run in 1..=args.repeat {
        let baseline = peak_rss();
        let reset = reset_peak_rss();
        let t0 = Instant::now();
        let report = replay::run(&options).context("replay")?;
        let total = t0.elapsed();
        let scan = report.processed.first().context("no scan processed")?;
        let stages: Vec<String> =
            scan.timings.iter().map(|(name, d)| format!("{name} {:.1}", d.as_secs_f64() * 1e3)).collect();
        let peak = peak_rss().filter(|_| reset);
        println!(
            "run {run}: end to end {:.0} ms (pipeline stages ms: {}); peak RSS {}",
            total.as_secs_f64() * 1e3,
            stages.join(", "),
            match (peak, baseline) {
                (Some(p), _) => format!("{:.0} MB = {:.2} x raw cloud", p as f64 / 1e6, p as f64 / (n as f64 * 16.0)),
                _ => "unavailable".into(),
            }
        );
    }
    Ok(())
}
