//! `DIR/results.mcap`: what the replay found, as a recording in the rosbag2 convention of its
//! inputs (profile `ros2`, CDR, `ros2msg` schemas, QoS metadata), so Foxglove or a ROS 2
//! player shows it without set-up: the input scan, the deviation map (32FC1 metres and an rgb8
//! picture with its scales), the face points with `deviation` and `filament` fields, the
//! markers, our FilamentArray and QualityReport, /tf_static, the printing path and
//! /diagnostics. Every message of a scan carries the scan's stamp and is logged at the scan's
//! log time. The messages are the node's ([`crate::msgs::outputs`]), under the names the node
//! publishes them on with its default name `filament_qc`.

use crate::core::config::Config;
use crate::core::pipeline::ScanResult;
use crate::core::scan::ScanError;
use crate::msgs::diagnostic_msgs::{DiagnosticArray, DiagnosticStatus, KeyValue};
use crate::msgs::nav_msgs::Path as PathMsg;
use crate::msgs::outputs::{self, ScanOutcome};
use crate::msgs::schemas::{DIAGNOSTIC_ARRAY, FILAMENT_ARRAY, MARKER_ARRAY, POINT_CLOUD2, QUALITY_REPORT};
use crate::msgs::std_msgs::Header;
use crate::msgs::tf2_msgs::TFMessage;
use crate::recording::{RecordingError, RecordingWriter, ScanMessage};
use crate::replay::ReplayError;
use image::RgbImage;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};
use std::time::Duration;

pub const FILAMENTS: &str = "/filament_qc/filaments";
pub const QUALITY: &str = "/filament_qc/quality";
pub const MARKERS: &str = "/filament_qc/markers";
/// 32FC1, metres, NaN unknown: the node's `~/deviation_map`.
pub const DEVIATION_MAP: &str = "/filament_qc/deviation_map";
/// rgb8: the deviation figure with its colour bar, axes and boundaries.
pub const DEVIATION_VIEW: &str = "/filament_qc/deviation_map/rgb";
pub const FACE_POINTS: &str = "/filament_qc/face_points";
pub const DIAGNOSTICS: &str = "/diagnostics";

/// Name of the processing status in /diagnostics: the node's, for the default node name the
/// topic names above assume (the node prefixes its fully qualified name).
const STATUS_NAME: &str = "/filament_qc: scan processing";

/// What one processed scan adds to the results recording.
pub struct ScanRecord<'a> {
    pub scan: &'a ScanMessage,
    pub result: &'a ScanResult,
    /// The deviation figure, published as the rgb8 view.
    pub view: &'a RgbImage,
    /// Decoding and pipeline stage times, in order.
    pub timings: &'a [(&'static str, Duration)],
    /// Points dropped while decoding: non-finite and (0, 0, 0) no-return.
    pub dropped: (usize, usize),
}

/// Counts of the replay so far, as /diagnostics reports them.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Counts {
    pub scans_read: usize,
    pub scans_processed: usize,
    pub scans_failed: usize,
    pub messages_skipped: usize,
}

/// The results recording being written, scan by scan.
pub struct ResultsWriter {
    inner: RecordingWriter<BufWriter<File>>,
    path: PathBuf,
    scan_topic: String,
    tf_static_topic: String,
    path_topic: String,
    design_frame: String,
    /// Transforms and path, written before the first scan (at its log time).
    context: Option<(TFMessage, Option<PathMsg>)>,
    config: Config,
}

impl ResultsWriter {
    /// Creates `path`; `transforms` and `printing_path` go in first, latched, as in the input.
    pub fn create(
        path: &Path,
        config: &Config,
        transforms: TFMessage,
        printing_path: Option<PathMsg>,
    ) -> Result<Self, ReplayError> {
        let file = File::create(path).map_err(|source| write_error(path, source))?;
        let t = &config.topics;
        let latched = [t.tf_static.as_str(), t.path.as_str(), FILAMENTS, QUALITY, MARKERS];
        let inner =
            RecordingWriter::uncompressed(BufWriter::new(file), &latched).map_err(|e| recording_error(path, e))?;
        Ok(Self {
            inner,
            path: path.to_path_buf(),
            scan_topic: t.scan.clone(),
            tf_static_topic: t.tf_static.clone(),
            path_topic: t.path.clone(),
            design_frame: config.frames.design.clone(),
            context: Some((transforms, printing_path)),
            config: config.clone(),
        })
    }

    fn write_context(&mut self, log_time: u64) -> Result<(), RecordingError> {
        if let Some((tf, path)) = self.context.take() {
            if !tf.transforms.is_empty() {
                self.inner.write_tf(&self.tf_static_topic, log_time, &tf)?;
            }
            if let Some(path) = path {
                self.inner.write_path(&self.path_topic, log_time, &path)?;
            }
        }
        Ok(())
    }

    /// The input scan, its message's bytes as recorded given apart (the scan's own `payload`
    /// is not used): written while the scan is decoded and processed, so that the message is
    /// dropped once both are done with it.
    pub fn input(&mut self, scan: &ScanMessage, payload: &[u8]) -> Result<(), ReplayError> {
        let path = self.path.clone();
        let result = self.write_context(scan.log_time).and_then(|()| {
            self.inner.write_raw(&self.scan_topic, POINT_CLOUD2, scan.log_time, scan.publish_time, payload)
        });
        result.map_err(|e| recording_error(&path, e))
    }

