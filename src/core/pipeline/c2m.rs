//! Cloud-to-model: scan points into the design frame, their signed distance to the design mesh,
//! and the crop to the scanned face. Output is structure-of-arrays in face coordinates.

use crate::core::config::C2mConfig;
use crate::core::design::DesignModel;
use crate::core::design::FaceClearance;
use crate::core::error::PipelineError;
use crate::core::geometry::{Face, Pose};
use nalgebra::{Point3, Vector3};
use rayon::prelude::*;

/// Points per rayon task: large enough to amortise scheduling, small enough to balance 2 cores.
const CHUNK: usize = 1 << 14;
/// A point belongs to the scanned face when its distance to the design equals its height above
/// the face plane within this (otherwise some other feature is nearer, or it hangs over a hole).
const FACE_TOL_M: f64 = 1e-4;
/// Fewer kept points than this (or than 1 % of the finite points) means a wrong pose or face.
pub const MIN_KEPT: usize = 1000;

/// Points on the scanned face: face coordinates (u, v) and signed C2M distance d (metres,
/// positive outside the design, i.e. towards the scanner on the scanned face).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct FacePoints {
    pub u: Vec<f32>,
    pub v: Vec<f32>,
    pub d: Vec<f32>,
    /// (u, v) of points within `max_distance` of the face's plane, inside the face rectangle or
    /// up to `max_distance` above it, whose nearest design feature is another face: the wall's
    /// top or an end. They carry no
    /// deviation of the scanned face, but they say where the material ends: a rounded or
    /// slumped top recedes from the face plane until the design's top face is nearer, and
    /// without them the material would seem to stop below its real top.
    pub edge: Vec<[f32; 2]>,
}

impl FacePoints {
    pub fn len(&self) -> usize {
        self.d.len()
    }
    pub fn is_empty(&self) -> bool {
        self.d.is_empty()
    }
}

/// What happened to the scan's points, for diagnostics.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct C2mStats {
    pub input: usize,
    pub non_finite: usize,
    /// Finite points whose projection falls outside the face extent, or that are nearer to
    /// another face of the design than to the scanned one.
    pub off_face: usize,
    /// Points on the face but farther than `max_distance` from the design.
    pub too_far: usize,
    pub kept: usize,
}

/// Scanner-frame points -> points of the scanned face with their signed C2M distance.
///
/// Each finite point is moved into the design frame and expressed in face coordinates; points
/// outside the face rectangle or farther than `max_distance` from its plane are dropped before
/// any mesh query. Where the face's clearance grid proves the face itself is the nearest design
/// feature, the distance is the height above the plane; elsewhere the mesh is queried and the
/// point kept only if its nearest design point lies on the face. Output keeps input order.
pub fn face_points(
    points: &[[f32; 3]],
    scanner_to_design: &Pose,
    design: &DesignModel,
    face: &Face,
    config: &C2mConfig,
) -> Result<(FacePoints, C2mStats), PipelineError> {
    let clearance = design.face_clearance(face, (config.max_distance / 2.0).max(0.005));
    let (out, stats) = classify(points, scanner_to_design, design, face, config.max_distance, &clearance);
    let finite = stats.input - stats.non_finite;
    if finite == 0 {
        return Err(PipelineError::NoFinitePoints);
    }
    if stats.kept < MIN_KEPT && stats.kept * 100 >= finite {
        let spacing = (face.width * face.height / stats.kept.max(1) as f64).sqrt();
        return Err(PipelineError::SparseFace {
            kept: stats.kept,
            needed: MIN_KEPT,
            width: face.width,
            height: face.height,
            spacing_mm: spacing * 1e3,
        });
    }
    if stats.kept < MIN_KEPT || stats.kept * 100 < finite {
        return Err(PipelineError::TooFewFacePoints {
            kept: stats.kept,
            total: stats.input,
            max_distance_mm: config.max_distance * 1e3,
        });
    }
    Ok((out, stats))
}

