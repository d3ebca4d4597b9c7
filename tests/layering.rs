//! The architecture as a test: the core (`src/core/`) names no message, recording, file, DDS
//! or async type, and the shells only depend on the layers below them (see ARCHITECTURE.md).
//! Reads the sources; a violation names the file, the line and the rule.

use std::path::{Path, PathBuf};

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    let mut entries: Vec<_> =
        std::fs::read_dir(dir).expect("source folder").map(|e| e.expect("entry").path()).collect();
    entries.sort();
    for path in entries {
        if path.is_dir() {
            rust_files(&path, out);
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.push(path);
        }
    }
}

/// Lines of `dir`'s sources that contain any of `forbidden` (comments included: a doc comment
/// that names a shell type is a hint the layering is leaking too).
fn violations(dir: &str, forbidden: &[&str]) -> Vec<String> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut files = Vec::new();
    rust_files(&root.join(dir), &mut files);
    assert!(!files.is_empty(), "no sources under {dir}");
    let mut out = Vec::new();
    for file in files {
        let text = std::fs::read_to_string(&file).expect("source");
        for (n, line) in text.lines().enumerate() {
            let code = line.split("//").next().unwrap_or_default();
            for word in forbidden {
                if code.contains(word) {
                    let rel = file.strip_prefix(root).unwrap_or(&file).display();
                    out.push(format!("{rel}:{}: `{word}` in {:?}", n + 1, line.trim()));
                }
            }
        }
    }
    out
}

#[test]
fn core_is_pure() {
    let forbidden = [
        "crate::msgs",
        "crate::recording",
        "crate::ros",
        "crate::replay",
        "crate::sim",
        "crate::eval",
        "crate::files",
        "crate::document",
        "crate::render",
        "mcap::",
        "std::fs",
        "File::open",
        "tokio",
        "ros2_client",
        "rustdds",
        "std::net",
    ];
    let found = violations("src/core", &forbidden);
    assert!(found.is_empty(), "the core must stay pure (ARCHITECTURE.md):\n{}", found.join("\n"));
}

#[test]
fn messages_and_recordings_know_no_shell() {
    let shells = ["crate::ros", "crate::replay", "crate::sim", "crate::eval", "crate::bench", "ros2_client", "tokio"];
    for dir in ["src/msgs", "src/recording"] {
        let found = violations(dir, &shells);
        assert!(found.is_empty(), "{dir} sits below the shells:\n{}", found.join("\n"));
    }
}

#[test]
fn only_the_node_touches_dds() {
    let dds = ["ros2_client", "rustdds", "tokio"];
    // src/bench reaches the live node only through `ros::feeder` (bench soak).
    for dir in ["src/replay", "src/sim", "src/eval", "src/bench", "src/msgs", "src/recording", "src/core", "src/fuzz"] {
        let found = violations(dir, &dds);
        assert!(found.is_empty(), "DDS and async stay in src/ros:\n{}", found.join("\n"));
    }
}

#[test]
fn fuzz_harnesses_know_no_shell() {
    // The harnesses run decoders as the shells do, but through the layers below them, so that
    // the fuzz build needs no DDS participant, no replay run and no files.
    let shells =
        ["crate::ros", "crate::replay", "crate::sim", "crate::eval", "crate::bench", "crate::files", "std::fs"];
    let found = violations("src/fuzz", &shells);
    assert!(found.is_empty(), "src/fuzz uses core, msgs and recording only:\n{}", found.join("\n"));
}

#[test]
fn the_checker_sees_a_violation() {
    // The rule itself must be able to fail: our own node uses ros2-client.
    assert!(!violations("src/ros", &["ros2_client"]).is_empty());
}

#[test]
fn report_and_pictures_know_no_messages_or_recordings() {
    let below = ["crate::msgs", "crate::recording", "crate::replay", "crate::ros", "mcap::", "ros2_client", "tokio"];
    for dir in ["src/report", "src/render"] {
        let found = violations(dir, &below);
        assert!(found.is_empty(), "{dir} draws from core values only (ARCHITECTURE.md):\n{}", found.join("\n"));
    }
}

#[test]
fn the_face_frame_is_read_only_where_it_is_published() {
    // Face coordinates go through `Face`'s mappings (to_face, point, map_from, v_of_height), so
    // a face that follows a curved path changes that type alone. Its frame at u = 0
    // (`frame_at_start`, the one accessor of the face's axes, so no binding's name can hide a
    // use) is read only by the outputs that publish it, and by tests of the face finder.
    let allowed = ["src/core/geometry.rs", "src/document.rs", "src/msgs/outputs.rs", "src/core/design/tests.rs"];
    let found: Vec<String> = violations("src", &[".frame_at_start()"])
        .into_iter()
        .filter(|v| !allowed.iter().any(|a| v.starts_with(a)))
        .collect();
    assert!(found.is_empty(), "face coordinates come from Face's mappings (ARCHITECTURE.md):\n{}", found.join("\n"));
    assert!(!violations("src/msgs", &[".frame_at_start()"]).is_empty(), "the rule must be able to fail");
}
