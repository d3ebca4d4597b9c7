//! The node's messages ([`crate::msgs::outputs`]) on the synthetic stand-in for the pipeline.

use crate::core::pipeline::model::LayerFlags;
use crate::core::plan::PrintPlan;
use crate::msgs::filament_qc::LayerQuality as LQ;
use crate::msgs::geometry_msgs::Point;
use crate::msgs::outputs::*;
use crate::msgs::std_msgs::Header;
use crate::msgs::visualization_msgs::Marker;

fn plan4() -> PrintPlan {
    PrintPlan { layer_tops: vec![0.05, 0.10, 0.15, 0.20] }
}

fn hdr() -> Header {
    Header::new(crate::msgs::builtin_interfaces::Time { sec: 12, nanosec: 34 }, "wall")
}

#[test]
fn filaments_are_placed_in_the_design_frame() {
    let points = [[0.5f32, -0.002, 0.07], [0.5, -0.004, 0.08]];
    let o = crate::ros::synthetic::outcome(&points, &crate::core::geometry::Pose::identity(), &plan4());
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
fn quality_is_the_cores_converted_field_by_field() {
    let mut o = crate::ros::synthetic::outcome(&[], &crate::core::geometry::Pose::identity(), &plan4());
    // Every core flag reaches the message as the .msg constant of the same name.
    let all = LayerFlags::ALL.iter().fold(LayerFlags::NONE, |acc, (f, _)| acc | *f);
    o.quality.layers[1].flags = all;
    o.quality.flags = all;
    o.quality.layers[2].measured_top = 0.123;
    let tol = crate::core::config::QualityConfig::default();
    let q = quality_report(&o, &tol, &hdr());
    let msg_all = LQ::FLAG_NOT_FOUND
        | LQ::FLAG_THICKNESS
        | LQ::FLAG_HEIGHT
        | LQ::FLAG_DEVIATION
        | LQ::FLAG_LOW_COVERAGE
        | LQ::FLAG_DISCONTINUOUS
        | LQ::FLAG_BULGING;
    assert_eq!((q.layers[1].flags, q.flags), (msg_all, msg_all));
    assert_eq!(q.layers[2].measured_top, 0.123);
    assert_eq!((q.planned_layers, q.measured_layers), (o.quality.planned_layers, o.quality.measured_layers));
    assert_eq!(q.thickness_tolerance, tol.thickness_tolerance);
    assert_eq!(q.header, hdr());
}

#[test]
fn markers_start_with_deleteall_and_label_each_filament() {
    let o = crate::ros::synthetic::outcome(&[], &crate::core::geometry::Pose::identity(), &plan4());
    let m = markers(&o, &hdr());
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
