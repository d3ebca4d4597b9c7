//! The worker thread: takes scans from the bounded queue, finds the scanner pose and the
//! print plan, runs the processor and turns the outcome into the messages to publish. It never
//! touches DDS itself: what to do with the messages is the caller's sink.

use super::outputs::{self, ScanOutcome};
use super::queue::BoundedQueue;
use crate::cloud::decode_xyz;
use crate::config::Config;
use crate::design::DesignModel;
use crate::geometry::{pose_from_tf, Pose};
use crate::msgs::diagnostic_msgs::{DiagnosticArray, DiagnosticStatus, KeyValue};
use crate::msgs::filament_qc::{FilamentArray, QualityReport};
use crate::msgs::sensor_msgs::{Image, PointCloud2};
use crate::msgs::std_msgs::Header;
use crate::msgs::visualization_msgs::MarkerArray;
use crate::plan::PrintPlan;
use crate::tf::TfBuffer;
use std::sync::{Mutex, MutexGuard};
use std::time::{Duration, Instant};

/// Turns the points of one scan into an outcome.
pub trait Processor: Send + Sync {
    fn process(&self, points: &[[f32; 3]], scanner_to_design: &Pose, plan: &PrintPlan) -> Result<ScanOutcome, String>;
}

/// The real pipeline.
pub struct PipelineProcessor {
    pub design: DesignModel,
    pub config: Config,
}

impl Processor for PipelineProcessor {
    fn process(&self, points: &[[f32; 3]], pose: &Pose, plan: &PrintPlan) -> Result<ScanOutcome, String> {
        let input = crate::pipeline::ScanInput { points, scanner_to_design: *pose };
        crate::pipeline::process_scan(input, &self.design, plan, &self.config)
            .map(Into::into)
            .map_err(|e| e.to_string())
    }
}

/// [`super::synthetic`]: unit tests of the worker without a design model.
#[cfg(test)]
pub struct SyntheticProcessor;

