//! `bench speed`: one large simulated scan replayed end to end from its MCAP file (read to
//! filaments.json and PNGs written), several times: per-stage and end-to-end medians, points/s
//! and peak memory against the raw cloud, beside the floor: the same file's scan message read
//! and decompressed alone, in the same process.

pub mod ply;
pub mod references;
pub mod stats;

use crate::core::config::{Config, TopicsConfig};
use crate::core::design::to_binary_stl;
use crate::recording;
use crate::replay::{self, ReplayOptions};
use crate::sim::{self, presets};
use stats::Spread;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// Bytes per point of the raw cloud the memory is compared with (x, y, z, intensity as f32).
pub const RAW_BYTES_PER_POINT: f64 = 16.0;

/// A simulated large wall written as a recording and a design file in a temporary directory
/// (removed on drop); the simulated points themselves are dropped once written.
pub struct SpeedCase {
    dir: tempfile::TempDir,
    pub recording: PathBuf,
    pub design: PathBuf,
    pub points: usize,
    pub spacing_m: f64,
    pub mcap_bytes: u64,
    pub simulated_in: Duration,
    /// The design-frame cloud for the C2M reference, when asked for.
    pub c2m_input: Option<references::C2mInput>,
}

impl SpeedCase {
    /// The large-wall preset with the scanner spacing that gives about `points` points.
    /// With `references`, the cloud is also written in the design frame as a PLY (for
    /// CloudCompare) before the points are dropped.
    pub fn simulate(points: usize, seed: u64, references: bool) -> Result<Self, String> {
        let mut spec = presets::large_wall();
        // The wall face gets most of the rays; floor, sides and clutter add about a quarter.
        let area = spec.length * spec.layers as f64 * spec.layer_height;
        spec.scanner.spacing = (area * 1.25 / points.max(1) as f64).sqrt();
        let started = Instant::now();
        let case = sim::simulate(&spec, seed).map_err(|e| format!("simulate: {e}"))?;
        let n = case.scans.first().map_or(0, |s| s.points.len());
        let dir = tempfile::tempdir().map_err(|e| format!("temporary directory: {e}"))?;
        let recording = dir.path().join("speed.mcap");
        let design = dir.path().join("speed_design.stl");
        let (v, t) = case.design_mesh();
        let write = |path: &PathBuf, bytes: &[u8]| {
            std::fs::write(path, bytes).map_err(|e| format!("write {}: {e}", path.display()))
        };
        write(&design, &to_binary_stl(&v, &t))?;
        let bytes = sim::recording::case_recording(&case, &TopicsConfig::default()).map_err(|e| e.to_string())?;
        write(&recording, &bytes)?;
        let c2m_input = match (references, case.scans.first()) {
            (true, Some(scan)) => {
                let cloud_ply = dir.path().join("refs").join("cloud.ply");
                std::fs::create_dir_all(dir.path().join("refs")).map_err(|e| format!("refs directory: {e}"))?;
                // The pose the recording's transforms give, as the replay starts from.
                let pose = &case.reported_scanner_pose;
                write(&cloud_ply, &references::design_frame_cloud(&scan.points, pose))?;
                let t = pose.translation.vector;
                Some(references::C2mInput { cloud_ply, scanner: [t.x, t.y, t.z] })
            }
            _ => None,
        };
        Ok(Self {
            c2m_input,
            recording,
            design,
            points: n,
            spacing_m: spec.scanner.spacing,
            mcap_bytes: bytes.len() as u64,
            simulated_in: started.elapsed(),
            dir,
        })
    }

    /// The raw cloud's size in bytes, at [`RAW_BYTES_PER_POINT`].
    pub fn raw_bytes(&self) -> f64 {
        self.points as f64 * RAW_BYTES_PER_POINT
    }

    pub fn dir(&self) -> &std::path::Path {
        self.dir.path()
    }
}

/// One replay of the case.
#[derive(Clone, Debug, PartialEq)]
pub struct Run {
    pub end_to_end: Duration,
    /// The replay's per-stage times of the scan ("decode", then the pipeline's stages).
    pub stages: Vec<(&'static str, Duration)>,
    /// Peak RSS of the process during the run, where the kernel lets us reset it.
    pub peak_rss: Option<u64>,
    /// The floor measured right after the run: see [`floor`].
    pub floor: Duration,
}

/// All runs on one case.
#[derive(Clone, Debug, PartialEq)]
pub struct Measure {
    pub points: usize,
    pub runs: Vec<Run>,
}

impl Measure {
    pub fn end_to_end(&self) -> Option<Spread> {
        Spread::of(&self.runs.iter().map(|r| r.end_to_end).collect::<Vec<_>>())
    }

