//! End-to-end tests of `evaluate` on synthetic walls with known answers.

use super::*;
use crate::report::{FaceFrame, FilamentRecord};

const LAYER: f64 = 0.06;
const WIDTH: f64 = 0.43;

fn scan(filaments: Vec<FilamentRecord>, size: Option<[f64; 2]>) -> ScanFilaments {
    let face = FaceFrame { origin: [0.0; 3], u_axis: [1.0, 0.0, 0.0], v_axis: [0.0, 0.0, 1.0], size };
    ScanFilaments {
        stamp_ns: 0,
        frame_id: "wall".into(),
        face,
        filaments,
        missing_layers: Vec::new(),
        path_z_offset: None,
    }
}

/// Filament between two edges v = f(u), sampled every 10 mm.
fn filament(index: u32, lower: impl Fn(f64) -> f64, upper: impl Fn(f64) -> f64) -> FilamentRecord {
    let us: Vec<f64> = (0..=43).map(|k| f64::from(k) * 0.01).collect();
    FilamentRecord::geometry(
        index,
        us.iter().map(|&u| [u, lower(u)]).collect(),
        us.iter().map(|&u| [u, upper(u)]).collect(),
    )
}

/// Flat layers k = 1..=n of LAYER thickness from the bed, raised by `shift`.
fn flat_wall(n: u32, shift: f64) -> Vec<FilamentRecord> {
    (1..=n)
        .map(|k| {
            let lo = f64::from(k - 1) * LAYER + shift;
            filament(k, move |_| lo, move |_| lo + LAYER)
        })
        .collect()
}

/// Wavy interlayers, as printed walls have, raised by `shift`.
fn wavy_wall(n: u32, shift: f64) -> Vec<FilamentRecord> {
    let edge = move |k: u32| move |u: f64| f64::from(k) * LAYER + shift + 0.004 * (u * 31.0 + f64::from(k)).sin();
    (1..=n).map(|k| filament(k, move |u| if k == 1 { shift } else { edge(k - 1)(u) }, edge(k))).collect()
}

fn run(labels: Vec<FilamentRecord>, detections: Vec<FilamentRecord>) -> Evaluation {
    let size = Some([WIDTH, 1.0]);
    evaluate_scans(&scan(labels, size), &scan(detections, size), &EvalParams::default()).unwrap()
}

#[test]
fn identical_sets_score_perfectly() {
    let e = run(wavy_wall(6, 0.0), wavy_wall(6, 0.0));
    assert_eq!((e.grid.cols, e.grid.rows), (430, 1000));
    for (k, row) in e.iou.iter().enumerate() {
        assert_eq!(row[k], 1.0);
        assert!(row.iter().enumerate().all(|(d, &v)| d == k || v == 0.0), "neighbours overlap: {row:?}");
    }
    assert_eq!(e.pairs.len(), 6);
    assert!(e.pairs.iter().all(|p| p.detected && p.precision == 1.0 && p.recall == 1.0 && p.f1 == 1.0));
    let s = &e.summary;
    assert_eq!((s.labelled, s.detected, s.missed, s.spurious), (6, 6, 0, 0));
    assert_eq!((s.mean_iou, s.mean_f1), (Some(1.0), Some(1.0)));
    assert_eq!(e.boundary.samples, 6 * 430);
    assert!(e.boundary.max_mm.unwrap() < 1e-9);
    assert!(e.table.iter().all(|r| r.overlaps.len() == 1 && r.overlaps[0].detection == r.label));
}

#[test]
fn shift_of_5_mm_gives_known_iou_and_boundary_error() {
    let e = run(flat_wall(5, 0.0), flat_wall(5, 0.005));
    // Each label shares 55 of 65 mm with its own detection and 5 of 115 mm with the one below.
    for k in 0..5 {
        assert!((e.iou[k][k] - 55.0 / 65.0).abs() < 1e-12, "{}", e.iou[k][k]);
        if k > 0 {
            assert!((e.iou[k][k - 1] - 5.0 / 115.0).abs() < 1e-12);
        }
    }
    let p = &e.pairs[2];
    assert!((p.precision - 55.0 / 60.0).abs() < 1e-12 && (p.recall - 55.0 / 60.0).abs() < 1e-12);
    assert_eq!(e.summary.detected, 5);
    let b = &e.boundary;
    for v in [b.median_mm, b.p95_mm, b.max_mm] {
        assert!((v.unwrap() - 5.0).abs() < 1e-9, "{v:?}");
    }
    assert!(b.boundaries.iter().all(|s| s.samples == 430 && (s.mean_mm.unwrap() - 5.0).abs() < 1e-9));

    // The same on wavy interlayers: the error is still 5 mm in every column.
    let e = run(wavy_wall(5, 0.0), wavy_wall(5, 0.005));
    assert!((e.boundary.max_mm.unwrap() - 5.0).abs() < 1e-9 && (e.boundary.median_mm.unwrap() - 5.0).abs() < 1e-9);
    assert!((e.iou[2][2] - 55.0 / 65.0).abs() < 0.01);
}

