//! Design model problems stop the replay at start-up with the cause, what was found and what to
//! change, before any scan is measured against a wrong model: a missing file, an open or a
//! non-manifold mesh, a wall 1000 times too large or too small, and a model none of whose faces
//! the scanner sees. The node refuses the same models at start-up with the same texts (the last
//! one when its scanner pose is fixed by frames.static_scanner_pose).

mod ros_common;

use filament_qc::core::config::TopicsConfig;
use filament_qc::core::design::to_binary_stl;
use filament_qc::files::load_design;
use filament_qc::msgs::geometry_msgs::{Quaternion, Transform, Vector3};
use filament_qc::msgs::tf2_msgs::TFMessage;
use filament_qc::recording::read::{scans, summarize};
use filament_qc::recording::write::RecordingWriter;
use std::path::{Path, PathBuf};
use std::process::Command;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn demo_design() -> (Vec<[f64; 3]>, Vec<[u32; 3]>) {
    let design = load_design(&root().join("recordings/demo_design.stl")).expect("demo design");
    (design.vertices().to_vec(), design.triangles().to_vec())
}

fn write_stl(dir: &Path, name: &str, v: &[[f64; 3]], t: &[[u32; 3]]) -> PathBuf {
    let path = dir.join(name);
    std::fs::write(&path, to_binary_stl(v, t)).expect("write");
    path
}

fn load_error(path: &Path) -> String {
    load_design(path).expect_err("must be refused").to_string()
}

/// `filament-qc replay` of `recording` against `design`: (success, stderr).
fn replay(recording: &Path, design: &Path, out: &Path) -> (bool, String) {
    let output = Command::new(env!("CARGO_BIN_EXE_filament-qc"))
        .arg("replay")
        .arg(recording)
        .arg("--design")
        .arg(design)
        .arg("--out")
        .arg(out)
        .env("RUST_LOG", "info")
        .env("NO_COLOR", "1")
        .output()
        .expect("run filament-qc");
    (output.status.success(), String::from_utf8_lossy(&output.stderr).to_string())
}

#[test]
fn a_missing_design_file_names_the_file_and_the_parameter() {
    let dir = tempfile::tempdir().expect("tempdir");
    let missing = dir.path().join("wall.stl");
    let expected = format!(
        "cannot read design model {}: No such file or directory (os error 2) (give the file with --design or design.path)",
        missing.display()
    );
    assert_eq!(load_error(&missing), expected);
    let (ok, stderr) = replay(&root().join("recordings/demo.mcap"), &missing, &dir.path().join("out"));
    assert!(!ok && stderr.contains(&expected), "{stderr}");
}

#[test]
fn open_and_non_manifold_meshes_are_refused_with_counts() {
    let dir = tempfile::tempdir().expect("tempdir");
    let (v, t) = demo_design();
    // One triangle left out: a hole with three open edges.
    let open = write_stl(dir.path(), "open.stl", &v, &t[1..]);
    let err = load_error(&open);
    assert!(err.starts_with("design model is not watertight: 3 open and 0 non-manifold edges (one at ["), "{err}");
    assert!(
        err.ends_with(
            "]); inside and outside need a closed surface: close the mesh where it is exported (design.path)"
        ),
        "{err}"
    );
    // One triangle twice: its three edges are each shared by three triangles.
    let mut doubled = t.clone();
    doubled.push(t[0]);
    let err = load_error(&write_stl(dir.path(), "nonmanifold.stl", &v, &doubled));
    assert!(err.starts_with("design model is not watertight: 0 open and 3 non-manifold edges (one at ["), "{err}");
    let (ok, stderr) = replay(&root().join("recordings/demo.mcap"), &open, &dir.path().join("out"));
    assert!(!ok && stderr.contains("design model is not watertight: 3 open"), "{stderr}");
    assert!(!stderr.contains("scan 1"), "no scan may be processed:\n{stderr}");
}

#[test]
fn a_wall_a_thousand_times_too_large_or_too_small_is_refused() {
    let dir = tempfile::tempdir().expect("tempdir");
    let (v, t) = demo_design();
    let extent = (0..3)
        .map(|k| v.iter().map(|p| p[k]).fold(f64::MIN, f64::max) - v.iter().map(|p| p[k]).fold(f64::MAX, f64::min))
        .fold(0.0, f64::max);
    let scaled = |s: f64| v.iter().map(|p| p.map(|c| c * s)).collect::<Vec<_>>();
    let large = load_error(&write_stl(dir.path(), "mm.stl", &scaled(1000.0), &t));
    assert_eq!(
        large,
        format!("design model spans {:.1} m; units must be metres (did you export millimetres?)", extent * 1000.0)
    );
    let small = load_error(&write_stl(dir.path(), "km.stl", &scaled(0.001), &t));
    assert_eq!(
        small,
        format!(
            "design model spans {:.3} mm, less than 10 mm; units must be metres (was it scaled by 0.001 or exported in kilometres?)",
            extent
        )
    );
}