    pub fn floor(&self) -> Option<Spread> {
        Spread::of(&self.runs.iter().map(|r| r.floor).collect::<Vec<_>>())
    }

    /// Median end to end over median floor.
    pub fn floor_ratio(&self) -> Option<f64> {
        let (e2e, floor) = (self.end_to_end()?, self.floor()?);
        Some(e2e.median.as_secs_f64() / floor.median.as_secs_f64().max(1e-9))
    }

    /// Each stage's spread over the runs, in the order of the first run.
    pub fn stages(&self) -> Vec<(&'static str, Spread)> {
        let Some(first) = self.runs.first() else { return Vec::new() };
        first
            .stages
            .iter()
            .filter_map(|(name, _)| {
                let samples: Vec<Duration> =
                    self.runs.iter().filter_map(|r| r.stages.iter().find(|s| s.0 == *name).map(|s| s.1)).collect();
                Spread::of(&samples).map(|s| (*name, s))
            })
            .collect()
    }

    /// End to end minus the stages: reading and summarizing the file, writing the outputs.
    pub fn outside_stages(&self) -> Option<Spread> {
        let rest: Vec<Duration> =
            self.runs.iter().map(|r| r.end_to_end.saturating_sub(r.stages.iter().map(|s| s.1).sum())).collect();
        Spread::of(&rest)
    }

    /// Points per second at the median end to end.
    pub fn points_per_second(&self) -> Option<f64> {
        self.end_to_end().map(|s| self.points as f64 / s.median.as_secs_f64().max(1e-9))
    }

