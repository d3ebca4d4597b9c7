//! Damaged and split recordings, built here from `recordings/demo.mcap`: no summary section, a
//! file cut inside a chunk, a chunk with a bad CRC, an unknown schema encoding, an undecodable
//! message, and rosbag2 bag directories (`metadata.yaml` + split files, as `ros2 bag record
//! --max-bag-size` writes them). Every message that can be recovered is used, every one that
//! cannot is counted with its reason, and the exit status is non-zero only when no scan at all
//! could be processed.

mod common;

use common::Replayed;
use filament_qc::core::config::{Config, TopicsConfig};
use filament_qc::msgs::builtin_interfaces::Time;
use filament_qc::msgs::cdr;
use filament_qc::msgs::sensor_msgs::PointCloud2;
use filament_qc::msgs::tf2_msgs::TFMessage;
use filament_qc::recording::read::{scans, summarize};
use filament_qc::recording::write::RecordingWriter;
use filament_qc::recording::RecordingSummary;
use filament_qc::replay::ReplayOptions;
use std::collections::BTreeMap;
use std::io::Cursor;
use std::path::{Path, PathBuf};
use std::process::Command;

const SEC: u64 = 1_000_000_000;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn design() -> PathBuf {
    root().join("recordings/demo_design.stl")
}

/// The demo's context (transforms and path) and its first scan.
fn demo() -> (RecordingSummary, PointCloud2, u64) {
    let bytes = std::fs::read(root().join("recordings/demo.mcap")).expect("demo");
    let topics = TopicsConfig::default();
    let summary = summarize(&bytes, &topics).expect("summary");
    let scan = scans(&bytes, &topics).next().expect("a scan").expect("decodes");
    (summary, scan.clone().into_cloud(), scan.log_time)
}

/// The demo scan, `k` seconds later.
fn later(cloud: &PointCloud2, k: u64) -> PointCloud2 {
    let mut c = cloud.clone();
    c.header.stamp = Time::from_ns(c.header.stamp.to_ns() + (k * SEC) as i64);
    c
}

/// A recording of the demo's context and `n` copies of its scan a second apart. `context`:
/// write the transforms and the path first; `own_chunks`: close a chunk after every message.
fn recording(n: u64, context: bool, chunk_size: u64, own_chunks: bool) -> Vec<u8> {
    let (summary, cloud, log_time) = demo();
    let topics = TopicsConfig::default();
    let latched = [topics.tf_static.as_str(), topics.path.as_str()];
    let mut w = RecordingWriter::with_chunk_size(Cursor::new(Vec::new()), &latched, chunk_size).expect("writer");
    if context {
        w.write_tf(&topics.tf_static, 1, &TFMessage { transforms: summary.transforms.clone() }).expect("tf");
        w.write_path(&topics.path, 2, summary.path.as_ref().expect("path")).expect("path");
        if own_chunks {
            w.end_chunk().expect("chunk");
        }
    }
    for k in 0..n {
        w.write_cloud(&topics.scan, log_time + k * SEC, &later(&cloud, k)).expect("scan");
        if own_chunks {
            w.end_chunk().expect("chunk");
        }
    }
    w.finish().expect("finish").into_inner()
}

/// The top-level records of an MCAP file: (offset, opcode, body length). Written here from the
/// format's framing (opcode byte, u64 length), independent of the reader under test.
fn records(bytes: &[u8]) -> Vec<(usize, u8, usize)> {
    let mut out = Vec::new();
    let mut pos = 8;
    while pos + 9 <= bytes.len() {
        let len = u64::from_le_bytes(bytes[pos + 1..pos + 9].try_into().expect("8 bytes")) as usize;
        out.push((pos, bytes[pos], len));
        pos += 9 + len;
    }
    out
}

const CHUNK: u8 = 0x06;
const DATA_END: u8 = 0x0F;

fn replay_path(recording: &Path, out: &Path) -> Replayed {
    let options = ReplayOptions {
        recording: recording.to_path_buf(),
        design: Some(design()),
        out: out.to_path_buf(),
        config: Config::default(),
    };
    common::replay(&options)
}

