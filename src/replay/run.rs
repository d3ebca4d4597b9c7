//! Offline replay: recording + design file in, filaments.json and one deviation-map PNG per
//! scan out. The only module of the replay that touches files.

use crate::cloud::decode_xyz;
use crate::config::Config;
use crate::design::{DesignModel, MeshFormat};
use crate::error::{DesignError, RecordingError, ReplayError};
use crate::geometry::{pose_from_tf, Pose};
use crate::msgs::tf2_msgs::TFMessage;
use crate::pipeline::{process_scan, ScanInput, ScanResult};
use crate::plan::PrintPlan;
use crate::replay::recording::{self, SkippedMessage};
use crate::report::{FilamentsDocument, ScanFilaments};
use crate::tf::TfBuffer;
use std::path::{Path, PathBuf};
use std::time::Instant;

#[derive(Clone, Debug)]
pub struct ReplayOptions {
    pub recording: PathBuf,
    pub design: Option<PathBuf>,
    pub out: PathBuf,
    pub config: Config,
}

/// A scan that was read but could not be processed; the replay went on without it.
#[derive(Clone, Debug)]
pub struct FailedScan {
    pub log_time: u64,
    pub reason: String,
}

#[derive(Debug)]
pub struct ReplayReport {
    pub document: FilamentsDocument,
    pub results: Vec<(i64, ScanResult)>,
    pub skipped: Vec<SkippedMessage>,
    pub failed: Vec<FailedScan>,
    pub truncated: Option<String>,
    pub written: Vec<PathBuf>,
}

pub fn load_design(path: &Path) -> Result<DesignModel, DesignError> {
    let name = path.display().to_string();
    let format = MeshFormat::from_path(&name)?;
    let bytes = std::fs::read(path).map_err(|source| DesignError::Io { path: name, source })?;
    DesignModel::from_bytes(&bytes, format)
}

/// The scanner pose: the recorded transform from the scan's frame to the design frame, else the
/// static pose in the params.
fn scanner_pose(
    summary: &recording::RecordingSummary,
    config: &Config,
    scanner_frame: &str,
    stamp_ns: i64,
) -> Result<Pose, RecordingError> {
    // The transforms known at the scan's stamp (latest per frame wins), through chains of
    // frames as tf does; all of them if none is that old.
    let mut tf = TfBuffer::default();
    let known: Vec<_> = summary.transforms.iter().filter(|t| t.header.stamp.to_ns() <= stamp_ns).cloned().collect();
    let transforms = if known.is_empty() { summary.transforms.clone() } else { known };
    tf.insert(&TFMessage { transforms }, true);
    if let Some(pose) = tf.lookup(&config.frames.design, scanner_frame) {
        return Ok(pose);
    }
    if let [x, y, z, qx, qy, qz, qw] = config.frames.static_scanner_pose[..] {
        return Ok(pose_from_tf([x, y, z], [qx, qy, qz, qw]));
    }
    let seen = recording::frames_seen(&summary.transforms);
    Err(RecordingError::NoTransform {
        parent: config.frames.design.clone(),
        child: scanner_frame.to_string(),
        topic: config.topics.tf_static.clone(),
        seen: if seen.is_empty() { "none".into() } else { seen },
    })
}

