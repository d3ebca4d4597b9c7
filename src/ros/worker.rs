//! The worker thread: takes scans from the bounded queue, finds the scanner pose and the
//! print plan, runs the processor and turns the outcome into the messages to publish. It never
//! touches DDS itself: what to do with the messages is the caller's sink.

use super::queue::BoundedQueue;
use crate::core::config::Config;
use crate::core::design::DesignModel;
use crate::core::geometry::{Face, Pose};
use crate::core::pipeline::{process_scan, FacePoints, Filament, ScanInput};
use crate::core::plan::PrintPlan;
use crate::core::scan::{self, RawScan, ScanError};
use crate::core::tf::TfBuffer;
use crate::msgs::diagnostic_msgs::{DiagnosticArray, DiagnosticStatus, KeyValue};
use crate::msgs::filament_qc::{FilamentArray, QualityReport};
use crate::msgs::outputs::{self, ScanOutcome};
use crate::msgs::sensor_msgs::{Image, PointCloud2};
use crate::msgs::std_msgs::Header;
use crate::msgs::visualization_msgs::MarkerArray;
use std::collections::VecDeque;
use std::sync::{Mutex, MutexGuard};
use std::time::{Duration, Instant};

/// Turns the points of one scan into an outcome.
pub trait Processor: Send + Sync {
    fn process(
        &self,
        points: &[[f32; 3]],
        scanner_to_design: &Pose,
        plan: &PrintPlan,
    ) -> Result<ScanOutcome, ScanError>;
}

/// The real pipeline.
pub struct PipelineProcessor {
    pub design: DesignModel,
    pub config: Config,
}

impl Processor for PipelineProcessor {
    fn process(&self, points: &[[f32; 3]], pose: &Pose, plan: &PrintPlan) -> Result<ScanOutcome, ScanError> {
        let input = ScanInput { points, scanner_to_design: *pose };
        Ok(process_scan(input, &self.design, plan, &self.config)?.into())
    }
}

/// [`super::synthetic`]: unit tests of the worker without a design model.
#[cfg(test)]
pub struct SyntheticProcessor;

#[cfg(test)]
impl Processor for SyntheticProcessor {
    fn process(&self, points: &[[f32; 3]], pose: &Pose, plan: &PrintPlan) -> Result<ScanOutcome, ScanError> {
        Ok(super::synthetic::outcome(points, pose, plan))
    }
}

/// One scan waiting for the worker.
pub struct Job {
    pub cloud: PointCloud2,
    pub received: Instant,
}

/// Counters for /diagnostics.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Counters {
    pub scans_received: u64,
    pub scans_processed: u64,
    pub scans_failed: u64,
    pub queue_drops: u64,
    /// Scans held now, waiting for their transform or the printing path.
    pub scans_waiting: u64,
    pub paths_received: u64,
    pub transforms_received: u64,
}

/// How long dynamic (/tf) transforms are kept after each frame's newest: tf2's default.
pub const TF_CACHE: Duration = Duration::from_secs(10);

/// State shared by the executor tasks (writers) and the worker (reader).
pub struct Shared {
    pub tf: Mutex<TfBuffer>,
    pub plan: Mutex<Option<PrintPlan>>,
    /// Why the last printing path gave no plan (see `plan_input::PathUpdate::ignored`); None
    /// once a path gave one.
    pub path_ignored: Mutex<Option<String>>,
    /// What `/diagnostics` says of the plan in use (see `plan_input::PathUpdate::summary`).
    pub path_summary: Mutex<Option<String>>,
    pub counters: Mutex<Counters>,
    /// The last scan received: when, and its `header.frame_id` (the scanner frame).
    pub last_scan: Mutex<Option<(Instant, String)>>,
    /// The status of the last scan's result, as the worker reported it.
    pub last_status: Mutex<Option<DiagnosticStatus>>,
}

