//! Offline replay: recording + design file in, filaments.json, results.mcap, report.html and
//! per scan a deviation PNG and figure out. Each scan's outputs are written as it is processed
//! and its result is then dropped, so memory does not grow with the number of scans.

use crate::core::config::Config;
use crate::core::pipeline::{process_scan, ScanInput, ScanResult};
use crate::core::scan::{self, RawScan, ScanError};
use crate::core::tf::TfBuffer;
use crate::document::{FilamentsDocument, ScanFilaments};
use crate::files;
use crate::msgs::convert;
use crate::msgs::schemas::{PATH, POINT_CLOUD2};
use crate::recording::{self, RecordingError, RecordingSummary, ScanMessage, SkippedMessage};
use crate::replay::outputs::ScanOutputs;
use crate::replay::{source, ReplayError};
use crate::report::RunSummary;
use std::path::PathBuf;
use std::time::{Duration, Instant};

#[derive(Clone, Debug)]
pub struct ReplayOptions {
    pub recording: PathBuf,
    pub design: Option<PathBuf>,
    pub out: PathBuf,
    pub config: Config,
}

/// A scan that was read but could not be processed; the replay went on without it.
#[derive(Debug)]
pub struct FailedScan {
    /// 1-based position among the recording's scan messages.
    pub index: usize,
    pub log_time: u64,
    pub stamp_ns: i64,
    pub reason: String,
    pub error: ScanError,
}

/// What is kept of a processed scan once its outputs are written (a few numbers).
#[derive(Clone, Debug)]
pub struct ProcessedScan {
    pub index: usize,
    pub stamp_ns: i64,
    pub filaments: usize,
    pub points_kept: usize,
    /// Decoding and pipeline stage times, in order (diagnostics only).
    pub timings: Vec<(&'static str, Duration)>,
}

/// How the replay went. The detections themselves are in the files written (filaments.json,
/// [`crate::document::FilamentsDocument::read`]) and go to `on_scan` as they are made: kept
/// here they would grow with every scan.
#[derive(Debug)]
pub struct ReplayReport {
    pub processed: Vec<ProcessedScan>,
    pub skipped: Vec<SkippedMessage>,
    pub failed: Vec<FailedScan>,
    pub truncated: Option<String>,
    /// Unusual but readable input (a bag without metadata.yaml, a missing split file, a schema
    /// encoding other than ros2msg), each said once.
    pub notes: Vec<String>,
    pub written: Vec<PathBuf>,
}

/// Every transform of the recording, each at its stamp (scans look them up at theirs, as the
/// node does): no cache window, since the whole recording is known up front.
fn tf_buffer(summary: &RecordingSummary) -> TfBuffer {
    let mut tf = TfBuffer::default();
    for (transforms, is_static) in [(&summary.transforms, true), (&summary.dynamic_transforms, false)] {
        let msg = crate::msgs::tf2_msgs::TFMessage { transforms: transforms.clone() };
        convert::insert_tf(&mut tf, &msg, is_static);
    }
    tf
}

/// The path and the scan topic must both be there with their types; every problem is named.
fn check_topics(summary: &RecordingSummary, config: &Config) -> Result<(), RecordingError> {
    let t = &config.topics;
    let problems: Vec<String> = [
        summary.unusable_topic(&t.path, "topics.path", PATH),
        summary.path.is_none().then(|| format!("no readable printing path on {} (parameter topics.path)", t.path)),
        summary.unusable_topic(&t.scan, "topics.scan", POINT_CLOUD2),
    ]
    .into_iter()
    .flatten()
    .collect();
    // A path topic of the wrong type explains the missing path; say it once.
    let mut problems = problems;
    if problems.len() > 1 && problems[0].contains(&t.path) && problems[1].starts_with("no readable printing path") {
        problems.remove(1);
    }
    if problems.is_empty() {
        return Ok(());
    }
    Err(RecordingError::MissingTopics {
        problems,
        present: summary.topics.iter().map(|t| format!("{} ({})", t.0, t.1)).collect::<Vec<_>>().join(", "),
        truncated: summary.truncated.clone(),
    })
}

/// The design must show the scanner a face. Checked once, at the first scan that decodes and
/// before it is processed, at its pose, so that a wrong model or pose is one start-up error
/// instead of every scan failing (or, worse, a face the scanner cannot see being measured).
/// Nothing is checked when the first scan has no pose yet; the scans then say so one by one.
fn check_scanned_face(
    first: &ScanMessage,
    design: &crate::core::design::DesignModel,
    tf: &TfBuffer,
    config: &Config,
    tf_topics: &str,
) -> Result<(), ReplayError> {
    let (frame, stamp) = (&first.shell.header.frame_id, first.shell.header.stamp.to_ns());
    let Ok(pose) = scan::scanner_pose(tf, &config.frames, frame, Some(stamp), tf_topics) else {
        return Ok(());
    };
    design.scanned_face(config.frames.scanner_position(&pose))?;
    Ok(())
}

/// How far a replay is, after each scan message (processed, failed or skipped).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Progress {
    /// Scan messages handled so far, of `total` in the recording.
    pub done: usize,
    pub total: usize,
    /// Points in the scan message just handled (0 for one that did not decode).
    pub points: usize,
}

