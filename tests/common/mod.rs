//! Helpers shared by the integration tests: the Python interop interpreter and scripts.
#![allow(dead_code)]

pub mod clouds;

use std::path::{Path as FsPath, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

pub fn python() -> Option<PathBuf> {
    let python = std::env::var_os("FQC_PYTHON")
        .map(PathBuf::from)
        .unwrap_or_else(|| FsPath::new(env!("CARGO_MANIFEST_DIR")).join(".venv/bin/python"));
    let ok = Command::new(&python)
        .args(["-c", "import mcap, mcap_ros2.decoder, mcap_ros2.writer"])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .is_ok_and(|s| s.success());
    if ok {
        return Some(python);
    }
    let note = format!(
        "{} cannot import mcap and mcap_ros2 (set FQC_PYTHON or create <crate>/.venv with \
         `pip install mcap mcap-ros2-support`)",
        python.display()
    );
    assert!(std::env::var("FQC_REQUIRE_INTEROP").as_deref() != Ok("1"), "FQC_REQUIRE_INTEROP=1 but {note}");
    eprintln!("NOTE: skipping Python interop test: {note}");
    None
}

/// Runs a script of tests/python with a time limit, so a stuck interpreter cannot hang CI.
pub fn run(python: &FsPath, script: &str, args: &[&FsPath]) -> String {
    let script = FsPath::new(env!("CARGO_MANIFEST_DIR")).join("tests/python").join(script);
    let dir = tempfile::tempdir().expect("tempdir");
    let (out_path, err_path) = (dir.path().join("stdout"), dir.path().join("stderr"));
    let mut child = Command::new(python)
        .arg(&script)
        .args(args)
        .stdout(std::fs::File::create(&out_path).expect("stdout file"))
        .stderr(std::fs::File::create(&err_path).expect("stderr file"))
        .spawn()
        .expect("spawn python");
    let deadline = Instant::now() + Duration::from_secs(120);
    let status = loop {
        if let Some(status) = child.try_wait().expect("wait") {
            break status;
        }
        if Instant::now() > deadline {
            let _ = child.kill();
            panic!("{} did not finish within 120 s", script.display());
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    let stderr = std::fs::read_to_string(&err_path).unwrap_or_default();
    assert!(status.success(), "{} failed ({status}):\n{stderr}", script.display());
    std::fs::read_to_string(&out_path).expect("stdout")
}

/// A replay's report and the filaments.json it wrote (the report keeps no detections: they are
/// only in the files, so a long replay does not hold them).
#[derive(Debug)]
pub struct Replayed {
    pub report: filament_qc::replay::ReplayReport,
    pub document: filament_qc::document::FilamentsDocument,
}

impl std::ops::Deref for Replayed {
    type Target = filament_qc::replay::ReplayReport;
    fn deref(&self) -> &Self::Target {
        &self.report
    }
}

/// Runs the replay and reads back the filaments.json it wrote.
pub fn replay(options: &filament_qc::replay::ReplayOptions) -> Replayed {
    let report = filament_qc::replay::run(options).expect("replay runs");
    let document = filament_qc::document::FilamentsDocument::read(&options.out.join("filaments.json"))
        .expect("the replay's filaments.json");
    Replayed { report, document }
}
