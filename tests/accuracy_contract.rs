//! What the default method promises beyond one simulator's figures, each on walls of the
//! randomised suite's tuning seeds (a small seeded set; the report seeds are for the bench):
//! - where the path's z sits on a layer does not move the interlayers (auto reference);
//! - a wall without layered relief yields no confident filament, and says why;
//! - the per-point sigmas are calibrated: most boundary columns lie within 2 sigma;
//! - lopsided grooves, whose deepest points one by one are too noisy to place, are placed by
//!   the wall's grooves together;
//! - a hose lying in front of the face, inside the C2M crop, is masked, not measured;
//! - an interlayer refined onto its neighbour's groove is placed by the plan instead;
//! - a bar hanging less than two layers above an unfinished wall is not the wall's top;
//! - asked to (`raster.pixel_spacing_fraction`), a sparse scan's map gets a coarser pixel,
//!   and the paper method's never.

use filament_qc::bench::accuracy::{prepare, score_scan, ScanScore};
use filament_qc::core::config::Config;
use filament_qc::core::pipeline::{process_scan, InterlayerLine, ScanInput};
use filament_qc::core::plan::PrintPlan;
use filament_qc::eval::Calibration;
use filament_qc::sim::{self, Phenomenon, WallSpec};

/// The first scan of a wall of the randomised suite, through `config`, scored.
fn first_scan(phenomenon: Phenomenon, seed: u64, config: &Config) -> ScanScore {
    let case = sim::simulate(&WallSpec::randomised(phenomenon, seed), seed).expect("simulate");
    let prepared = prepare(&case, config).expect("prepare");
    score_scan(&case, &case.scans[0], &prepared, config).expect("score")
}

/// Boundary errors, mm, sorted.
fn sorted_errors(score: &ScanScore) -> Vec<f64> {
    let mut errors = score.boundary_mm.clone();
    errors.sort_by(f64::total_cmp);
    errors
}

fn lines_with_plan(case: &sim::SimCase, plan: &PrintPlan, config: &Config) -> Vec<InterlayerLine> {
    let prepared = prepare(case, config).expect("prepare");
    let scan = &case.scans[0];
    let points: Vec<[f32; 3]> = scan.points.iter().filter(|p| p[0].is_finite()).map(|p| [p[0], p[1], p[2]]).collect();
    let input = ScanInput { points: &points, scanner_to_design: case.reported_scanner_pose };
    process_scan(input, &prepared.design, plan, config).expect("process").lines
}

fn v_at(line: &InterlayerLine, u: f64) -> f64 {
    filament_qc::core::geometry::polyline_at(&line.polyline, u)
}

#[test]
fn a_shifted_or_raised_path_moves_no_interlayer() {
    let config = Config::default();
    let case = sim::simulate(&WallSpec::randomised(Phenomenon::Baseline, 2), 2).expect("simulate");
    let plan = prepare(&case, &config).expect("prepare").plan;
    let step = plan.nominal_step();
    let reference = lines_with_plan(&case, &plan, &config);
    assert!(reference.len() >= 5, "{} lines", reference.len());
    let width = reference[0].polyline.last().expect("points")[0];
    for shift in [0.5 * step, -0.5 * step, 0.1] {
        let moved = PrintPlan { layer_tops: plan.layer_tops.iter().map(|z| z + shift).collect() };
        let lines = lines_with_plan(&case, &moved, &config);
        assert_eq!(lines.len(), reference.len(), "path shifted by {shift} m");
        for (a, b) in reference.iter().zip(&lines) {
            let mut d: Vec<f64> =
                (0..100).map(|i| (i as f64 + 0.5) / 100.0 * width).map(|u| (v_at(a, u) - v_at(b, u)).abs()).collect();
            d.sort_by(f64::total_cmp);
            assert!(
                d[50] <= 0.0005,
                "path shifted by {shift} m moved interlayer {} by {:.2} mm",
                a.boundary,
                d[50] * 1e3
            );
        }
    }
}

#[test]
fn a_wall_without_relief_gives_no_confident_filament() {
    let config = Config::default();
    let mut processed = 0;
    for seed in 1..=3 {
        let score = first_scan(Phenomenon::NoRelief, seed, &config);
        if score.failed {
            continue;
        }
        processed += 1;
        assert!(!score.confidences.is_empty(), "seed {seed}: nothing reported");
        assert!(score.confidences.iter().all(|&c| c <= 0.2), "seed {seed}: {:?}", score.confidences);
        assert!(
            score.warnings.iter().any(|w| w.contains("no layered relief")),
            "seed {seed}: no warning says why: {:?}",
            score.warnings
        );
    }
    assert!(processed >= 2, "only {processed} of 3 flat walls were processed at all");
    // A scan far below the sampling limit is refused, and says it is too sparse.
    let score = first_scan(Phenomenon::Undersampled, 1, &config);
    assert!(
        score.failed && score.warnings.iter().any(|w| w.contains("too sparse to resolve layers")),
        "{:?}",
        score.warnings
    );
    // ... while on a printed wall the confidences stay high.
    let mut c = first_scan(Phenomenon::Baseline, 1, &config).confidences;
    c.sort_by(f64::total_cmp);
    assert!(c[c.len() / 2] >= 0.8, "{c:?}");
}

