//! A wall like the paper's (430 x 1685 mm, 29 layers), simulated: each detector must reach at
//! least the paper's result (all but one filament, mean precision 0.76); the profile detector
//! must do far better.

use filament_qc::bench::accuracy::score_case;
use filament_qc::core::config::{Config, Method};
use filament_qc::sim::{presets, WallSpec};

#[test]
fn paper_method_reaches_the_papers_level() {
    let s = score_case(&WallSpec::paper(), 1, Method::Paper, &Config::default()).expect("case");
    assert_eq!(s.labelled, 29);
    assert!(s.detected >= 28, "{s:?}");
    assert!(s.mean_precision >= 0.76, "{s:?}");
}

#[test]
fn profile_method_beats_the_paper_on_the_paper_wall() {
    let s = score_case(&WallSpec::paper(), 1, Method::Profile, &Config::default()).expect("case");
    assert_eq!((s.detected, s.spurious), (29, 0), "{s:?}");
    assert!(s.mean_iou >= 0.93 && s.mean_precision >= 0.95, "{s:?}");
    assert!(s.boundary_median_mm <= 2.0 && s.boundary_p95_mm <= 6.0, "{s:?}");
}

#[test]
fn in_progress_scans_yield_exactly_the_printed_filaments() {
    let s = score_case(&presets::in_progress(), 1, Method::Profile, &Config::default()).expect("case");
    assert_eq!(s.scans, 3);
    assert_eq!((s.labelled, s.detected, s.spurious), (10 + 20 + 29, 59, 0), "{s:?}");
}
