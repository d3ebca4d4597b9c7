//! Tests of whole simulated cases: determinism, labels, geometry of the points, error rates.

use super::*;
use crate::core::plan::PrintPlan;

/// A quick case: the demo wall, coarsely sampled, with exact noise knobs.
fn quick(layers: usize, scans: Vec<usize>) -> WallSpec {
    let mut s = WallSpec::demo();
    s.layers = layers;
    s.scans = scans;
    s.faded_grooves.retain(|f| f.interlayer < layers);
    s.scanner.spacing = 0.003;
    s.scanner.mixed_pixel_fraction = 0.0;
    s.scanner.dropout_patches = 0;
    s.scanner.dropout_fraction = 0.0;
    s.scanner.nan_fraction = 0.0;
    s
}

fn wall_points(case: &SimCase, scan: &SimScan) -> Vec<Point3<f64>> {
    scan.points
        .iter()
        .filter(|p| p[0].is_finite())
        .map(|p| case.true_scanner_pose * Point3::new(p[0] as f64, p[1] as f64, p[2] as f64))
        .collect()
}

fn bits(points: &[[f32; 4]]) -> Vec<[u32; 4]> {
    points.iter().map(|p| p.map(f32::to_bits)).collect()
}

#[test]
fn same_seed_same_case_other_seed_other_case() {
    let spec = quick(6, vec![3, 6]);
    let a = simulate(&spec, 11).expect("simulates");
    let b = simulate(&spec, 11).expect("simulates");
    let c = simulate(&spec, 12).expect("simulates");
    assert_eq!(a.scans.len(), 2);
    for (sa, sb) in a.scans.iter().zip(&b.scans) {
        assert_eq!(bits(&sa.points), bits(&sb.points));
        assert_eq!(sa.labels, sb.labels);
    }
    assert_eq!(a.true_scanner_pose, b.true_scanner_pose);
    assert_ne!(a.scans[1].labels, c.scans[1].labels);
    assert_ne!(bits(&a.scans[1].points), bits(&c.scans[1].points));
}

#[test]
fn labels_are_consistent() {
    let spec = quick(8, vec![2, 5, 8]);
    let case = simulate(&spec, 3).expect("simulates");
    let us = label_us(spec.length);
    for scan in &case.scans {
        let l = &scan.labels;
        assert_eq!(l.frame_id, "wall");
        assert_eq!(l.stamp_ns, scan.stamp_ns);
        assert_eq!(l.face.size, Some([spec.length, case.design_max[2]]));
        assert_eq!(l.filaments.len(), scan.printed_layers);
        for (i, f) in l.filaments.iter().enumerate() {
            assert_eq!(f.index as usize, i + 1);
            assert_eq!(f.lower.len(), us.len());
            assert_eq!(f.upper.len(), us.len());
            for (j, (lo, up)) in f.lower.iter().zip(&f.upper).enumerate() {
                assert_eq!(lo[0], us[j]);
                assert_eq!(up[0], us[j]);
                assert!(up[1] > lo[1] + 0.01, "filament {} at u {}: {} <= {}", f.index, lo[0], up[1], lo[1]);
            }
            if i == 0 {
                assert!(f.lower.iter().all(|p| p[1] == 0.0));
            } else {
                assert_eq!(f.lower, l.filaments[i - 1].upper);
            }
        }
    }
    // The same wall in every scan: shared filaments are identical.
    assert_eq!(case.scans[0].labels.filaments[..], case.scans[2].labels.filaments[..2]);
    assert_eq!(us[0], 0.0);
    assert_eq!(us[us.len() - 1], spec.length);
}

