//! Turns raw vertices and triangles into an indexed, closed, outward-oriented mesh with edge
//! adjacency, or says precisely why that is impossible.

use crate::core::error::DesignError;
use std::collections::HashMap;

/// A design whose largest extent exceeds this is almost surely in millimetres.
pub const MAX_EXTENT_M: f64 = 100.0;

/// A design whose largest extent is below this is no printed wall (a 1 cm one would be a
/// single filament's width): it was scaled wrong.
pub const MIN_EXTENT_M: f64 = 0.01;

/// A triangle whose doubled area is below this fraction of its longest edge squared is a sliver
/// with no usable normal; it is dropped before the topology checks.
const SLIVER_RATIO: f64 = 1e-12;

/// A validated mesh: every triangle has a usable normal, every edge is shared by exactly two
/// triangles winding it in opposite directions, and the enclosed volume is positive.
#[derive(Debug)]
pub struct CleanMesh {
    pub vertices: Vec<[f64; 3]>,
    pub triangles: Vec<[u32; 3]>,
    /// `neighbours[t][k]` shares edge k (vertices k and k+1 mod 3) with triangle t.
    pub neighbours: Vec<[u32; 3]>,
}

pub fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

pub fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
}

pub fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

pub fn norm(a: [f64; 3]) -> f64 {
    dot(a, a).sqrt()
}

/// Twice the area vector of a triangle (its normal scaled by twice its area).
pub fn area_vector(v: &[[f64; 3]], t: [u32; 3]) -> [f64; 3] {
    let a = v[t[0] as usize];
    cross(sub(v[t[1] as usize], a), sub(v[t[2] as usize], a))
}

/// Validates and cleans a triangle list; see [`CleanMesh`] for what holds afterwards.
pub fn clean(vertices: Vec<[f64; 3]>, triangles: Vec<[u32; 3]>) -> Result<CleanMesh, DesignError> {
    if triangles.is_empty() {
        return Err(DesignError::Empty);
    }
    if let Some((i, p)) = vertices.iter().enumerate().find(|(_, p)| !p.iter().all(|c| c.is_finite())) {
        return Err(DesignError::Degenerate(format!("vertex {i} has non-finite coordinates {p:?}")));
    }
    let n = vertices.len();
    if let Some((t, tri)) = triangles.iter().enumerate().find(|(_, tri)| tri.iter().any(|&i| i as usize >= n)) {
        return Err(DesignError::Degenerate(format!(
            "triangle {t} refers to vertices {tri:?}, but there are only {n}"
        )));
    }
    let (vertices, triangles) = weld(&vertices, &triangles);
    let total = triangles.len();
    let triangles: Vec<[u32; 3]> = triangles.into_iter().filter(|&t| !is_sliver(&vertices, t)).collect();
    if triangles.is_empty() {
        return Err(DesignError::Degenerate(format!("all {total} triangles have zero area")));
    }
    let (vertices, mut triangles) = compact(vertices, triangles);
    let extent = max_extent(&vertices);
    if extent > MAX_EXTENT_M {
        return Err(DesignError::NotMetres { extent_m: extent });
    }
    if extent < MIN_EXTENT_M {
        return Err(DesignError::TooSmall { extent_mm: extent * 1e3, min_mm: MIN_EXTENT_M * 1e3 });
    }
    let mut neighbours = adjacency(&vertices, &triangles)?;
    let volume = signed_volume(&vertices, &triangles);
    if volume.abs() <= 1e-12 * extent.powi(3) {
        return Err(DesignError::Degenerate(format!("the surface encloses no volume ({volume:e} m^3)")));
    }
    if volume < 0.0 {
        // Consistently inward: the whole surface is inside out (a common export mistake), so
        // flipping every triangle is the only reading under which "outside" makes sense.
        tracing::warn!(volume, "design mesh is oriented inwards; flipping all triangles");
        for (t, nb) in triangles.iter_mut().zip(neighbours.iter_mut()) {
            t.swap(1, 2);
            nb.swap(0, 2);
        }
    }
    Ok(CleanMesh { vertices, triangles, neighbours })
}

/// Merges vertices with bit-identical coordinates (STL stores triangle soups); -0 equals +0.
fn weld(vertices: &[[f64; 3]], triangles: &[[u32; 3]]) -> (Vec<[f64; 3]>, Vec<[u32; 3]>) {
    let mut index: HashMap<[u64; 3], u32> = HashMap::with_capacity(vertices.len());
    let mut out = Vec::with_capacity(vertices.len());
    let remap: Vec<u32> = vertices
        .iter()
        .map(|p| {
            let p = p.map(|c| c + 0.0);
            *index.entry(p.map(f64::to_bits)).or_insert_with(|| {
                out.push(p);
                (out.len() - 1) as u32
            })
        })
        .collect();
    let tris = triangles.iter().map(|t| t.map(|i| remap[i as usize])).collect();
    (out, tris)
}

