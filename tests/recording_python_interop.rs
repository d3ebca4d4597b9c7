//! Interop with an independent implementation: recordings we write are decoded by the Python
//! `mcap` + `mcap-ros2-support` packages, and their re-encoding is read back by our reader. Our
//! own FilamentArray and QualityReport too: Python decodes them by the .msg text the file
//! carries, every field.
//!
//! Python comes from `FQC_PYTHON` (default `<crate>/.venv/bin/python`). Without it, or without
//! the packages, the test prints a note and passes, unless `FQC_REQUIRE_INTEROP=1` (CI).

use common::{python, run};
use filament_qc::core::config::TopicsConfig;
use filament_qc::msgs::builtin_interfaces::Time;
use filament_qc::msgs::cdr;
use filament_qc::msgs::convert::encode_xyzi;
use filament_qc::msgs::filament_qc::{Filament, FilamentArray, LayerQuality, QualityReport};
use filament_qc::msgs::geometry_msgs::{Point, Pose, PoseStamped, Quaternion, Transform, TransformStamped, Vector3};
use filament_qc::msgs::nav_msgs::Path;
use filament_qc::msgs::schemas;
use filament_qc::msgs::sensor_msgs::{Image, PointCloud2, PointField};
use filament_qc::msgs::std_msgs::Header;
use filament_qc::msgs::tf2_msgs::TFMessage;
use filament_qc::recording::read::{scans, summarize, ScanMessage};
use filament_qc::recording::write::RecordingWriter;
use serde_json::Value;
use std::path::Path as FsPath;

mod common;

const SEC: u64 = 1_000_000_000;

fn stamp(sec: i32) -> Time {
    Time { sec, nanosec: 250_000_000 }
}

fn transform(parent: &str, child: &str, t: [f64; 3], q: [f64; 4], sec: i32) -> TransformStamped {
    TransformStamped {
        header: Header::new(stamp(sec), parent),
        child_frame_id: child.into(),
        transform: Transform {
            translation: Vector3 { x: t[0], y: t[1], z: t[2] },
            rotation: Quaternion { x: q[0], y: q[1], z: q[2], w: q[3] },
        },
    }
}

/// A cloud unlike the common layout: big endian, FLOAT64 z before y, an INT16 x, padding.
fn odd_cloud() -> PointCloud2 {
    let (width, height, point_step, row_step) = (3u32, 2u32, 24u32, 80u32);
    let mut data = vec![0xEEu8; (row_step * height) as usize];
    for r in 0..height as usize {
        for c in 0..width as usize {
            let base = r * row_step as usize + c * point_step as usize;
            let i = (r * width as usize + c) as f64;
            data[base..base + 2].copy_from_slice(&(-7i16 + i as i16).to_be_bytes());
            data[base + 4..base + 12].copy_from_slice(&(0.5 + i).to_be_bytes());
            data[base + 16..base + 20].copy_from_slice(&(1.25 * i as f32).to_be_bytes());
        }
    }
    PointCloud2 {
        header: Header::new(stamp(30), "scanner"),
        height,
        width,
        fields: vec![
            PointField::new("x", 0, PointField::INT16, 1),
            PointField::new("z", 4, PointField::FLOAT64, 1),
            PointField::new("y", 16, PointField::FLOAT32, 1),
        ],
        is_bigendian: true,
        point_step,
        row_step,
        data,
        is_dense: true,
    }
}

struct Written {
    transforms: Vec<TransformStamped>,
    path: Path,
    clouds: Vec<(u64, PointCloud2)>,
    image: Image,
    filaments: FilamentArray,
    quality: QualityReport,
}

const FILAMENTS: &str = "/filament_qc/filaments";
const QUALITY: &str = "/filament_qc/quality";

