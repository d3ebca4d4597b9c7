//! Tests of the design model against analytic shapes and a brute-force reference.

use super::*;
use nalgebra::{Isometry3, Point3, Vector3};
use proptest::prelude::*;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

type V = [f64; 3];

fn box_model(min: V, max: V) -> DesignModel {
    let (v, t) = box_mesh(min, max);
    DesignModel::from_triangles(v, t).expect("box")
}

/// Exact signed distance of an axis-aligned box.
fn box_sdf(p: V, min: V, max: V) -> f64 {
    let q: Vec<f64> = (0..3).map(|k| (p[k] - (min[k] + max[k]) / 2.0).abs() - (max[k] - min[k]) / 2.0).collect();
    let outside = q.iter().map(|x| x.max(0.0).powi(2)).sum::<f64>().sqrt();
    let inside = q.iter().copied().fold(f64::NEG_INFINITY, f64::max).min(0.0);
    outside + inside
}

fn sub(a: V, b: V) -> V {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
fn dot(a: V, b: V) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
fn cross(a: V, b: V) -> V {
    [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
}

fn segment_distance(p: V, a: V, b: V) -> f64 {
    let ab = sub(b, a);
    let t = (dot(sub(p, a), ab) / dot(ab, ab)).clamp(0.0, 1.0);
    let c = [a[0] + t * ab[0], a[1] + t * ab[1], a[2] + t * ab[2]];
    dot(sub(p, c), sub(p, c)).sqrt()
}

/// Distance to a triangle the slow obvious way: the plane if the foot is inside, else the edges.
fn triangle_distance(p: V, a: V, b: V, c: V) -> f64 {
    let n = cross(sub(b, a), sub(c, a));
    let h = dot(sub(p, a), n) / dot(n, n);
    let foot = [p[0] - h * n[0], p[1] - h * n[1], p[2] - h * n[2]];
    let side = |x: V, y: V| dot(cross(sub(y, x), sub(foot, x)), n) >= 0.0;
    if side(a, b) && side(b, c) && side(c, a) {
        return (h * h * dot(n, n)).sqrt();
    }
    segment_distance(p, a, b).min(segment_distance(p, b, c)).min(segment_distance(p, c, a))
}

/// Brute force: closest point over all triangles, sign from an analytic inside test.
fn reference_sdf(v: &[V], t: &[[u32; 3]], p: V, inside: bool) -> f64 {
    let d = t
        .iter()
        .map(|tri| triangle_distance(p, v[tri[0] as usize], v[tri[1] as usize], v[tri[2] as usize]))
        .fold(f64::INFINITY, f64::min);
    if inside {
        -d
    } else {
        d
    }
}

/// A vertical prism over a counter-clockwise polygon, from z = 0 to `h`.
fn prism(poly: &[[f64; 2]], cap: &[[u32; 3]], h: f64) -> (Vec<V>, Vec<[u32; 3]>) {
    let n = poly.len() as u32;
    let mut v: Vec<V> = poly.iter().map(|p| [p[0], p[1], 0.0]).collect();
    v.extend(poly.iter().map(|p| [p[0], p[1], h]));
    let mut t: Vec<[u32; 3]> = cap.iter().map(|&[a, b, c]| [a + n, b + n, c + n]).collect();
    t.extend(cap.iter().map(|&[a, b, c]| [a, c, b]));
    for i in 0..n {
        let j = (i + 1) % n;
        t.push([i, j, j + n]);
        t.push([i, j + n, i + n]);
    }
    (v, t)
}

const L_POLY: [[f64; 2]; 6] = [[0.0, 0.0], [2.0, 0.0], [2.0, 0.2], [0.2, 0.2], [0.2, 1.0], [0.0, 1.0]];
const L_CAP: [[u32; 3]; 4] = [[3, 4, 5], [3, 5, 0], [3, 0, 1], [3, 1, 2]];
const L_H: f64 = 1.5;

fn in_polygon(poly: &[[f64; 2]], x: f64, y: f64) -> bool {
    let mut inside = false;
    for i in 0..poly.len() {
        let (a, b) = (poly[i], poly[(i + 1) % poly.len()]);
        if (a[1] > y) != (b[1] > y) && x < a[0] + (y - a[1]) / (b[1] - a[1]) * (b[0] - a[0]) {
            inside = !inside;
        }
    }
    inside
}

fn close(a: V, b: V) -> bool {
    (0..3).all(|k| (a[k] - b[k]).abs() < 1e-9)
}

#[test]
fn box_signs_at_faces_edges_and_corners() {
    let (lo, hi) = ([0.0, 0.0, 0.0], [1.0, 0.2, 1.5]);
    let m = box_model(lo, hi);
    let mut probes = Vec::new();
    // Every corner, edge midpoint and face centre of the box, pushed along every combination of
    // axis directions, inwards and outwards, by several distances.
    for cx in [0.0, 0.5, 1.0] {
        for cy in [0.0, 0.5, 1.0] {
            for cz in [0.0, 0.5, 1.0] {
                let base = [cx * hi[0], cy * hi[1], cz * hi[2]];
                for dx in [-1.0, 0.0, 1.0] {
                    for dy in [-1.0, 0.0, 1.0] {
                        for dz in [-1.0, 0.0, 1.0] {
                            for s in [0.003, 0.02, 0.07] {
                                probes.push([base[0] + dx * s, base[1] + dy * s, base[2] + dz * s]);
                            }
                        }
                    }
                }
            }
        }
    }
    for p in probes {
        let want = box_sdf(p, lo, hi);
        let got = m.signed_distance(p.map(|x| x as f32)) as f64;
        assert!((got - want).abs() < 1e-5, "at {p:?}: {got} vs {want}");
    }
    assert!(m.signed_distance([f32::NAN, 0.0, 0.0]).is_nan());
}

#[test]
fn rotated_translated_box_matches_analytic() {
    let (lo, hi) = ([0.0, 0.0, 0.0], [0.43, 0.06, 1.685]);
    let pose = Isometry3::new(Vector3::new(12.0, -3.0, 0.5), Vector3::new(0.1, -0.2, 0.7));
    let (v, t) = box_mesh(lo, hi);
    let moved: Vec<V> = v.iter().map(|p| (pose * Point3::from(*p)).into()).collect();
    let m = DesignModel::from_triangles(moved, t).expect("box");
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    for _ in 0..2000 {
        let local: V = [0, 1, 2].map(|k| rng.random_range(lo[k] - 0.1..hi[k] + 0.1));
        let p: V = (pose * Point3::from(local)).into();
        let want = box_sdf(local, lo, hi);
        let got = m.signed_distance_f64(p) as f64;
        assert!((got - want).abs() < 2e-5, "at {local:?}: {got} vs {want}");
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(512))]

    #[test]
    fn l_prism_matches_brute_force(x in -0.3f64..2.3, y in -0.3f64..1.3, z in -0.3f64..1.8) {
        let (v, t) = prism(&L_POLY, &L_CAP, L_H);
        let m = DesignModel::from_triangles(v.clone(), t.clone()).expect("prism");
        let inside = in_polygon(&L_POLY, x, y) && z > 0.0 && z < L_H;
        let want = reference_sdf(&v, &t, [x, y, z], inside);
        prop_assume!(want.abs() > 1e-5);
        let got = m.signed_distance_f64([x, y, z]) as f64;
        prop_assert!((got - want).abs() < 1e-5, "at {:?}: {} vs {}", [x, y, z], got, want);
    }

    #[test]
    fn l_prism_concave_edge_region(x in 0.1f64..0.3, y in 0.1f64..0.3, z in -0.05f64..0.05) {
        // Around the reflex vertical edge and its bottom corner, where pseudo-normals matter.
        let (v, t) = prism(&L_POLY, &L_CAP, L_H);
        let m = DesignModel::from_triangles(v.clone(), t.clone()).expect("prism");
        let inside = in_polygon(&L_POLY, x, y) && z > 0.0 && z < L_H;
        let want = reference_sdf(&v, &t, [x, y, z], inside);
        prop_assume!(want.abs() > 1e-5);
        let got = m.signed_distance_f64([x, y, z]) as f64;
        prop_assert!((got - want).abs() < 1e-5, "at {:?}: {} vs {}", [x, y, z], got, want);
    }
}

#[test]
fn scanned_face_of_a_box_from_each_side() {
    let (l, t, h) = (0.43, 0.06, 1.685);
    let m = box_model([0.0; 3], [l, t, h]);
    // (scanner, origin, u, normal, width)
    let cases: [(V, V, V, V, f64); 4] = [
        ([0.2, -3.0, 1.0], [0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, -1.0, 0.0], l),
        ([0.2, 3.0, 1.0], [l, t, 0.0], [-1.0, 0.0, 0.0], [0.0, 1.0, 0.0], l),
        ([-3.0, 0.03, 1.0], [0.0, t, 0.0], [0.0, -1.0, 0.0], [-1.0, 0.0, 0.0], t),
        ([3.0, 0.03, 1.0], [l, 0.0, 0.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0], t),
    ];
    for (scanner, origin, u, n, width) in cases {
        let f = m.scanned_face(scanner).expect("face");
        assert!(
            close(f.frame_at_start().origin, origin)
                && close(f.frame_at_start().u_axis, u)
                && close(f.normal_at(0.0), n),
            "{scanner:?}: {f:?}"
        );
        assert!(close(f.frame_at_start().v_axis, [0.0, 0.0, 1.0]));
        assert!((f.width - width).abs() < 1e-9 && (f.height - h).abs() < 1e-9, "{f:?}");
    }
    // Seen from straight above, no wall face looks at the scanner.
    let err = m.scanned_face([l / 2.0, t / 2.0, 10.0]).expect_err("above");
    assert!(matches!(err, DesignError::NoFaceTowardsScanner { .. }));
    // From the wall's corner, a rounding error in front of the front face's plane: edge-on,
    // not seen (a registered cloud's frame origin, taken for the scanner).
    let err = m.scanned_face([0.0, -1e-7, 0.0]).expect_err("edge-on");
    assert!(matches!(err, DesignError::NoFaceTowardsScanner { .. }));
    // High above it, the face is seen from 2 degrees off its plane, not from half a degree.
    let off = |deg: f64| [l / 2.0, -10.0 * deg.to_radians().tan(), h / 2.0 + 10.0];
    let f = m.scanned_face(off(2.0)).expect("2 degrees off");
    assert!(close(f.normal_at(0.0), [0.0, -1.0, 0.0]), "{f:?}");
    let err = m.scanned_face(off(0.5)).expect_err("half a degree off");
    assert!(matches!(err, DesignError::NoFaceTowardsScanner { .. }));
}

#[test]
fn scanned_face_of_l_wall() {
    let (v, t) = prism(&L_POLY, &L_CAP, L_H);
    let m = DesignModel::from_triangles(v, t).expect("prism");
    assert_eq!(m.planar_faces().len(), 8);
    let f = m.scanned_face([1.0, -3.0, 1.0]).expect("front");
    assert!(
        close(f.frame_at_start().origin, [0.0; 3])
            && close(f.normal_at(0.0), [0.0, -1.0, 0.0])
            && (f.width - 2.0).abs() < 1e-9
    );
    // From inside the notch the long leg's inner face is seen largest.
    let f = m.scanned_face([1.0, 1.0, 1.0]).expect("notch");
    assert!(close(f.frame_at_start().origin, [2.0, 0.2, 0.0]) && close(f.normal_at(0.0), [0.0, 1.0, 0.0]), "{f:?}");
    assert!((f.width - 1.8).abs() < 1e-9 && (f.height - L_H).abs() < 1e-9);
}

#[test]
fn scanned_face_of_rotated_wall() {
    let pose = Isometry3::new(Vector3::new(5.0, 2.0, 0.0), Vector3::new(0.0, 0.0, 0.5));
    let (v, t) = box_mesh([0.0; 3], [3.0, 0.1, 1.2]);
    let moved: Vec<V> = v.iter().map(|p| (pose * Point3::from(*p)).into()).collect();
    let m = DesignModel::from_triangles(moved, t).expect("wall");
    let scanner: V = (pose * Point3::new(1.5, -4.0, 1.5)).into();
    let f = m.scanned_face(scanner).expect("face");
    let r = |x: V| -> V { (pose.rotation * Vector3::from(x)).into() };
    let origin: V = (pose * Point3::origin()).into();
    assert!(
        close(f.frame_at_start().origin, origin)
            && close(f.frame_at_start().u_axis, r([1.0, 0.0, 0.0]))
            && close(f.normal_at(0.0), r([0.0, -1.0, 0.0]))
    );
    assert!((f.width - 3.0).abs() < 1e-9 && (f.height - 1.2).abs() < 1e-9);
}

fn obj_text(v: &[V], t: &[[u32; 3]]) -> String {
    let mut s = String::from("# box\no wall\n");
    for p in v {
        s += &format!("v {} {} {}\n", p[0], p[1], p[2]);
    }
    for tri in t {
        s += &format!("f {} {} {}\n", tri[0] + 1, tri[1] + 1, tri[2] + 1);
    }
    s
}

fn ply_text(v: &[V], t: &[[u32; 3]]) -> String {
    let mut s = format!(
        "ply\nformat ascii 1.0\nelement vertex {}\nproperty float x\nproperty float y\nproperty float z\nelement face {}\nproperty list uchar int vertex_indices\nend_header\n",
        v.len(),
        t.len()
    );
    for p in v {
        s += &format!("{} {} {}\n", p[0], p[1], p[2]);
    }
    for tri in t {
        s += &format!("3 {} {} {}\n", tri[0], tri[1], tri[2]);
    }
    s
}

#[test]
fn every_format_loads_the_same_box() {
    let (lo, hi) = ([0.0, 0.0, 0.0], [0.5, 0.25, 1.25]);
    let (v, t) = box_mesh(lo, hi);
    let files: [(Vec<u8>, MeshFormat); 4] = [
        (to_binary_stl(&v, &t), MeshFormat::Stl),
        (to_ascii_stl(&v, &t).into_bytes(), MeshFormat::Stl),
        (obj_text(&v, &t).into_bytes(), MeshFormat::Obj),
        (ply_text(&v, &t).into_bytes(), MeshFormat::Ply),
    ];
    for (bytes, format) in files {
        let m = DesignModel::from_bytes(&bytes, format).expect("load");
        assert_eq!((m.vertices().len(), m.triangles().len()), (8, 12), "{format:?}");
        let p = [0.25, -0.01, 0.6];
        assert!((m.signed_distance(p.map(|x| x as f32)) as f64 - box_sdf(p, lo, hi)).abs() < 1e-6, "{format:?}");
    }
    assert_eq!(MeshFormat::from_path("a/Wall.PLY").expect("ply"), MeshFormat::Ply);
    assert!(MeshFormat::from_path("wall.step").is_err());
}

#[test]
fn malformed_files_are_errors_with_reasons() {
    let (v, t) = box_mesh([0.0; 3], [0.5, 0.25, 1.25]);
    let mm: Vec<V> = v.iter().map(|p| p.map(|x| x * 1000.0)).collect();
    let err = DesignModel::from_bytes(&to_binary_stl(&mm, &t), MeshFormat::Stl).expect_err("mm");
    assert!(matches!(err, DesignError::NotMetres { extent_m } if (extent_m - 1250.0).abs() < 1e-6), "{err}");
    let mut nan = v.clone();
    nan[2][0] = f64::NAN;
    let err = DesignModel::from_bytes(&to_binary_stl(&nan, &t), MeshFormat::Stl).expect_err("nan");
    assert!(matches!(err, DesignError::Degenerate(ref r) if r.contains("non-finite")), "{err}");
    let err = DesignModel::from_bytes(&to_binary_stl(&v, &[]), MeshFormat::Stl).expect_err("empty");
    assert!(matches!(err, DesignError::Empty), "{err}");
    let stl = to_binary_stl(&v, &t);
    let err = DesignModel::from_bytes(&stl[..stl.len() - 50], MeshFormat::Stl).expect_err("truncated");
    assert!(matches!(err, DesignError::Parse { format: "STL", .. }), "{err}");
    let mut bad = t.clone();
    bad[4][1] = 8;
    let err = DesignModel::from_bytes(obj_text(&v, &bad).as_bytes(), MeshFormat::Obj).expect_err("obj index");
    assert!(matches!(err, DesignError::Parse { format: "OBJ", .. }), "{err}");
    let err = DesignModel::from_bytes(ply_text(&v, &bad).as_bytes(), MeshFormat::Ply).expect_err("ply index");
    assert!(err.to_string().contains("8"), "{err}");
    let err = DesignModel::from_bytes(ply_text(&v, &t[1..]).as_bytes(), MeshFormat::Ply).expect_err("open");
    assert!(matches!(err, DesignError::NotWatertight { .. }), "{err}");
    for format in [MeshFormat::Stl, MeshFormat::Obj, MeshFormat::Ply] {
        assert!(DesignModel::from_bytes(b"", format).is_err(), "{format:?}");
    }
}

#[test]
fn garbage_and_mutated_files_never_panic() {
    let (v, t) = box_mesh([0.0; 3], [0.5, 0.25, 1.25]);
    let seeds: [(Vec<u8>, MeshFormat); 4] = [
        (to_binary_stl(&v, &t), MeshFormat::Stl),
        (to_ascii_stl(&v, &t).into_bytes(), MeshFormat::Stl),
        (obj_text(&v, &t).into_bytes(), MeshFormat::Obj),
        (ply_text(&v, &t).into_bytes(), MeshFormat::Ply),
    ];
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    for (seed, format) in &seeds {
        for _ in 0..300 {
            let mut bytes = seed.clone();
            match rng.random_range(0..3) {
                0 => bytes.truncate(rng.random_range(0..bytes.len())),
                1 => {
                    for _ in 0..rng.random_range(1..8) {
                        let i = rng.random_range(0..bytes.len());
                        bytes[i] = rng.random();
                    }
                }
                _ => bytes = (0..rng.random_range(0..400)).map(|_| rng.random()).collect(),
            }
            let _ = DesignModel::from_bytes(&bytes, *format);
        }
    }
}