fn replay_bytes(dir: &Path, bytes: &[u8]) -> Replayed {
    let path = dir.join("rec.mcap");
    std::fs::write(&path, bytes).expect("write");
    replay_path(&path, &dir.join("out"))
}

/// `filament-qc replay` on a recording: (exit success, stderr).
fn cli(recording: &Path, out: &Path) -> (bool, String) {
    let output = Command::new(env!("CARGO_BIN_EXE_filament-qc"))
        .arg("replay")
        .arg(recording)
        .arg("--design")
        .arg(design())
        .arg("--out")
        .arg(out)
        .arg("--params")
        .arg(root().join("launch-config/filament_qc.yaml"))
        .env("RUST_LOG", "error")
        .output()
        .expect("run filament-qc");
    (output.status.success(), String::from_utf8_lossy(&output.stderr).to_string())
}

fn stamps(report: &Replayed) -> Vec<i64> {
    report.document.scans.iter().map(|s| s.stamp_ns).collect()
}

fn demo_stamp(k: u64) -> i64 {
    demo().1.header.stamp.to_ns() + (k * SEC) as i64
}

#[test]
fn a_recording_without_summary_section_replays_whole() {
    let full = recording(2, true, 1 << 20, false);
    let data_end = records(&full).into_iter().find(|r| r.1 == DATA_END).expect("data end record");
    // Data section up to and with its end record, then a footer pointing at no summary.
    let mut bytes = full[..data_end.0 + 9 + data_end.2].to_vec();
    bytes.push(0x02);
    bytes.extend(20u64.to_le_bytes());
    bytes.extend([0u8; 20]);
    bytes.extend_from_slice(mcap::MAGIC);
    assert!(mcap::Summary::read(&bytes).expect("footer reads").is_none(), "the file must have no summary");
    let dir = tempfile::tempdir().expect("tempdir");
    let report = replay_bytes(dir.path(), &bytes);
    assert_eq!(stamps(&report), [demo_stamp(0), demo_stamp(1)]);
    assert!(report.document.scans.iter().all(|s| s.filaments.len() == 10));
    assert_eq!((report.truncated.as_deref(), report.skipped.len(), report.failed.len()), (None, 0, 0));
}

#[test]
fn a_file_cut_inside_a_chunk_keeps_the_messages_before_the_cut() {
    // One chunk holds everything: the transforms, the path and two scans.
    let full = recording(2, true, 64 << 20, false);
    let chunks: Vec<_> = records(&full).into_iter().filter(|r| r.1 == CHUNK).collect();
    assert_eq!(chunks.len(), 1, "{chunks:?}");
    let (pos, _, len) = chunks[0];
    // Cut at 70 % of the chunk: the second scan is lost, what comes before it is not.
    let cut = pos + 9 + len * 7 / 10;
    let dir = tempfile::tempdir().expect("tempdir");
    let report = replay_bytes(dir.path(), &full[..cut]);
    assert_eq!(stamps(&report), [demo_stamp(0)]);
    assert_eq!(report.document.scans[0].filaments.len(), 10);
    let present = cut - pos - 9;
    let (_, _, log_time) = demo();
    assert_eq!(
        report.truncated.as_deref(),
        Some(
            format!(
                "stopped after 3 messages, last log time {log_time}: the file ends at byte {cut}, inside a chunk \
                 record at byte {pos} ({present} of its {len} bytes present: cut short)"
            )
            .as_str()
        )
    );
    let path = dir.path().join("rec.mcap");
    let (ok, stderr) = cli(&path, &dir.path().join("cli"));
    assert!(ok, "{stderr}");
    assert!(stderr.contains("warning: recording is truncated: stopped after 3 messages"), "{stderr}");
}

