//! Malformed PointCloud2 scans, one per case of issue #12, each followed by a good scan in the
//! same recording: the bad one fails with an error naming the field and the value (or, for
//! what can be decoded, is processed with what was dropped counted), and the good scan after it
//! is processed. The cases are `common::clouds`'s, shared with the node's DDS test
//! (tests/ros_clouds.rs).

mod common;

use common::clouds::*;
use filament_qc::core::config::Config;
use filament_qc::msgs::sensor_msgs::PointCloud2;
use filament_qc::replay::ReplayOptions;
use std::process::Command;

fn replay_file(path: &std::path::Path, out: &std::path::Path) -> common::Replayed {
    let options = ReplayOptions {
        recording: path.to_path_buf(),
        design: Some(root().join("recordings/demo_design.stl")),
        out: out.to_path_buf(),
        config: Config::default(),
    };
    common::replay(&options)
}

#[test]
fn each_malformed_scan_is_explained_and_the_next_scan_processed() {
    let good = demo_scan();
    let cases = cases(&good);
    let bad: Vec<PointCloud2> = cases.iter().map(|c| c.1.clone()).collect();
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("malformed.mcap");
    std::fs::write(&path, recording(&good, &bad)).expect("write");
    let report = replay_file(&path, &dir.path().join("out"));
    assert!(report.skipped.is_empty(), "{:?}", report.skipped);
    let processed: Vec<usize> = report.processed.iter().map(|p| p.index).collect();
    let failed: Vec<(usize, &str)> = report.failed.iter().map(|f| (f.index, f.reason.as_str())).collect();
    for (k, (name, _, expected)) in cases.iter().enumerate() {
        let (bad_index, good_index) = (2 * k + 1, 2 * k + 2);
        assert!(processed.contains(&good_index), "the good scan after {name:?} was not processed: {failed:?}");
        match expected {
            Some(reason) => {
                assert!(failed.contains(&(bad_index, reason.as_str())), "{name}: expected {reason:?} in {failed:?}")
            }
            None => assert!(processed.contains(&bad_index), "{name} must be processed: {failed:?}"),
        }
    }
    assert_eq!(report.failed.len(), cases.iter().filter(|c| c.2.is_some()).count(), "{failed:?}");
    // The big-endian copy is the same scan: the same filaments as the little-endian one after it.
    let k = cases.iter().position(|c| c.0 == "big endian").expect("case");
    let scans = &report.document.scans;
    let at = |index: usize| scans[processed.iter().position(|&p| p == index).expect("processed")].filaments.clone();
    let (be, le) = (at(2 * k + 1), at(2 * k + 2));
    assert_eq!(be.len(), 10);
    assert_eq!(serde_json::to_string(&be).expect("json"), serde_json::to_string(&le).expect("json"));
}

#[test]
fn dropped_points_and_failed_scans_are_logged_with_index_and_stamp() {
    let good = demo_scan();
    let n = good.width as usize;
    let cases = cases(&good);
    let pick = |name: &str| cases.iter().find(|c| c.0 == name).expect("case").1.clone();
    let (nan, no_z) = (pick("NaN, Inf and (0, 0, 0) points"), pick("missing z"));
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("rec.mcap");
    std::fs::write(&path, recording(&good, &[nan.clone(), no_z])).expect("write");
    let output = Command::new(env!("CARGO_BIN_EXE_filament-qc"))
        .arg("replay")
        .arg(&path)
        .args(["--design", &root().join("recordings/demo_design.stl").display().to_string()])
        .args(["--out", &dir.path().join("out").display().to_string()])
        .env("RUST_LOG", "info")
        .env("NO_COLOR", "1")
        .output()
        .expect("run");
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(output.status.success(), "{stderr}");
    let (non_finite, zeros) = dropped(&nan);
    assert!(non_finite > dropped(&good).0 + n / 10, "the case adds NaN and Inf points");
    assert!(zeros > dropped(&good).1 + n / 20, "the case adds (0, 0, 0) points");
    let stamp = |k: i64| good.header.stamp.to_ns() + k * 1_000_000_000;
    let line = format!(
        "scan 1 (stamp {}): dropped {non_finite} non-finite and {zeros} (0, 0, 0) no-return point(s), kept {}",
        stamp(0),
        n - non_finite - zeros
    );
    assert!(stderr.contains(&line), "expected {line:?} in:\n{stderr}");
    let line = format!(
        "scan 3 (stamp {}, log time 12) not processed: PointCloud2 has no field named \"z\" (fields: [x, y, intensity])",
        stamp(2)
    );
    assert!(stderr.contains(&line), "expected {line:?} in:\n{stderr}");
    assert_eq!(stderr.matches("no field named").count(), 1, "logged once:\n{stderr}");
}