impl Default for Shared {
    fn default() -> Self {
        Self {
            tf: Mutex::new(TfBuffer::with_cache(TF_CACHE)),
            plan: Mutex::new(None),
            path_ignored: Mutex::new(None),
            path_summary: Mutex::new(None),
            counters: Mutex::new(Counters::default()),
            last_scan: Mutex::new(None),
            last_status: Mutex::new(None),
        }
    }
}

/// Locks a mutex whose data stays consistent across panics (plain values, replaced whole).
pub fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|p| p.into_inner())
}

/// Everything published for one scan.
#[derive(Clone, Debug)]
pub struct Published {
    pub filaments: FilamentArray,
    pub quality: QualityReport,
    pub markers: MarkerArray,
    pub deviation_map: Option<Image>,
    /// `~/face_points`, when `worker.publish_face_points` is on and the outcome has points:
    /// built by the publisher after the other results are out, so it never delays them.
    pub face_points: Option<FaceCloud>,
}

/// What `~/face_points` is built from.
#[derive(Clone, Debug)]
pub struct FaceCloud {
    points: FacePoints,
    face: Face,
    filaments: Vec<Filament>,
    header: Header,
}

impl FaceCloud {
    pub fn build(&self) -> PointCloud2 {
        outputs::face_cloud(&self.points, &self.face, &self.filaments, &self.header)
    }
}

/// What the worker hands to the sink.
#[derive(Clone, Debug)]
pub enum Event {
    /// `dropped`: what decoding dropped ([`scan::LocatedScan::dropped_note`]), to log once.
    Done {
        published: Box<Published>,
        diagnostics: DiagnosticArray,
        warnings: Vec<String>,
        dropped: Option<String>,
    },
    Failed {
        stamp_ns: i64,
        error: ScanError,
        diagnostics: DiagnosticArray,
    },
}

/// Settings the worker needs.
#[derive(Clone, Debug)]
pub struct WorkerSettings {
    /// Frames, quality tolerances, worker and diagnostics settings.
    pub config: Config,
    /// Where transforms are read (resolved names), for the "no transform" error.
    pub tf_topics: String,
    pub path_topic: String,
    /// `<fully qualified node name>: scan processing` ([`super::status::status_name`]).
    pub status_name: String,
}

/// Runs until the queue is closed and drained. A scan whose transform or printing path is not
/// there yet is held (`waiting.*`) and processed as soon as both are; held scans are retried
/// every time the queue is polled, oldest first.
pub fn run(
    queue: &BoundedQueue<Job>,
    shared: &Shared,
    processor: &dyn Processor,
    settings: &WorkerSettings,
    sink: &mut dyn FnMut(Event),
) {
    let timeout = Duration::from_secs_f64(settings.config.waiting.timeout);
    let max_held = settings.config.waiting.max_scans as usize;
    let mut held: VecDeque<Job> = VecDeque::new();
    loop {
        let closed = queue.is_closed() && queue.is_empty();
        if closed && held.is_empty() {
            break;
        }
        for job in std::mem::take(&mut held) {
            match ready(&job, shared, settings) {
                Err(_) if !closed && job.received.elapsed() < timeout => held.push_back(job),
                Err(cause) => {
                    let waited_s = job.received.elapsed().as_secs_f64();
                    let error =
                        ScanError::TimedOut { cause: Box::new(cause), waited_s, timeout_s: timeout.as_secs_f64() };
                    sink(fail(&job, error, queue, shared, settings));
                }
                Ok(()) => sink(handle(job, queue, shared, processor, settings)),
            }
        }
        lock(&shared.counters).scans_waiting = held.len() as u64;
        let Some(job) = queue.pop_timeout(Duration::from_millis(200)) else { continue };
        if timeout.is_zero() || ready(&job, shared, settings).is_ok() {
            sink(handle(job, queue, shared, processor, settings));
            continue;
        }
        held.push_back(job);
        if held.len() > max_held {
            if let Some(oldest) = held.pop_front() {
                let event = match ready(&oldest, shared, settings) {
                    Ok(()) => handle(oldest, queue, shared, processor, settings),
                    Err(cause) => {
                        let error = ScanError::Displaced { cause: Box::new(cause), max_scans: max_held };
                        fail(&oldest, error, queue, shared, settings)
                    }
                };
                sink(event);
            }
        }
        lock(&shared.counters).scans_waiting = held.len() as u64;
    }
}