    /// Every message of one processed scan but the input scan ([`Self::input`]).
    pub fn scan(&mut self, record: &ScanRecord<'_>, counts: Counts) -> Result<(), ReplayError> {
        let path = self.path.clone();
        self.write_scan(record, counts).map_err(|e| recording_error(&path, e))
    }

    fn write_scan(&mut self, r: &ScanRecord<'_>, counts: Counts) -> Result<(), RecordingError> {
        let t = r.scan.log_time;
        self.write_context(t)?;
        let header = Header::new(r.scan.shell.header.stamp, self.design_frame.clone());
        let outcome = ScanOutcome::from(r.result);
        let (w, h) = r.view.dimensions();
        let view = outputs::rgb8_image(w, h, r.view.as_raw().clone(), &header);
        self.inner.write_image(DEVIATION_VIEW, t, &view)?;
        self.inner.write_image(DEVIATION_MAP, t, &outputs::deviation_image(&r.result.map.image, &header))?;
        let (points, face, filaments) = (&r.result.points, &r.result.face, &r.result.filaments);
        let cloud = outputs::face_cloud_message(points, face, filaments, &header)
            .map_err(|e| RecordingError::Write(format!("{FACE_POINTS}: {e}")))?;
        self.inner.write_raw(FACE_POINTS, POINT_CLOUD2, t, t, &cloud)?;
        // The cloud's chunk goes to the file now, not with the next scan's or at the end: a
        // chunk is held in memory until it is closed.
        drop(cloud);
        self.inner.end_chunk()?;
        self.inner.write(MARKERS, MARKER_ARRAY, t, &outputs::markers(&outcome, &header))?;
        self.inner.write(FILAMENTS, FILAMENT_ARRAY, t, &outputs::filament_array(&outcome, &header))?;
        let quality = outputs::quality_report(&outcome, &self.config.quality, &header);
        self.inner.write(QUALITY, QUALITY_REPORT, t, &quality)?;
        let diagnostics = processed_status(&header, r, &outcome, counts);
        self.inner.write(DIAGNOSTICS, DIAGNOSTIC_ARRAY, t, &diagnostics)
    }

    /// A scan that could not be processed: an ERROR status naming why (the input scan went in
    /// before, [`Self::input`]).
    pub fn failed(&mut self, scan: &ScanMessage, error: &ScanError, counts: Counts) -> Result<(), ReplayError> {
        let path = self.path.clone();
        let result = (|| {
            self.write_context(scan.log_time)?;
            let header = Header::new(scan.shell.header.stamp, "");
            let status = DiagnosticStatus {
                level: DiagnosticStatus::ERROR,
                name: STATUS_NAME.into(),
                message: format!("scan not processed: {error}"),
                hardware_id: String::new(),
                values: count_values(counts),
            };
            let msg = DiagnosticArray { header, status: vec![status] };
            self.inner.write(DIAGNOSTICS, DIAGNOSTIC_ARRAY, scan.log_time, &msg)
        })();
        result.map_err(|e| recording_error(&path, e))
    }

    /// Writes the summary section; the file is complete after this.
    pub fn finish(mut self) -> Result<PathBuf, ReplayError> {
        let path = self.path.clone();
        self.write_context(0).map_err(|e| recording_error(&path, e))?;
        let mut file = self.inner.finish().map_err(|e| recording_error(&path, e))?;
        std::io::Write::flush(&mut file).map_err(|source| write_error(&path, source))?;
        Ok(path)
    }
}

fn write_error(path: &Path, source: std::io::Error) -> ReplayError {
    ReplayError::Write { path: path.display().to_string(), source }
}

fn recording_error(path: &Path, e: RecordingError) -> ReplayError {
    write_error(path, std::io::Error::other(e.to_string()))
}

fn count_values(c: Counts) -> Vec<KeyValue> {
    vec![
        KeyValue::new("scans_read", c.scans_read),
        KeyValue::new("scans_processed", c.scans_processed),
        KeyValue::new("scans_failed", c.scans_failed),
        KeyValue::new("messages_skipped", c.messages_skipped),
    ]
}

/// The status of a processed scan: OK, or WARN with the pipeline's warnings; the same values
/// the node reports for a scan (points, filaments, stage times).
fn processed_status(header: &Header, r: &ScanRecord<'_>, o: &ScanOutcome, counts: Counts) -> DiagnosticArray {
    let mut values = count_values(counts);
    values.push(KeyValue::new("points_kept", o.points_kept));
    values.push(KeyValue::new("points_non_finite", r.dropped.0));
    values.push(KeyValue::new("points_no_return", r.dropped.1));
    values.push(KeyValue::new("filaments", o.filaments.len()));
    values.push(KeyValue::new("interlayer_lines", o.lines.len()));
    for (stage, d) in r.timings {
        values.push(KeyValue::new(format!("time_{stage}_ms"), format!("{:.1}", d.as_secs_f64() * 1e3)));
    }
    let (level, message) = if o.warnings.is_empty() {
        (DiagnosticStatus::OK, format!("{} filaments", o.filaments.len()))
    } else {
        (DiagnosticStatus::WARN, o.warnings.join("; "))
    };
    DiagnosticArray {
        header: Header::new(header.stamp, ""),
        status: vec![DiagnosticStatus { level, name: STATUS_NAME.into(), message, hardware_id: String::new(), values }],
    }
}