#[test]
fn split_detection_is_one_match_and_one_spurious() {
    // Label 2 (60..120 mm) is found as two pieces, 60..95 and 95..120 mm, as in the paper's rows 3-5.
    let labels = flat_wall(3, 0.0);
    let mut detections = vec![
        filament(1, |_| 0.0, |_| 0.06),
        filament(2, |_| 0.06, |_| 0.095),
        filament(3, |_| 0.095, |_| 0.12),
        filament(4, |_| 0.12, |_| 0.18),
    ];
    detections.reverse(); // input order must not matter
    let e = run(labels, detections);
    assert_eq!(e.detections, vec![1, 2, 3, 4]);
    let row = &e.table[1];
    assert_eq!(row.overlaps.iter().map(|o| o.detection).collect::<Vec<_>>(), vec![2, 3]);
    assert!((row.overlaps[0].iou - 35.0 / 60.0).abs() < 1e-12 && (row.overlaps[1].iou - 25.0 / 60.0).abs() < 1e-12);
    let p = e.pairs.iter().find(|p| p.label == 2).unwrap();
    assert_eq!((p.detection, p.detected), (2, true));
    assert!((p.precision - 1.0).abs() < 1e-12 && (p.recall - 35.0 / 60.0).abs() < 1e-12);
    assert_eq!(e.pairs.iter().find(|p| p.label == 3).map(|p| p.detection), Some(4));
    assert_eq!((e.summary.detected, e.summary.missed, e.summary.spurious), (3, 0, 1));
    assert_eq!(e.spurious, vec![3]);
    // Label 2's upper edge (120 mm) is compared with detection 2's (95 mm).
    assert!((e.boundary.boundaries[1].mean_mm.unwrap() - 25.0).abs() < 1e-9);

    let text = format_report(&e);
    assert!(text.contains("    2 | 2 3          | 0.58 0.42"), "{text}");
    assert!(text.contains("spurious detections: 3"), "{text}");
}

#[test]
fn missing_detection_counts_as_missed_with_zero_iou() {
    let labels = flat_wall(3, 0.0);
    let detections = flat_wall(2, 0.0);
    let e = run(labels, detections);
    let s = &e.summary;
    assert_eq!((s.detected, s.missed, s.spurious), (2, 1, 0));
    assert_eq!(e.missed, vec![3]);
    assert!((s.mean_iou.unwrap() - 2.0 / 3.0).abs() < 1e-12);
    assert_eq!((s.mean_iou_matched, s.mean_precision_matched), (Some(1.0), Some(1.0)));
    assert!((s.mean_recall.unwrap() - 2.0 / 3.0).abs() < 1e-12);
    // Label 3's top (180 mm) has no matched detection: the nearest detected top is at 120 mm.
    let b3 = &e.boundary.boundaries[2];
    assert_eq!(b3.detection, None);
    assert!((b3.mean_mm.unwrap() - 60.0).abs() < 1e-9);
    assert!(format_report(&e).contains("    3         -      -         -       -      -  missed"));
}

#[test]
fn low_iou_match_is_reported_but_missed() {
    // Detection 1 covers a quarter of label 1 only: assigned, shown, not detected.
    let e = run(flat_wall(1, 0.0), vec![filament(1, |_| 0.0, |_| 0.015)]);
    assert_eq!(e.pairs.len(), 1);
    assert!(!e.pairs[0].detected && (e.pairs[0].iou - 0.25).abs() < 1e-12);
    assert_eq!((e.missed.clone(), e.spurious.clone()), (vec![1], vec![1]));
    assert_eq!(e.summary.mean_iou, Some(0.0));
    assert!(format_report(&e).contains("below threshold"));
}

#[test]
fn grid_from_bounding_box_gives_the_same_scores() {
    let (labels, detections) = (scan(wavy_wall(4, 0.0), None), scan(wavy_wall(4, 0.003), None));
    let e = evaluate_scans(&labels, &detections, &EvalParams::default()).unwrap();
    let sized = run(wavy_wall(4, 0.0), wavy_wall(4, 0.003));
    assert_eq!(e.iou, sized.iou);
    assert_eq!(e.summary, sized.summary);
    assert!(e.grid.rows < sized.grid.rows);
}

#[test]
fn cvat_labels_evaluate_like_the_records_they_came_from() {
    let records = wavy_wall(4, 0.0);
    let set = PolygonSet::from(&scan(records.clone(), Some([WIDTH, 1.0])));
    let image = LabelledImage::new("map.png", set, 0.001).unwrap();
    let xml = to_cvat_xml(&[image], 0.001).unwrap();
    let labels = from_cvat_xml(&xml, 0.001).unwrap().remove(0).labels;
    let e = evaluate(&labels, &PolygonSet::from(&scan(records, None)), &EvalParams::default()).unwrap();
    assert!(e.pairs.iter().all(|p| p.iou > 0.99), "{:?}", e.pairs);
    assert!(e.boundary.max_mm.unwrap() < 0.01);
}

#[test]
fn report_serializes_and_bad_input_is_an_error() {
    let e = run(flat_wall(2, 0.0), flat_wall(2, 0.0));
    let json = serde_json::to_value(&e).unwrap();
    assert_eq!(json["summary"]["detected"], 2);
    assert_eq!(json["table"][0]["overlaps"][0]["iou"], 1.0);

    let (l, d) = (scan(flat_wall(2, 0.0), None), scan(flat_wall(2, 0.0), None));
    let bad = EvalParams { match_iou: 0.0, ..EvalParams::default() };
    assert!(matches!(evaluate_scans(&l, &d, &bad), Err(EvalError::BadParameter { name: "match_iou", .. })));
    let bad = EvalParams { cell_size: f64::NAN, ..EvalParams::default() };
    assert!(matches!(evaluate_scans(&l, &d, &bad), Err(EvalError::BadParameter { name: "cell_size", .. })));
    let mut broken = flat_wall(2, 0.0);
    broken[1].upper[3][1] = f64::INFINITY;
    let err = evaluate_scans(&l, &scan(broken, None), &EvalParams::default());
    assert!(matches!(err, Err(EvalError::NonFiniteVertex { index: 2, .. })));

    let empty = evaluate_scans(&scan(vec![], None), &scan(vec![], None), &EvalParams::default()).unwrap();
    assert_eq!((empty.summary.labelled, empty.summary.mean_iou, empty.boundary.median_mm), (0, None, None));
}