/// Whether `job` can be processed now: its transform (at its stamp) and a printing path are
/// known. Cheap: nothing is decoded.
fn ready(job: &Job, shared: &Shared, s: &WorkerSettings) -> Result<(), ScanError> {
    let header = &job.cloud.header;
    scan::scanner_pose(
        &lock(&shared.tf),
        &s.config.frames,
        &header.frame_id,
        Some(header.stamp.to_ns()),
        &s.tf_topics,
    )?;
    if lock(&shared.plan).is_none() {
        return Err(ScanError::NoPlan { topic: s.path_topic.clone() });
    }
    Ok(())
}

/// The event of a scan that failed before processing.
fn fail(job: &Job, error: ScanError, queue: &BoundedQueue<Job>, shared: &Shared, s: &WorkerSettings) -> Event {
    let header = Header::new(job.cloud.header.stamp, s.config.frames.design.clone());
    let mut counters = lock(&shared.counters);
    counters.queue_drops = queue.dropped();
    counters.scans_failed += 1;
    let counters = counters.clone();
    let diagnostics = diagnostics(&header, &job.cloud.header.frame_id, s, &counters, Status::Failed(&error));
    Event::Failed { stamp_ns: job.cloud.header.stamp.to_ns(), error, diagnostics }
}

/// A processed scan with the times diagnostics report.
struct Processed {
    outcome: ScanOutcome,
    decode: Duration,
    /// Points dropped while decoding: non-finite, and (0, 0, 0) "no return".
    dropped: (usize, usize),
    dropped_note: Option<String>,
}

fn handle(
    job: Job,
    queue: &BoundedQueue<Job>,
    shared: &Shared,
    processor: &dyn Processor,
    s: &WorkerSettings,
) -> Event {
    let header = Header::new(job.cloud.header.stamp, s.config.frames.design.clone());
    let outcome = process(&job, shared, processor, s);
    let total = job.received.elapsed();
    let mut counters = lock(&shared.counters);
    counters.queue_drops = queue.dropped();
    match outcome {
        Ok(Processed { mut outcome, decode, dropped, dropped_note }) => {
            counters.scans_processed += 1;
            let counters = counters.clone();
            let quality = outputs::quality_report(&outcome, &s.config.quality, &header);
            let markers = outputs::markers(&outcome, &header);
            let filaments = outputs::filament_array(&outcome, &header);
            let deviation_map = if s.config.worker.publish_deviation_map {
                outcome.deviation.as_ref().map(|d| outputs::deviation_image(d, &header))
            } else {
                None
            };
            let face_points = match (outcome.points.take(), s.config.worker.publish_face_points) {
                (Some(points), true) => Some(FaceCloud {
                    points,
                    face: outcome.face.clone(),
                    filaments: outcome.filaments.clone(),
                    header: header.clone(),
                }),
                _ => None,
            };
            let mut timings = vec![("decode", decode)];
            timings.extend(outcome.timings.iter().copied());
            let status = Status::Done { outcome: &outcome, timings: &timings, total, dropped };
            let diagnostics = diagnostics(&header, &job.cloud.header.frame_id, s, &counters, status);
            let published = Box::new(Published { filaments, quality, markers, deviation_map, face_points });
            Event::Done { published, diagnostics, warnings: outcome.warnings, dropped: dropped_note }
        }
        Err(error) => {
            drop(counters);
            fail(&job, error, queue, shared, s)
        }
    }
}