/// The whole stage without the final checks; an empty `clearance` makes every candidate take
/// the exact mesh query (the reference the fast path is tested against).
fn classify(
    points: &[[f32; 3]],
    pose: &Pose,
    design: &DesignModel,
    face: &Face,
    max_distance: f64,
    clearance: &FaceClearance,
) -> (FacePoints, C2mStats) {
    let map = face.map_from(pose);
    // Each chunk writes its kept points at its own place in arrays as long as the input, which
    // are then closed up in place: the face's points are held once, where gathering chunks'
    // own vectors and joining them held them twice (the stage's peak memory). The arrays start
    // zeroed, so pages no point was written to are never touched.
    let n = points.len();
    let (mut u, mut v, mut d) = (vec![0f32; n], vec![0f32; n], vec![0f32; n]);
    let parts: Vec<(Vec<[f32; 2]>, C2mStats)> = points
        .par_chunks(CHUNK)
        .zip(u.par_chunks_mut(CHUNK))
        .zip(v.par_chunks_mut(CHUNK))
        .zip(d.par_chunks_mut(CHUNK))
        .map(|(((chunk, u_out), v_out), d_out)| {
            let mut edge = Vec::new();
            let mut stats = C2mStats { input: chunk.len(), ..Default::default() };
            let mut kept = 0;
            for q in chunk {
                if !q.iter().all(|c| c.is_finite()) {
                    stats.non_finite += 1;
                    continue;
                }
                let p = Vector3::new(q[0] as f64, q[1] as f64, q[2] as f64);
                let [u, v, w] = map.apply(&p);
                // Up to max_distance above the design's top: material printed higher than
                // designed, near the design as the crop defines it.
                if !(0.0..=face.width).contains(&u) || !(0.0..=face.height + max_distance).contains(&v) {
                    stats.off_face += 1;
                    continue;
                }
                if w.abs() > max_distance {
                    stats.too_far += 1;
                    continue;
                }
                if v > face.height {
                    // Above the design the face is never the nearest feature: an edge point.
                    stats.off_face += 1;
                    edge.push([u as f32, v as f32]);
                    continue;
                }
                let d = if w.abs() < clearance.safe_depth(u, v) {
                    w
                } else {
                    let design_point: [f64; 3] = (pose * Point3::from(p)).into();
                    let d = design.signed_distance_f64(design_point) as f64;
                    if (d.abs() - w.abs()).abs() > FACE_TOL_M {
                        stats.off_face += 1;
                        edge.push([u as f32, v as f32]);
                        continue;
                    }
                    if d.abs() > max_distance {
                        stats.too_far += 1;
                        continue;
                    }
                    d
                };
                (u_out[kept], v_out[kept], d_out[kept]) = (u as f32, v as f32, d as f32);
                kept += 1;
            }
            stats.kept = kept;
            (edge, stats)
        })
        .collect();
    let mut stats = C2mStats::default();
    let mut edge = Vec::with_capacity(parts.iter().map(|(e, _)| e.len()).sum());
    for (i, (part_edge, s)) in parts.into_iter().enumerate() {
        let from = i * CHUNK;
        for column in [&mut u, &mut v, &mut d] {
            column.copy_within(from..from + s.kept, stats.kept);
        }
        edge.extend_from_slice(&part_edge);
        stats.input += s.input;
        stats.non_finite += s.non_finite;
        stats.off_face += s.off_face;
        stats.too_far += s.too_far;
        stats.kept += s.kept;
    }
    for column in [&mut u, &mut v, &mut d] {
        column.truncate(stats.kept);
        column.shrink_to_fit();
    }
    (FacePoints { u, v, d, edge }, stats)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::core::design::box_mesh;
    use nalgebra::Isometry3;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    const WALL: [f64; 3] = [0.43, 0.06, 1.685];

    fn wall() -> DesignModel {
        let (v, t) = box_mesh([0.0; 3], WALL);
        DesignModel::from_triangles(v, t).expect("wall")
    }

    /// A scanner 3 m in front of the wall, turned and tilted a little.
    fn pose() -> Pose {
        Isometry3::new(Vector3::new(0.2, -3.0, 1.1), Vector3::new(0.05, -0.1, 1.3))
    }

    fn to_scanner(pose: &Pose, p: Point3<f64>) -> [f32; 3] {
        let s = pose.inverse() * p;
        [s.x as f32, s.y as f32, s.z as f32]
    }

    #[test]
    fn crop_counts_and_analytic_values() {
        let design = wall();
        let pose = pose();
        let face = design.scanned_face(pose.translation.vector.into()).expect("face");
        let cfg = C2mConfig { max_distance: 0.05 };
        let mut points = Vec::new();
        let mut expected = Vec::new();
        // On the face with a smooth deviation of +-15 mm: kept, d = w.
        for i in 0..40 {
            for j in 0..160 {
                let (u, v) = (0.005 + i as f64 * 0.0105, 0.005 + j as f64 * 0.0105);
                let w = 0.015 * (u * 20.0).sin() * (v * 7.0).cos();
                points.push(to_scanner(&pose, face.point(u, v, w)));
                // Behind the plane, a side, the top, the bed or the back may be nearer.
                let others = u.min(WALL[0] - u).min(v).min(WALL[2] - v).min(WALL[1] + w);
                if w >= 0.0 || -w <= others {
                    expected.push([u, v, w]);
                }
            }
        }
        let grid = points.len();
        let on_face = expected.len();
        assert!(grid - on_face > 5, "the grid should reach past some edges");
        let at = |u: f64, v: f64, w: f64| to_scanner(&pose, face.point(u, v, w));
        points.extend([[f32::NAN, 0.0, 0.0], [0.0, f32::INFINITY, 1.0]]); // non-finite
        points.extend([at(-0.01, 0.5, 0.0), at(0.2, 1.8, 0.0), at(0.2, -0.2, 0.01)]); // off the rectangle
        points.extend([at(0.2, 0.5, -0.04), at(0.2, 1.68, -0.02)]); // nearer the back, the top
        points.extend([at(0.2, 0.5, 0.08), at(0.2, 0.5, -0.3)]); // too far from the plane
        let (out, stats) = face_points(&points, &pose, &design, &face, &cfg).expect("c2m");
        let want = C2mStats { input: grid + 9, non_finite: 2, off_face: 5 + grid - on_face, too_far: 2, kept: on_face };
        assert_eq!(stats, want);
        for (k, [u, v, w]) in expected.iter().enumerate() {
            let got = [out.u[k], out.v[k], out.d[k]].map(f64::from);
            assert!((got[0] - u).abs() < 1e-5 && (got[1] - v).abs() < 1e-5 && (got[2] - w).abs() < 1e-5, "{k}");
        }
    }

    #[test]
    fn a_receding_top_is_kept_as_edge_points() {
        // A slumped top: 15 mm behind the face plane, 5 mm below the design's top, where the
        // top face is nearer than the scanned one. Not a deviation of the face, but material.
        let design = wall();
        let pose = pose();
        let face = design.scanned_face(pose.translation.vector.into()).expect("face");
        let at = |u: f64, v: f64, w: f64| to_scanner(&pose, face.point(u, v, w));
        let mut points: Vec<[f32; 3]> =
            (0..2000).map(|i| at(0.01 + 0.0002 * i as f64, 0.2 + 0.0007 * i as f64, 0.001)).collect();
        points.extend((0..50).map(|i| at(0.1 + 0.004 * i as f64, WALL[2] - 0.005, -0.015)));
        // Too far from the plane to be the face's material: neither kept nor an edge.
        points.push(at(0.2, WALL[2] - 0.005, -0.08));
        // Printed 30 mm higher than designed: an edge point; 60 mm higher: beyond the crop.
        points.extend([at(0.3, WALL[2] + 0.03, 0.002), at(0.3, WALL[2] + 0.06, 0.002)]);
        let (out, stats) = face_points(&points, &pose, &design, &face, &C2mConfig { max_distance: 0.05 }).expect("c2m");
        assert_eq!((stats.kept, stats.off_face, stats.too_far), (2000, 52, 1));
        assert_eq!(out.edge.len(), 51);
        let [u, v] = out.edge[50].map(f64::from);
        assert!((u - 0.3).abs() < 1e-5 && (v - (WALL[2] + 0.03)).abs() < 1e-5, "{u} {v}");
        let out = FacePoints { edge: out.edge[..50].to_vec(), ..out };
        for (i, [u, v]) in out.edge.iter().enumerate() {
            let (u, v) = (f64::from(*u), f64::from(*v));
            assert!((u - (0.1 + 0.004 * i as f64)).abs() < 1e-5 && (v - (WALL[2] - 0.005)).abs() < 1e-5, "{u} {v}");
        }
    }

    #[test]
    fn fast_path_matches_exact_queries() {
        // A long wall, so that the clearance grid covers most of the face.
        let (v, t) = box_mesh([0.0; 3], [3.0, 0.3, 1.5]);
        let design = DesignModel::from_triangles(v, t).expect("wall");
        let pose = pose();
        let face = design.scanned_face(pose.translation.vector.into()).expect("face");
        let clearance = design.face_clearance(&face, 0.025);
        assert!(clearance.coverage() > 0.5, "{}", clearance.coverage());
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let points: Vec<[f32; 3]> = (0..20_000)
            .map(|_| {
                let (u, v, w) = (rng.random_range(-0.1..3.1), rng.random_range(-0.1..1.6), rng.random_range(-0.1..0.1));
                to_scanner(&pose, face.point(u, v, w))
            })
            .collect();
        let fast = classify(&points, &pose, &design, &face, 0.05, &clearance);
        let exact = classify(&points, &pose, &design, &face, 0.05, &FaceClearance::default());
        assert_eq!(fast.1, exact.1);
        assert_eq!(fast.0.u, exact.0.u);
        assert_eq!(fast.0.v, exact.0.v);
        assert_eq!(fast.0.edge, exact.0.edge);
        for (a, b) in fast.0.d.iter().zip(&exact.0.d) {
            assert!((a - b).abs() < 1e-5, "{a} vs {b}");
        }
    }

    /// Rough throughput, printed only: `cargo test --release --lib c2m::tests::timing -- --ignored --nocapture`.
    #[test]
    #[ignore]
    fn timing() {
        let (v, t) = box_mesh([0.0; 3], [3.0, 0.3, 1.5]);
        let design = DesignModel::from_triangles(v, t).expect("wall");
        let pose = pose();
        let face = design.scanned_face(pose.translation.vector.into()).expect("face");
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let design_points: Vec<[f64; 3]> = (0..1_000_000)
            .map(|_| {
                let (u, v, w) = (rng.random_range(0.0..3.0), rng.random_range(0.0..1.5), rng.random_range(-0.02..0.02));
                face.point(u, v, w).into()
            })
            .collect();
        let start = std::time::Instant::now();
        let sum: f32 = design_points.iter().map(|p| design.signed_distance_f64(*p)).sum();
        let single = start.elapsed();
        let scan: Vec<[f32; 3]> = design_points.iter().map(|p| to_scanner(&pose, Point3::from(*p))).collect();
        let cfg = C2mConfig { max_distance: 0.05 };
        let start = std::time::Instant::now();
        let (out, _) = face_points(&scan, &pose, &design, &face, &cfg).expect("c2m");
        let stage = start.elapsed();
        let start = std::time::Instant::now();
        let grid = design.face_clearance(&face, 0.025);
        let build = start.elapsed();
        let start = std::time::Instant::now();
        let _ = classify(&scan, &pose, &design, &face, 0.05, &grid);
        println!(
            "clearance grid: {build:?} to build, covers {:.2}; classify with it: {:?}",
            grid.coverage(),
            start.elapsed()
        );
        let map = face.map_from(&pose);
        let exact_share = scan
            .iter()
            .filter(|p| {
                let [u, v, w] = map.apply(&Vector3::new(p[0] as f64, p[1] as f64, p[2] as f64));
                w.abs() >= grid.safe_depth(u, v)
            })
            .count();
        let one = rayon::ThreadPoolBuilder::new().num_threads(1).build().expect("pool");
        let start = std::time::Instant::now();
        let _ = one.install(|| classify(&scan, &pose, &design, &face, 0.05, &grid));
        println!("one thread: {:?}, {exact_share} exact queries", start.elapsed());
        let inner: Vec<[f32; 3]> = (0..1_000_000)
            .map(|i| {
                to_scanner(&pose, face.to_design(0.5 + (i % 1000) as f64 * 0.002, 0.3 + (i / 1000) as f64 * 0.0008))
            })
            .collect();
        let start = std::time::Instant::now();
        let (o, _) = one.install(|| classify(&inner, &pose, &design, &face, 0.05, &grid));
        println!("one thread, fast path only: {:?} for {}", start.elapsed(), o.len());
        let exact = FaceClearance::default();
        let start = std::time::Instant::now();
        let (ref_out, _) = classify(&scan, &pose, &design, &face, 0.05, &exact);
        let stage_exact = start.elapsed();
        println!(
            "signed_distance: {single:?} per 1M points (1 thread, checksum {sum}); face_points: {stage:?} per 1M \
             ({} kept, rayon); face_points without clearance grid: {stage_exact:?} ({} kept)",
            out.len(),
            ref_out.len()
        );
    }

    #[test]
    fn empty_far_and_nan_scans_are_errors() {
        let design = wall();
        let pose = pose();
        let face = design.scanned_face(pose.translation.vector.into()).expect("face");
        let cfg = C2mConfig { max_distance: 0.05 };
        let run = |pts: &[[f32; 3]]| face_points(pts, &pose, &design, &face, &cfg);
        assert_eq!(run(&[]).expect_err("empty"), PipelineError::NoFinitePoints);
        assert_eq!(run(&[[f32::NAN; 3]; 10]).expect_err("nan"), PipelineError::NoFinitePoints);
        let far = vec![[100.0f32, 0.0, 0.0]; 5000];
        let err = run(&far).expect_err("far");
        assert_eq!(err, PipelineError::TooFewFacePoints { kept: 0, total: 5000, max_distance_mm: 50.0 });
        // A handful of points, all on the face: too sparse, not a wrong pose.
        let sparse: Vec<[f32; 3]> = (0..40)
            .map(|i| {
                let (u, v) = (0.05 + 0.3 * (i % 8) as f64 / 8.0, 0.1 + 1.5 * (i / 8) as f64 / 5.0);
                to_scanner(&pose, face.point(u, v, 0.002))
            })
            .collect();
        match run(&sparse).expect_err("sparse") {
            PipelineError::SparseFace { kept: 40, needed: MIN_KEPT, .. } => {}
            other => panic!("{other:?}"),
        }
    }
}
