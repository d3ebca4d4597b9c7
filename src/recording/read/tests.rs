//! Recordings written in memory with [`RecordingWriter`] and read back.

use super::*;
use crate::msgs::builtin_interfaces::Time;
use crate::msgs::convert::encode_xyzi;
use crate::msgs::geometry_msgs::{Point, Pose as PoseMsg, PoseStamped, Quaternion, Transform, Vector3};
use crate::msgs::sensor_msgs::Image;
use crate::msgs::std_msgs::Header;
use crate::recording::write::{RecordingWriter, QOS_KEY};
use mcap::MessageStream;
use nalgebra::Point3;
use std::io::Cursor;

const SEC: u64 = 1_000_000_000;

fn tf(parent: &str, child: &str, t: [f64; 3], stamp: Time) -> TransformStamped {
    let s = std::f64::consts::FRAC_1_SQRT_2;
    TransformStamped {
        header: Header::new(stamp, parent),
        child_frame_id: child.into(),
        transform: Transform {
            translation: Vector3 { x: t[0], y: t[1], z: t[2] },
            rotation: Quaternion { x: 0.0, y: 0.0, z: s, w: s },
        },
    }
}

fn path() -> Path {
    let poses = (0..5)
        .map(|i| PoseStamped {
            header: Header::new(Time::default(), "wall"),
            pose: PoseMsg { position: Point { x: 0.1 * i as f64, y: 0.0, z: 0.025 * i as f64 }, ..Default::default() },
        })
        .collect();
    Path { header: Header::new(Time { sec: 1, nanosec: 0 }, "wall"), poses }
}

fn cloud(i: usize, n: usize) -> PointCloud2 {
    let pts: Vec<[f32; 4]> = (0..n).map(|k| [k as f32 * 0.01, i as f32, 2.0, (k % 7) as f32]).collect();
    encode_xyzi(&pts, Header::new(Time { sec: 10 + i as i32, nanosec: 5 }, "scanner"))
}

/// tf_static, path, then `scans` clouds of `n` points with a tf between them.
fn recording(scans: usize, n: usize, chunk_size: u64) -> (Vec<u8>, Vec<PointCloud2>) {
    let topics = TopicsConfig::default();
    let latched = [topics.tf_static.as_str(), topics.path.as_str()];
    let mut w = RecordingWriter::with_chunk_size(Cursor::new(Vec::new()), &latched, chunk_size).expect("writer");
    let stamp = Time { sec: 1, nanosec: 0 };
    w.write_tf("/tf_static", SEC, &TFMessage { transforms: vec![tf("wall", "scanner", [1.0, -3.0, 0.5], stamp)] })
        .expect("tf_static");
    w.write_path("/printing_path", SEC + 1, &path()).expect("path");
    let mut clouds = Vec::new();
    for i in 0..scans {
        let c = cloud(i, n);
        w.write_cloud("/scan", (10 + i as u64) * SEC, &c).expect("cloud");
        w.write_tf(
            "/tf",
            (10 + i as u64) * SEC + 1,
            &TFMessage { transforms: vec![tf("odom", "base", [i as f64, 0.0, 0.0], stamp)] },
        )
        .expect("tf");
        clouds.push(c);
    }
    let image =
        Image { height: 1, width: 2, encoding: "mono8".into(), step: 2, data: vec![1, 2], ..Default::default() };
    w.write_image("/deviation", 99 * SEC, &image).expect("image");
    (w.finish().expect("finish").into_inner(), clouds)
}

fn read_scans(bytes: &[u8]) -> Vec<Result<ScanMessage, SkippedMessage>> {
    scans(bytes, &TopicsConfig::default()).collect()
}

#[test]
fn written_recording_reads_back() {
    let (bytes, clouds) = recording(3, 50, 1 << 20);
    let s = summarize(&bytes, &TopicsConfig::default()).expect("summary");
    assert_eq!(s.scan_count, 3);
    // /tf_static and /tf are kept apart: the static scanner pose, the dynamic odom -> base.
    assert_eq!((s.transforms.len(), s.dynamic_transforms.len()), (1, 3));
    assert_eq!(s.transforms[0].child_frame_id, "scanner");
    assert_eq!(s.path, Some(path()));
    assert!(s.skipped.is_empty() && s.truncated.is_none(), "{s:?}");
    let topics: Vec<(&str, &str, u64)> = s.topics.iter().map(|(t, n, c)| (t.as_str(), n.as_str(), *c)).collect();
    assert_eq!(
        topics,
        [
            ("/deviation", "sensor_msgs/msg/Image", 1),
            ("/printing_path", "nav_msgs/msg/Path", 1),
            ("/scan", "sensor_msgs/msg/PointCloud2", 3),
            ("/tf", "tf2_msgs/msg/TFMessage", 3),
            ("/tf_static", "tf2_msgs/msg/TFMessage", 1),
        ]
    );
    let read: Vec<ScanMessage> = read_scans(&bytes).into_iter().map(|r| r.expect("scan")).collect();
    assert_eq!(read.iter().map(|m| m.log_time).collect::<Vec<_>>(), [10 * SEC, 11 * SEC, 12 * SEC]);
    assert_eq!(read.into_iter().map(|m| m.into_cloud()).collect::<Vec<_>>(), clouds);
}