#[test]
fn a_chunk_with_a_bad_crc_is_skipped_and_its_scan_counted() {
    let mut bytes = recording(3, true, 1 << 20, true);
    // Chunks: context, scan 0, scan 1, scan 2. Spoil scan 1's CRC (after three u64 in the body).
    let chunks: Vec<_> = records(&bytes).into_iter().filter(|r| r.1 == CHUNK).collect();
    assert_eq!(chunks.len(), 4, "{chunks:?}");
    let pos = chunks[2].0;
    let at = pos + 9 + 24;
    let saved = u32::from_le_bytes(bytes[at..at + 4].try_into().expect("crc"));
    assert_ne!(saved, 0, "the writer computes chunk CRCs");
    bytes[at..at + 4].copy_from_slice(&(saved ^ 0xFFFF_FFFF).to_le_bytes());
    let dir = tempfile::tempdir().expect("tempdir");
    let report = replay_bytes(dir.path(), &bytes);
    assert_eq!(stamps(&report), [demo_stamp(0), demo_stamp(2)]);
    assert_eq!(report.skipped.len(), 1, "{:?}", report.skipped);
    let (_, _, log_time) = demo();
    assert_eq!(
        report.skipped[0].to_string(),
        format!(
            "skipped message on /scan at log time {}: chunk at byte {pos} has a bad CRC (saved {:#010x}, computed {saved:#010x})",
            log_time + SEC,
            saved ^ 0xFFFF_FFFF
        )
    );
    assert_eq!(report.truncated, None);
}

/// A recording written with the mcap crate directly: the scan on a channel whose schema has
/// an encoding we do not know, then one whose messages are not CDR, then a good one again.
fn odd_channels() -> Vec<u8> {
    let (summary, cloud, log_time) = demo();
    let topics = TopicsConfig::default();
    let mut w = mcap::Writer::new(Cursor::new(Vec::new())).expect("writer");
    let meta = BTreeMap::new();
    let tf_schema = w.add_schema("tf2_msgs/msg/TFMessage", "ros2msg", b"").expect("schema");
    let tf = w.add_channel(tf_schema, &topics.tf_static, "cdr", &meta).expect("channel");
    let path_schema = w.add_schema("nav_msgs/msg/Path", "ros2msg", b"").expect("schema");
    let path = w.add_channel(path_schema, &topics.path, "cdr", &meta).expect("channel");
    let odd_schema = w.add_schema("sensor_msgs/msg/PointCloud2", "x-vendor-idl", b"opaque").expect("schema");
    let odd = w.add_channel(odd_schema, &topics.scan, "cdr", &meta).expect("channel");
    let json = w.add_channel(odd_schema, &topics.scan, "json", &meta).expect("channel");
    let write = |w: &mut mcap::Writer<_>, channel_id, t, data: &[u8]| {
        let header = mcap::records::MessageHeader { channel_id, sequence: 0, log_time: t, publish_time: t };
        w.write_to_known_channel(&header, data).expect("message");
    };
    write(&mut w, tf, 1, &cdr::encode(&TFMessage { transforms: summary.transforms.clone() }).expect("cdr"));
    write(&mut w, path, 2, &cdr::encode(summary.path.as_ref().expect("path")).expect("cdr"));
    write(&mut w, odd, log_time, &cdr::encode(&cloud).expect("cdr"));
    write(&mut w, json, log_time + SEC, b"{\"height\": 1}");
    write(&mut w, odd, log_time + 2 * SEC, &cdr::encode(&later(&cloud, 2)).expect("cdr"));
    w.finish().expect("finish");
    w.into_inner().into_inner()
}

#[test]
fn an_unknown_schema_encoding_is_read_by_the_type_name_and_a_foreign_message_encoding_skipped() {
    let dir = tempfile::tempdir().expect("tempdir");
    let report = replay_bytes(dir.path(), &odd_channels());
    assert_eq!(stamps(&report), [demo_stamp(0), demo_stamp(2)]);
    assert_eq!(
        report.notes,
        ["/scan declares schema encoding \"x-vendor-idl\", not \"ros2msg\"; its messages are decoded as sensor_msgs/msg/PointCloud2 by the schema name"]
    );
    let (_, _, log_time) = demo();
    assert_eq!(report.skipped.len(), 1, "{:?}", report.skipped);
    assert_eq!(
        report.skipped[0].to_string(),
        format!(
            "skipped message on /scan at log time {}: message encoding is \"json\", expected \"cdr\"",
            log_time + SEC
        )
    );
}

