//! Replay loses nothing to bad input: a malformed scan message, a scan whose cloud cannot be
//! decoded and a scan that cannot be processed are each skipped, counted and reported, and every
//! good scan before and after them is still in filaments.json. A cut-off recording still yields
//! the scans before the cut.

mod common;

use filament_qc::core::config::{Config, TopicsConfig};
use filament_qc::core::design::to_binary_stl;
use filament_qc::msgs::builtin_interfaces::Time;
use filament_qc::msgs::convert::encode_xyzi;
use filament_qc::msgs::sensor_msgs::PointCloud2;
use filament_qc::msgs::std_msgs::Header;
use filament_qc::replay::ReplayOptions;
use filament_qc::sim::{self, recording::case_recording, WallSpec};
use std::path::Path;

const SCAN_SCHEMA: &str = "sensor_msgs/msg/PointCloud2";

/// The demo case with three more scans appended: garbage bytes, a cloud without a z field, a
/// cloud of points far from the wall, and a good scan again.
fn troubled_recording() -> (Vec<u8>, Vec<u8>, i64) {
    let case = sim::simulate(&WallSpec::demo(), 1).expect("simulate");
    let good = &case.scans[0];
    let mut extended = case.clone();
    let mut again = good.clone();
    again.stamp_ns += 40_000_000_000;
    extended.scans.push(again);
    let bytes = case_recording(&extended, &TopicsConfig::default()).expect("recording");
    // Rewrite through the writer so the bad messages sit between the two good scans.
    let mut writer = filament_qc::recording::write::RecordingWriter::for_topics(
        std::io::Cursor::new(Vec::new()),
        &TopicsConfig::default(),
    )
    .expect("writer");
    let summary = filament_qc::recording::read::summarize(&bytes, &TopicsConfig::default()).expect("summary");
    let tf = filament_qc::msgs::tf2_msgs::TFMessage { transforms: summary.transforms.clone() };
    writer.write_tf("/tf_static", 1, &tf).expect("tf");
    writer.write_path("/printing_path", 2, summary.path.as_ref().expect("path")).expect("path");
    let scans: Vec<_> =
        filament_qc::recording::read::scans(&bytes, &TopicsConfig::default()).map(|s| s.expect("scan")).collect();
    writer.write_cloud("/scan", scans[0].log_time, &scans[0].clone().into_cloud()).expect("scan 1");
    writer
        .write_raw("/scan", SCAN_SCHEMA, scans[0].log_time + 1, scans[0].log_time + 1, &[0, 1, 0, 0, 7, 7, 7])
        .expect("garbage");
    let mut no_z: PointCloud2 = scans[0].clone().into_cloud();
    no_z.fields.retain(|f| f.name != "z");
    writer.write_cloud("/scan", scans[0].log_time + 2, &no_z).expect("no z");
    let far: Vec<[f32; 4]> = (0..5000).map(|i| [50.0 + i as f32 * 0.001, 0.0, 0.0, 1.0]).collect();
    let header = Header { stamp: Time::from_ns(good.stamp_ns + 3), frame_id: "scanner".into() };
    writer.write_cloud("/scan", scans[0].log_time + 3, &encode_xyzi(&far, header)).expect("far");
    writer.write_cloud("/scan", scans[1].log_time, &scans[1].clone().into_cloud()).expect("scan 2");
    let recording = writer.finish().expect("finish").into_inner();
    let (v, t) = case.design_mesh();
    (recording, to_binary_stl(&v, &t), scans[1].shell.header.stamp.to_ns())
}

fn replay_bytes(dir: &Path, recording: &[u8], design: &[u8]) -> common::Replayed {
    std::fs::write(dir.join("rec.mcap"), recording).expect("write");
    std::fs::write(dir.join("design.stl"), design).expect("write");
    let options = ReplayOptions {
        recording: dir.join("rec.mcap"),
        design: Some(dir.join("design.stl")),
        out: dir.join("out"),
        config: Config::default(),
    };
    common::replay(&options)
}

#[test]
fn bad_scans_are_skipped_counted_and_the_rest_replayed() {
    let dir = tempfile::tempdir().expect("tempdir");
    let (recording, design, last_stamp) = troubled_recording();
    let report = replay_bytes(dir.path(), &recording, &design);
    let stamps: Vec<i64> = report.document.scans.iter().map(|s| s.stamp_ns).collect();
    assert_eq!(stamps.len(), 2, "{stamps:?}");
    assert_eq!(stamps[1], last_stamp);
    assert!(report.document.scans.iter().all(|s| s.filaments.len() == 10));
    assert_eq!(report.skipped.len(), 1, "{:?}", report.skipped);
    assert!(report.skipped[0].reason.contains("CDR"), "{:?}", report.skipped);
    assert_eq!(report.failed.len(), 2, "{:?}", report.failed);
    assert!(report.failed.iter().any(|f| f.reason.contains("\"z\"")), "{:?}", report.failed);
    assert!(report.failed.iter().any(|f| f.reason.contains("points")), "{:?}", report.failed);
}

#[test]
fn truncated_recording_replays_the_scans_before_the_cut() {
    let dir = tempfile::tempdir().expect("tempdir");
    let (recording, design, _) = troubled_recording();
    // Cut inside the last scan: everything before it must still be replayed.
    let cut = &recording[..recording.len() - 1_500_000];
    let report = replay_bytes(dir.path(), cut, &design);
    assert!(report.truncated.is_some());
    assert_eq!(report.document.scans.len(), 1);
    assert_eq!(report.document.scans[0].filaments.len(), 10);
}