#[cfg(test)]
impl Processor for SyntheticProcessor {
    fn process(&self, points: &[[f32; 3]], pose: &Pose, plan: &PrintPlan) -> Result<ScanOutcome, String> {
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
    pub paths_received: u64,
    pub transforms_received: u64,
}

/// State shared by the executor tasks (writers) and the worker (reader).
#[derive(Default)]
pub struct Shared {
    pub tf: Mutex<TfBuffer>,
    pub plan: Mutex<Option<PrintPlan>>,
    pub counters: Mutex<Counters>,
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
}

/// What the worker hands to the sink.
#[derive(Clone, Debug)]
pub enum Event {
    Done { published: Box<Published>, diagnostics: DiagnosticArray, warnings: Vec<String> },
    Failed { stamp_ns: i64, reason: String, diagnostics: DiagnosticArray },
}

/// Settings the worker needs.
#[derive(Clone, Debug)]
pub struct WorkerSettings {
    /// Frames, quality tolerances, worker and diagnostics settings.
    pub config: Config,
    pub tf_topic: String,
    pub path_topic: String,
    pub hardware_id: String,
}

/// Runs until the queue is closed and drained.
pub fn run(
    queue: &BoundedQueue<Job>,
    shared: &Shared,
    processor: &dyn Processor,
    settings: &WorkerSettings,
    sink: &mut dyn FnMut(Event),
) {
    while !(queue.is_closed() && queue.is_empty()) {
        let Some(job) = queue.pop_timeout(Duration::from_millis(200)) else { continue };
        sink(handle(job, queue, shared, processor, settings));
    }
}

fn handle(
    job: Job,
    queue: &BoundedQueue<Job>,
    shared: &Shared,
    processor: &dyn Processor,
    s: &WorkerSettings,
) -> Event {
    let header = Header::new(job.cloud.header.stamp, s.config.frames.design.clone());
    let stamp_ns = job.cloud.header.stamp.to_ns();
    let started = Instant::now();
    let outcome = process(&job, shared, processor, s);
    let total = job.received.elapsed();
    let mut counters = lock(&shared.counters);
    counters.queue_drops = queue.dropped();
    match outcome {
        Ok((outcome, plan, decode)) => {
            counters.scans_processed += 1;
            let counters = counters.clone();
            let quality = outputs::quality_report(&outcome, &plan, &s.config.quality, &header);
            let markers = outputs::markers(&outcome, Some(&quality), &header);
            let filaments = outputs::filament_array(&outcome, &header);
            let deviation_map = if s.config.worker.publish_deviation_map {
                outcome.deviation.as_ref().map(|d| outputs::deviation_image(d, &header))
            } else {
                None
            };
            let mut timings = vec![("decode", decode)];
            timings.extend(outcome.timings.iter().copied());
            let diagnostics =
                diagnostics(&header, s, &counters, Some((&outcome, &timings, total, started.elapsed())), None);
            let published = Box::new(Published { filaments, quality, markers, deviation_map });
            Event::Done { published, diagnostics, warnings: outcome.warnings }
        }
        Err(reason) => {
            counters.scans_failed += 1;
            let counters = counters.clone();
            let diagnostics = diagnostics(&header, s, &counters, None, Some(&reason));
            Event::Failed { stamp_ns, reason, diagnostics }
        }
    }
}

type Processed = (ScanOutcome, PrintPlan, Duration);

fn process(job: &Job, shared: &Shared, processor: &dyn Processor, s: &WorkerSettings) -> Result<Processed, String> {
    let t0 = Instant::now();
    let cloud = decode_xyz(&job.cloud).map_err(|e| e.to_string())?;
    let decode = t0.elapsed();
    let frame = &job.cloud.header.frame_id;
    let pose = {
        let tf = lock(&shared.tf);
        match (tf.lookup(&s.config.frames.design, frame), &s.config.frames.static_scanner_pose[..]) {
            (Some(pose), _) => pose,
            (None, &[x, y, z, qx, qy, qz, qw]) => pose_from_tf([x, y, z], [qx, qy, qz, qw]),
            (None, _) => {
                return Err(format!(
                    "no transform from {frame:?} to {:?} on {} and frames.static_scanner_pose is empty (known: {})",
                    s.config.frames.design,
                    s.tf_topic,
                    tf.describe()
                ))
            }
        }
    };
    let plan =
        lock(&shared.plan).clone().ok_or_else(|| format!("no printing path received on {} yet", s.path_topic))?;
    let outcome = processor.process(&cloud.points, &pose, &plan)?;
    Ok((outcome, plan, decode))
}

type Stage<'a> = (&'a ScanOutcome, &'a [(&'static str, Duration)], Duration, Duration);

fn diagnostics(
    header: &Header,
    s: &WorkerSettings,
    c: &Counters,
    done: Option<Stage<'_>>,
    failure: Option<&str>,
) -> DiagnosticArray {
    let mut values = vec![
        KeyValue::new("scans_received", c.scans_received),
        KeyValue::new("scans_processed", c.scans_processed),
        KeyValue::new("scans_failed", c.scans_failed),
        KeyValue::new("queue_drops", c.queue_drops),
        KeyValue::new("paths_received", c.paths_received),
        KeyValue::new("transforms_received", c.transforms_received),
    ];
    let limit = s.config.diagnostics.max_processing_time;
    let (level, message) = match (done, failure) {
        (_, Some(reason)) => (DiagnosticStatus::ERROR, format!("scan not processed: {reason}")),
        (Some((outcome, timings, total, _)), None) => {
            values.push(KeyValue::new("points_kept", outcome.points_kept));
            values.push(KeyValue::new("filaments", outcome.filaments.len()));
            values.push(KeyValue::new("interlayer_lines", outcome.lines.len()));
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
                (DiagnosticStatus::OK, format!("{} filaments", outcome.filaments.len()))
            }
        }
        (None, None) => (DiagnosticStatus::OK, "waiting for scans".into()),
    };
    DiagnosticArray {
        header: Header::new(header.stamp, ""),
        status: vec![DiagnosticStatus {
            level,
            name: "filament_qc: scan processing".into(),
            message,
            hardware_id: s.hardware_id.clone(),
            values,
        }],
    }
}

#[cfg(test)]
mod tests;