#[test]
fn scans_filling_their_chunks_read_back() {
    // 40 000 points (640 kB) per scan in 256 kB chunks: each scan ends its chunk and takes the
    // chunk's buffer; the tf after it opens the next.
    let (bytes, clouds) = recording(3, 40_000, 256 << 10);
    let read: Vec<PointCloud2> = read_scans(&bytes).into_iter().map(|r| r.expect("scan").into_cloud()).collect();
    assert_eq!(read, clouds);
    let s = summarize(&bytes, &TopicsConfig::default()).expect("summary");
    assert_eq!((s.scan_count, s.dynamic_transforms.len()), (3, 3));
}

#[test]
fn channels_carry_rosbag2_metadata() {
    let (bytes, _) = recording(1, 5, 1 << 20);
    let mut seen = BTreeMap::new();
    for msg in MessageStream::new(&bytes).expect("stream") {
        let msg = msg.expect("message");
        let ch = &msg.channel;
        assert_eq!(ch.message_encoding, "cdr");
        let schema = ch.schema.as_ref().expect("schema");
        assert_eq!(schema.encoding, "ros2msg");
        assert_eq!(String::from_utf8_lossy(&schema.data), schemas::schema_text(&schema.name).expect("known"));
        seen.insert(ch.topic.clone(), ch.metadata.get(QOS_KEY).cloned().expect("qos"));
    }
    assert!(seen["/tf_static"].contains("durability: 1") && seen["/printing_path"].contains("durability: 1"));
    assert!(seen["/scan"].contains("durability: 2") && seen["/scan"].contains("reliability: 1"));
    let header = mcap::read::LinearReader::new(&bytes).expect("reader").next().expect("record").expect("header");
    assert!(matches!(header, mcap::records::Record::Header(h) if h.profile == "ros2"));
}

/// The recorded transforms as the replay looks them up.
fn find_transform(transforms: &[TransformStamped], target: &str, source: &str) -> Option<crate::core::geometry::Pose> {
    let mut tf = crate::core::tf::TfBuffer::default();
    let msg = crate::msgs::tf2_msgs::TFMessage { transforms: transforms.to_vec() };
    crate::msgs::convert::insert_tf(&mut tf, &msg, true);
    tf.lookup(target, source, None)
}

#[test]
fn transforms_are_found_directly_and_inverted() {
    let (bytes, _) = recording(2, 5, 1 << 20);
    let s = summarize(&bytes, &TopicsConfig::default()).expect("summary");
    let all: Vec<TransformStamped> = s.transforms.iter().chain(&s.dynamic_transforms).cloned().collect();
    let pose = find_transform(&all, "wall", "scanner").expect("direct");
    let p = pose * Point3::new(1.0, 0.0, 0.0);
    assert!((p - Point3::new(1.0, -2.0, 0.5)).norm() < 1e-12, "{p}");
    let inverse = find_transform(&all, "/scanner", "wall").expect("inverse");
    assert!(((inverse * p) - Point3::new(1.0, 0.0, 0.0)).norm() < 1e-12);
    // The latest of several wins.
    let odom = find_transform(&all, "odom", "base").expect("tf");
    assert_eq!(odom.translation.vector.x, 1.0);
    assert!(find_transform(&all, "wall", "base").is_none());
    let mut pairs: Vec<_> = all.iter().map(|t| (t.header.frame_id.as_str(), t.child_frame_id.as_str())).collect();
    pairs.sort();
    pairs.dedup();
    assert_eq!(pairs, [("odom", "base"), ("wall", "scanner")]);
}

