//! Reading STL and OBJ bytes into raw vertex and triangle lists, and writing binary STL.

use crate::core::error::DesignError;
use std::io::Cursor;

/// Raw mesh as read from a file, before validation.
pub type RawMesh = (Vec<[f64; 3]>, Vec<[u32; 3]>);

const STL_HEADER: usize = 84;
const STL_RECORD: usize = 50;

fn stl_err(reason: impl Into<String>) -> DesignError {
    DesignError::Parse { format: "STL", reason: reason.into() }
}

/// Runs a third-party parser so that a panic on hostile input becomes an error, not a crash.
fn guarded<T>(format: &'static str, f: impl FnOnce() -> Result<T, DesignError>) -> Result<T, DesignError> {
    std::panic::catch_unwind(std::panic::AssertUnwindSafe(f))
        .unwrap_or_else(|_| Err(DesignError::Parse { format, reason: "the parser rejected the input".into() }))
}

/// Binary or ASCII STL. Binary is recognised by its exact size, because many exporters start
/// binary headers with "solid" too.
pub fn read_stl(bytes: &[u8]) -> Result<RawMesh, DesignError> {
    if bytes.len() >= STL_HEADER {
        let count = u32::from_le_bytes([bytes[80], bytes[81], bytes[82], bytes[83]]) as usize;
        if count.checked_mul(STL_RECORD).and_then(|b| b.checked_add(STL_HEADER)) == Some(bytes.len()) {
            return Ok(read_binary_stl(&bytes[STL_HEADER..]));
        }
        if !bytes.starts_with(b"solid") {
            let expected = STL_HEADER as u64 + count as u64 * STL_RECORD as u64;
            return Err(stl_err(format!(
                "binary header announces {count} triangles ({expected} bytes), but the data has {} bytes",
                bytes.len()
            )));
        }
    } else if !bytes.starts_with(b"solid") {
        return Err(stl_err(format!("{} bytes is shorter than a binary STL header (84 bytes)", bytes.len())));
    }
    read_ascii_stl(bytes)
}

fn read_binary_stl(records: &[u8]) -> RawMesh {
    let mut vertices = Vec::with_capacity(records.len() / STL_RECORD * 3);
    for rec in records.chunks_exact(STL_RECORD) {
        for k in 0..3 {
            let at = |i: usize| {
                let o = 12 + 12 * k + 4 * i;
                f32::from_le_bytes([rec[o], rec[o + 1], rec[o + 2], rec[o + 3]]) as f64
            };
            vertices.push([at(0), at(1), at(2)]);
        }
    }
    let triangles = (0..vertices.len() as u32 / 3).map(|t| [3 * t, 3 * t + 1, 3 * t + 2]).collect();
    (vertices, triangles)
}

fn read_ascii_stl(bytes: &[u8]) -> Result<RawMesh, DesignError> {
    // stl_io wants "solid " with a space; a bare "solid" line is common and just as valid.
    let patched;
    let bytes = if bytes.starts_with(b"solid ") {
        bytes
    } else {
        patched = [b"solid ".as_slice(), &bytes[5..]].concat();
        patched.as_slice()
    };
    guarded("STL", || {
        let mut cursor = Cursor::new(bytes);
        let mesh = stl_io::read_stl(&mut cursor).map_err(|e| stl_err(format!("ASCII STL: {e}")))?;
        let vertices = mesh.vertices.iter().map(|v| v.0.map(f64::from)).collect();
        let triangles = mesh.faces.iter().map(|f| f.vertices.map(|i| i as u32)).collect();
        Ok((vertices, triangles))
    })
}

/// Wavefront OBJ: all objects' faces, polygons triangulated; materials are ignored.
pub fn read_obj(bytes: &[u8]) -> Result<RawMesh, DesignError> {
    let obj_err = |reason: String| DesignError::Parse { format: "OBJ", reason };
    guarded("OBJ", || {
        let options = tobj::LoadOptions { triangulate: true, single_index: false, ..Default::default() };
        let (models, _) =
            tobj::load_obj_buf(&mut Cursor::new(bytes), &options, |_| Err(tobj::LoadError::OpenFileFailed))
                .map_err(|e| obj_err(e.to_string()))?;
        let mut vertices = Vec::new();
        let mut triangles = Vec::new();
        for model in &models {
            let mesh = &model.mesh;
            let base = vertices.len();
            vertices.extend(mesh.positions.chunks_exact(3).map(|p| [p[0] as f64, p[1] as f64, p[2] as f64]));
            let local = vertices.len() - base;
            for tri in mesh.indices.chunks_exact(3) {
                if let Some(&bad) = tri.iter().find(|&&i| i as usize >= local) {
                    return Err(obj_err(format!("object {:?} face refers to vertex {bad} of {local}", model.name)));
                }
                triangles.push([tri[0], tri[1], tri[2]].map(|i| (i as usize + base) as u32));
            }
        }
        Ok((vertices, triangles))
    })
}

