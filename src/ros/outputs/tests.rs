use super::*;
use crate::msgs::filament_qc::LayerQuality as LQ;
use crate::msgs::visualization_msgs::Marker;

fn plan4() -> PrintPlan {
    PrintPlan { layer_tops: vec![0.05, 0.10, 0.15, 0.20] }
}

fn hdr() -> Header {
    header(Time { sec: 12, nanosec: 34 }, "wall")
}

#[test]
fn filaments_are_placed_in_the_design_frame() {
    let points = [[0.5f32, -0.002, 0.07], [0.5, -0.004, 0.08]];
    let o = crate::ros::synthetic::outcome(&points, &crate::geometry::Pose::identity(), &plan4());
    let fa = filament_array(&o, &hdr());
    assert_eq!(fa.header, hdr());
    assert_eq!(fa.filaments.len(), 4);
    let f2 = &fa.filaments[1];
    assert_eq!(f2.index, 2);
    assert!((f2.deviation_mean - 0.003).abs() < 1e-6, "{}", f2.deviation_mean);
    assert_eq!(f2.lower[0], Point { x: 0.0, y: 0.0, z: 0.05 });
    assert_eq!(f2.upper[1], Point { x: 1.0, y: 0.0, z: 0.10 });
}

#[test]
fn missing_interlayer_flags_the_merged_and_the_missing_layer() {
    let mut o = crate::ros::synthetic::outcome(&[], &crate::geometry::Pose::identity(), &plan4());
    // Drop the line between layers 2 and 3 (planned interlayer 1) and merge their filaments.
    o.lines.remove(1);
    let merged_upper = o.filaments[2].upper.clone();
    o.filaments.remove(2);
    o.filaments[1].upper = merged_upper;
    o.filaments[1].measures.mean_thickness = 0.10;
    for f in &mut o.filaments {
        f.measures.coverage = 1.0;
    }
    let tol = crate::config::QualityConfig::default();
    let q = quality_report(&o, &plan4(), &tol, &hdr());
    assert_eq!((q.planned_layers, q.measured_layers), (4, 3));
    let flags: Vec<u16> = q.layers.iter().map(|l| l.flags).collect();
    assert_eq!(flags, vec![0, LQ::FLAG_NOT_FOUND, LQ::FLAG_THICKNESS, 0]);
    assert!(q.layers[1].measured_top.is_nan());
    assert!((q.layers[2].thickness_error - 0.05).abs() < 1e-12);
    assert!(q.layers[2].top_error.abs() < 1e-12);
    assert_eq!(q.flags, LQ::FLAG_NOT_FOUND | LQ::FLAG_THICKNESS);
}

#[test]
fn deviation_and_coverage_tolerances_flag_layers() {
    let mut o = crate::ros::synthetic::outcome(&[], &crate::geometry::Pose::identity(), &plan4());
    o.filaments[0].measures.deviation_mean = -0.02;
    o.filaments[0].measures.coverage = 1.0;
    o.filaments[3].measures.coverage = 0.2;
    o.filaments[3].measures.deviation_mean = 0.0;
    let q = quality_report(&o, &plan4(), &crate::config::QualityConfig::default(), &hdr());
    assert_eq!(q.layers[0].flags, LQ::FLAG_DEVIATION);
    assert_eq!(q.layers[3].flags, LQ::FLAG_LOW_COVERAGE);
}

#[test]
fn unprinted_layers_are_not_defects() {
    let mut o = crate::ros::synthetic::outcome(&[], &crate::geometry::Pose::identity(), &plan4());
    for f in &mut o.filaments {
        f.measures.coverage = 1.0;
    }
    let plan = PrintPlan { layer_tops: vec![0.05, 0.10, 0.15, 0.20, 0.25, 0.30] };
    let q = quality_report(&o, &plan, &crate::config::QualityConfig::default(), &hdr());
    assert_eq!(q.layers[4].flags, 0);
    assert_eq!(q.layers[5].flags, 0);
    assert_eq!(q.flags, 0);
}

#[test]
fn markers_start_with_deleteall_and_label_each_filament() {
    let o = crate::ros::synthetic::outcome(&[], &crate::geometry::Pose::identity(), &plan4());
    let q = quality_report(&o, &plan4(), &crate::config::QualityConfig::default(), &hdr());
    let m = markers(&o, Some(&q), &hdr());
    assert_eq!(m.markers[0].action, Marker::DELETEALL);
    let lines: Vec<_> = m.markers.iter().filter(|m| m.ns == "interlayers").collect();
    let labels: Vec<_> = m.markers.iter().filter(|m| m.ns == "labels").collect();
    assert_eq!((lines.len(), labels.len()), (3, 4));
    assert!(lines.iter().all(|l| l.type_ == Marker::LINE_STRIP && l.points.len() == 2 && l.header == hdr()));
    assert!((lines[0].points[0].z - 0.05).abs() < 1e-12);
    assert!(labels[1].text.starts_with("#2 50.0 mm"), "{}", labels[1].text);
    // Ids are unique per namespace, so RViz keeps every marker.
    let mut ids: Vec<(String, i32)> = m.markers.iter().skip(1).map(|m| (m.ns.clone(), m.id)).collect();
    ids.sort();
    ids.dedup();
    assert_eq!(ids.len(), m.markers.len() - 1);
}

#[test]
fn deviation_image_is_32fc1_row_major() {
    let map = image::ImageBuffer::from_fn(3, 2, |x, y| {
        image::Luma([if (x, y) == (1, 1) { f32::NAN } else { x as f32 + 10.0 * y as f32 }])
    });
    let img = deviation_image(&map, &hdr());
    assert_eq!((img.width, img.height, img.step, img.encoding.as_str()), (3, 2, 12, "32FC1"));
    let at = |x: usize, y: usize| f32::from_le_bytes(img.data[y * 12 + x * 4..][..4].try_into().expect("4"));
    assert_eq!(at(2, 0), 2.0);
    assert_eq!(at(0, 1), 10.0);
    assert!(at(1, 1).is_nan());
}