#[test]
fn an_undecodable_message_is_skipped_with_the_decoder_error_and_the_next_scan_used() {
    let (summary, cloud, log_time) = demo();
    let topics = TopicsConfig::default();
    let mut w = RecordingWriter::for_topics(Cursor::new(Vec::new()), &topics).expect("writer");
    w.write_tf(&topics.tf_static, 1, &TFMessage { transforms: summary.transforms.clone() }).expect("tf");
    w.write_path(&topics.path, 2, summary.path.as_ref().expect("path")).expect("path");
    // A PointCloud2 whose data length prefix claims 4 GiB that are not there.
    let mut bad = cdr::encode(&PointCloud2 { data: vec![], ..later(&cloud, 1) }).expect("cdr");
    let n = bad.len();
    bad[n - 5..n - 1].copy_from_slice(&u32::MAX.to_le_bytes());
    w.write_raw(&topics.scan, "sensor_msgs/msg/PointCloud2", log_time, log_time, &bad).expect("bad");
    w.write_cloud(&topics.scan, log_time + SEC, &later(&cloud, 1)).expect("good");
    let bytes = w.finish().expect("finish").into_inner();
    let dir = tempfile::tempdir().expect("tempdir");
    let report = replay_bytes(dir.path(), &bytes);
    assert_eq!(stamps(&report), [demo_stamp(1)]);
    let expected = cdr::decode::<PointCloud2>(&bad).expect_err("must not decode");
    assert_eq!(report.skipped.len(), 1, "{:?}", report.skipped);
    assert_eq!(report.skipped[0].to_string(), format!("skipped message on /scan at log time {log_time}: {expected}"));
    assert!(expected.to_string().starts_with(&format!("CDR payload of {n} bytes does not decode: ")), "{expected}");
}

const METADATA: &str = "rosbag2_bagfile_information:\n  version: 9\n  storage_identifier: mcap\n  \
    compression_format: ''\n  compression_mode: ''\n  relative_file_paths:\n  - bag_0.mcap\n  - bag_1.mcap\n  \
    - bag_2.mcap\n  ros_distro: jazzy\n";

/// A bag as `ros2 bag record --max-bag-size` splits it: the context and the first scan in the
/// first file, one scan in each next file, each file a complete MCAP of its own.
fn write_bag(dir: &Path, names: [&str; 3], metadata: Option<&str>) -> PathBuf {
    let (summary, cloud, log_time) = demo();
    let topics = TopicsConfig::default();
    let bag = dir.join("bag");
    std::fs::create_dir_all(&bag).expect("mkdir");
    for (k, name) in names.iter().enumerate() {
        let mut w = RecordingWriter::for_topics(Cursor::new(Vec::new()), &topics).expect("writer");
        if k == 0 {
            w.write_tf(&topics.tf_static, 1, &TFMessage { transforms: summary.transforms.clone() }).expect("tf");
            w.write_path(&topics.path, 2, summary.path.as_ref().expect("path")).expect("path");
        }
        w.write_cloud(&topics.scan, log_time + k as u64 * SEC, &later(&cloud, k as u64)).expect("scan");
        std::fs::write(bag.join(name), w.finish().expect("finish").into_inner()).expect("write");
    }
    if let Some(text) = metadata {
        std::fs::write(bag.join("metadata.yaml"), text).expect("metadata");
    }
    bag
}

#[test]
fn a_bag_directory_is_read_file_by_file_in_metadata_order() {
    let dir = tempfile::tempdir().expect("tempdir");
    let bag = write_bag(dir.path(), ["bag_0.mcap", "bag_1.mcap", "bag_2.mcap"], Some(METADATA));
    let report = replay_path(&bag, &dir.path().join("out"));
    assert_eq!(stamps(&report), [demo_stamp(0), demo_stamp(1), demo_stamp(2)]);
    assert!(report.notes.is_empty() && report.skipped.is_empty() && report.truncated.is_none(), "{report:?}");
    // The order is the metadata's, not the names': listed the other way round, read that way.
    let reversed = METADATA.replace("- bag_0.mcap\n  - bag_1.mcap", "- bag_1.mcap\n  - bag_0.mcap");
    std::fs::write(bag.join("metadata.yaml"), reversed).expect("metadata");
    let report = replay_path(&bag, &dir.path().join("out2"));
    assert_eq!(stamps(&report), [demo_stamp(1), demo_stamp(0), demo_stamp(2)]);
}