#[test]
fn boundary_sigmas_are_calibrated_on_a_small_seeded_set() {
    let config = Config::default();
    let mut calibration = Calibration::default();
    for (phenomenon, seed) in [(Phenomenon::Baseline, 3), (Phenomenon::Texture, 4), (Phenomenon::Sag, 5)] {
        let case = sim::simulate(&WallSpec::randomised(phenomenon, seed), seed).expect("simulate");
        let prepared = prepare(&case, &config).expect("prepare");
        for scan in &case.scans {
            calibration.extend(&score_scan(&case, scan, &prepared, &config).expect("score").calibration);
        }
    }
    let within = calibration.fraction_within(2.0).expect("samples");
    let sigma = calibration.median_sigma_mm().expect("samples");
    assert!((0.85..=0.98).contains(&within), "within 2 sigma: {:.1} %", within * 100.0);
    assert!(sigma <= 3.0, "median sigma {sigma:.2} mm");
}

#[test]
fn lopsided_grooves_are_placed_by_the_whole_wall() {
    // Tuning walls where each groove's deepest point stands less than two of its own sigmas
    // from its flank midpoint: judged one by one, most interlayers stayed at the flank
    // midpoint, 1.65 and 2.36 mm off (median), with 60 and 41 % of columns within 2 sigma;
    // together, 0.31 mm and 95 and 94 %.
    let config = Config::default();
    for seed in [7, 8] {
        let score = first_scan(Phenomenon::SkewedGroove, seed, &config);
        let errors = sorted_errors(&score);
        let median = errors[errors.len() / 2];
        assert!(median <= 0.6, "seed {seed}: boundary error median {median:.2} mm");
        let within = score.calibration.fraction_within(2.0).expect("samples");
        assert!(within >= 0.85, "seed {seed}: within 2 sigma {:.1} %", within * 100.0);
    }
}

#[test]
fn a_hose_in_front_of_the_face_is_masked_not_measured() {
    // Tuning wall occluded #2: a bar 34 mm thick lying 16 mm in front of the face across
    // interlayers 11 and 12, and a post. Taken for material, it moved those interlayers by 8.0
    // and 5.4 mm (median) and the wall's p95 was 8.3 mm.
    let config = Config::default();
    let score = first_scan(Phenomenon::Occluded, 2, &config);
    let errors = sorted_errors(&score);
    let p95 = errors[errors.len() * 95 / 100];
    assert!(p95 <= 3.0, "boundary error p95 {p95:.2} mm");
    // Its height above the wall lies between the gap behind it and its front.
    let proud = score.warnings.iter().find(|w| w.contains("1 object(s) in front of the face")).and_then(|w| {
        let before = w.split(" mm proud").next()?;
        before.rsplit(' ').next()?.parse::<f64>().ok()
    });
    assert!(proud.is_some_and(|mm| (16.0..=50.0).contains(&mm)), "{:?}", score.warnings);
    // A clean wall says nothing of the kind.
    let score = first_scan(Phenomenon::Baseline, 1, &config);
    assert!(!score.warnings.iter().any(|w| w.contains("in front of the face")), "{:?}", score.warnings);
}

#[test]
fn a_step_between_beads_leaves_the_interlayer_in_its_groove() {
    // Tuning wall stepped_layers #9: beads standing 5 mm apart (std) with the step within a
    // groove's width of each interlayer. Where a step was more than its groove was deep, the
    // groove's centre landed on the lower bead at the step's foot: interlayers 14/15 and 18/19
    // 17 mm off with a 0.2 mm sigma, the wall's p95 16.8 mm.
    let config = Config::default();
    let score = first_scan(Phenomenon::SteppedLayers, 9, &config);
    let errors = sorted_errors(&score);
    let (p95, max) = (errors[errors.len() * 95 / 100], errors[errors.len() - 1]);
    // Now 0.87 and 1.92 mm.
    assert!(p95 <= 2.0 && max <= 5.0, "boundary error p95 {p95:.2} mm, max {max:.2} mm");
}

#[test]
fn an_interlayer_drawn_onto_its_neighbour_s_groove_is_placed_by_the_plan() {
    // Tuning wall combined #19 (stepped, sparse, flat-bottomed grooves): the profile put
    // interlayer 6 on a texture trough 20 mm below its groove, and the refinement followed the
    // strongest groove within reach, interlayer 5's. Filament 6 came out 0.5 mm thick and
    // filaments 6 and 7 were missed (IoU 0.711, p95 33.9 mm).
    let config = Config::default();
    let score = first_scan(Phenomenon::Combined, 19, &config);
    assert_eq!((score.detected, score.spurious), (score.labelled, 0), "{:?}", score.warnings);
    let errors = sorted_errors(&score);
    let p95 = errors[errors.len() * 95 / 100];
    // Now 3.7 mm.
    assert!(p95 <= 6.0, "boundary error p95 {p95:.2} mm");
    assert!(score.warnings.iter().any(|w| w.contains("6 onto 5")), "{:?}", score.warnings);
    // A clean wall says nothing of the kind.
    let score = first_scan(Phenomenon::Baseline, 1, &config);
    assert!(!score.warnings.iter().any(|w| w.contains("onto the groove")), "{:?}", score.warnings);
}

