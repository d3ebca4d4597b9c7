//! Planar faces of the design (edge-connected coplanar triangles) and the choice of the one the
//! scanner looks at, with its face frame.

use super::validate::{area_vector, cross, dot, norm, sub, CleanMesh};
use crate::core::error::DesignError;
use crate::core::geometry::Face;

/// Triangles whose normals differ by less than this (cosine of 1 degree) may share a face.
const COPLANAR_COS: f64 = 0.999_847_7;
/// ... and whose vertices lie within this distance of the face plane.
const COPLANAR_OFFSET_M: f64 = 1e-3;
/// A face steeper than this (|n.z| below) is a wall face rather than a top or bottom.
const MAX_VERTICAL_NZ: f64 = 0.5;
/// A face is seen only from more than 1 degree off its own plane (the cosine of the view to its
/// normal above sin 1°): edge-on, the beam grazes it and returns nothing a map could be made
/// of, and a viewpoint in the face's plane (a registered cloud's frame origin at the wall's
/// corner) would otherwise see it or not by the sign of a rounding error.
const MIN_VIEW_COS: f64 = 0.017_452_4;

/// One planar face: its triangles and area-weighted plane.
#[derive(Clone, Debug)]
pub struct PlanarFace {
    pub triangles: Vec<u32>,
    /// Outward unit normal.
    pub normal: [f64; 3],
    /// Plane offset: `normal . p` for points p on the face.
    pub offset: f64,
    pub area: f64,
    pub centroid: [f64; 3],
}

/// Groups triangles into planar faces by flood fill across shared edges, comparing each
/// candidate with the seed's plane so that a gently curved surface does not chain into one face.
pub fn planar_faces(mesh: &CleanMesh) -> Vec<PlanarFace> {
    let v = &mesh.vertices;
    let normals: Vec<([f64; 3], f64)> = mesh
        .triangles
        .iter()
        .map(|&t| {
            let a = area_vector(v, t);
            let len = norm(a);
            (a.map(|x| x / len), len / 2.0)
        })
        .collect();
    let mut group = vec![u32::MAX; mesh.triangles.len()];
    let mut faces = Vec::new();
    let mut stack = Vec::new();
    for seed in 0..mesh.triangles.len() {
        if group[seed] != u32::MAX {
            continue;
        }
        let id = faces.len() as u32;
        let (n0, _) = normals[seed];
        let d0 = dot(n0, v[mesh.triangles[seed][0] as usize]);
        let mut members = Vec::new();
        group[seed] = id;
        stack.push(seed as u32);
        while let Some(t) = stack.pop() {
            members.push(t);
            for &nb in &mesh.neighbours[t as usize] {
                let nbu = nb as usize;
                if group[nbu] != u32::MAX || dot(normals[nbu].0, n0) < COPLANAR_COS {
                    continue;
                }
                let on_plane =
                    mesh.triangles[nbu].iter().all(|&i| (dot(n0, v[i as usize]) - d0).abs() <= COPLANAR_OFFSET_M);
                if on_plane {
                    group[nbu] = id;
                    stack.push(nb);
                }
            }
        }
        faces.push(summarize(mesh, &normals, members));
    }
    faces
}

fn summarize(mesh: &CleanMesh, normals: &[([f64; 3], f64)], triangles: Vec<u32>) -> PlanarFace {
    let v = &mesh.vertices;
    let (mut n, mut c, mut area) = ([0.0; 3], [0.0; 3], 0.0);
    for &t in &triangles {
        let (nt, a) = normals[t as usize];
        let tri = mesh.triangles[t as usize].map(|i| v[i as usize]);
        for k in 0..3 {
            n[k] += nt[k] * a;
            c[k] += a * (tri[0][k] + tri[1][k] + tri[2][k]) / 3.0;
        }
        area += a;
    }
    let len = norm(n);
    let normal = n.map(|x| x / len);
    let centroid = c.map(|x| x / area);
    PlanarFace { triangles, normal, offset: dot(normal, centroid), area, centroid }
}

/// The face frame of a planar face: v is world up projected onto the plane, u = v x n, and the
/// origin is the (u, v) bounding-box corner of the face's vertices, on the plane.
pub fn frame(mesh: &CleanMesh, face: &PlanarFace) -> Option<Face> {
    let n = face.normal;
    let up = [0.0, 0.0, 1.0];
    let along = sub(up, n.map(|x| x * n[2]));
    let len = norm(along);
    if len < 1e-9 {
        return None;
    }
    let v_axis = along.map(|x| x / len);
    let u_axis = cross(v_axis, n);
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for &t in &face.triangles {
        for &i in &mesh.triangles[t as usize] {
            let d = sub(mesh.vertices[i as usize], face.centroid);
            let uv = [dot(d, u_axis), dot(d, v_axis)];
            for k in 0..2 {
                lo[k] = lo[k].min(uv[k]);
                hi[k] = hi[k].max(uv[k]);
            }
        }
    }
    let origin = [0, 1, 2].map(|k| face.centroid[k] + lo[0] * u_axis[k] + lo[1] * v_axis[k]);
    Some(Face::planar(origin, u_axis, v_axis, n, hi[0] - lo[0], hi[1] - lo[1]))
}

/// The near-vertical face whose outward side is seen largest from the scanner (area times the
/// cosine of the viewing angle), among those seen from more than [`MIN_VIEW_COS`] off their
/// plane.
pub fn scanned_face(mesh: &CleanMesh, faces: &[PlanarFace], scanner: [f64; 3]) -> Result<Face, DesignError> {
    let seen = |f: &PlanarFace| {
        let to_scanner = sub(scanner, f.centroid);
        let dist = norm(to_scanner);
        let cos = if dist > 0.0 { dot(f.normal, to_scanner) / dist } else { 0.0 };
        (f.normal[2].abs() < MAX_VERTICAL_NZ && cos > MIN_VIEW_COS).then_some(f.area * cos)
    };
    let best = faces.iter().filter_map(|f| seen(f).map(|s| (s, f))).max_by(|a, b| a.0.total_cmp(&b.0)).map(|(_, f)| f);
    best.and_then(|f| frame(mesh, f)).ok_or(DesignError::NoFaceTowardsScanner { scanner })
}

/// The planar face a [`Face`] frame was made from: same plane, centroid inside its extent.
pub fn matching<'a>(faces: &'a [PlanarFace], face: &Face) -> Option<&'a PlanarFace> {
    let tol = COPLANAR_OFFSET_M;
    faces
        .iter()
        .filter(|f| {
            let [u, v, w] = face.to_face(&f.centroid.into());
            dot(f.normal, face.normal_at(u)) >= COPLANAR_COS
                && w.abs() <= tol
                && (-tol..=face.width + tol).contains(&u)
                && (-tol..=face.height + tol).contains(&v)
        })
        .max_by(|a, b| a.area.total_cmp(&b.area))
}