#[test]
fn face_points_lie_on_the_labelled_surface() {
    let spec = quick(6, vec![]);
    let (case, model) = simulate_with_model(&spec, 5).expect("simulates");
    let scan = &case.scans[0];
    let n = scan.printed_layers;
    let (mut sum, mut sum_sq, mut count) = (0.0, 0.0, 0usize);
    for p in wall_points(&case, scan) {
        if p.y.abs() > 0.03 || p.x < 0.005 || p.x > spec.length - 0.005 || p.z < 0.005 {
            continue;
        }
        let top = model.top(p.x, n);
        assert!(p.z < top + 0.003, "point {p} above the material top {top}");
        if p.z > top - 0.03 {
            continue;
        }
        let residual = p.y + model.protrusion(p.x, p.z, n);
        assert!(residual.abs() < 6.0 * spec.scanner.range_noise + 2e-4, "point {p}: residual {residual}");
        sum += residual;
        sum_sq += residual * residual;
        count += 1;
    }
    let expected = spec.length * model.boundaries.min_of(n) / (spec.scanner.spacing * spec.scanner.spacing);
    assert!(count as f64 > 0.6 * expected, "{count} face points, expected about {expected}");
    let mean = sum / count as f64;
    let std = (sum_sq / count as f64 - mean * mean).sqrt();
    assert!(mean.abs() < 0.2 * spec.scanner.range_noise, "mean residual {mean}");
    assert!((std / spec.scanner.range_noise - 1.0).abs() < 0.2, "residual std {std}");
}

#[test]
fn a_wide_laser_spot_fills_the_grooves_it_straddles() {
    // Mean residual against the ideal surface within 2 mm of the interlayers: about 0 for a
    // point-like beam; a 10 mm spot averages each groove bottom with its flanks, so the
    // measured surface lies in front of the groove's bottom (it protrudes more).
    let groove_residual = |diameter: f64| {
        let mut spec = quick(6, vec![]);
        spec.scanner.beam_diameter = diameter;
        spec.scanner.range_noise = 1e-5;
        let (case, model) = simulate_with_model(&spec, 5).expect("simulates");
        let scan = &case.scans[0];
        let n = scan.printed_layers;
        let (mut sum, mut count) = (0.0, 0usize);
        for p in wall_points(&case, scan) {
            if p.y.abs() > 0.03 || p.x < 0.02 || p.x > spec.length - 0.02 {
                continue;
            }
            if (1..n).any(|k| (p.z - model.boundaries.at(k, p.x)).abs() < 0.002) {
                sum += p.y + model.protrusion(p.x, p.z, n);
                count += 1;
            }
        }
        assert!(count > 500, "{count} groove points");
        sum / count as f64
    };
    let (point, spot) = (groove_residual(0.0), groove_residual(0.01));
    assert!(point.abs() < 0.05e-3, "point beam: {point}");
    assert!(spot < -0.2e-3, "10 mm spot: {spot}");
}

#[test]
fn nan_and_dropout_fractions_are_as_configured() {
    let base = quick(6, vec![]);
    let clean = simulate(&base, 9).expect("simulates").scans.remove(0).points;
    assert!(clean.iter().all(|p| p[0].is_finite()));
    let mut noisy = base.clone();
    noisy.scanner.dropout_fraction = 0.1;
    noisy.scanner.nan_fraction = 0.05;
    let points = simulate(&noisy, 9).expect("simulates").scans.remove(0).points;
    let returns = clean.len() as f64;
    let kept = points.len() as f64 / returns;
    let sigma = (0.1 * 0.9 / returns).sqrt();
    assert!((kept - 0.9).abs() < 4.0 * sigma, "kept {kept}");
    let nan = points.iter().filter(|p| p.iter().take(3).all(|v| v.is_nan())).count() as f64 / points.len() as f64;
    let sigma = (0.05 * 0.95 / points.len() as f64).sqrt();
    assert!((nan - 0.05).abs() < 4.0 * sigma, "nan fraction {nan}");
    assert!(points.iter().all(|p| p.iter().take(3).all(|v| v.is_nan()) || p.iter().all(|v| v.is_finite())));

    let mut patched = base.clone();
    patched.scanner.dropout_patches = 3;
    patched.scanner.dropout_patch_radius = 0.03;
    let lost = clean.len() - simulate(&patched, 9).expect("simulates").scans.remove(0).points.len();
    let one_patch = std::f64::consts::PI * 0.03f64.powi(2) / base.scanner.spacing.powi(2);
    assert!(lost as f64 > 1.5 * one_patch && (lost as f64) < 3.5 * one_patch, "lost {lost}, one patch {one_patch}");
}

