//! Malformed PointCloud2 scans of issue #12, built from `recordings/demo.mcap`'s scan, with the
//! failure each must give: one list for the replay (tests/malformed_clouds.rs) and the live node
//! over DDS (tests/ros_clouds.rs), so both are held to the same texts.

use filament_qc::core::config::TopicsConfig;
use filament_qc::msgs::builtin_interfaces::Time;
use filament_qc::msgs::sensor_msgs::PointCloud2;
use filament_qc::msgs::tf2_msgs::TFMessage;
use filament_qc::recording::read::{scans, summarize};
use filament_qc::recording::write::RecordingWriter;
use std::io::Cursor;
use std::path::PathBuf;

pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The demo's first scan (x, y, z, intensity as FLOAT32, 16 bytes a point, one row).
pub fn demo_scan() -> PointCloud2 {
    let bytes = std::fs::read(root().join("recordings/demo.mcap")).expect("demo");
    let cloud = scans(&bytes, &TopicsConfig::default()).next().expect("scan").expect("decodes").into_cloud();
    assert_eq!((cloud.height, cloud.point_step, cloud.is_bigendian), (1, 16, false));
    let offsets: Vec<(&str, u32, u8)> = cloud.fields.iter().map(|f| (f.name.as_str(), f.offset, f.datatype)).collect();
    assert_eq!(offsets, [("x", 0, 7), ("y", 4, 7), ("z", 8, 7), ("intensity", 12, 7)]);
    cloud
}

/// Sets coordinate `axis` of point `i` (little endian FLOAT32).
pub fn set(cloud: &mut PointCloud2, i: usize, axis: usize, value: f32) {
    let at = i * 16 + axis * 4;
    cloud.data[at..at + 4].copy_from_slice(&value.to_le_bytes());
}

/// (points with a NaN or infinite coordinate, points at (0, 0, 0)) of a little-endian cloud of
/// the demo's layout, counted here from the bytes.
pub fn dropped(cloud: &PointCloud2) -> (usize, usize) {
    let xyz = |p: &[u8]| [0, 4, 8].map(|o| f32::from_le_bytes(p[o..o + 4].try_into().expect("f32")));
    let points: Vec<[f32; 3]> = cloud.data.chunks_exact(16).map(xyz).collect();
    let non_finite = points.iter().filter(|p| !p.iter().all(|c| c.is_finite())).count();
    (non_finite, points.iter().filter(|p| **p == [0.0; 3]).count())
}

/// The same points with every field big endian.
pub fn big_endian(cloud: &PointCloud2) -> PointCloud2 {
    let mut c = cloud.clone();
    c.is_bigendian = true;
    c.data.chunks_exact_mut(4).for_each(|w| w.reverse());
    c
}