fn is_sliver(v: &[[f64; 3]], t: [u32; 3]) -> bool {
    if t[0] == t[1] || t[1] == t[2] || t[0] == t[2] {
        return true;
    }
    let [a, b, c] = t.map(|i| v[i as usize]);
    let longest = [norm(sub(b, a)), norm(sub(c, b)), norm(sub(a, c))].into_iter().fold(0.0, f64::max);
    norm(area_vector(v, t)) <= SLIVER_RATIO * longest * longest
}

/// Drops vertices no triangle uses, so extents and pseudo-normals see only the surface.
fn compact(vertices: Vec<[f64; 3]>, triangles: Vec<[u32; 3]>) -> (Vec<[f64; 3]>, Vec<[u32; 3]>) {
    let mut remap = vec![u32::MAX; vertices.len()];
    let mut out = Vec::with_capacity(vertices.len());
    let tris = triangles
        .iter()
        .map(|t| {
            t.map(|i| {
                let slot = &mut remap[i as usize];
                if *slot == u32::MAX {
                    out.push(vertices[i as usize]);
                    *slot = (out.len() - 1) as u32;
                }
                *slot
            })
        })
        .collect();
    (out, tris)
}

pub fn bounds(vertices: &[[f64; 3]]) -> ([f64; 3], [f64; 3]) {
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for p in vertices {
        for k in 0..3 {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
    }
    (lo, hi)
}

fn max_extent(vertices: &[[f64; 3]]) -> f64 {
    let (lo, hi) = bounds(vertices);
    (0..3).map(|k| hi[k] - lo[k]).fold(0.0, f64::max)
}

/// Volume enclosed by the surface, positive when the triangles wind outwards.
fn signed_volume(v: &[[f64; 3]], triangles: &[[u32; 3]]) -> f64 {
    // Relative to the bounding-box centre, so that large coordinates do not cancel badly.
    let (lo, hi) = bounds(v);
    let c = [(lo[0] + hi[0]) / 2.0, (lo[1] + hi[1]) / 2.0, (lo[2] + hi[2]) / 2.0];
    triangles
        .iter()
        .map(|t| {
            let [a, b, d] = t.map(|i| sub(v[i as usize], c));
            dot(a, cross(b, d)) / 6.0
        })
        .sum()
}

/// Edge adjacency, rejecting open, non-manifold and inconsistently wound surfaces: without a
/// closed, oriented surface the sign of a distance means nothing.
fn adjacency(v: &[[f64; 3]], triangles: &[[u32; 3]]) -> Result<Vec<[u32; 3]>, DesignError> {
    // Undirected edge -> (uses, first triangle, its slot, whether it ran low -> high).
    let mut edges: HashMap<(u32, u32), (u32, u32, u32, bool)> = HashMap::with_capacity(triangles.len() * 3 / 2);
    let mut neighbours = vec![[u32::MAX; 3]; triangles.len()];
    let (mut nonmanifold, mut conflicting) = (0usize, 0usize);
    let (mut bad_manifold, mut bad_orient) = (None, None);
    for (t, tri) in triangles.iter().enumerate() {
        for k in 0..3 {
            let (a, b) = (tri[k], tri[(k + 1) % 3]);
            let forward = a < b;
            let key = if forward { (a, b) } else { (b, a) };
            let entry = edges.entry(key).or_insert((0, t as u32, k as u32, forward));
            entry.0 += 1;
            match entry.0 {
                1 => {}
                2 => {
                    let (_, t0, k0, f0) = *entry;
                    if f0 == forward {
                        conflicting += 1;
                        bad_orient.get_or_insert(key);
                    }
                    neighbours[t][k] = t0;
                    neighbours[t0 as usize][k0 as usize] = t as u32;
                }
                3 => {
                    nonmanifold += 1;
                    bad_manifold.get_or_insert(key);
                }
                _ => {}
            }
        }
    }
    let open: Vec<(u32, u32)> = edges.iter().filter(|(_, e)| e.0 == 1).map(|(k, _)| *k).collect();
    let midpoint = |(a, b): (u32, u32)| {
        let (p, q) = (v[a as usize], v[b as usize]);
        [(p[0] + q[0]) / 2.0, (p[1] + q[1]) / 2.0, (p[2] + q[2]) / 2.0]
    };
    if let Some(&key) = open.iter().min().or(bad_manifold.as_ref()) {
        return Err(DesignError::NotWatertight {
            open_edges: open.len(),
            nonmanifold_edges: nonmanifold,
            example: midpoint(key),
        });
    }
    if let Some(key) = bad_orient {
        return Err(DesignError::NotOriented { conflicting_edges: conflicting, example: midpoint(key) });
    }
    Ok(neighbours)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::core::design::box_mesh;

    #[test]
    fn box_is_clean_and_soup_is_welded() {
        let (v, t) = box_mesh([0.0; 3], [1.0, 0.2, 1.5]);
        // Triangle soup: every corner duplicated per triangle, as STL stores it.
        let soup: Vec<[f64; 3]> = t.iter().flat_map(|tri| tri.map(|i| v[i as usize])).collect();
        let tris: Vec<[u32; 3]> = (0..t.len() as u32).map(|i| [3 * i, 3 * i + 1, 3 * i + 2]).collect();
        let m = clean(soup, tris).expect("clean");
        assert_eq!(m.vertices.len(), 8);
        assert_eq!(m.triangles.len(), 12);
        assert!(m.neighbours.iter().flatten().all(|&n| (n as usize) < 12));
        assert!(signed_volume(&m.vertices, &m.triangles) > 0.29);
    }

    #[test]
    fn inside_out_box_is_flipped() {
        let (v, t) = box_mesh([0.0; 3], [1.0, 1.0, 1.0]);
        let inverted: Vec<[u32; 3]> = t.iter().map(|&[a, b, c]| [a, c, b]).collect();
        let m = clean(v, inverted).expect("clean");
        assert!((signed_volume(&m.vertices, &m.triangles) - 1.0).abs() < 1e-12);
        // Adjacency still names the triangle across each edge.
        for (t, tri) in m.triangles.iter().enumerate() {
            for k in 0..3 {
                let other = m.triangles[m.neighbours[t][k] as usize];
                let (a, b) = (tri[k], tri[(k + 1) % 3]);
                assert!(other.contains(&a) && other.contains(&b), "triangle {t} edge {k}");
            }
        }
    }

    #[test]
    fn open_nonmanifold_and_misoriented_surfaces_are_rejected() {
        let (v, t) = box_mesh([0.0; 3], [1.0, 1.0, 1.0]);
        let open = clean(v.clone(), t[1..].to_vec()).expect_err("open");
        assert!(matches!(open, DesignError::NotWatertight { open_edges: 3, .. }), "{open}");
        let mut flipped = t.clone();
        flipped[0].swap(1, 2);
        let err = clean(v.clone(), flipped).expect_err("misoriented");
        assert!(matches!(err, DesignError::NotOriented { conflicting_edges: 3, .. }), "{err}");
        let mut doubled = t.clone();
        doubled.extend_from_slice(&t[..2]);
        let err = clean(v, doubled).expect_err("non-manifold");
        assert!(matches!(err, DesignError::NotWatertight { nonmanifold_edges: n, .. } if n > 0), "{err}");
    }

    #[test]
    fn bad_values_are_rejected_with_reasons() {
        let (mut v, t) = box_mesh([0.0; 3], [1.0, 1.0, 1.0]);
        assert!(matches!(clean(v.clone(), vec![]), Err(DesignError::Empty)));
        let err = clean(v.clone(), vec![[0, 1, 99]]).expect_err("index");
        assert!(err.to_string().contains("99"), "{err}");
        let flat = clean(vec![[0.0; 3], [1.0, 0.0, 0.0], [2.0, 0.0, 0.0]], vec![[0, 1, 2]]).expect_err("sliver");
        assert!(matches!(flat, DesignError::Degenerate(_)), "{flat}");
        let mm: Vec<[f64; 3]> = v.iter().map(|p| p.map(|c| c * 1000.0 * 0.43)).collect();
        assert!(matches!(clean(mm, t.clone()), Err(DesignError::NotMetres { extent_m }) if extent_m > 400.0));
        let km: Vec<[f64; 3]> = v.iter().map(|p| p.map(|c| c * 0.43e-3)).collect();
        let err = clean(km, t.clone()).expect_err("kilometres");
        assert!(matches!(err, DesignError::TooSmall { extent_mm, .. } if (extent_mm - 0.43).abs() < 1e-9), "{err}");
        v[3][1] = f64::NAN;
        let err = clean(v, t).expect_err("nan");
        assert!(err.to_string().contains("vertex 3"), "{err}");
    }
}
