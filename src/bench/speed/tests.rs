use super::stats::{median_f64, Spread};
use super::*;
use crate::core::pipeline::c2m;

fn ms_(v: u64) -> Duration {
    Duration::from_millis(v)
}

fn run(total: u64, stages: &[(&'static str, u64)], peak: Option<u64>) -> Run {
    let stages = stages.iter().map(|&(n, d)| (n, ms_(d))).collect();
    Run { end_to_end: ms_(total), stages, peak_rss: peak, floor: ms_(total / 4) }
}

#[test]
fn spread_takes_median_and_range() {
    let s = Spread::of(&[ms_(30), ms_(10), ms_(20)]).unwrap();
    assert_eq!((s.median, s.min, s.max), (ms_(20), ms_(10), ms_(30)));
    let even = Spread::of(&[ms_(40), ms_(10), ms_(20), ms_(30)]).unwrap();
    assert_eq!(even.median, ms_(25));
    assert_eq!(Spread::of(&[]), None);
    assert_eq!(even.format_ms(), "25 (10-40)");
    assert_eq!(median_f64(&[3.0, 1.0]), Some(2.0));
    assert_eq!(median_f64(&[]), None);
}

#[test]
fn measure_medians_per_stage_and_memory() {
    let m = Measure {
        points: 1_000_000,
        runs: vec![
            run(700, &[("decode", 30), ("c2m", 100)], Some(80_000_000)),
            run(500, &[("decode", 50), ("c2m", 90)], Some(64_000_000)),
            run(600, &[("decode", 40), ("c2m", 300)], Some(96_000_000)),
        ],
    };
    assert_eq!(m.end_to_end().unwrap().median, ms_(600));
    let stages = m.stages();
    assert_eq!(stages.iter().map(|s| s.0).collect::<Vec<_>>(), ["decode", "c2m"]);
    assert_eq!(stages[0].1.median, ms_(40));
    assert_eq!(stages[1].1, Spread { median: ms_(100), min: ms_(90), max: ms_(300) });
    // 570, 360, 260 ms outside the stages.
    assert_eq!(m.outside_stages().unwrap().median, ms_(360));
    assert!((m.points_per_second().unwrap() - 1e6 / 0.6).abs() < 1e-6);
    // Raw 16 MB: 5, 4 and 6 x raw.
    assert_eq!(m.peak_ratio(), Some((5.0, 4.0, 6.0)));
    assert_eq!(m.floor().unwrap().median, ms_(150));
    assert!((m.floor_ratio().unwrap() - 4.0).abs() < 1e-9);
    let text = format_medians(&m);
    assert!(text.contains("end to end   600 (500-700)  = 1.67 M points/s"), "{text}");
    assert!(text.contains("floor        150 (125-175)"), "{text}");
    assert!(text.contains("end to end / floor  4.00"), "{text}");
    assert!(text.contains("decode 40 (30-50), c2m 100 (90-300)"), "{text}");
    assert!(text.contains("5.00 x raw cloud (4.00-6.00)"), "{text}");
}

#[test]
fn memory_unavailable_is_said() {
    let m = Measure { points: 10, runs: vec![run(5, &[], None)] };
    assert_eq!(m.peak_ratio(), None);
    assert!(format_medians(&m).contains("unavailable"));
}

#[test]
fn series_rows_and_table() {
    let m = Measure {
        points: 2_000_000,
        runs: vec![run(800, &[], Some(64_000_000)), run(600, &[], Some(96_000_000)), run(700, &[], None)],
    };
    let row = SeriesRow::of(&m).unwrap();
    assert_eq!(row.end_to_end.median, ms_(700));
    assert_eq!(row.floor.median, ms_(175));
    assert_eq!(row.peak_ratio, Some(3.0));
    assert!((row.ns_per_point() - 350.0).abs() < 1e-9);
    let table = format_series(&[row]);
    assert_eq!(table.lines().count(), 3, "{table}");
    assert!(table.ends_with("| 2.00 M | 700 (600-800) | 175 | 4.00 | 3.00 | 350 |\n"), "{table}");
    assert_eq!(SeriesRow::of(&Measure { points: 1, runs: Vec::new() }), None);
}

#[test]
fn ply_cloud_round_trips_and_mesh_header_counts() {
    let points = [[1.0f32, -2.5, 3.25], [0.0, 1e-3, -7.0]];
    let bytes = ply::cloud(&points);
    let (names, columns) = ply::read_vertices(&bytes).unwrap();
    assert_eq!(names, ["x", "y", "z"]);
    assert_eq!(columns, [vec![1.0, 0.0], vec![-2.5, 1e-3], vec![3.25, -7.0]]);
    let (v, t) = crate::core::design::box_mesh([0.0; 3], [2.0, 0.1, 1.2]);
    let mesh = ply::mesh(&v, &t);
    // Vertices read back; the face element after them is skipped.
    let (_, columns) = ply::read_vertices(&mesh).unwrap();
    assert_eq!(columns[0].len(), 8);
    assert_eq!(columns[1][2], 0.1);
    let header_end = mesh.windows(11).position(|w| w == b"end_header\n").unwrap() + 11;
    assert_eq!(mesh.len() - header_end, 8 * 12 + 12 * 13);
    assert!(ply::read_vertices(b"ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nend_header\n").is_err());
    assert!(ply::read_vertices(&bytes[..bytes.len() - 1]).is_err());
}

#[test]
fn ply_reads_double_and_extra_float_properties() {
    let mut bytes =
        b"ply\nformat binary_little_endian 1.0\nelement vertex 1\nproperty double x\nproperty float scalar_C2M_signed_distances\nend_header\n".to_vec();
    bytes.extend_from_slice(&0.5f64.to_le_bytes());
    bytes.extend_from_slice(&(-0.25f32).to_le_bytes());
    let (names, columns) = ply::read_vertices(&bytes).unwrap();
    assert_eq!(names[1], "scalar_C2M_signed_distances");
    assert_eq!(columns, [vec![0.5], vec![-0.25]]);
}

#[test]
fn subdivided_box_is_the_same_closed_box() {
    let (v, t) = crate::core::design::box_mesh([0.0; 3], [2.0, 0.1, 1.2]);
    let (fv, ft) = ply::subdivide(&v, &t, 2);
    assert_eq!(ft.len(), 12 * 16);
    // Closed: V - E + F = 2 with E = 3F/2 (each edge shared once).
    assert_eq!(fv.len() as i64 - (3 * ft.len() / 2) as i64 + ft.len() as i64, 2);
    let coarse = crate::core::design::DesignModel::from_triangles(v, t).unwrap();
    let fine = crate::core::design::DesignModel::from_triangles(fv, ft).unwrap();
    for p in [[1.0, 0.15, 0.6], [1.0, 0.05, 0.6], [-0.3, 0.05, 1.5], [0.5, -0.02, 0.3]] {
        assert!((coarse.signed_distance_f64(p) - fine.signed_distance_f64(p)).abs() < 1e-6, "{p:?}");
    }
}

#[test]
fn agreement_counts_signs_and_largest_difference() {
    let theirs = [0.010f32, -0.002, 0.0, 0.5];
    let ours = [(0, 0.011f32), (1, 0.001), (2, 0.0), (9, 1.0)];
    let a = references::agreement(&ours, &theirs);
    assert_eq!((a.compared, a.same_sign), (3, 2));
    assert!((a.max_abs_diff - 0.003).abs() < 1e-6, "{a:?}");
    assert!((a.max_magnitude_diff - 0.001).abs() < 1e-6, "{a:?}");
    assert_eq!(a.differing, [1]);
    assert!((a.same_sign_fraction() - 2.0 / 3.0).abs() < 1e-12);
    let nan = references::agreement(&[(0, f32::NAN)], &[0.0]);
    assert_eq!(nan.max_abs_diff, f64::INFINITY);
}

#[test]
fn kept_points_pair_with_their_inputs() {
    let face = crate::core::geometry::Face::planar(
        [0.0, 0.0, 0.0],
        [1.0, 0.0, 0.0],
        [0.0, 0.0, 1.0],
        [0.0, -1.0, 0.0],
        2.0,
        1.0,
    );
    let points = [[0.1f32, -0.01, 0.2], [5.0, 0.0, 0.0], [0.3, 0.02, 0.4], [0.5, -0.5, 0.6]];
    let kept = c2m::FacePoints { u: vec![0.1, 0.3], v: vec![0.2, 0.4], d: vec![0.01, -0.02], edge: Vec::new() };
    assert_eq!(references::pair_kept(&points, &face, &kept, 1e-5), [(0, 0.01), (2, -0.02)]);
}

#[test]
fn npy_header_is_aligned_and_data_follows() {
    let bytes = references::npy_f32(3, 2, &[1.0, 2.0, 3.0, 4.0, 5.0, 6.0]);
    assert!(bytes.starts_with(b"\x93NUMPY\x01\x00"));
    let header_len = u16::from_le_bytes([bytes[8], bytes[9]]) as usize;
    assert_eq!((10 + header_len) % 64, 0);
    let header = std::str::from_utf8(&bytes[10..10 + header_len]).unwrap();
    assert!(header.starts_with("{'descr': '<f4', 'fortran_order': False, 'shape': (2, 3), }"), "{header}");
    assert!(header.ends_with('\n'));
    assert_eq!(bytes.len(), 10 + header_len + 24);
    assert_eq!(&bytes[10 + header_len..][..4], &1.0f32.to_le_bytes());
}

#[test]
fn cloudcompare_reported_time_is_read() {
    let log = "[computeApproxDistances] Time: 0.12 s.\n[ComputeDistances] Time: 4.35 s.\n";
    assert_eq!(references::reported_time(log), Some(4.35));
    assert_eq!(references::reported_time("nothing"), None);
}