#[test]
fn in_progress_scan_has_nothing_above_its_material_top() {
    let spec = quick(8, vec![3, 8]);
    let (case, model) = simulate_with_model(&spec, 2).expect("simulates");
    let partial = &case.scans[0];
    assert_eq!(partial.printed_layers, 3);
    let mut near_top = 0;
    for p in wall_points(&case, partial) {
        if p.y > -0.03 && p.y < spec.thickness && p.x > 0.0 && p.x < spec.length {
            let top = model.top(p.x, 3);
            assert!(p.z < top + 0.003, "point {p} above the 3-layer top {top}");
            near_top += usize::from(p.z > top - 0.01);
        }
    }
    assert!(near_top > 0, "the top of the partial wall is seen");
    let full = wall_points(&case, &case.scans[1]);
    let above = |pts: &[Point3<f64>]| pts.iter().filter(|p| p.y.abs() < 0.03 && p.z > model.top(p.x, 3) + 0.01).count();
    assert!(above(&full) > 100 * above(&wall_points(&case, partial)).max(1));
}

#[test]
fn path_plan_and_poses_fit_together() {
    let mut spec = quick(6, vec![]);
    spec.planned_variation = 0.2;
    spec.scanner.misregistration_angle = 0.3_f64.to_radians();
    spec.scanner.misregistration_offset = 0.002;
    let case = simulate(&spec, 4).expect("simulates");
    assert_eq!(case.path.len(), 6 * PATH_POSES_PER_LAYER);
    let z: Vec<f64> = case.path.iter().map(|p| p[2]).collect();
    let plan = PrintPlan::from_path_heights(&z, 0.005).expect("plan");
    assert_eq!(plan.layer_count(), case.plan.layer_count());
    assert!(plan.layer_tops.iter().zip(&case.plan.layer_tops).all(|(a, b)| (a - b).abs() < 1e-12));
    assert_eq!(case.design_max[2], case.plan.layer_tops[5]);
    let heights: Vec<f64> = (0..6).map(|k| plan.layer_height(k) / spec.layer_height).collect();
    assert!(
        heights.iter().all(|h| (0.8 - 1e-9..=1.2 + 1e-9).contains(h)) && heights.iter().any(|h| (h - 1.0).abs() > 0.02)
    );
    let (t, r) = (&case.true_scanner_pose, &case.reported_scanner_pose);
    let angle = t.rotation.angle_to(&r.rotation);
    assert!((angle - spec.scanner.misregistration_angle).abs() < 1e-9, "angle {angle}");
    let shift = (r.translation.vector - t.translation.vector).norm();
    assert!((shift - 0.002).abs() < 1e-9, "shift {shift}");
    // The scanner looks at the face from the front.
    assert!(t.translation.vector.y < -1.0);
}

