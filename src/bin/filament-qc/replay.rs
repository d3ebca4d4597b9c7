//! `filament-qc replay`: every scan of a recording through the pipeline, or (`--publish`) the
//! recording played onto ROS 2 topics.

use crate::params::ParamsArgs;
use anyhow::{bail, Result};
use filament_qc::document::FilamentsDocument;
use filament_qc::files;
use filament_qc::replay::{self, Extras, Progress, ReplayOptions};
use filament_qc::ros::domain_id_from_env;
use filament_qc::ros::player::{play, PlayOptions};
use std::path::PathBuf;

#[derive(clap::Args)]
pub struct ReplayArgs {
    /// Recording (MCAP, as rosbag2 writes it), or a rosbag2 bag directory (metadata.yaml and its
    /// split .mcap files).
    #[arg(default_value = "recordings/demo.mcap")]
    recording: PathBuf,
    /// Design model (STL, OBJ or PLY, metres, design frame). Default: design.path of the params,
    /// else the recording's `<name>_design.stl` beside it.
    #[arg(long)]
    design: Option<PathBuf>,
    /// Output folder: filaments.json, results.mcap, report.html, deviation_<stamp>.png (plain map,
    /// one pixel per cell, for labelling) and figure_<stamp>.png (with scales) per scan.
    #[arg(long, default_value = "out")]
    out: PathBuf,
    /// Labels (filaments.json schema, e.g. the simulator's ground truth): scans with the same
    /// stamp are evaluated; figures show the labelled boundaries and the report the paper's
    /// Table 1 and Figure 6 views.
    #[arg(long, conflicts_with = "publish")]
    labels: Option<PathBuf>,
    /// Instead of processing: play the recording onto ROS 2 topics (like `ros2 bag play`), to
    /// drive a live `filament-qc node`. Uses ROS_DOMAIN_ID and the params' topic names.
    #[arg(long)]
    publish: bool,
    /// With --publish: playback speed relative to the recorded pace.
    #[arg(long, default_value_t = 1.0)]
    rate: f64,
    /// With --publish: seconds given to DDS discovery before the first message and after the last.
    #[arg(long, default_value_t = 2.0)]
    wait: f64,
    #[command(flatten)]
    params: ParamsArgs,
}

fn run_publish(args: &ReplayArgs) -> Result<()> {
    let config = args.params.load()?;
    let domain_id = domain_id_from_env()?;
    let valid = args.rate > 0.0 && args.rate.is_finite() && args.wait >= 0.0 && args.wait.is_finite();
    if !valid {
        bail!("--rate must be > 0 and --wait >= 0 (got {} and {})", args.rate, args.wait);
    }
    let options = PlayOptions {
        topics: config.topics.clone(),
        rate: args.rate,
        wait: std::time::Duration::from_secs_f64(args.wait),
        domain_id,
        socket_receive_buffer: usize::try_from(config.dds.socket_receive_buffer).unwrap_or(usize::MAX),
    };
    let report = play(&args.recording, &options)?;
    println!(
        "published {} scan(s), {} transform(s), a path of {} poses from {}",
        report.scans,
        report.transforms,
        report.path_poses,
        args.recording.display()
    );
    for note in &report.notes {
        eprintln!("warning: {note}");
    }
    for s in &report.skipped {
        eprintln!("warning: {s}");
    }
    Ok(())
}

pub fn run(args: &ReplayArgs) -> Result<()> {
    if args.publish {
        return run_publish(args);
    }
    // As the node does: per-scan buffers are unmapped when freed, so that a long replay's RSS
    // stays that of one scan instead of glibc's arenas keeping what earlier scans freed.
    filament_qc::malloc::return_large_buffers_to_the_os();
    let config = args.params.load()?;
    let design = files::design_path(args.design.as_deref(), &config, Some(&args.recording));
    let options = ReplayOptions { recording: args.recording.clone(), design, out: args.out.clone(), config };
    let labels = match &args.labels {
        Some(path) => Some(FilamentsDocument::read(path).map_err(anyhow::Error::msg)?),
        None => None,
    };
    // Each scan's table is printed as the scan is done: the replay keeps no scan's filaments.
    let shown = std::cell::RefCell::new(crate::progress::ScanProgress::new());
    let mut on_progress = |p: Progress| shown.borrow_mut().update(p);
    let extras = Extras { labels, on_progress: Some(&mut on_progress) };
    let report = replay::run_full(&options, extras, &mut |scan, _| {
        let table = filament_qc::document::filament_table(scan);
        shown.borrow().print(&format!("scan stamp {} ({} filaments):\n{table}", scan.stamp_ns, scan.filaments.len()));
    });
    shown.borrow().finish();
    let report = report?;
    for path in &report.written {
        println!("wrote {}", path.display());
    }
    for note in &report.notes {
        eprintln!("warning: {note}");
    }
    if let Some(t) = &report.truncated {
        eprintln!("warning: recording is truncated: {t}");
    }
    if !report.skipped.is_empty() || !report.failed.is_empty() {
        eprintln!(
            "warning: {} message(s) skipped, {} scan(s) not processed (see log above)",
            report.skipped.len(),
            report.failed.len()
        );
    }
    if report.processed.is_empty() {
        let why =
            report.failed.first().map(|f| f.reason.clone()).or_else(|| report.skipped.first().map(|m| m.to_string()));
        bail!("no scan of {} could be processed: {}", args.recording.display(), why.unwrap_or_default());
    }
    Ok(())
}