/// What a replay may do besides its outputs.
#[derive(Default)]
pub struct Extras<'a> {
    /// Labels (a filaments.json document): scans with the same stamp are evaluated, and the
    /// figures and the report show the labels beside the detections.
    pub labels: Option<FilamentsDocument>,
    pub on_progress: Option<&'a mut dyn FnMut(Progress)>,
}

/// [`run_with`] without looking at the results.
pub fn run(options: &ReplayOptions) -> Result<ReplayReport, ReplayError> {
    run_with(options, &mut |_, _| {})
}

/// What `on_scan` is given for each processed scan before it is dropped: its filaments as
/// filaments.json has them, and the whole result.
pub type OnScan<'a> = dyn FnMut(&ScanFilaments, &ScanResult) + 'a;

/// Replays every scan; `on_scan` sees each one's filaments and result before they are dropped.
pub fn run_with(options: &ReplayOptions, on_scan: &mut OnScan<'_>) -> Result<ReplayReport, ReplayError> {
    run_full(options, Extras::default(), on_scan)
}

/// [`run_with`], with labels to evaluate against and a progress callback.
pub fn run_full(
    options: &ReplayOptions,
    mut extras: Extras<'_>,
    on_scan: &mut OnScan<'_>,
) -> Result<ReplayReport, ReplayError> {
    let config = &options.config;
    let design_path = options.design.clone().ok_or(ReplayError::NoDesign)?;
    let design = files::load_design(&design_path)?;
    let t_read = Instant::now();
    let source = source::recording_files(&options.recording)?;
    let summary = source::summarize(&source, &config.topics)?;
    tracing::debug!(
        "read and summarized {} file(s) in {:.0} ms",
        source.files.len(),
        t_read.elapsed().as_secs_f64() * 1e3
    );
    let notes: Vec<String> = source.notes.iter().chain(&summary.notes).cloned().collect();
    for note in &notes {
        tracing::warn!("{note}");
    }
    check_topics(&summary, config)?;
    let path = summary.path.as_ref().ok_or_else(|| RecordingError::MissingTopics {
        problems: vec![format!("no readable printing path on {}", config.topics.path)],
        present: String::new(),
        truncated: summary.truncated.clone(),
    })?;
    let plan = convert::print_plan(path, config.plan.layer_z_tolerance)?;
    std::fs::create_dir_all(&options.out)
        .map_err(|source| ReplayError::Write { path: options.out.display().to_string(), source })?;
    tracing::info!(
        "replaying {} scan(s) of {}: {} planned layers, nominal layer height {:.1} mm",
        summary.scan_count,
        options.recording.display(),
        plan.layer_count(),
        plan.nominal_layer_height() * 1e3
    );
    let mut outputs = ScanOutputs::create(&options.out, config, &summary, extras.labels.take())?;
    let mut progress = |done: usize, points: usize| {
        if let Some(f) = extras.on_progress.as_mut() {
            f(Progress { done, total: summary.scan_count, points });
        }
    };
    let tf = tf_buffer(&summary);
    let tf_topics = format!("{} or {}", config.topics.tf_static, config.topics.tf);

    let mut report = ReplayReport {
        processed: Vec::new(),
        // Bad scan messages are counted once, by the scan stream below.
        skipped: summary.skipped.iter().filter(|m| m.topic != config.topics.scan).cloned().collect(),
        failed: Vec::new(),
        truncated: summary.truncated.clone(),
        notes,
        written: Vec::new(),
    };
    let mut index = 0;
    let mut cuts = Vec::new();
    // Checked at the first scan that decodes, before any is processed (reading it ahead would
    // decompress it twice).
    let mut face_checked = false;
    for file in &source.files {
        let bytes = source::read(file)?;
        let mut stream = recording::scans(&bytes, &config.topics);
        while let Some(item) = stream.next() {
            // The scan is decoded: the file before it is not needed again.
            bytes.release_before(stream.consumed());
            index += 1;
            let mut scan = match item {
                Ok(scan) if face_checked => scan,
                Ok(scan) => {
                    check_scanned_face(&scan, &design, &tf, config, &tf_topics)?;
                    face_checked = true;
                    scan
                }
                Err(skipped) => {
                    tracing::warn!("scan message {index}: {skipped}");
                    report.skipped.push(skipped);
                    progress(index, 0);
                    continue;
                }
            };
            outputs.counts.scans_read = index;
            outputs.counts.messages_skipped = report.skipped.len();
            let points_in = scan.shell.width as usize * scan.shell.height as usize;
            let started = Instant::now();
            let stamp_ns = scan.shell.header.stamp.to_ns();
            let layout = scan.shell.layout();
            // The message is shared by results.mcap, which stores it as it came, and the
            // decoder, which reads its points where they lie; the two run side by side, and the
            // message is freed as soon as both are done with it: holding it through the
            // pipeline and the outputs would be a raw cloud's worth of peak memory.
            let for_decoder = std::sync::Arc::new(std::mem::take(&mut scan.payload));
            let for_results = std::sync::Arc::clone(&for_decoder);
            let scan_ref = &scan;
            let (recorded, outcome) = rayon::join(
                || {
                    let recorded = outputs.input_scan(scan_ref, &for_results);
                    drop(for_results);
                    recorded
                },
                || {
                    let raw = RawScan {
                        data: &for_decoder[scan_ref.points.clone()],
                        layout: &layout,
                        frame_id: &scan_ref.shell.header.frame_id,
                        stamp_ns,
                    };
                    let located = scan::locate(raw, &tf, &config.frames, Some(stamp_ns), &tf_topics);
                    drop(for_decoder);
                    located.and_then(|located| {
                        if let Some(note) = located.dropped_note() {
                            tracing::info!("scan {index} (stamp {stamp_ns}): {note}");
                        }
                        let input = ScanInput { points: &located.points, scanner_to_design: located.scanner_to_design };
                        let result = process_scan(input, &design, &plan, config)?;
                        Ok((located.decode_time, (located.non_finite, located.no_return), result))
                    })
                },
            );
            recorded?;
            let (decode_time, dropped, result) = match outcome {
                Ok(done) => done,
                Err(error) => {
                    let reason = error.to_string();
                    tracing::error!(
                        "scan {index} (stamp {stamp_ns}, log time {}) not processed: {reason}",
                        scan.log_time
                    );
                    outputs.failed(index, &scan, &error)?;
                    report.failed.push(FailedScan { index, log_time: scan.log_time, stamp_ns, reason, error });
                    progress(index, points_in);
                    continue;
                }
            };
            for w in &result.warnings {
                tracing::warn!("scan {index} (stamp {stamp_ns}): {w}");
            }
            tracing::info!(
                "scan {index}/{} (stamp {stamp_ns}): {} points on the face, {} filaments, {}, {:.0} ms",
                summary.scan_count,
                result.c2m.kept,
                result.filaments.len(),
                config.plan.reference().describe(result.path_z_offset),
                started.elapsed().as_secs_f64() * 1e3
            );
            let detected = ScanFilaments::from_result(stamp_ns, &config.frames.design, &result);
            let mut timings = vec![("decode", decode_time)];
            timings.extend(result.timings.iter().copied());
            tracing::debug!(
                "scan {index} (stamp {stamp_ns}) stages: {}",
                timings
                    .iter()
                    .map(|(s, d)| format!("{s} {:.1} ms", d.as_secs_f64() * 1e3))
                    .collect::<Vec<_>>()
                    .join(", ")
            );
            outputs.processed(index, &scan, &result, &detected, &timings, dropped)?;
            on_scan(&detected, &result);
            report.processed.push(ProcessedScan {
                index,
                stamp_ns,
                filaments: result.filaments.len(),
                points_kept: result.c2m.kept,
                timings,
            });
            progress(index, points_in);
        }
        if let Some(why) = stream.stopped() {
            cuts.push(if source.files.len() == 1 { why.to_string() } else { format!("{}: {why}", file.display()) });
        }
    }
    if report.truncated.is_none() && !cuts.is_empty() {
        report.truncated = Some(cuts.join("; "));
    }
    let run = RunSummary {
        recording: options.recording.display().to_string(),
        design: design_path.display().to_string(),
        method: format!("{:?}", config.method).to_lowercase(),
        scans_read: summary.scan_count,
        processed: report.processed.len(),
        failed: report.failed.len(),
        skipped: report.skipped.len(),
        truncated: report.truncated.clone(),
        notes: report.notes.iter().cloned().chain(report.skipped.iter().map(ToString::to_string)).collect(),
    };
    report.written.extend(outputs.finish(&run)?);
    Ok(report)
}