/// ASCII STL of a mesh: the other STL dialect the loader reads (tests and fuzz seeds). Normals
/// are written as zero, which readers recompute from the winding.
pub fn to_ascii_stl(vertices: &[[f64; 3]], triangles: &[[u32; 3]]) -> String {
    let mut s = String::from("solid filament_qc\n");
    let at = |i: u32| vertices.get(i as usize).copied().unwrap_or([f64::NAN; 3]);
    for t in triangles {
        s += "facet normal 0 0 0\nouter loop\n";
        for p in t.map(at) {
            s += &format!("vertex {} {} {}\n", p[0], p[1], p[2]);
        }
        s += "endloop\nendfacet\n";
    }
    s + "endsolid filament_qc\n"
}

/// Binary STL of a mesh (what the simulator ships as the design file). Normals are recomputed
/// from the winding, which is what readers trust anyway.
pub fn to_binary_stl(vertices: &[[f64; 3]], triangles: &[[u32; 3]]) -> Vec<u8> {
    let mut out = Vec::with_capacity(STL_HEADER + STL_RECORD * triangles.len());
    let mut header = [b' '; 80];
    let title = b"binary STL written by filament-qc";
    header[..title.len()].copy_from_slice(title);
    out.extend_from_slice(&header);
    out.extend_from_slice(&(triangles.len() as u32).to_le_bytes());
    let at = |i: u32| vertices.get(i as usize).copied().unwrap_or([f64::NAN; 3]);
    for t in triangles {
        let [a, b, c] = t.map(at);
        let n = super::validate::cross(super::validate::sub(b, a), super::validate::sub(c, a));
        let len = super::validate::norm(n);
        let n = if len > 0.0 { n.map(|x| x / len) } else { [0.0; 3] };
        for p in [n, a, b, c] {
            for x in p {
                out.extend_from_slice(&(x as f32).to_le_bytes());
            }
        }
        out.extend_from_slice(&[0, 0]);
    }
    out
}

/// An axis-aligned box as a closed, outward-oriented triangle mesh.
pub fn box_mesh(min: [f64; 3], max: [f64; 3]) -> RawMesh {
    // Corner i has x from bit 0, y from bit 1, z from bit 2 (0 = min, 1 = max).
    let vertices = (0..8)
        .map(|i| {
            let pick = |k: usize| if i >> k & 1 == 0 { min[k] } else { max[k] };
            [pick(0), pick(1), pick(2)]
        })
        .collect();
    let triangles = vec![
        [0, 2, 1], // z = min
        [1, 2, 3],
        [4, 5, 6], // z = max
        [5, 7, 6],
        [0, 1, 4], // y = min
        [1, 5, 4],
        [2, 6, 3], // y = max
        [3, 6, 7],
        [0, 4, 2], // x = min
        [2, 4, 6],
        [1, 3, 5], // x = max
        [3, 7, 5],
    ];
    (vertices, triangles)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn binary_stl_round_trip() {
        let (v, t) = box_mesh([0.0, 0.0, 0.0], [0.5, 0.25, 2.0]);
        let bytes = to_binary_stl(&v, &t);
        assert_eq!(bytes.len(), 84 + 50 * 12);
        let (rv, rt) = read_stl(&bytes).expect("read");
        assert_eq!(rt.len(), 12);
        for (tri, orig) in rt.iter().zip(&t) {
            for k in 0..3 {
                assert_eq!(rv[tri[k] as usize], v[orig[k] as usize]);
            }
        }
    }

    #[test]
    fn binary_stl_with_solid_header_is_binary() {
        let (v, t) = box_mesh([0.0; 3], [1.0; 3]);
        let mut bytes = to_binary_stl(&v, &t);
        bytes[..6].copy_from_slice(b"solid ");
        assert_eq!(read_stl(&bytes).expect("read").1.len(), 12);
    }

    #[test]
    fn truncated_and_garbage_stl_are_errors() {
        let (v, t) = box_mesh([0.0; 3], [1.0; 3]);
        let bytes = to_binary_stl(&v, &t);
        let err = read_stl(&bytes[..bytes.len() - 7]).expect_err("truncated");
        assert!(err.to_string().contains("12 triangles"), "{err}");
        assert!(read_stl(&bytes[..40]).is_err());
        assert!(read_stl(b"").is_err());
        assert!(read_stl(b"solid x\n facet normal 0 0 1\n outer loop\n vertex 0 0\n").is_err());
    }

    #[test]
    fn ascii_stl_with_and_without_name() {
        let body =
            "facet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 0 1 0\nendloop\nendfacet\nendsolid\n";
        for head in ["solid wall\n", "solid\n"] {
            let (v, t) = read_stl(format!("{head}{body}").as_bytes()).expect("ascii");
            assert_eq!((v.len(), t.len()), (3, 1));
            assert_eq!(v[t[0][1] as usize], [1.0, 0.0, 0.0]);
        }
    }

    #[test]
    fn obj_with_quads_and_negative_indices() {
        let obj = "o wall\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3 4\nf -4 -2 -1\n";
        let (v, t) = read_obj(obj.as_bytes()).expect("obj");
        assert_eq!(v.len(), 4);
        assert_eq!(t.len(), 3);
        assert!(read_obj(b"v 0 0 0\nf 1 2 3\n").is_err());
        assert!(read_obj(b"v 0 0 zero\n").is_err());
    }
}