pub fn run(options: &ReplayOptions) -> Result<ReplayReport, ReplayError> {
    let config = &options.config;
    let design_path = match (&options.design, config.design.path.as_str()) {
        (Some(p), _) => p.clone(),
        (None, "") => return Err(ReplayError::NoDesign),
        (None, p) => PathBuf::from(p),
    };
    let design = load_design(&design_path)?;
    let rec_name = options.recording.display().to_string();
    let t_read = Instant::now();
    let bytes = std::fs::read(&options.recording).map_err(|source| RecordingError::Io { path: rec_name, source })?;
    let t_summary = Instant::now();
    let summary = recording::summarize(&bytes, &config.topics)?;
    tracing::debug!(
        "read {} bytes in {:.0} ms, summarized in {:.0} ms",
        bytes.len(),
        (t_summary - t_read).as_secs_f64() * 1e3,
        t_summary.elapsed().as_secs_f64() * 1e3
    );
    let path = summary.path.as_ref().ok_or_else(|| RecordingError::MissingTopic {
        topic: config.topics.path.clone(),
        present: summary.topics.iter().map(|t| t.0.clone()).collect::<Vec<_>>().join(", "),
    })?;
    let heights: Vec<f64> = path.poses.iter().map(|p| p.pose.position.z).collect();
    let plan = PrintPlan::from_path_heights(&heights, config.plan.layer_z_tolerance)?;
    if summary.scan_count == 0 {
        return Err(RecordingError::MissingTopic {
            topic: config.topics.scan.clone(),
            present: summary.topics.iter().map(|t| t.0.clone()).collect::<Vec<_>>().join(", "),
        }
        .into());
    }
    std::fs::create_dir_all(&options.out)
        .map_err(|source| ReplayError::Write { path: options.out.display().to_string(), source })?;
    tracing::info!(
        "replaying {} scan(s) of {}: {} planned layers, nominal layer height {:.1} mm",
        summary.scan_count,
        options.recording.display(),
        plan.layer_count(),
        plan.nominal_layer_height() * 1e3
    );

    let mut report = ReplayReport {
        document: FilamentsDocument::new(Vec::new()),
        results: Vec::new(),
        // Bad scan messages are counted once, by the scan stream below.
        skipped: summary.skipped.iter().filter(|m| m.topic != config.topics.scan).cloned().collect(),
        failed: Vec::new(),
        truncated: summary.truncated.clone(),
        written: Vec::new(),
    };
    let mut stream = recording::scans(&bytes, &config.topics);
    let mut t_next = Instant::now();
    for (n, item) in (&mut stream).enumerate() {
        tracing::debug!("scan message {} read in {:.0} ms", n + 1, t_next.elapsed().as_secs_f64() * 1e3);
        let scan = match item {
            Ok(scan) => scan,
            Err(skipped) => {
                tracing::warn!("skipped message on {} at {}: {}", skipped.topic, skipped.log_time, skipped.reason);
                report.skipped.push(skipped);
                continue;
            }
        };
        let started = Instant::now();
        let stamp_ns = scan.cloud.header.stamp.to_ns();
        let outcome = decode_xyz(&scan.cloud).map_err(|e| e.to_string()).and_then(|cloud| {
            tracing::debug!("decoded {} points in {:.0} ms", cloud.points.len(), started.elapsed().as_secs_f64() * 1e3);
            let pose =
                scanner_pose(&summary, config, &scan.cloud.header.frame_id, stamp_ns).map_err(|e| e.to_string())?;
            let input = ScanInput { points: &cloud.points, scanner_to_design: pose };
            process_scan(input, &design, &plan, config).map_err(|e| e.to_string())
        });
        match outcome {
            Ok(result) => {
                for w in &result.warnings {
                    tracing::warn!("scan {stamp_ns}: {w}");
                }
                tracing::info!(
                    "scan {}/{} (stamp {}): {} points on the face, {} filaments, {:.0} ms",
                    n + 1,
                    summary.scan_count,
                    stamp_ns,
                    result.c2m.kept,
                    result.filaments.len(),
                    started.elapsed().as_secs_f64() * 1e3
                );
                // Scans sharing a stamp (a driver that leaves it at 0) must not overwrite each other.
                let mut png = options.out.join(format!("deviation_{stamp_ns}.png"));
                if report.written.contains(&png) {
                    png = options.out.join(format!("deviation_{stamp_ns}_{n}.png"));
                }
                super::outputs::write_deviation_png(&png, &result)?;
                report.written.push(png);
                let scan_doc = ScanFilaments::from_result(stamp_ns, &config.frames.design, &result);
                report.document.scans.push(scan_doc);
                report.results.push((stamp_ns, result));
            }
            Err(reason) => {
                tracing::error!("scan at log time {} not processed: {reason}", scan.log_time);
                report.failed.push(FailedScan { log_time: scan.log_time, reason });
            }
        }
        t_next = Instant::now();
    }
    if let (None, Some(why)) = (&report.truncated, stream.stopped()) {
        report.truncated = Some(why.to_string());
    }
    let json_path = options.out.join("filaments.json");
    super::outputs::write_json(&json_path, &report.document)?;
    report.written.push(json_path);
    Ok(report)
}