#[test]
fn a_bar_held_a_layer_above_the_wall_is_not_its_top() {
    // Tuning wall combined #20, second scan (16 of 24 layers printed, 61 mm each): a bar 16-42
    // mm in front of the face hangs 112 mm above the material, less than the two planned
    // layers a void must exceed to end the wall, and was taken for its top: 18 filaments, 2
    // of them spurious.
    let config = Config::default();
    let case = sim::simulate(&WallSpec::randomised(Phenomenon::Combined, 20), 20).expect("simulate");
    let prepared = prepare(&case, &config).expect("prepare");
    let score = score_scan(&case, &case.scans[1], &prepared, &config).expect("score");
    assert_eq!((score.detected, score.spurious), (score.labelled, 0), "{:?}", score.warnings);
    assert!(
        score.warnings.iter().any(|w| w.contains("void above the material's top and standing +")),
        "{:?}",
        score.warnings
    );
}

#[test]
fn a_registered_cloud_gives_the_same_interlayers_once_told_its_viewpoint() {
    // The scan's points already in the design frame, as a registered or merged cloud is
    // published: its frame's origin is not where the scanner stood.
    let config = Config::default();
    let case = sim::simulate(&WallSpec::randomised(Phenomenon::Baseline, 2), 2).expect("simulate");
    let prepared = prepare(&case, &config).expect("prepare");
    let pose = case.reported_scanner_pose;
    let reference = lines_with_plan(&case, &prepared.plan, &config);
    let points: Vec<[f32; 3]> = case.scans[0]
        .points
        .iter()
        .filter(|p| p[0].is_finite())
        .map(|p| {
            let q = pose.transform_point(&nalgebra::Point3::new(p[0] as f64, p[1] as f64, p[2] as f64));
            [q.x as f32, q.y as f32, q.z as f32]
        })
        .collect();
    let identity = filament_qc::core::geometry::Pose::identity();
    let registered = || ScanInput { points: &points, scanner_to_design: identity };
    // Taken as the scanner, the design frame's origin sees no face, and the error says what to set.
    let err = process_scan(registered(), &prepared.design, &prepared.plan, &config).expect_err("no face");
    assert!(err.to_string().contains("frames.viewpoint"), "{err}");
    let mut told = config.clone();
    let at = pose.translation.vector;
    told.frames.viewpoint = vec![at.x, at.y, at.z];
    let lines = process_scan(registered(), &prepared.design, &prepared.plan, &told).expect("process").lines;
    assert_eq!(lines.len(), reference.len());
    let width = reference[0].polyline.last().expect("points")[0];
    for (a, b) in reference.iter().zip(&lines) {
        let worst = (0..100)
            .map(|i| (i as f64 + 0.5) / 100.0 * width)
            .map(|u| (v_at(a, u) - v_at(b, u)).abs())
            .fold(0.0, f64::max);
        assert!(worst <= 1e-4, "interlayer {} moved by up to {:.3} mm", a.boundary, worst * 1e3);
    }
}

#[test]
fn a_sparse_scan_gets_a_coarser_pixel_when_asked_and_the_paper_method_never() {
    // Tuning wall noisy_sparse #3: about 4.7 mm spacing. Asked for a pixel of half the spacing,
    // the profile method's map has about that pixel and still finds every filament; the paper
    // method keeps its 1 mm grid.
    let spec = WallSpec::randomised(Phenomenon::NoisySparse, 3);
    let case = sim::simulate(&spec, 3).expect("simulate");
    let scan = &case.scans[0];
    let points: Vec<[f32; 3]> = scan.points.iter().filter(|p| p[0].is_finite()).map(|p| [p[0], p[1], p[2]]).collect();
    let input = || ScanInput { points: &points, scanner_to_design: case.reported_scanner_pose };
    let mut config = Config::default();
    config.raster.pixel_spacing_fraction = 0.5;
    let prepared = prepare(&case, &config).expect("prepare");
    let profile = process_scan(input(), &prepared.design, &prepared.plan, &config).expect("profile");
    let spacing = profile.map.sampling.mean_spacing;
    let px = profile.map.pixel_size;
    assert!(spacing > 0.004, "spacing {spacing}");
    assert!((px / (0.5 * spacing) - 1.0).abs() < 0.15, "pixel {px} for spacing {spacing}");
    assert_eq!(profile.lines.len(), spec.layers - 1, "{:?}", profile.warnings);
    config.method = filament_qc::core::config::Method::Paper;
    let paper = process_scan(input(), &prepared.design, &prepared.plan, &config).expect("paper");
    assert_eq!(paper.map.pixel_size, config.raster.pixel_size);
}
