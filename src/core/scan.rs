//! One scan from arrival to pipeline input, as the replay and the node both need it: decode the
//! cloud, then find where the scanner stood (tf, else the static pose of the params). Written
//! once, so the two shells cannot disagree on a scan.

use crate::core::cloud::{decode_xyz, CloudLayout};
use crate::core::config::FramesConfig;
use crate::core::error::{CloudError, PipelineError};
use crate::core::geometry::Pose;
use crate::core::tf::TfBuffer;
use std::time::{Duration, Instant};
use thiserror::Error;

/// Why one scan was not turned into filaments. The scan is skipped; the next one is served.
#[derive(Clone, Debug, Error, PartialEq)]
pub enum ScanError {
    #[error(transparent)]
    Decode(#[from] CloudError),
    #[error("no transform from {source_frame:?} to {target_frame:?} on {topics} and frames.static_scanner_pose is empty (transforms known: {known})")]
    NoTransform { source_frame: String, target_frame: String, topics: String, known: String },
    #[error("no printing path received on {topic} yet")]
    NoPlan { topic: String },
    #[error(transparent)]
    Pipeline(#[from] PipelineError),
    /// Held for its transform or path until `waiting.timeout` ran out.
    #[error("{cause} (held {waited_s:.1} s, waiting.timeout = {timeout_s} s)")]
    TimedOut { cause: Box<ScanError>, waited_s: f64, timeout_s: f64 },
    /// Held, then pushed out by newer held scans.
    #[error("{cause} (held, then displaced by newer scans: waiting.max_scans = {max_scans})")]
    Displaced { cause: Box<ScanError>, max_scans: usize },
}

/// A scan as it arrived: its bytes, their layout, its frame and stamp.
#[derive(Clone, Copy, Debug)]
pub struct RawScan<'a> {
    pub data: &'a [u8],
    pub layout: &'a CloudLayout,
    pub frame_id: &'a str,
    pub stamp_ns: i64,
}

/// A decoded scan and the pose of its frame in the design frame.
#[derive(Clone, Debug)]
pub struct LocatedScan {
    /// Finite points in the scanner frame.
    pub points: Vec<[f32; 3]>,
    pub non_finite: usize,
    /// (0, 0, 0) "no return" points dropped.
    pub no_return: usize,
    pub scanner_to_design: Pose,
    /// Decoding time (diagnostics only).
    pub decode_time: Duration,
}

impl LocatedScan {
    /// What decoding dropped, for the log (the replay's and the node's alike, so an operator
    /// reads the same line from both); None when nothing was dropped.
    pub fn dropped_note(&self) -> Option<String> {
        (self.non_finite + self.no_return > 0).then(|| {
            format!(
                "dropped {} non-finite and {} (0, 0, 0) no-return point(s), kept {}",
                self.non_finite,
                self.no_return,
                self.points.len()
            )
        })
    }
}

/// The pose of `scanner_frame` in the design frame at `at` (the latest transforms when `None`),
/// else the params' static pose. `topics` names where transforms are read, for the error.
pub fn scanner_pose(
    tf: &TfBuffer,
    frames: &FramesConfig,
    scanner_frame: &str,
    at: Option<i64>,
    topics: &str,
) -> Result<Pose, ScanError> {
    if let Some(pose) = tf.lookup(&frames.design, scanner_frame, at) {
        return Ok(pose);
    }
    frames.static_pose().ok_or_else(|| ScanError::NoTransform {
        source_frame: scanner_frame.to_string(),
        target_frame: frames.design.clone(),
        topics: topics.to_string(),
        known: tf.describe(),
    })
}

/// Decodes `scan` and finds its scanner pose (see [`scanner_pose`]).
pub fn locate(
    scan: RawScan<'_>,
    tf: &TfBuffer,
    frames: &FramesConfig,
    at: Option<i64>,
    topics: &str,
) -> Result<LocatedScan, ScanError> {
    let started = Instant::now();
    let cloud = decode_xyz(scan.data, scan.layout)?;
    let decode_time = started.elapsed();
    let scanner_to_design = scanner_pose(tf, frames, scan.frame_id, at, topics)?;
    // After the pose: a scan that is empty and has no pose is reported for its pose, the
    // configuration problem that also spoils every later scan.
    if cloud.points.is_empty() {
        let (width, height) = (scan.layout.width, scan.layout.height);
        let declared = width as usize * height as usize;
        return Err(ScanError::Decode(if declared == 0 {
            CloudError::Empty { width, height }
        } else {
            CloudError::NoUsablePoints { declared, non_finite: cloud.non_finite, no_return: cloud.no_return }
        }));
    }
    Ok(LocatedScan {
        points: cloud.points,
        non_finite: cloud.non_finite,
        no_return: cloud.no_return,
        scanner_to_design,
        decode_time,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::core::geometry::pose_from_tf;
    use crate::core::tf::StampedTransform;

    #[test]
    fn tf_first_then_static_pose_then_an_error_naming_what_is_known() {
        let frames = FramesConfig::default();
        let mut tf = TfBuffer::default();
        let err = scanner_pose(&tf, &frames, "scanner", None, "/tf_static").expect_err("nothing known");
        assert_eq!(
            err.to_string(),
            "no transform from \"scanner\" to \"wall\" on /tf_static and frames.static_scanner_pose is empty (transforms known: none)"
        );
        let fixed = FramesConfig { static_scanner_pose: vec![1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0], ..frames.clone() };
        let p = scanner_pose(&tf, &fixed, "scanner", None, "/tf").expect("static");
        assert_eq!(p.translation.vector.x, 1.0);
        let pose = pose_from_tf([0.0, 2.0, 0.0], [0.0, 0.0, 0.0, 1.0]);
        tf.insert(StampedTransform { parent: "wall".into(), child: "scanner".into(), stamp_ns: 0, pose }, true);
        assert_eq!(scanner_pose(&tf, &fixed, "scanner", None, "/tf").expect("tf").translation.vector.y, 2.0);
    }
}
