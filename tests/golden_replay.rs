//! Golden test: replaying the shipped recording gives the committed summary, within 0.5 mm,
//! and scores against its labels at least at the paper's level. Regenerate the summary with
//! `FQC_REGENERATE_GOLDEN=1 cargo test --test golden_replay` after an intended change.

mod common;

use filament_qc::core::config::{Config, Method};
use filament_qc::document::FilamentsDocument;
use filament_qc::eval::{self, EvalParams, PolygonSet};
use filament_qc::replay::{self, ReplayOptions};
use serde_json::{json, Value};
use std::path::{Path, PathBuf};

/// Tolerance on every length in the summary (mm): covers float differences across CPUs.
const TOLERANCE_MM: f64 = 0.5;

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn shipped_config() -> Config {
    let path = root().join("launch-config/filament_qc.yaml");
    let text = std::fs::read_to_string(&path).expect("params file");
    Config::from_ros_params_yaml(&text, "filament_qc.yaml", "filament_qc").expect("params")
}

fn replay_demo(out: &Path) -> common::Replayed {
    replay_demo_with(out, shipped_config())
}

fn replay_demo_with(out: &Path, config: Config) -> common::Replayed {
    let options = ReplayOptions {
        recording: root().join("recordings/demo.mcap"),
        design: Some(root().join("recordings/demo_design.stl")),
        out: out.to_path_buf(),
        config,
    };
    common::replay(&options)
}

fn mm(x: f64) -> f64 {
    (x * 1e4).round() / 10.0
}

fn summary(doc: &FilamentsDocument) -> Value {
    let scans: Vec<Value> = doc
        .scans
        .iter()
        .map(|s| {
            let filaments: Vec<Value> = s
                .filaments
                .iter()
                .map(|f| {
                    let m = f.measures.as_ref().expect("measures");
                    json!({"index": f.index, "centre_mm": mm(m.mean_height), "thickness_mm": mm(m.mean_thickness)})
                })
                .collect();
            json!({"stamp_ns": s.stamp_ns, "filaments": filaments})
        })
        .collect();
    json!({"scans": scans})
}

fn assert_close(expected: &Value, actual: &Value, path: &str) {
    match (expected, actual) {
        (Value::Object(e), Value::Object(a)) => {
            assert_eq!(e.keys().collect::<Vec<_>>(), a.keys().collect::<Vec<_>>(), "keys at {path}");
            for (k, v) in e {
                assert_close(v, &a[k], &format!("{path}.{k}"));
            }
        }
        (Value::Array(e), Value::Array(a)) => {
            assert_eq!(e.len(), a.len(), "length at {path}");
            for (i, (x, y)) in e.iter().zip(a).enumerate() {
                assert_close(x, y, &format!("{path}[{i}]"));
            }
        }
        (Value::Number(e), Value::Number(a)) if path.ends_with("_mm") => {
            let (e, a) = (e.as_f64().expect("f64"), a.as_f64().expect("f64"));
            assert!((e - a).abs() <= TOLERANCE_MM, "{path}: expected {e} mm, got {a} mm (tolerance {TOLERANCE_MM})");
        }
        _ => assert_eq!(expected, actual, "at {path}"),
    }
}

#[test]
fn shipped_recording_matches_golden_summary() {
    let dir = tempfile::tempdir().expect("tempdir");
    let report = replay_demo(dir.path());
    assert!(report.skipped.is_empty() && report.failed.is_empty() && report.truncated.is_none());
    let actual = summary(&report.document);
    let golden: PathBuf = root().join("tests/golden/demo_summary.json");
    if std::env::var("FQC_REGENERATE_GOLDEN").as_deref() == Ok("1") {
        std::fs::write(&golden, serde_json::to_string_pretty(&actual).expect("json") + "\n").expect("write golden");
    }
    let expected: Value =
        serde_json::from_str(&std::fs::read_to_string(&golden).expect("golden summary")).expect("golden json");
    assert_close(&expected, &actual, "summary");

    // The outputs the contract names exist and parse.
    let written = &report.document;
    assert_eq!(written.schema, "filament-qc/filaments/v1");
    let stamp = written.scans[0].stamp_ns;
    let png = image::open(dir.path().join(format!("deviation_{stamp}.png"))).expect("png");
    assert_eq!((png.width(), png.height()), (430, 581));
}

/// Both detectors reach the paper's level on the shipped recording (the paper: 28 of 29
/// filaments, mean precision 0.76); the default one must reach IoU 0.9 on every filament.
#[test]
fn shipped_recording_scores_at_least_the_paper_level() {
    for method in [Method::Paper, Method::Profile] {
        let e = evaluate_demo(Config { method, ..shipped_config() });
        assert!(e.summary.detected + 1 >= e.summary.labelled, "{method:?}\n{}", eval::format_report(&e));
        assert!(e.summary.mean_precision_matched.unwrap_or(0.0) >= 0.76, "{method:?}\n{}", eval::format_report(&e));
    }
    let e = evaluate_demo(shipped_config());
    assert_eq!((e.summary.detected, e.summary.spurious), (e.summary.labelled, 0), "{}", eval::format_report(&e));
    assert!(e.pairs.iter().all(|p| p.iou >= 0.9), "{}", eval::format_report(&e));
}

fn evaluate_demo(config: Config) -> eval::Evaluation {
    let dir = tempfile::tempdir().expect("tempdir");
    let report = replay_demo_with(dir.path(), config);
    let labels: FilamentsDocument =
        serde_json::from_str(&std::fs::read_to_string(root().join("recordings/demo_labels.json")).expect("labels"))
            .expect("labels json");
    let detections = &report.document.scans[0];
    let label_scan = labels.scans.iter().find(|s| s.stamp_ns == detections.stamp_ns).expect("labels for the scan");
    eval::evaluate(&PolygonSet::from(label_scan), &PolygonSet::from(detections), &EvalParams::default())
        .expect("evaluate")
}

/// filaments.json is written scan by scan as the replay goes; the file must be byte for byte the
/// pretty-printed document of the scans the replay handed out.
#[test]
fn the_streamed_filaments_json_is_the_whole_document() {
    let dir = tempfile::tempdir().expect("tempdir");
    let options = ReplayOptions {
        recording: root().join("recordings/demo.mcap"),
        design: Some(root().join("recordings/demo_design.stl")),
        out: dir.path().to_path_buf(),
        config: shipped_config(),
    };
    let mut seen = Vec::new();
    replay::run_with(&options, &mut |scan, _| seen.push(scan.clone())).expect("replay");
    assert!(!seen.is_empty());
    let whole = serde_json::to_string_pretty(&FilamentsDocument::new(seen)).expect("json") + "\n";
    let written = std::fs::read_to_string(dir.path().join("filaments.json")).expect("filaments.json");
    assert!(written == whole, "filaments.json differs from the whole document");
}