#[test]
fn path_reference_puts_the_path_z_where_it_says() {
    let mut spec = quick(5, vec![]);
    spec.planned_variation = 0.2;
    spec.scanner.spacing = 0.01;
    let tops = simulate(&spec, 8).expect("simulates").plan.layer_tops;
    for (reference, expected) in [
        (PathReference::Top, tops.clone()),
        (PathReference::Centre, (0..5).map(|k| 0.5 * (tops[k] + if k == 0 { 0.0 } else { tops[k - 1] })).collect()),
        (PathReference::Standoff(0.1), tops.iter().map(|t| t + 0.1).collect()),
    ] {
        spec.path_reference = reference;
        let case = simulate(&spec, 8).expect("simulates");
        // The wall is the same; only the path moves.
        assert_eq!(case.plan.layer_tops, tops);
        for (k, want) in expected.iter().enumerate() {
            let poses = &case.path[k * PATH_POSES_PER_LAYER..(k + 1) * PATH_POSES_PER_LAYER];
            assert!(poses.iter().all(|p| (p[2] - want).abs() < 1e-12), "{reference:?} layer {k}: {poses:?}");
            assert!((case.path_z_offsets[k] - (want - tops[k])).abs() < 1e-12);
        }
        let plan = case.path_plan(0.005).expect("plan");
        assert_eq!(plan.layer_count(), 5, "{reference:?}");
        assert!(plan.layer_tops.iter().zip(&expected).all(|(a, b)| (a - b).abs() < 1e-12), "{reference:?}");
    }
}

#[test]
fn bed_plate_lifts_the_wall_off_the_floor() {
    let mut spec = quick(4, vec![]);
    spec.scanner.spacing = 0.004;
    spec.scanner.height = 0.5;
    spec.scanner.range_noise = 1e-4;
    spec.scene.clutter_boxes = 0;
    spec.scanner.fov_margin = 0.4;
    let plate = BedPlate { thickness: 0.03, margin: 0.1 };
    spec.bed_plate = Some(plate);
    let case = simulate(&spec, 3).expect("simulates");
    let (mut on_plate, mut on_floor) = (0, 0);
    for p in wall_points(&case, &case.scans[0]) {
        let in_front = p.x > 0.02 && p.x < spec.length - 0.02;
        if in_front && p.y < -0.02 && p.y > -plate.margin + 0.02 {
            assert!(p.z.abs() < 0.002, "point {p} in front of the wall is not on the plate top");
            on_plate += 1;
        }
        if in_front && p.y < -plate.margin - 0.05 && p.z < 0.1 {
            assert!((p.z + plate.thickness).abs() < 0.002, "point {p} beyond the plate is not on the floor");
            on_floor += 1;
        }
    }
    assert!(on_plate > 100 && on_floor > 100, "plate {on_plate}, floor {on_floor}");
    // The wall itself is the same as without a plate.
    spec.bed_plate = None;
    assert_eq!(simulate(&spec, 3).expect("simulates").scans[0].labels, case.scans[0].labels);
}

#[test]
fn an_occluder_hides_the_face_behind_it_and_shows_itself() {
    let mut spec = quick(4, vec![]);
    spec.scanner.spacing = 0.004;
    spec.scanner.range_noise = 1e-4;
    spec.scene.clutter_boxes = 0;
    // A bar 20 mm thick lying 30 mm in front of the face, across the middle fifth, at 10 cm.
    let x = [0.4 * spec.length, 0.6 * spec.length];
    let bar = Occluder { min: [x[0], -0.05, 0.1], max: [x[1], -0.03, 0.12] };
    spec.scene.occluders = vec![bar];
    let case = simulate(&spec, 3).expect("simulates");
    let (mut on_bar, mut behind) = (0, 0);
    let eye = case.true_scanner_pose.translation.vector;
    for p in wall_points(&case, &case.scans[0]) {
        let on_front = p.x > x[0] + 0.01 && p.x < x[1] - 0.01 && p.z > 0.102 && p.z < 0.118;
        if on_front && (p.y + 0.05).abs() < 0.002 {
            on_bar += 1;
        }
        // A face point whose ray from the scanner crosses the bar's middle plane inside it.
        if p.y > -0.01 {
            let t = (-0.04 - eye.y) / (p.y - eye.y);
            let q = eye + t * (p.coords - eye);
            if q.x > x[0] + 0.002 && q.x < x[1] - 0.002 && q.z > 0.102 && q.z < 0.118 {
                behind += 1;
            }
        }
    }
    assert!(on_bar > 10 && behind == 0, "on the bar {on_bar}, on the face behind it {behind}");
    // The labels are the wall's, whatever hides it.
    spec.scene.occluders.clear();
    assert_eq!(simulate(&spec, 3).expect("simulates").scans[0].labels, case.scans[0].labels);
    // An occluder must stand between the scanner and the face.
    spec.scene.occluders = vec![Occluder { min: [0.0, -0.01, 0.0], max: [0.1, 0.01, 0.1] }];
    assert!(simulate(&spec, 3).is_err());
}