/// Every field set, values distinct (exact in binary), a NaN where a layer was not measured.
fn our_messages() -> (FilamentArray, QualityReport) {
    let p = |x: f64| Point { x, y: x + 0.25, z: x + 0.5 };
    let filament = |k: u32| {
        let f = f64::from(k);
        Filament {
            index: k,
            mean_height: f + 0.125,
            mean_thickness: f + 0.0625,
            min_thickness: f + 0.03125,
            max_thickness: f + 0.09375,
            deviation_mean: f - 0.5,
            deviation_min: f - 0.75,
            deviation_max: f + 0.375,
            coverage: 0.875,
            confidence: 0.625 - 0.125 * f,
            planned_layer: k + 1,
            flags: 32 + k as u16,
            lower: vec![p(f), p(f + 1.0)],
            upper: vec![p(f + 2.0), p(f + 3.0), p(f + 4.0)],
            lower_sigma: vec![0.001 * f, 0.0015],
            upper_sigma: if k == 1 { vec![] } else { vec![0.25, 0.5, 0.75] },
            lower_bridged: vec![],
            upper_bridged: vec![0.125, 0.25 * f, 0.5, 0.75],
        }
    };
    let filaments = FilamentArray {
        header: Header::new(stamp(50), "wall"),
        face_origin: p(7.0),
        face_u_axis: Vector3 { x: 1.0, y: 0.0, z: 0.0 },
        face_v_axis: Vector3 { x: 0.0, y: 0.0, z: 1.0 },
        face_width: 0.4375,
        face_height: 1.625,
        path_z_offset: -0.0125,
        filaments: vec![filament(1), filament(2)],
    };
    let layer = |k: u32, measured: bool| {
        let f = f64::from(k);
        let m = |x: f64| if measured { x } else { f64::NAN };
        LayerQuality {
            layer: k,
            planned_top: f * 0.05,
            measured_top: m(f * 0.05 + 0.001),
            top_error: m(0.001),
            planned_thickness: 0.05,
            measured_thickness: m(0.0495),
            thickness_error: m(-0.0005),
            min_thickness: m(0.045),
            max_thickness: m(0.055),
            deviation_mean: m(0.002),
            deviation_min: m(-0.004),
            deviation_max: m(0.008),
            coverage: m(0.75),
            flags: if measured { 2 } else { LayerQuality::FLAG_NOT_FOUND },
        }
    };
    let quality = QualityReport {
        header: Header::new(stamp(50), "wall"),
        planned_layers: 3,
        measured_layers: 2,
        material_top: 0.15,
        path_z_offset: -0.0125,
        thickness_tolerance: 0.005,
        height_tolerance: 0.006,
        deviation_tolerance: 0.01,
        min_coverage: 0.5,
        flags: 3,
        layers: vec![layer(1, true), layer(2, false), layer(3, true)],
        missing_layers: vec![2],
        warnings: vec!["sparse sampling".into()],
    };
    (filaments, quality)
}

fn write_recording(file: &FsPath) -> Written {
    let topics = TopicsConfig::default();
    let mut w = RecordingWriter::for_topics(std::fs::File::create(file).expect("create"), &topics).expect("writer");
    let s = std::f64::consts::FRAC_1_SQRT_2;
    let tf_static = transform("wall", "scanner", [1.5, -4.0, 0.75], [0.0, 0.0, s, s], 1);
    let tf = transform("wall", "nozzle", [0.2, 0.1, 1.6], [0.0, 0.0, 0.0, 1.0], 5);
    w.write_tf(&topics.tf_static, SEC, &TFMessage { transforms: vec![tf_static.clone()] }).expect("tf_static");
    let poses = (0..4)
        .map(|i| PoseStamped {
            header: Header::new(stamp(2), "wall"),
            pose: Pose {
                position: Point { x: 0.3 * i as f64, y: 0.0, z: 0.0125 + 0.025 * i as f64 },
                ..Default::default()
            },
        })
        .collect();
    let path = Path { header: Header::new(stamp(2), "wall"), poses };
    w.write_path(&topics.path, 2 * SEC, &path).expect("path");
    let points: Vec<[f32; 4]> =
        (0..1000).map(|k| [0.001 * k as f32, -0.5, 3.0 + 0.0001 * k as f32, (k % 100) as f32]).collect();
    let mut clouds = vec![(10 * SEC, encode_xyzi(&points, Header::new(stamp(10), "scanner")))];
    let mut with_nan = points[..10].to_vec();
    with_nan[0][1] = f32::NAN;
    clouds.push((20 * SEC + 7, encode_xyzi(&with_nan, Header::new(stamp(20), "scanner"))));
    clouds.push((30 * SEC, odd_cloud()));
    for (log_time, cloud) in &clouds {
        w.write_cloud(&topics.scan, *log_time, cloud).expect("cloud");
    }
    w.write_tf(&topics.tf, 21 * SEC, &TFMessage { transforms: vec![tf.clone()] }).expect("tf");
    let image = Image {
        header: Header::new(stamp(40), "wall"),
        height: 2,
        width: 3,
        encoding: "mono8".into(),
        is_bigendian: 0,
        step: 3,
        data: vec![0, 50, 100, 150, 200, 250],
    };
    w.write_image("/filament_qc/deviation", 40 * SEC, &image).expect("image");
    let (filaments, quality) = our_messages();
    w.write(FILAMENTS, schemas::FILAMENT_ARRAY, 50 * SEC, &filaments).expect("filaments");
    w.write(QUALITY, schemas::QUALITY_REPORT, 50 * SEC, &quality).expect("quality");
    w.finish().expect("finish");
    Written { transforms: vec![tf_static, tf], path, clouds, image, filaments, quality }
}