#[test]
fn a_bag_without_metadata_is_read_in_split_order_and_a_missing_split_is_noted() {
    let dir = tempfile::tempdir().expect("tempdir");
    // Numbered past 9, so that text order (bag_10 < bag_8) would be wrong.
    let bag = write_bag(dir.path(), ["bag_8.mcap", "bag_9.mcap", "bag_10.mcap"], None);
    let report = replay_path(&bag, &dir.path().join("out"));
    assert_eq!(stamps(&report), [demo_stamp(0), demo_stamp(1), demo_stamp(2)]);
    assert_eq!(
        report.notes,
        [format!("{} has no metadata.yaml; reading its 3 .mcap file(s) in split order", bag.display())]
    );

    let dir = tempfile::tempdir().expect("tempdir");
    let bag = write_bag(dir.path(), ["bag_0.mcap", "bag_1.mcap", "bag_2.mcap"], Some(METADATA));
    std::fs::remove_file(bag.join("bag_1.mcap")).expect("remove");
    let report = replay_path(&bag, &dir.path().join("out"));
    assert_eq!(stamps(&report), [demo_stamp(0), demo_stamp(2)]);
    assert_eq!(
        report.notes,
        [format!("bag_1.mcap, listed in {}/metadata.yaml, is missing: its messages are lost", bag.display())]
    );
}

#[test]
fn a_bag_whose_last_split_is_cut_keeps_everything_before_and_names_the_file() {
    let dir = tempfile::tempdir().expect("tempdir");
    let bag = write_bag(dir.path(), ["bag_0.mcap", "bag_1.mcap", "bag_2.mcap"], Some(METADATA));
    let last = bag.join("bag_2.mcap");
    let bytes = std::fs::read(&last).expect("read");
    std::fs::write(&last, &bytes[..bytes.len() / 2]).expect("cut");
    let report = replay_path(&bag, &dir.path().join("out"));
    assert_eq!(stamps(&report), [demo_stamp(0), demo_stamp(1)]);
    let truncated = report.truncated.clone().expect("truncated");
    assert!(truncated.starts_with("bag_2.mcap: stopped after 0 messages: the file ends at byte"), "{truncated}");
    let (ok, stderr) = cli(&bag, &dir.path().join("cli"));
    assert!(ok, "{stderr}");
}

#[test]
fn the_exit_status_is_non_zero_only_when_no_scan_is_usable() {
    let dir = tempfile::tempdir().expect("tempdir");
    // Every scan's chunk spoiled: nothing usable.
    let mut bytes = recording(2, true, 1 << 20, true);
    let chunks: Vec<_> = records(&bytes).into_iter().filter(|r| r.1 == CHUNK).collect();
    for &(pos, _, _) in &chunks[1..] {
        bytes[pos + 9 + 24] ^= 0xFF;
    }
    let path = dir.path().join("spoiled.mcap");
    std::fs::write(&path, &bytes).expect("write");
    let (ok, stderr) = cli(&path, &dir.path().join("out"));
    assert!(!ok);
    assert!(stderr.contains("no scan of") && stderr.contains("has a bad CRC"), "{stderr}");
    // One chunk left intact: success.
    let pos = chunks[2].0;
    bytes[pos + 9 + 24] ^= 0xFF;
    std::fs::write(&path, &bytes).expect("write");
    let (ok, stderr) = cli(&path, &dir.path().join("out"));
    assert!(ok, "{stderr}");
    assert!(stderr.contains("warning: 1 message(s) skipped"), "{stderr}");
}