#[test]
fn hidden_layers_are_labelled_with_zero_confidence() {
    let mut spec = quick(4, vec![]);
    spec.scanner.spacing = 0.01;
    let visible = simulate(&spec, 1).expect("simulates");
    assert!(visible.scans[0].labels.filaments.iter().all(|f| f.confidence.is_none()) && !visible.hidden_layers);
    spec.hidden_layers = true;
    let hidden = simulate(&spec, 1).expect("simulates");
    assert!(hidden.hidden_layers);
    assert!(hidden.scans[0].labels.filaments.iter().all(|f| f.confidence == Some(0.0)));
    assert_eq!(hidden.scans[0].labels.filaments.len(), 4);
}

#[test]
fn bad_specs_are_errors_not_panics() {
    let mut s = quick(6, vec![]);
    s.scanner.spacing = 0.0;
    assert!(matches!(simulate(&s, 1), Err(SimError::Invalid { name: "scanner.spacing", .. })));
    let mut s = quick(6, vec![]);
    s.length = f64::NAN;
    assert!(simulate(&s, 1).is_err());
    let mut s = quick(6, vec![7]);
    s.layers = 6;
    assert!(matches!(simulate(&s, 1), Err(SimError::Invalid { name: "scans", .. })));
    let mut s = quick(6, vec![]);
    s.scanner.spacing = 1e-4;
    s.length = 20.0;
    assert!(simulate(&s, 1).is_err());
}

/// Timing of the paper wall (run with `--ignored --nocapture`); informative only.
#[test]
#[ignore]
fn paper_wall_timing() {
    let start = std::time::Instant::now();
    let case = simulate(&WallSpec::paper(), 1).expect("simulates");
    println!("paper: {} points in {:?}", case.scans[0].points.len(), start.elapsed());
}

#[test]
#[ignore]
fn scratch_render() {
    for spec in [WallSpec::paper(), WallSpec::demo(), presets::sag_and_bulking(), presets::faded()] {
        let (case, model) = simulate_with_model(&spec, 1).expect("simulates");
        let scan = &case.scans[0];
        let px = 0.001;
        let h = case.design_max[2] + 0.1;
        let (w, hh) = ((spec.length / px) as u32 + 1, (h / px) as u32 + 1);
        let mut img = image::GrayImage::new(w, hh);
        let mut counts = std::collections::BTreeMap::new();
        let pts = wall_points(&case, scan);
        for p in &pts {
            if p.y.abs() < 0.05 && p.x >= 0.0 && p.x < spec.length && p.z >= 0.0 && p.z < h {
                let v = ((-p.y + 0.01) / 0.025 * 255.0).clamp(0.0, 255.0) as u8;
                img.put_pixel((p.x / px) as u32, hh - 1 - (p.z / px) as u32, image::Luma([v]));
            }
            let key = if p.y.abs() < 0.05 {
                "face"
            } else if p.z.abs() < 0.01 {
                "floor"
            } else {
                "other"
            };
            *counts.entry(key).or_insert(0) += 1;
        }
        img.save(format!("/tmp/sim_{}.png", spec.name)).expect("save");
        println!(
            "{} {} pts {:?} s range {} {} slopes {} {}",
            spec.name,
            scan.points.len(),
            counts,
            model.s_min,
            model.s_max,
            model.slope_x,
            model.slope_z
        );
    }
}