#[test]
fn a_model_whose_faces_the_scanner_does_not_see_stops_the_replay_at_start_up() {
    let dir = tempfile::tempdir().expect("tempdir");
    let (v, _) = demo_design();
    let centre = |k: usize| {
        (v.iter().map(|p| p[k]).fold(f64::MIN, f64::max) + v.iter().map(|p| p[k]).fold(f64::MAX, f64::min)) / 2.0
    };
    let top = v.iter().map(|p| p[2]).fold(f64::MIN, f64::max);
    // The scanner 3 m straight above the wall: it sees the top, no side face.
    let above = [centre(0), centre(1), top + 3.0];
    let topics = TopicsConfig::default();
    let bytes = std::fs::read(root().join("recordings/demo.mcap")).expect("demo");
    let summary = summarize(&bytes, &topics).expect("summary");
    let mut transforms = summary.transforms.clone();
    let scanner = transforms.iter_mut().find(|t| t.child_frame_id == "scanner").expect("wall -> scanner");
    assert_eq!(scanner.header.frame_id, "wall");
    scanner.transform = Transform {
        translation: Vector3 { x: above[0], y: above[1], z: above[2] },
        rotation: Quaternion { x: 0.0, y: 0.0, z: 0.0, w: 1.0 },
    };
    let mut w = RecordingWriter::for_topics(std::io::Cursor::new(Vec::new()), &topics).expect("writer");
    w.write_tf(&topics.tf_static, 1, &TFMessage { transforms }).expect("tf");
    w.write_path(&topics.path, 2, summary.path.as_ref().expect("path")).expect("path");
    for scan in scans(&bytes, &topics) {
        let scan = scan.expect("scan");
        w.write_cloud(&topics.scan, scan.log_time, &scan.clone().into_cloud()).expect("scan");
    }
    let recording = dir.path().join("above.mcap");
    std::fs::write(&recording, w.finish().expect("finish").into_inner()).expect("write");
    let (ok, stderr) = replay(&recording, &root().join("recordings/demo_design.stl"), &dir.path().join("out"));
    assert!(!ok);
    let expected = format!(
        "no near-vertical face of the design model faces the scanner at {above:?} (design frame): check the design model (--design or design.path) and the scanner pose (the transform from the scan's frame to frames.design, or frames.static_scanner_pose); a registered or merged cloud, whose frame is not where the scanner stood, needs frames.viewpoint"
    );
    assert!(stderr.contains(&expected), "expected {expected:?} in:\n{stderr}");
    assert!(!stderr.contains("scan 1"), "no scan may be processed:\n{stderr}");
}

/// `filament-qc node` given a design it must refuse exits at start-up, before it joins DDS,
/// with the replay's text. Inside a loopback-only network namespace all the same, in case it
/// ever got as far as DDS.
#[test]
fn the_node_refuses_a_bad_design_at_start_up_with_the_same_text() {
    const NAME: &str = "the_node_refuses_a_bad_design_at_start_up_with_the_same_text";
    if !ros_common::enter_loopback_netns(NAME) {
        return;
    }
    let dir = tempfile::tempdir().expect("tempdir");
    let (v, t) = demo_design();
    let missing = dir.path().join("wall.stl");
    let open = write_stl(dir.path(), "open.stl", &v, &t[1..]);
    let mm = write_stl(dir.path(), "mm.stl", &v.iter().map(|p| p.map(|c| c * 1000.0)).collect::<Vec<_>>(), &t);
    for design in [missing, open, mm] {
        let want = load_error(&design);
        let mut node = Command::new(env!("CARGO_BIN_EXE_filament-qc"));
        node.arg("node").arg("--design").arg(&design).env("NO_COLOR", "1");
        let out = ros_common::run_with_deadline(node, std::time::Duration::from_secs(30)).expect("node exits");
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "the node started with {}", design.display());
        assert!(stderr.contains(&want), "{stderr:?} does not say {want:?}");
    }
    // A fixed scanner pose 3 m above the wall (frames.static_scanner_pose): no face to see,
    // refused at start-up with the replay's text.
    let (v, _) = demo_design();
    let centre = |k: usize| {
        (v.iter().map(|p| p[k]).fold(f64::MIN, f64::max) + v.iter().map(|p| p[k]).fold(f64::MAX, f64::min)) / 2.0
    };
    let above = [centre(0), centre(1), v.iter().map(|p| p[2]).fold(f64::MIN, f64::max) + 3.0];
    let pose = format!("frames.static_scanner_pose:=[{}, {}, {}, 0.0, 0.0, 0.0, 1.0]", above[0], above[1], above[2]);
    let mut node = Command::new(env!("CARGO_BIN_EXE_filament-qc"));
    node.arg("node").arg("--design").arg(root().join("recordings/demo_design.stl"));
    node.args(["--ros-args", "-p", &pose]).env("NO_COLOR", "1");
    let out = ros_common::run_with_deadline(node, std::time::Duration::from_secs(30)).expect("node exits");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "the node started with a scanner that sees no face:\n{stderr}");
    let want = format!("no near-vertical face of the design model faces the scanner at {above:?} (design frame)");
    assert!(stderr.contains(&want), "{stderr:?} does not say {want:?}");
    println!("PEER OK: the node refused every bad design");
}