fn check_python_view(json: &Value, written: &Written) {
    assert_eq!(json["profile"], "ros2");
    let topics = &json["topics"];
    let expect_topic = |topic: &str, schema: &str, count: u64| {
        let t = &topics[topic];
        assert_eq!(t["schema"], schema, "{topic}");
        assert_eq!(t["count"], count, "{topic}");
        assert_eq!(t["schema_encoding"], "ros2msg");
        assert_eq!(t["message_encoding"], "cdr");
    };
    expect_topic("/scan", "sensor_msgs/msg/PointCloud2", 3);
    expect_topic("/tf_static", "tf2_msgs/msg/TFMessage", 1);
    expect_topic("/tf", "tf2_msgs/msg/TFMessage", 1);
    expect_topic("/printing_path", "nav_msgs/msg/Path", 1);
    expect_topic("/filament_qc/deviation", "sensor_msgs/msg/Image", 1);
    expect_topic(FILAMENTS, schemas::FILAMENT_ARRAY, 1);
    expect_topic(QUALITY, schemas::QUALITY_REPORT, 1);
    // Decoded by the .msg texts alone, every field of ours is what we wrote.
    let ours = json["ours"].as_array().expect("ours");
    assert_eq!(ours.len(), 2);
    assert_eq!(ours[0]["topic"], FILAMENTS);
    assert_eq!(ours[0]["message"], serde_json::to_value(&written.filaments).expect("json"));
    assert_eq!(ours[1]["topic"], QUALITY);
    assert_eq!(ours[1]["message"], serde_json::to_value(&written.quality).expect("json"));
    assert!(topics["/tf_static"]["qos"].as_str().is_some_and(|q| q.contains("durability: 1")));
    assert!(topics["/scan"]["qos"].as_str().is_some_and(|q| q.contains("durability: 2")));

    let clouds = json["clouds"].as_array().expect("clouds");
    assert_eq!(clouds.len(), written.clouds.len());
    for (py, (log_time, cloud)) in clouds.iter().zip(&written.clouds) {
        assert_eq!(py["log_time"], *log_time);
        assert_eq!(py["stamp_ns"], cloud.header.stamp.to_ns());
        assert_eq!(py["frame_id"], cloud.header.frame_id.as_str());
        assert_eq!(
            (py["width"].as_u64(), py["height"].as_u64()),
            (Some(cloud.width.into()), Some(cloud.height.into()))
        );
        assert_eq!(py["point_step"], cloud.point_step);
        assert_eq!(py["row_step"], cloud.row_step);
        assert_eq!(py["is_bigendian"], cloud.is_bigendian);
        assert_eq!(py["is_dense"], cloud.is_dense);
        assert_eq!(py["data_len"], cloud.data.len());
        let fields: Vec<Value> =
            cloud.fields.iter().map(|f| serde_json::json!([f.name, f.offset, f.datatype, f.count])).collect();
        assert_eq!(py["fields"], Value::Array(fields));
    }
    // First points, decoded by Python's struct module from the fields alone.
    let first = |i: usize| -> Vec<f64> {
        clouds[i]["first_point"].as_array().expect("point").iter().map(|v| v.as_f64().unwrap_or(f64::NAN)).collect()
    };
    assert_eq!(first(0), [0.0, -0.5, 3.0]);
    assert_eq!(first(2), [-7.0, 0.0, 0.5]);
    assert!(clouds[1]["first_point"][1].is_null(), "NaN y of the second cloud's first point");

    let tf = json["tf"].as_array().expect("tf");
    assert_eq!(tf.len(), 2);
    for (py, t) in tf.iter().zip(&written.transforms) {
        assert_eq!(py["parent"], t.header.frame_id.as_str());
        assert_eq!(py["child"], t.child_frame_id.as_str());
        assert_eq!(py["stamp_ns"], t.header.stamp.to_ns());
        let tr = t.transform.translation;
        assert_eq!(py["translation"], serde_json::json!([tr.x, tr.y, tr.z]));
        let q = t.transform.rotation;
        assert_eq!(py["rotation"], serde_json::json!([q.x, q.y, q.z, q.w]));
    }
    let path = &json["paths"][0];
    assert_eq!(path["pose_count"], written.path.poses.len());
    let z: Vec<f64> = written.path.poses.iter().map(|p| p.pose.position.z).collect();
    assert_eq!(path["z"], serde_json::json!(z));
    let image = &json["images"][0];
    assert_eq!((image["width"].as_u64(), image["height"].as_u64()), (Some(3), Some(2)));
    assert_eq!(image["encoding"], "mono8");
    assert_eq!(image["data"], serde_json::json!(written.image.data));
}