fn process(job: &Job, shared: &Shared, processor: &dyn Processor, s: &WorkerSettings) -> Result<Processed, ScanError> {
    let cloud = &job.cloud;
    let layout = cloud.layout();
    let raw = RawScan {
        data: &cloud.data,
        layout: &layout,
        frame_id: &cloud.header.frame_id,
        stamp_ns: cloud.header.stamp.to_ns(),
    };
    let located = {
        let tf = lock(&shared.tf);
        // At the scan's stamp, as the replay does and tf2's message filters do.
        scan::locate(raw, &tf, &s.config.frames, Some(raw.stamp_ns), &s.tf_topics)?
    };
    let plan = lock(&shared.plan).clone().ok_or_else(|| ScanError::NoPlan { topic: s.path_topic.clone() })?;
    let outcome = processor.process(&located.points, &located.scanner_to_design, &plan)?;
    let (dropped, dropped_note) = ((located.non_finite, located.no_return), located.dropped_note());
    Ok(Processed { outcome, decode: located.decode_time, dropped, dropped_note })
}

/// What a diagnostics status reports on.
enum Status<'a> {
    Done { outcome: &'a ScanOutcome, timings: &'a [(&'static str, Duration)], total: Duration, dropped: (usize, usize) },
    Failed(&'a ScanError),
}

/// The counters as diagnostics key-values (the node refreshes these every second).
pub fn counter_values(c: &Counters) -> Vec<KeyValue> {
    vec![
        KeyValue::new("scans_received", c.scans_received),
        KeyValue::new("scans_processed", c.scans_processed),
        KeyValue::new("scans_failed", c.scans_failed),
        KeyValue::new("queue_drops", c.queue_drops),
        KeyValue::new("scans_waiting", c.scans_waiting),
        KeyValue::new("paths_received", c.paths_received),
        KeyValue::new("transforms_received", c.transforms_received),
    ]
}

/// Key of the value that names the scan a status reports on (its header stamp, nanoseconds).
pub const LAST_SCAN_STAMP: &str = "last_scan_stamp_ns";

/// The status of one scan's result; `scanner_frame` (the scan's frame id) is its hardware id.
fn diagnostics(
    header: &Header,
    scanner_frame: &str,
    s: &WorkerSettings,
    c: &Counters,
    status: Status<'_>,
) -> DiagnosticArray {
    let mut values = counter_values(c);
    values.push(KeyValue::new(LAST_SCAN_STAMP, header.stamp.to_ns()));
    let limit = s.config.diagnostics.max_processing_time;
    let (level, message) = match status {
        Status::Failed(error) => (DiagnosticStatus::ERROR, format!("scan not processed: {error}")),
        Status::Done { outcome, timings, total, dropped } => {
            values.push(KeyValue::new("points_kept", outcome.points_kept));
            values.push(KeyValue::new("points_non_finite", dropped.0));
            values.push(KeyValue::new("points_no_return", dropped.1));
            values.push(KeyValue::new("filaments", outcome.filaments.len()));
            values.push(KeyValue::new("interlayer_lines", outcome.lines.len()));
            values.push(KeyValue::new("path_z_offset_mm", format!("{:.1}", outcome.quality.path_z_offset * 1e3)));
            for (stage, d) in timings {
                values.push(KeyValue::new(format!("time_{stage}_ms"), format!("{:.1}", d.as_secs_f64() * 1e3)));
            }
            values.push(KeyValue::new("time_total_ms", format!("{:.1}", total.as_secs_f64() * 1e3)));
            if total.as_secs_f64() > limit {
                let text = format!(
                    "processing took {:.3} s, above diagnostics.max_processing_time = {limit} s",
                    total.as_secs_f64()
                );
                (DiagnosticStatus::WARN, text)
            } else if !outcome.warnings.is_empty() {
                (DiagnosticStatus::WARN, outcome.warnings.join("; "))
            } else {
                let reference = s.config.plan.reference().describe(outcome.quality.path_z_offset);
                (DiagnosticStatus::OK, format!("{} filaments; {reference}", outcome.filaments.len()))
            }
        }
    };
    DiagnosticArray {
        header: Header::new(header.stamp, ""),
        status: vec![DiagnosticStatus {
            level,
            name: s.status_name.clone(),
            message,
            hardware_id: scanner_frame.to_string(),
            values,
        }],
    }
}

#[cfg(test)]
mod tests;