    /// Peak RSS over the runs as a multiple of the raw cloud: (median, min, max).
    pub fn peak_ratio(&self) -> Option<(f64, f64, f64)> {
        let raw = self.points as f64 * RAW_BYTES_PER_POINT;
        let ratios: Vec<f64> = self.runs.iter().filter_map(|r| r.peak_rss).map(|p| p as f64 / raw).collect();
        stats::median_f64(&ratios).map(|m| {
            let (lo, hi) = ratios.iter().fold((f64::INFINITY, 0f64), |(lo, hi), &r| (lo.min(r), hi.max(r)));
            (m, lo, hi)
        })
    }
}

/// Peak resident set size of this process (VmHWM), in bytes.
pub fn peak_rss() -> Option<u64> {
    crate::bench::soak::Memory::of(std::process::id()).map(|m| m.peak).filter(|&p| p > 0)
}

/// Resets VmHWM to the current RSS (Linux: "5" to clear_refs), so the next peak is the run's.
fn reset_peak_rss() -> bool {
    std::fs::write("/proc/self/clear_refs", "5").is_ok()
}

/// Replays the case `repeat` times; `on_run` sees each run as it ends. With `capture`, the
/// first run's deviation map is kept (a copy of a few MB, inside that run's peak).
pub fn measure(
    case: &SpeedCase,
    config: &Config,
    repeat: usize,
    capture: bool,
    on_run: &mut dyn FnMut(usize, &Run),
) -> Result<(Measure, Option<references::CapturedMap>), String> {
    let options = ReplayOptions {
        recording: case.recording.clone(),
        design: Some(case.design.clone()),
        out: case.dir().join("out"),
        config: config.clone(),
    };
    let mut runs = Vec::new();
    let mut captured = None;
    for index in 1..=repeat.max(1) {
        let keep = capture && index == 1;
        let reset = reset_peak_rss();
        let t0 = Instant::now();
        let report = replay::run_with(&options, &mut |_, result| {
            if keep {
                let map = &result.map;
                captured = Some(references::CapturedMap { image: map.image.clone(), pixel_size: map.pixel_size });
            }
        })
        .map_err(|e| format!("replay: {e}"))?;
        let end_to_end = t0.elapsed();
        let scan = report.processed.first().ok_or("replay: no scan processed")?;
        let peak_rss = peak_rss().filter(|_| reset);
        let floor = floor(&case.recording, &config.topics)?;
        let run = Run { end_to_end, stages: scan.timings.clone(), peak_rss, floor };
        on_run(index, &run);
        runs.push(run);
    }
    Ok((Measure { points: case.points, runs }, captured))
}

/// The floor of a replay: the recording mapped as the replay maps it, its first scan message
/// found and decompressed by the repo's reader (`recording::scans`, which copies the message
/// out only where it does not end its chunk), and dropped. Nothing of the scan is decoded.
pub fn floor(recording: &Path, topics: &TopicsConfig) -> Result<Duration, String> {
    let t0 = Instant::now();
    let bytes = replay::source::read(recording).map_err(|e| format!("floor: {e}"))?;
    let scan =
        recording::scans(&bytes, topics).next().ok_or("floor: no scan message")?.map_err(|e| format!("floor: {e}"))?;
    std::hint::black_box(scan.data().len());
    drop(scan);
    drop(bytes);
    Ok(t0.elapsed())
}

/// One run as a line: end to end, the stages (ms) and the peak RSS.
pub fn format_run(index: usize, run: &Run, points: usize) -> String {
    let stages: Vec<String> = run.stages.iter().map(|(n, d)| format!("{n} {:.1}", ms(*d))).collect();
    format!(
        "run {index}: end to end {:.0} ms, floor {:.0} ms (stages ms: {}); peak RSS {}",
        ms(run.end_to_end),
        ms(run.floor),
        stages.join(", "),
        format_rss(run.peak_rss, points)
    )
}

fn format_rss(peak: Option<u64>, points: usize) -> String {
    match peak {
        Some(p) => format!("{:.0} MB = {:.2} x raw", p as f64 / 1e6, p as f64 / (points as f64 * RAW_BYTES_PER_POINT)),
        None => "unavailable".into(),
    }
}

/// The medians block: end to end, points/s, each stage, the rest and the peak RSS.
pub fn format_medians(m: &Measure) -> String {
    let mut out = String::new();
    let Some(e2e) = m.end_to_end() else { return "no runs\n".into() };
    out += &format!("medians of {} run(s), min-max in brackets, ms:\n", m.runs.len());
    out += &format!(
        "  end to end   {}  = {:.2} M points/s\n",
        e2e.format_ms(),
        m.points_per_second().unwrap_or(0.0) / 1e6
    );
    if let (Some(floor), Some(ratio)) = (m.floor(), m.floor_ratio()) {
        out += &format!("  floor        {}  (map the MCAP, decompress the scan message alone)\n", floor.format_ms());
        out += &format!("  end to end / floor  {ratio:.2}\n");
    }
    let stages: Vec<String> = m.stages().iter().map(|(n, s)| format!("{n} {}", s.format_ms())).collect();
    out += &format!("  stages       {}\n", stages.join(", "));
    if let Some(rest) = m.outside_stages() {
        out += &format!("  outside the stages (read + summarize the file, write outputs) {}\n", rest.format_ms());
    }
    out += &match m.peak_ratio() {
        Some((med, lo, hi)) => format!("  peak RSS     {med:.2} x raw cloud ({lo:.2}-{hi:.2})\n"),
        None => "  peak RSS     unavailable (no /proc/self/clear_refs)\n".into(),
    };
    out
}

/// One size of the scaling series: the medians of its runs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SeriesRow {
    pub points: usize,
    pub end_to_end: Spread,
    pub floor: Spread,
    /// The highest peak RSS of its runs over the raw cloud.
    pub peak_ratio: Option<f64>,
}

impl SeriesRow {
    pub fn of(m: &Measure) -> Option<Self> {
        Some(Self {
            points: m.points,
            end_to_end: m.end_to_end()?,
            floor: m.floor()?,
            peak_ratio: m.peak_ratio().map(|r| r.2),
        })
    }

    /// Median end to end per point.
    pub fn ns_per_point(&self) -> f64 {
        self.end_to_end.median.as_secs_f64() * 1e9 / self.points.max(1) as f64
    }
}

/// The scaling series as a markdown table.
pub fn format_series(rows: &[SeriesRow]) -> String {
    let mut out = String::from(
        "| points | end to end, median (min-max) ms | floor, median ms | end to end / floor | peak RSS x raw (max) | ns/point |\n|---:|---:|---:|---:|---:|---:|\n",
    );
    for r in rows {
        out += &format!(
            "| {:.2} M | {} | {:.0} | {:.2} | {} | {:.0} |\n",
            r.points as f64 / 1e6,
            r.end_to_end.format_ms(),
            ms(r.floor.median),
            r.end_to_end.median.as_secs_f64() / r.floor.median.as_secs_f64().max(1e-9),
            r.peak_ratio.map_or("unavailable".into(), |p| format!("{p:.2}")),
            r.ns_per_point()
        );
    }
    out
}

pub(crate) fn ms(d: Duration) -> f64 {
    d.as_secs_f64() * 1e3
}

#[cfg(test)]
mod tests;
