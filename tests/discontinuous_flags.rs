//! Faded grooves (discontinuous filaments) are bridged and flagged where they fade, and only
//! there: the flags name the right interlayer and span.

use filament_qc::core::config::Config;
use filament_qc::core::design::DesignModel;
use filament_qc::core::pipeline::model::{Edge, FilamentFlag};
use filament_qc::core::pipeline::{process_scan, ScanInput};
use filament_qc::sim::{self, presets};

fn overlap(a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[1].min(b[1]) - a[0].max(b[0])).max(0.0)
}

#[test]
fn faded_grooves_are_flagged_on_the_right_interlayer_and_span() {
    let spec = presets::faded();
    let case = sim::simulate(&spec, 1).expect("simulate");
    let (v, t) = case.design_mesh();
    let design = DesignModel::from_triangles(v, t).expect("design");
    let scan = &case.scans[0];
    let points: Vec<[f32; 3]> = scan.points.iter().filter(|p| p[0].is_finite()).map(|p| [p[0], p[1], p[2]]).collect();
    let input = ScanInput { points: &points, scanner_to_design: case.reported_scanner_pose };
    let result = process_scan(input, &design, &case.plan, &Config::default()).expect("pipeline");
    let flagged: Vec<(u32, Vec<[f64; 2]>)> = result
        .filaments
        .iter()
        .flat_map(|f| {
            f.flags.iter().filter_map(move |flag| match flag {
                FilamentFlag::Discontinuous { edge: Edge::Upper, spans } => Some((f.index, spans.clone())),
                _ => None,
            })
        })
        .collect();
    for fade in &spec.faded_grooves {
        let truth = [fade.start, fade.end];
        let (_, spans) = flagged
            .iter()
            .find(|(index, _)| *index as usize == fade.interlayer)
            .unwrap_or_else(|| panic!("interlayer {} not flagged; flagged: {flagged:?}", fade.interlayer));
        let covered: f64 = spans.iter().map(|s| overlap(*s, truth)).sum();
        assert!(covered >= 0.6 * (truth[1] - truth[0]), "interlayer {}: {spans:?} vs {truth:?}", fade.interlayer);
        let allowed = [fade.start - fade.ramp - 0.02, fade.end + fade.ramp + 0.02];
        let outside: f64 = spans.iter().map(|s| (s[1] - s[0]) - overlap(*s, allowed)).sum();
        assert!(outside <= 0.02, "interlayer {}: {spans:?} reaches beyond {allowed:?}", fade.interlayer);
    }
    let faded: Vec<usize> = spec.faded_grooves.iter().map(|f| f.interlayer).collect();
    let elsewhere: Vec<_> = flagged.iter().filter(|(i, _)| !faded.contains(&(*i as usize))).collect();
    assert!(elsewhere.is_empty(), "interlayers flagged without a fade: {elsewhere:?}");
    // The bridged edge lowers the filament's confidence; clean filaments keep 1.
    for f in &result.filaments {
        let is_faded = faded.contains(&(f.index as usize)) || faded.contains(&(f.index as usize - 1));
        assert_eq!(f.confidence < 1.0, is_faded, "filament {} confidence {}", f.index, f.confidence);
    }
}