/// (name, bad scan, expected failure: `None` when the scan must be processed).
pub fn cases(good: &PointCloud2) -> Vec<(&'static str, PointCloud2, Option<String>)> {
    let n = good.width as usize;
    let len = good.data.len();
    let mut out = Vec::new();
    let mut c = good.clone();
    c.fields.retain(|f| f.name != "z");
    out.push(("missing z", c, Some("PointCloud2 has no field named \"z\" (fields: [x, y, intensity])".to_string())));
    let mut c = good.clone();
    c.fields[0].datatype = 9;
    out.push((
        "datatype 9",
        c,
        Some("PointCloud2 field \"x\" has datatype 9, which is not a number type (1..=8)".into()),
    ));
    let mut c = good.clone();
    c.fields[2].offset = 14;
    out.push((
        "offset past the point",
        c,
        Some("PointCloud2 field \"z\" at offset 14 with size 4 does not fit in point_step 16".into()),
    ));
    let mut c = good.clone();
    c.data.truncate(len - 5);
    let short = format!(
        "PointCloud2 data has {} bytes, but height 1 x row_step {len} is {len}: the layout does not describe the data",
        len - 5
    );
    out.push(("data short", c, Some(short)));
    let mut c = good.clone();
    c.data.extend([0u8; 16]);
    let long = format!(
        "PointCloud2 data has {} bytes, but height 1 x row_step {len} is {len}: the layout does not describe the data",
        len + 16
    );
    out.push(("data long", c, Some(long)));
    let mut c = good.clone();
    c.row_step -= 1;
    let row = format!("PointCloud2 row_step {} is smaller than width {n} x point_step 16", len - 1);
    out.push(("row_step below width x point_step", c, Some(row)));
    out.push(("big endian", big_endian(good), None));
    let mut c = good.clone();
    for i in (0..n).step_by(10) {
        set(&mut c, i, 0, f32::NAN);
        set(&mut c, (i + 5).min(n - 1), 2, f32::INFINITY);
        (0..3).for_each(|a| set(&mut c, (i + 3).min(n - 1), a, 0.0));
    }
    out.push(("NaN, Inf and (0, 0, 0) points", c, None));
    let mut c = good.clone();
    (c.width, c.row_step, c.data) = (0, 0, Vec::new());
    out.push(("zero points", c, Some("PointCloud2 has no points (width 0 x height 1)".into())));
    let mut c = good.clone();
    (0..n).for_each(|i| set(&mut c, i, 1, f32::NAN));
    let nan = format!("PointCloud2 has no usable point: of its {n} points, {n} have a NaN or infinite coordinate and 0 are (0, 0, 0) no-return points");
    out.push(("only NaN", c, Some(nan)));
    let mut c = good.clone();
    (0..n).for_each(|i| (0..3).for_each(|a| set(&mut c, i, a, 0.0)));
    let zeros = format!("PointCloud2 has no usable point: of its {n} points, 0 have a NaN or infinite coordinate and {n} are (0, 0, 0) no-return points");
    out.push(("only no-return", c, Some(zeros)));
    let mut c = good.clone();
    // Clutter: the same points 5 m further along the scanner's x axis, nowhere near the wall.
    (0..n).for_each(|i| {
        let x = f32::from_le_bytes(c.data[i * 16..i * 16 + 4].try_into().expect("x"));
        set(&mut c, i, 0, x + 5.0);
    });
    let (non_finite, zeros) = dropped(good);
    let usable = n - non_finite - zeros;
    let clutter = format!("only 0 of {usable} points lie within 50 mm (c2m.max_distance) of the scanned face; is the scanner pose right (the transform to the design frame, or frames.static_scanner_pose)?");
    out.push(("only clutter", c, Some(clutter)));
    let mut c = good.clone();
    (c.width, c.height, c.row_step) = (1 << 20, 1 << 20, 16 << 20);
    let absurd = format!("PointCloud2 data has {len} bytes, but height 1048576 x row_step 16777216 is 17592186044416: the layout does not describe the data");
    out.push(("2^40 points claimed", c, Some(absurd)));
    out
}

/// The demo's context, then each bad scan followed by the good one, a second apart.
pub fn recording(good: &PointCloud2, bad: &[PointCloud2]) -> Vec<u8> {
    let bytes = std::fs::read(root().join("recordings/demo.mcap")).expect("demo");
    let topics = TopicsConfig::default();
    let summary = summarize(&bytes, &topics).expect("summary");
    let mut w = RecordingWriter::for_topics(Cursor::new(Vec::new()), &topics).expect("writer");
    w.write_tf(&topics.tf_static, 1, &TFMessage { transforms: summary.transforms.clone() }).expect("tf");
    w.write_path(&topics.path, 2, summary.path.as_ref().expect("path")).expect("path");
    let base = good.header.stamp.to_ns();
    for (k, cloud) in bad.iter().flat_map(|b| [b, good]).enumerate() {
        let mut c = cloud.clone();
        c.header.stamp = Time::from_ns(base + k as i64 * 1_000_000_000);
        w.write_cloud(&topics.scan, 10 + k as u64, &c).expect("scan");
    }
    w.finish().expect("finish").into_inner()
}
