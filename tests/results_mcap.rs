//! `DIR/results.mcap` read by an independent decoder (Python `mcap` + `mcap-ros2-support`): every
//! topic has a ros2msg schema and one message per scan stamped like the scan; the markers agree
//! with filaments.json (one LINE_STRIP per interlayer on the filaments' boundaries, a label per
//! filament, DELETEALL first, colours from the quality report); the face points carry their
//! deviation and filament; our FilamentArray and QualityReport carry filaments.json's sigmas,
//! bridged spans, planned layers, flags, missing layers and path z offset, under the schema text
//! of the .msg files; the images and diagnostics are what they say. Also: the topic names are
//! the node's.
//!
//! Python comes from `FQC_PYTHON` (see tests/common); without it the decoder part is skipped
//! with a note, unless `FQC_REQUIRE_INTEROP=1`.

use common::{python, run};
use filament_qc::core::config::{Config, TopicsConfig};
use filament_qc::core::geometry::polyline_at;
use filament_qc::core::pipeline::model::{Edge, FilamentFlag, LayerFlags, Verdict};
use filament_qc::document::FilamentsDocument;
use filament_qc::msgs::builtin_interfaces::Time;
use filament_qc::msgs::schemas;
use filament_qc::recording::read::{scans, summarize};
use filament_qc::recording::write::RecordingWriter;
use filament_qc::replay::results_mcap as topics;
use filament_qc::replay::{self, Extras, Progress, ReplayOptions};
use serde_json::Value;
use std::path::{Path, PathBuf};

mod common;

const SEC: u64 = 1_000_000_000;

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

/// The shipped demo with its scan recorded twice, 40 s apart: two scans, only the first labelled.
fn two_scan_recording(dir: &Path) -> (PathBuf, Vec<(i64, u64)>) {
    let topics = TopicsConfig::default();
    let bytes = std::fs::read(root().join("recordings/demo.mcap")).expect("demo");
    let summary = summarize(&bytes, &topics).expect("summary");
    let scan = scans(&bytes, &topics).next().expect("one scan").expect("decodes");
    let path = dir.join("two.mcap");
    let mut w = RecordingWriter::for_topics(std::fs::File::create(&path).expect("create"), &topics).expect("writer");
    let tf = filament_qc::msgs::tf2_msgs::TFMessage { transforms: summary.transforms.clone() };
    w.write_tf(&topics.tf_static, scan.log_time - 2 * SEC, &tf).expect("tf");
    w.write_path(&topics.path, scan.log_time - SEC, summary.path.as_ref().expect("path")).expect("path");
    let mut expected = Vec::new();
    for k in 0..2u64 {
        let mut cloud = scan.clone().into_cloud();
        let stamp = cloud.header.stamp.to_ns() + (40 * SEC * k) as i64;
        cloud.header.stamp = Time::from_ns(stamp);
        let log_time = scan.log_time + 40 * SEC * k;
        w.write_cloud(&topics.scan, log_time, &cloud).expect("scan");
        expected.push((stamp, log_time));
    }
    w.finish().expect("finish");
    (path, expected)
}

fn replay_two(dir: &Path) -> (replay::ReplayReport, Vec<(i64, u64)>, Vec<Progress>) {
    let (recording, expected) = two_scan_recording(dir);
    let options = ReplayOptions {
        recording,
        design: Some(root().join("recordings/demo_design.stl")),
        out: dir.join("out"),
        config: Config::default(),
    };
    let text = std::fs::read_to_string(root().join("recordings/demo_labels.json")).expect("labels");
    let labels: FilamentsDocument = serde_json::from_str(&text).expect("labels parse");
    let mut seen = Vec::new();
    let mut on_progress = |p: Progress| seen.push(p);
    let extras = Extras { labels: Some(labels), on_progress: Some(&mut on_progress) };
    let report = replay::run_full(&options, extras, &mut |_, _| {}).expect("replay");
    (report, expected, seen)
}

fn f(v: &Value) -> f64 {
    v.as_f64().unwrap_or(f64::NAN)
}