fn read_all(bytes: &[u8]) -> Vec<ScanMessage> {
    scans(bytes, &TopicsConfig::default()).map(|r| r.expect("scan decodes")).collect()
}

#[test]
fn python_reads_what_we_write_and_we_read_what_python_rewrites() {
    let Some(python) = python() else { return };
    let dir = tempfile::tempdir().expect("tempdir");
    let ours = dir.path().join("ours.mcap");
    let theirs = dir.path().join("rewritten.mcap");
    let written = write_recording(&ours);

    let json: Value = serde_json::from_str(&run(&python, "check_recording.py", &[&ours])).expect("json");
    check_python_view(&json, &written);

    run(&python, "rewrite_recording.py", &[&ours, &theirs]);
    let (a, b) = (std::fs::read(&ours).expect("ours"), std::fs::read(&theirs).expect("theirs"));
    let topics = TopicsConfig::default();
    let (sa, sb) = (summarize(&a, &topics).expect("ours"), summarize(&b, &topics).expect("theirs"));
    assert!(sb.skipped.is_empty() && sb.truncated.is_none(), "{sb:?}");
    assert_eq!((&sb.transforms, &sb.dynamic_transforms), (&sa.transforms, &sa.dynamic_transforms));
    // /tf_static's, then /tf's: the file holds one message on each.
    let all: Vec<_> = sb.transforms.iter().chain(&sb.dynamic_transforms).cloned().collect();
    assert_eq!(all, written.transforms);
    assert_eq!(sb.path.as_ref(), Some(&written.path));
    assert_eq!(sb.scan_count, 3);
    assert_eq!(sb.topics, sa.topics);
    let (ra, rb) = (read_all(&a), read_all(&b));
    assert_eq!(rb.len(), written.clouds.len());
    for ((ma, mb), (log_time, cloud)) in ra.iter().zip(&rb).zip(&written.clouds) {
        assert_eq!((mb.log_time, mb.publish_time), (*log_time, *log_time));
        assert_eq!(&mb.clone().into_cloud(), cloud);
        assert_eq!(ma, mb);
    }
    // Python's encoding of our messages decodes to what we wrote (NaN compared as JSON null).
    let mut seen = 0;
    for m in mcap::MessageStream::new(&b).expect("rewritten mcap") {
        let m = m.expect("message");
        let got = match m.channel.topic.as_str() {
            FILAMENTS => serde_json::to_value(cdr::decode::<FilamentArray>(&m.data).expect("decodes")),
            QUALITY => serde_json::to_value(cdr::decode::<QualityReport>(&m.data).expect("decodes")),
            _ => continue,
        };
        let want = if m.channel.topic == FILAMENTS {
            serde_json::to_value(&written.filaments)
        } else {
            serde_json::to_value(&written.quality)
        };
        assert_eq!(got.expect("json"), want.expect("json"), "{}", m.channel.topic);
        seen += 1;
    }
    assert_eq!(seen, 2);
}
