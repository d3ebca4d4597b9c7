//! Binary little-endian PLY: a cloud and a triangle mesh out (what CloudCompare reads), a
//! vertex element with float properties back in (what CloudCompare saves).

use std::collections::HashMap;

/// x, y, z of each point as float.
pub fn cloud(points: &[[f32; 3]]) -> Vec<u8> {
    let header = format!(
        "ply\nformat binary_little_endian 1.0\nelement vertex {}\nproperty float x\nproperty float y\nproperty float z\nend_header\n",
        points.len()
    );
    let mut out = Vec::with_capacity(header.len() + points.len() * 12);
    out.extend_from_slice(header.as_bytes());
    for p in points {
        for c in p {
            out.extend_from_slice(&c.to_le_bytes());
        }
    }
    out
}

/// Float vertices, triangles as `list uchar int vertex_indices`.
pub fn mesh(vertices: &[[f64; 3]], triangles: &[[u32; 3]]) -> Vec<u8> {
    let header = format!(
        "ply\nformat binary_little_endian 1.0\nelement vertex {}\nproperty float x\nproperty float y\nproperty float z\nelement face {}\nproperty list uchar int vertex_indices\nend_header\n",
        vertices.len(),
        triangles.len()
    );
    let mut out = Vec::with_capacity(header.len() + vertices.len() * 12 + triangles.len() * 13);
    out.extend_from_slice(header.as_bytes());
    for v in vertices {
        for c in v {
            out.extend_from_slice(&(*c as f32).to_le_bytes());
        }
    }
    for t in triangles {
        out.push(3);
        for i in t {
            out.extend_from_slice(&(*i as i32).to_le_bytes());
        }
    }
    out
}

/// The vertex element of a binary little-endian PLY whose vertex properties are all float or
/// double: the property names and, per property, its column of values as f32. Elements after the vertices
/// are ignored.
pub fn read_vertices(bytes: &[u8]) -> Result<(Vec<String>, Vec<Vec<f32>>), String> {
    const END: &[u8] = b"end_header\n";
    let end = bytes.windows(END.len()).position(|w| w == END).ok_or("PLY: no end_header")? + END.len();
    let header = std::str::from_utf8(&bytes[..end]).map_err(|_| "PLY: header is not text")?;
    let mut lines = header.lines();
    if lines.next() != Some("ply") {
        return Err("PLY: no 'ply' magic".into());
    }
    let (mut count, mut names, mut sizes) = (None, Vec::new(), Vec::new());
    let mut in_vertex = false;
    for line in lines {
        let words: Vec<&str> = line.split_whitespace().collect();
        match words.as_slice() {
            ["format", f, _] if *f != "binary_little_endian" => return Err(format!("PLY: format {f} not read")),
            ["element", name, n] => {
                in_vertex = *name == "vertex";
                if in_vertex {
                    count = Some(n.parse::<usize>().map_err(|_| format!("PLY: vertex count {n}"))?);
                } else if count.is_none() {
                    return Err(format!("PLY: element {name} before the vertices"));
                }
            }
            ["property", ty, name] if in_vertex => {
                sizes.push(match *ty {
                    "float" | "float32" => 4,
                    "double" | "float64" => 8,
                    other => return Err(format!("PLY: vertex property {name} of type {other} not read")),
                });
                names.push(name.to_string());
            }
            ["property", ..] if in_vertex => return Err(format!("PLY: vertex property '{line}' not read")),
            _ => {}
        }
    }
    let count = count.ok_or("PLY: no vertex element")?;
    let stride: usize = sizes.iter().sum();
    let body = &bytes[end..];
    if body.len() < count * stride {
        return Err(format!("PLY: {} vertex bytes, {} needed", body.len(), count * stride));
    }
    let mut columns: Vec<Vec<f32>> = sizes.iter().map(|_| Vec::with_capacity(count)).collect();
    for row in body[..count * stride].chunks_exact(stride.max(1)) {
        let mut at = 0;
        for (&size, column) in sizes.iter().zip(columns.iter_mut()) {
            let field = &row[at..at + size];
            at += size;
            column.push(match field.try_into() {
                Ok(b4) => f32::from_le_bytes(b4),
                Err(_) => field.try_into().map_or(f32::NAN, |b8| f64::from_le_bytes(b8) as f32),
            });
        }
    }
    Ok((names, columns))
}

/// Each triangle split in four at its edges' midpoints, `levels` times (12 triangles become
/// 12 * 4^levels); shared edges share their midpoint, so the mesh stays closed and keeps its
/// orientation.
pub fn subdivide(vertices: &[[f64; 3]], triangles: &[[u32; 3]], levels: u32) -> (Vec<[f64; 3]>, Vec<[u32; 3]>) {
    let (mut v, mut t) = (vertices.to_vec(), triangles.to_vec());
    for _ in 0..levels {
        let mut mid: HashMap<(u32, u32), u32> = HashMap::new();
        let mut next = Vec::with_capacity(t.len() * 4);
        for &[a, b, c] in &t {
            let mut m = |i: u32, j: u32| {
                *mid.entry((i.min(j), i.max(j))).or_insert_with(|| {
                    let (p, q) = (v[i as usize], v[j as usize]);
                    v.push([0, 1, 2].map(|k| (p[k] + q[k]) / 2.0));
                    (v.len() - 1) as u32
                })
            };
            let (ab, bc, ca) = (m(a, b), m(b, c), m(c, a));
            next.extend([[a, ab, ca], [ab, b, bc], [ca, bc, c], [ab, bc, ca]]);
        }
        t = next;
    }
    (v, t)
}