fn vec3(v: &Value) -> [f64; 3] {
    [f(&v[0]), f(&v[1]), f(&v[2])]
}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// Face coordinates (u, v) of a design-frame point, by the face frame of filaments.json.
fn to_face(scan: &filament_qc::document::ScanFilaments, p: [f64; 3]) -> [f64; 2] {
    let o = scan.face.origin;
    let d = [p[0] - o[0], p[1] - o[1], p[2] - o[2]];
    [dot(d, scan.face.u_axis), dot(d, scan.face.v_axis)]
}

#[test]
fn topic_names_are_the_nodes() {
    use filament_qc::ros::topics as node;
    let resolved = |t: &str| format!("/filament_qc/{}", t.trim_start_matches("~/"));
    assert_eq!(topics::FILAMENTS, resolved(node::FILAMENTS));
    assert_eq!(topics::QUALITY, resolved(node::QUALITY));
    assert_eq!(topics::MARKERS, resolved(node::MARKERS));
    assert_eq!(topics::DEVIATION_MAP, resolved(node::DEVIATION_MAP));
    assert_eq!(topics::DIAGNOSTICS, node::DIAGNOSTICS);
}

#[test]
fn results_mcap_decodes_independently_and_agrees_with_filaments_json() {
    let dir = tempfile::tempdir().expect("tempdir");
    let (report, expected, progress) = replay_two(dir.path());
    let out = dir.path().join("out");
    // Progress was reported once per scan message, in order.
    let done: Vec<(usize, usize)> = progress.iter().map(|p| (p.done, p.total)).collect();
    assert_eq!(done, [(1, 2), (2, 2)]);
    assert!(progress.iter().all(|p| p.points > 100_000), "{progress:?}");
    let results = out.join("results.mcap");
    assert!(report.written.contains(&results) && report.written.contains(&out.join("report.html")));
    let doc: FilamentsDocument =
        serde_json::from_str(&std::fs::read_to_string(out.join("filaments.json")).expect("json")).expect("parse");
    assert_eq!(doc.scans.len(), 2);
    // The input scans are stored as they came: the same bytes at the same times.
    let topics = TopicsConfig::default();
    let read = |path: &Path| -> Vec<(u64, u64, Vec<u8>)> {
        let bytes = std::fs::read(path).expect("read");
        scans(&bytes, &topics).map(|s| s.expect("scan")).map(|s| (s.log_time, s.publish_time, s.payload)).collect()
    };
    let (input, stored) = (read(&dir.path().join("two.mcap")), read(&results));
    assert!(input.len() == 2 && input == stored, "{} input scans, {} stored", input.len(), stored.len());

    let Some(python) = python() else { return };
    let decoded: Value = serde_json::from_str(&run(&python, "check_results.py", &[&results])).expect("json");
    assert_eq!(decoded["profile"], "ros2");

    // Every topic: a ros2msg schema, CDR, QoS metadata; the per-scan topics once per scan, stamped
    // and logged like it.
    let config = Config::default();
    let per_scan = [
        config.topics.scan.as_str(),
        topics::FILAMENTS,
        topics::QUALITY,
        topics::MARKERS,
        topics::DEVIATION_MAP,
        topics::DEVIATION_VIEW,
        topics::FACE_POINTS,
        topics::DIAGNOSTICS,
    ];
    let latched = [config.topics.tf_static.as_str(), config.topics.path.as_str()];
    let all = decoded["topics"].as_object().expect("topics");
    let mut names: Vec<&str> = all.keys().map(String::as_str).collect();
    names.sort_unstable();
    let mut want: Vec<&str> = per_scan.iter().chain(&latched).copied().collect();
    want.sort_unstable();
    assert_eq!(names, want);
    let stamps: Vec<i64> = expected.iter().map(|e| e.0).collect();
    let log_times: Vec<u64> = expected.iter().map(|e| e.1).collect();
    for (name, t) in all {
        assert_eq!(t["schema_encoding"], "ros2msg", "{name}");
        assert_eq!(t["message_encoding"], "cdr", "{name}");
        assert!(t["schema_bytes"].as_u64().unwrap_or(0) > 20, "{name}: empty schema");
        assert!(t["schema"].as_str().is_some_and(|s| s.contains("/msg/")), "{name}");
        assert!(t["qos"].as_str().is_some_and(|q| q.contains("reliability")), "{name}: no QoS");
        let logged: Vec<u64> = t["log_times"].as_array().expect("times").iter().filter_map(Value::as_u64).collect();
        if per_scan.contains(&name.as_str()) {
            assert_eq!(logged, log_times, "{name}: one message per scan at its log time");
            if name != topics::MARKERS {
                let st: Vec<i64> = t["stamps"].as_array().expect("stamps").iter().filter_map(Value::as_i64).collect();
                assert_eq!(st, stamps, "{name}: stamped like the scans");
            }
        } else {
            assert_eq!(logged.len(), 1, "{name}: latched context once");
            assert!(logged[0] <= log_times[0], "{name} comes before the scans");
        }
    }
    let latched_qos = |name: &str| all[name]["qos"].as_str().is_some_and(|q| q.contains("durability: 1"));
    assert!(latched_qos(topics::MARKERS) && latched_qos(topics::FILAMENTS) && latched_qos("/tf_static"));
    assert!(!latched_qos(topics::FACE_POINTS));

    let quality_of = |stamp: i64| -> Vec<u16> {
        let q = decoded["quality"].as_array().expect("quality").iter().find(|q| q["stamp_ns"] == stamp);
        let flags = q.expect("quality for the scan")["layer_flags"].as_array().expect("flags").clone();
        flags.iter().map(|v| v.as_u64().expect("u16") as u16).collect()
    };
    for (scan, msg) in doc.scans.iter().zip(decoded["markers"].as_array().expect("markers")) {
        let markers = msg["markers"].as_array().expect("markers");
        assert_eq!(markers[0]["action"], 3, "DELETEALL first");
        let layer_flags = quality_of(scan.stamp_ns);
        let verdict_rgba = |planned: u32| {
            let flags = LayerFlags::from_bits(layer_flags[planned as usize - 1]);
            let [r, g, b] = Verdict::of(flags).rgb();
            [f64::from(r) / 255.0, f64::from(g) / 255.0, f64::from(b) / 255.0, 1.0]
        };
        let close = |a: [f64; 4], b: &Value| (0..4).all(|i| (a[i] - f(&b[i])).abs() < 1e-6);
        let lines: Vec<&Value> = markers.iter().filter(|m| m["ns"] == "interlayers").collect();
        let labels: Vec<&Value> = markers.iter().filter(|m| m["ns"] == "labels").collect();
        assert_eq!(lines.len(), scan.filaments.len() - 1, "one strip per interlayer");
        assert_eq!(labels.len(), scan.filaments.len(), "one label per filament");
        for m in markers.iter().skip(1) {
            assert_eq!(m["frame_id"], config.frames.design.as_str());
            assert_eq!(m["stamp_ns"], scan.stamp_ns);
        }
        for (i, line) in lines.iter().enumerate() {
            assert_eq!(line["type"], 4, "LINE_STRIP");
            // Strip i runs along filament i+1's upper boundary (= filament i+2's lower one).
            let below = &scan.filaments[i];
            let points = line["points"].as_array().expect("points");
            assert!(points.len() >= 2);
            for p in points {
                let [u, v] = to_face(scan, vec3(p));
                let on = polyline_at(&below.upper, u);
                assert!((v - on).abs() < 1e-6, "strip {i} at u {u}: v {v} vs boundary {on}");
            }
            let planned = below.planned_layer.expect("planned layer");
            assert!(close(verdict_rgba(planned), &line["color"]), "strip {i} colour {:?}", line["color"]);
        }
        for (label, fil) in labels.iter().zip(&scan.filaments) {
            let m = fil.measures.as_ref().expect("measures");
            assert_eq!(label["id"], fil.index);
            assert_eq!(label["type"], 9, "TEXT_VIEW_FACING");
            let text = label["text"].as_str().expect("text");
            assert!(text.starts_with(&format!("#{} {:.1} mm", fil.index, m.mean_thickness * 1e3)), "{text}");
            let [_, v] = to_face(scan, vec3(&label["position"]));
            assert!((v - m.mean_height).abs() < 1e-6, "label {} at v {v}", fil.index);
            assert!(close(verdict_rgba(fil.planned_layer.expect("planned")), &label["color"]));
        }
        // Colours say something: the demo's faded interlayer (6) is flagged, others are not.
        let distinct: std::collections::BTreeSet<String> = labels.iter().map(|l| l["color"].to_string()).collect();
        assert!(distinct.len() >= 2, "all labels one colour: {distinct:?}");
    }

    // Our own messages: their schema text is the .msg files' (as rosbag2 stores them), and they
    // carry what filaments.json says of each filament and scan.
    for (name, schema, file) in [
        (topics::FILAMENTS, schemas::FILAMENT_ARRAY, "FilamentArray"),
        (topics::QUALITY, schemas::QUALITY_REPORT, "QualityReport"),
    ] {
        let text = all[name]["schema_text"].as_str().expect("schema text");
        assert_eq!(Some(text), schemas::schema_text(schema).as_deref(), "{name}");
        let msg = std::fs::read_to_string(root().join(format!("msg/msg/{file}.msg"))).expect(".msg");
        assert!(text.starts_with(&msg), "{name}: schema is not {file}.msg");
    }
    let filament_msg = std::fs::read_to_string(root().join("msg/msg/Filament.msg")).expect(".msg");
    assert!(all[topics::FILAMENTS]["schema_text"].as_str().is_some_and(|t| t.contains(&filament_msg)));
    let mut bridged_seen = false;
    for (scan, fa) in doc.scans.iter().zip(decoded["filaments"].as_array().expect("filaments")) {
        assert_eq!(fa["stamp_ns"], scan.stamp_ns);
        let offset = scan.path_z_offset.expect("path z offset");
        assert!((f(&fa["path_z_offset"]) - offset).abs() < 1e-12, "{} vs {offset}", fa["path_z_offset"]);
        let q = decoded["quality"].as_array().expect("quality").iter().find(|q| q["stamp_ns"] == scan.stamp_ns);
        let q = q.expect("quality for the scan");
        assert!((f(&q["path_z_offset"]) - offset).abs() < 1e-12);
        assert_eq!(q["missing_layers"], serde_json::json!(scan.missing_layers));
        assert!((f(&q["min_coverage"]) - config.quality.min_coverage).abs() < 1e-12);
        let layer_flags = quality_of(scan.stamp_ns);
        let msgs = fa["filaments"].as_array().expect("filaments");
        assert_eq!(msgs.len(), scan.filaments.len());
        for (m, fil) in msgs.iter().zip(&scan.filaments) {
            let planned = fil.planned_layer.expect("planned layer");
            assert_eq!((&m["index"], &m["planned_layer"]), (&Value::from(fil.index), &Value::from(planned)));
            assert!((f(&m["confidence"]) - fil.confidence.expect("confidence")).abs() < 1e-12);
            assert_eq!(m["flags"], layer_flags[planned as usize - 1], "filament {}", fil.index);
            for (edge, sigma, points, want) in [
                (Edge::Lower, &m["lower_sigma"], &m["lower"], &fil.lower_sigma),
                (Edge::Upper, &m["upper_sigma"], &m["upper"], &fil.upper_sigma),
            ] {
                let sigma: Vec<f64> = sigma.as_array().expect("sigma").iter().map(f).collect();
                assert_eq!(sigma.len(), want.len(), "filament {} {edge:?}", fil.index);
                assert!(want.is_empty() || Some(sigma.len() as u64) == points.as_u64());
                assert!(sigma.iter().zip(want).all(|(a, b)| (a - b).abs() < 1e-12 || (a.is_nan() && b.is_nan())));
                let spans: Vec<f64> = fil
                    .flags
                    .iter()
                    .filter_map(|fl| match fl {
                        FilamentFlag::Discontinuous { edge: e, spans } if *e == edge => Some(spans),
                        _ => None,
                    })
                    .flatten()
                    .flat_map(|s| *s)
                    .collect();
                let key = if edge == Edge::Lower { "lower_bridged" } else { "upper_bridged" };
                let got: Vec<f64> = m[key].as_array().expect("bridged").iter().map(f).collect();
                assert_eq!(got.len(), spans.len(), "filament {} {key}", fil.index);
                assert!(got.iter().zip(&spans).all(|(a, b)| (a - b).abs() < 1e-12), "{key}: {got:?} vs {spans:?}");
                bridged_seen |= !spans.is_empty();
            }
        }
    }
    assert!(bridged_seen, "the demo's faded interlayer is bridged");

    // The face points: every filament's points, at its height in the design frame.
    for (scan, cloud) in doc
        .scans
        .iter()
        .zip(decoded["clouds"].as_array().expect("clouds").iter().filter(|c| c["topic"] == topics::FACE_POINTS))
    {
        assert_eq!(cloud["fields"], serde_json::json!(["x", "y", "z", "deviation", "filament"]));
        assert_eq!(cloud["frame_id"], config.frames.design.as_str());
        let kept = report.processed.iter().find(|p| p.stamp_ns == scan.stamp_ns).expect("processed").points_kept;
        assert_eq!(cloud["points"], kept);
        let range = cloud["deviation_range"].as_array().expect("range");
        assert!(f(&range[0]) > -0.1 && f(&range[1]) < 0.1, "{range:?}");
        for fil in &scan.filaments {
            let key = fil.index.to_string();
            assert!(cloud["filament_counts"][&key].as_u64().unwrap_or(0) > 1000, "filament {key} has no points");
            let z = f(&cloud["mean_z"][&key]);
            let expected_z = scan.face.origin[2] + fil.measures.as_ref().expect("m").mean_height * scan.face.v_axis[2];
            assert!((z - expected_z).abs() < 0.005, "filament {key}: mean z {z} vs centre {expected_z}");
        }
    }

    // Images: the raw map in metres and the picture of it.
    let images = decoded["images"].as_array().expect("images");
    for img in images {
        let (w, h) = (img["width"].as_u64().expect("w"), img["height"].as_u64().expect("h"));
        if img["topic"] == topics::DEVIATION_MAP {
            assert_eq!((img["encoding"].as_str(), img["step"].as_u64()), (Some("32FC1"), Some(w * 4)));
            assert_eq!(img["data_len"], w * h * 4);
            assert!(img["finite"].as_u64().unwrap_or(0) > w * h / 2);
            assert!(f(&img["min"]) > -0.1 && f(&img["max"]) < 0.1 && f(&img["max"]) > 0.0);
        } else {
            assert_eq!((img["encoding"].as_str(), img["step"].as_u64()), (Some("rgb8"), Some(w * 3)));
            assert!(img["distinct_colours"].as_u64().unwrap_or(0) > 100, "a picture, not a blank");
        }
    }
    assert_eq!(images.len(), 4);

    // Diagnostics: one status per scan with the scan's numbers; the transforms of the input.
    for (scan, d) in doc.scans.iter().zip(decoded["diagnostics"].as_array().expect("diag")) {
        assert_eq!(d["name"], "/filament_qc: scan processing");
        assert!(d["level"] == 0 || d["level"] == 1, "{d}");
        assert_eq!(d["values"]["filaments"], scan.filaments.len().to_string());
        assert!(d["values"]["time_c2m_ms"].is_string());
    }
    let tf = decoded["tf"].as_array().expect("tf");
    assert!(tf.iter().any(|t| t["parent"] == "wall" && t["child"] == "scanner"), "{tf:?}");
}
