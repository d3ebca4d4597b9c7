//! The shipped recording, design and labels are exactly what the committed command makes
//! (`filament-qc simulate --preset demo --seed 1 --out recordings`): nothing was hand-edited.

use filament_qc::core::config::TopicsConfig;
use filament_qc::core::design::to_binary_stl;
use filament_qc::document::FilamentsDocument;
use filament_qc::sim::{self, recording::case_recording, WallSpec};
use std::path::Path;

#[test]
fn shipped_demo_files_regenerate_bit_for_bit() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("recordings");
    let case = sim::simulate(&WallSpec::demo(), 1).expect("simulate");
    let (vertices, triangles) = case.design_mesh();
    let labels = FilamentsDocument::new(case.scans.iter().map(|s| s.labels.clone()).collect());
    let hint = "regenerate with the command in recordings/README.md";
    let shipped: FilamentsDocument =
        serde_json::from_str(&std::fs::read_to_string(root.join("demo_labels.json")).expect("labels")).expect("json");
    assert_eq!(shipped, labels, "labels differ; {hint}");
    assert_eq!(
        std::fs::read(root.join("demo_design.stl")).expect("stl"),
        to_binary_stl(&vertices, &triangles),
        "{hint}"
    );
    let bytes = case_recording(&case, &TopicsConfig::default()).expect("recording");
    assert!(std::fs::read(root.join("demo.mcap")).expect("mcap") == bytes, "demo.mcap differs; {hint}");
}
