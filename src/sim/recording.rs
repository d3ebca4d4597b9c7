//! A simulated case as a recording in the print cell's convention (tf_static first, then the
//! printing path, then the scans), built in memory so tests and the CLI share one encoder.

use crate::core::config::TopicsConfig;
use crate::msgs::builtin_interfaces::Time;
use crate::msgs::convert::encode_xyzi;
use crate::msgs::geometry_msgs::{Point, Pose, PoseStamped, Quaternion, Transform, TransformStamped};
use crate::msgs::nav_msgs::Path;
use crate::msgs::std_msgs::Header;
use crate::msgs::tf2_msgs::TFMessage;
use crate::recording::write::RecordingWriter;
use crate::recording::RecordingError;
use crate::sim::SimCase;
use std::io::Cursor;

pub const DESIGN_FRAME: &str = "wall";
pub const SCANNER_FRAME: &str = "scanner";

fn header(stamp_ns: i64, frame_id: &str) -> Header {
    Header { stamp: Time::from_ns(stamp_ns), frame_id: frame_id.to_string() }
}

/// The MCAP bytes of a case: the reported (registered) scanner pose on tf_static, the planned
/// path, and every scan, each logged at its stamp.
pub fn case_recording(case: &SimCase, topics: &TopicsConfig) -> Result<Vec<u8>, RecordingError> {
    write_case(case, topics, None)
}

/// As [`case_recording`] for a scanner that moves between scans (on a robot, or a tripod
/// carried around the wall): scan `i` is taken from the reported pose moved by `moves[i]`
/// (in the reported scanner frame; the last move repeats for later scans), its points are
/// expressed in that moved frame, and its pose goes out on `/tf` at the scan's stamp instead
/// of on `/tf_static`. Only a reader that looks each scan's transform up at its stamp places
/// every scan where the simulated one was.
pub fn moving_scanner_recording(
    case: &SimCase,
    topics: &TopicsConfig,
    moves: &[crate::core::geometry::Pose],
) -> Result<Vec<u8>, RecordingError> {
    write_case(case, topics, Some(moves))
}

fn scanner_tf(stamp_ns: i64, pose: &crate::core::geometry::Pose) -> TFMessage {
    TFMessage {
        transforms: vec![TransformStamped {
            header: header(stamp_ns, DESIGN_FRAME),
            child_frame_id: SCANNER_FRAME.to_string(),
            transform: Transform::from_pose(pose),
        }],
    }
}

fn write_case(
    case: &SimCase,
    topics: &TopicsConfig,
    moves: Option<&[crate::core::geometry::Pose]>,
) -> Result<Vec<u8>, RecordingError> {
    let t0 = case.scans.first().map_or(0, |s| s.stamp_ns) - 1_000_000_000;
    let mut writer = RecordingWriter::for_topics(Cursor::new(Vec::new()), topics)?;
    if moves.is_none() {
        writer.write_tf(&topics.tf_static, t0 as u64, &scanner_tf(t0, &case.reported_scanner_pose))?;
    }
    let poses = case
        .path
        .iter()
        .map(|p| PoseStamped {
            header: header(t0, DESIGN_FRAME),
            pose: Pose {
                position: Point { x: p[0], y: p[1], z: p[2] },
                orientation: Quaternion { x: 0.0, y: 0.0, z: 0.0, w: 1.0 },
            },
        })
        .collect();
    writer.write_path(&topics.path, t0 as u64 + 1, &Path { header: header(t0, DESIGN_FRAME), poses })?;
    // The context in a chunk of its own: a reader gets it without decompressing any scan.
    writer.end_chunk()?;
    for (i, scan) in case.scans.iter().enumerate() {
        let cloud = match moves {
            None => encode_xyzi(&scan.points, header(scan.stamp_ns, SCANNER_FRAME)),
            Some(moves) => {
                let m = moves.get(i).or(moves.last()).copied().unwrap_or_else(crate::core::geometry::Pose::identity);
                writer.write_tf(
                    &topics.tf,
                    scan.stamp_ns as u64,
                    &scanner_tf(scan.stamp_ns, &(case.reported_scanner_pose * m)),
                )?;
                let inv = m.inverse();
                let moved: Vec<[f32; 4]> = scan
                    .points
                    .iter()
                    .map(|p| {
                        let q = inv * nalgebra::Point3::new(f64::from(p[0]), f64::from(p[1]), f64::from(p[2]));
                        [q.x as f32, q.y as f32, q.z as f32, p[3]]
                    })
                    .collect();
                encode_xyzi(&moved, header(scan.stamp_ns, SCANNER_FRAME))
            }
        };
        writer.write_cloud(&topics.scan, scan.stamp_ns as u64, &cloud)?;
    }
    Ok(writer.finish()?.into_inner())
}