#[test]
fn bad_scans_are_skipped_and_the_next_is_still_read() {
    let topics = TopicsConfig::default();
    let mut w = RecordingWriter::for_topics(Cursor::new(Vec::new()), &topics).expect("writer");
    w.write_cloud("/scan", 10, &cloud(0, 4)).expect("cloud 0");
    let mut bad = cdr::encode(&cloud(1, 4)).expect("encode");
    bad.truncate(bad.len() / 2);
    w.write_raw("/scan", POINT_CLOUD2, 20, 20, &bad).expect("corrupt cloud");
    w.write_raw("/scan", POINT_CLOUD2, 25, 25, &[0x00, 0x07, 0, 0, 1, 2]).expect("bad encapsulation");
    w.write_cloud("/scan", 30, &cloud(2, 4)).expect("cloud 2");
    w.write_path("/tf", 40, &path()).expect("path on the tf topic");
    let bytes = w.finish().expect("finish").into_inner();

    // The summary counts scan messages and checks the context topics; the scans themselves are
    // checked, and bad ones skipped and counted, by `scans`.
    let s = summarize(&bytes, &topics).expect("summary");
    assert_eq!(s.scan_count, 4);
    let skipped: Vec<(&str, u64)> = s.skipped.iter().map(|k| (k.topic.as_str(), k.log_time)).collect();
    assert_eq!(skipped, [("/tf", 40)]);
    assert!(s.skipped[0].reason.contains("nav_msgs/msg/Path"), "{}", s.skipped[0]);

    let read = read_scans(&bytes);
    assert_eq!(read.len(), 4);
    assert_eq!(read[0].as_ref().map(|m| m.clone().into_cloud()), Ok(cloud(0, 4)));
    assert!(matches!(&read[1], Err(k) if k.log_time == 20));
    assert!(matches!(&read[2], Err(k) if k.log_time == 25 && k.reason.contains("0x00 0x07")), "{:?}", read[2]);
    assert!(read[1].as_ref().err().is_some_and(|k| k.to_string().contains("/scan at log time 20")));
    assert_eq!(read[3].as_ref().map(|m| m.clone().into_cloud()), Ok(cloud(2, 4)));
}

#[test]
fn not_an_mcap_is_an_error() {
    for junk in [&b"PK\x03\x04 a zip file, not a recording"[..], b"\x89MCAQ0\r\n"] {
        let err = summarize(junk, &TopicsConfig::default()).expect_err("junk");
        assert!(matches!(err, RecordingError::Mcap(_)), "{err}");
        assert_eq!(read_scans(junk).len(), 0);
    }
    let empty = summarize(&[], &TopicsConfig::default()).expect("empty file is a recording cut at 0");
    assert!(empty.truncated.is_some());
}

#[test]
fn truncated_recordings_yield_a_prefix() {
    let (bytes, clouds) = recording(6, 300, 4096);
    let full = read_scans(&bytes);
    assert_eq!(full.len(), 6);
    let mut best_seen = 0;
    let mut cuts: Vec<usize> = (0..200).collect();
    cuts.extend((200..bytes.len()).step_by(89));
    for cut in cuts {
        let part = &bytes[..cut];
        let s = summarize(part, &TopicsConfig::default()).expect("a cut recording is still a recording");
        let read = read_scans(part);
        assert!(read.len() <= clouds.len());
        for (r, c) in read.iter().zip(&clouds) {
            assert_eq!(r.as_ref().map(|m| m.clone().into_cloud()), Ok(c.clone()), "cut at {cut}");
        }
        assert_eq!(s.scan_count, read.len(), "cut at {cut}");
        assert!(s.skipped.is_empty(), "cut at {cut}: {:?}", s.skipped);
        assert!(s.truncated.is_some() || read.len() == clouds.len(), "cut at {cut}: no truncation reported");
        best_seen = best_seen.max(read.len());
    }
    assert!(best_seen >= 5, "late cuts keep most scans ({best_seen})");
    let mut it = scans(&bytes[..bytes.len() / 2], &TopicsConfig::default());
    while it.next().is_some() {}
    assert!(it.stopped().is_some_and(|r| r.contains("stopped after")), "{:?}", it.stopped());
}

#[test]
fn indexed_summary_equals_the_streamed_one() {
    let bytes = std::fs::read(concat!(env!("CARGO_MANIFEST_DIR"), "/recordings/demo.mcap")).expect("demo");
    let topics = TopicsConfig::default();
    let indexed = summarize_indexed(&bytes, &topics).expect("the demo has a summary section");
    let streamed = summarize_streamed(&bytes, &topics).expect("streamed");
    assert_eq!(indexed, streamed);
    assert_eq!((indexed.scan_count, indexed.transforms.len()), (1, 1));
    assert!(indexed.path.is_some());
}
