//! A small PLY reader: ASCII and binary (either endianness), vertex x/y/z of any number type,
//! face index lists (`vertex_indices` or `vertex_index`) fanned into triangles; every other
//! element and property is parsed past and ignored.

use super::mesh_io::RawMesh;
use crate::core::error::DesignError;

fn err(reason: impl Into<String>) -> DesignError {
    DesignError::Parse { format: "PLY", reason: reason.into() }
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum Encoding {
    Ascii,
    Little,
    Big,
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum Scalar {
    I8,
    U8,
    I16,
    U16,
    I32,
    U32,
    F32,
    F64,
}

impl Scalar {
    fn parse(name: &str) -> Result<Self, DesignError> {
        Ok(match name {
            "char" | "int8" => Self::I8,
            "uchar" | "uint8" => Self::U8,
            "short" | "int16" => Self::I16,
            "ushort" | "uint16" => Self::U16,
            "int" | "int32" => Self::I32,
            "uint" | "uint32" => Self::U32,
            "float" | "float32" => Self::F32,
            "double" | "float64" => Self::F64,
            other => return Err(err(format!("unknown property type {other:?}"))),
        })
    }

    fn size(self) -> usize {
        match self {
            Self::I8 | Self::U8 => 1,
            Self::I16 | Self::U16 => 2,
            Self::I32 | Self::U32 | Self::F32 => 4,
            Self::F64 => 8,
        }
    }
}

#[derive(Debug)]
struct Property {
    name: String,
    /// `Some(count type)` for a list property.
    list: Option<Scalar>,
    item: Scalar,
}

#[derive(Debug)]
struct Element {
    name: String,
    count: usize,
    properties: Vec<Property>,
}

/// The body after the header: a cursor over binary values or ASCII tokens.
struct Body<'a> {
    encoding: Encoding,
    bytes: &'a [u8],
    pos: usize,
}

impl Body<'_> {
    fn next(&mut self, ty: Scalar) -> Result<f64, DesignError> {
        if self.encoding == Encoding::Ascii {
            return self.next_token();
        }
        let n = ty.size();
        let raw =
            self.bytes.get(self.pos..self.pos + n).ok_or_else(|| err("data ends before all elements are read"))?;
        self.pos += n;
        let mut b = [0u8; 8];
        b[..n].copy_from_slice(raw);
        if self.encoding == Encoding::Big {
            b[..n].reverse();
        }
        Ok(match ty {
            Scalar::I8 => b[0] as i8 as f64,
            Scalar::U8 => b[0] as f64,
            Scalar::I16 => i16::from_le_bytes([b[0], b[1]]) as f64,
            Scalar::U16 => u16::from_le_bytes([b[0], b[1]]) as f64,
            Scalar::I32 => i32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f64,
            Scalar::U32 => u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f64,
            Scalar::F32 => f32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f64,
            Scalar::F64 => f64::from_le_bytes(b),
        })
    }

    fn next_token(&mut self) -> Result<f64, DesignError> {
        let rest = &self.bytes[self.pos..];
        let start = rest.iter().position(|c| !c.is_ascii_whitespace()).ok_or_else(|| err("data ends early"))?;
        let len = rest[start..].iter().position(|c| c.is_ascii_whitespace()).unwrap_or(rest.len() - start);
        self.pos += start + len;
        let token = std::str::from_utf8(&rest[start..start + len]).map_err(|_| err("non-text data in ASCII body"))?;
        token.parse::<f64>().map_err(|_| err(format!("{token:?} is not a number")))
    }
}

/// Splits the header off and parses it; returns the encoding, elements and body offset.
fn header(bytes: &[u8]) -> Result<(Encoding, Vec<Element>, usize), DesignError> {
    if !bytes.starts_with(b"ply") {
        return Err(err("does not start with \"ply\""));
    }
    let marker = b"end_header";
    let end = bytes.windows(marker.len()).position(|w| w == marker).ok_or_else(|| err("no end_header"))?;
    let mut body = end + marker.len();
    // The header ends with the line break after end_header (\n or \r\n).
    if bytes.get(body) == Some(&b'\r') {
        body += 1;
    }
    if bytes.get(body) == Some(&b'\n') {
        body += 1;
    }
    let text = std::str::from_utf8(&bytes[..end]).map_err(|_| err("header is not text"))?;
    let mut encoding = None;
    let mut elements: Vec<Element> = Vec::new();
    for line in text.lines().skip(1) {
        let words: Vec<&str> = line.split_whitespace().collect();
        match words.as_slice() {
            [] | ["comment", ..] | ["obj_info", ..] => {}
            ["format", f, _version] => {
                encoding = Some(match *f {
                    "ascii" => Encoding::Ascii,
                    "binary_little_endian" => Encoding::Little,
                    "binary_big_endian" => Encoding::Big,
                    other => return Err(err(format!("unknown format {other:?}"))),
                })
            }
            ["element", name, count] => {
                let count = count.parse().map_err(|_| err(format!("element {name} count {count:?}")))?;
                elements.push(Element { name: name.to_string(), count, properties: Vec::new() });
            }
            ["property", "list", count, item, name] => {
                let property =
                    Property { name: name.to_string(), list: Some(Scalar::parse(count)?), item: Scalar::parse(item)? };
                elements.last_mut().ok_or_else(|| err("property before any element"))?.properties.push(property);
            }
            ["property", ty, name] => {
                let property = Property { name: name.to_string(), list: None, item: Scalar::parse(ty)? };
                elements.last_mut().ok_or_else(|| err("property before any element"))?.properties.push(property);
            }
            _ => return Err(err(format!("unexpected header line {line:?}"))),
        }
    }
    let encoding = encoding.ok_or_else(|| err("header has no format line"))?;
    Ok((encoding, elements, body))
}

pub fn read_ply(bytes: &[u8]) -> Result<RawMesh, DesignError> {
    let (encoding, elements, start) = header(bytes)?;
    let mut body = Body { encoding, bytes, pos: start };
    let mut vertices = Vec::new();
    let mut triangles = Vec::new();
    let mut polygon = Vec::new();
    for element in &elements {
        let is_vertex = element.name == "vertex";
        let is_face = element.name == "face";
        let slot = |name: &str| element.properties.iter().position(|p| p.name == name && p.list.is_none());
        let xyz = [slot("x"), slot("y"), slot("z")];
        if is_vertex && xyz.iter().any(Option::is_none) {
            return Err(err("vertex element lacks x, y or z"));
        }
        let indices = element
            .properties
            .iter()
            .position(|p| p.list.is_some() && matches!(p.name.as_str(), "vertex_indices" | "vertex_index"));
        if is_face && indices.is_none() {
            return Err(err("face element has no vertex_indices list"));
        }
        if element.properties.is_empty() {
            continue; // rows of nothing: a huge count must not spin
        }
        // Never trust a count for allocation: each row takes at least one byte.
        let room = bytes.len().saturating_sub(start);
        if is_vertex {
            vertices.reserve(element.count.min(room));
        }
        for row in 0..element.count {
            let mut p = [0.0; 3];
            for (k, property) in element.properties.iter().enumerate() {
                if let Some(count_ty) = property.list {
                    let n = body.next(count_ty)?;
                    if !(n >= 0.0 && n.fract() == 0.0 && n as usize <= room) {
                        return Err(err(format!("{} row {row}: list length {n}", element.name)));
                    }
                    let take = is_face && Some(k) == indices;
                    polygon.clear();
                    for _ in 0..n as usize {
                        let i = body.next(property.item)?;
                        if take {
                            polygon.push(i);
                        }
                    }
                    if take {
                        fan(&polygon, row, &mut triangles)?;
                    }
                } else {
                    let value = body.next(property.item)?;
                    if is_vertex {
                        if let Some(axis) = xyz.iter().position(|&s| s == Some(k)) {
                            p[axis] = value;
                        }
                    }
                }
            }
            if is_vertex {
                vertices.push(p);
            }
        }
    }
    Ok((vertices, triangles))
}

/// Triangulates one face as a fan; indices must be non-negative integers.
fn fan(polygon: &[f64], row: usize, triangles: &mut Vec<[u32; 3]>) -> Result<(), DesignError> {
    if polygon.len() < 3 {
        return Err(err(format!("face {row} has {} vertices", polygon.len())));
    }
    let index = |x: f64| {
        if x >= 0.0 && x.fract() == 0.0 && x <= u32::MAX as f64 {
            Ok(x as u32)
        } else {
            Err(err(format!("face {row} has vertex index {x}")))
        }
    };
    let first = index(polygon[0])?;
    for pair in polygon[1..].windows(2) {
        triangles.push([first, index(pair[0])?, index(pair[1])?]);
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::core::design::box_mesh;

    /// Writes a box as binary PLY with double coordinates, an extra property and a quad.
    fn binary_ply(big: bool) -> Vec<u8> {
        let fmt = if big { "binary_big_endian" } else { "binary_little_endian" };
        let (v, _) = box_mesh([0.0; 3], [1.0, 2.0, 3.0]);
        let mut out = format!(
            "ply\r\nformat {fmt} 1.0\r\ncomment test\r\nelement vertex 8\r\nproperty double x\r\nproperty double y\r\nproperty double z\r\nproperty uchar red\r\nelement face 2\r\nproperty list uchar int vertex_indices\r\nend_header\r\n"
        )
        .into_bytes();
        for p in &v {
            for c in p {
                out.extend(if big { c.to_be_bytes() } else { c.to_le_bytes() });
            }
            out.push(200);
        }
        for face in [[0i32, 2, 3, 1].as_slice(), &[4, 5, 7]] {
            out.push(face.len() as u8);
            for i in face {
                out.extend(if big { i.to_be_bytes() } else { i.to_le_bytes() });
            }
        }
        out
    }

    #[test]
    fn binary_both_endiannesses() {
        for big in [false, true] {
            let (v, t) = read_ply(&binary_ply(big)).expect("ply");
            assert_eq!(v.len(), 8);
            assert_eq!(v[7], [1.0, 2.0, 3.0]);
            assert_eq!(t, vec![[0, 2, 3], [0, 3, 1], [4, 5, 7]]);
        }
    }

    #[test]
    fn ascii_with_other_elements() {
        let ply = "ply\nformat ascii 1.0\nelement vertex 3\nproperty float y\nproperty float x\nproperty float z\nelement face 1\nproperty list uchar uint vertex_index\nelement edge 1\nproperty int vertex1\nproperty int vertex2\nend_header\n0 1 2\n3 4 5\n6 7 8\n3 0 1 2\n0 1\n";
        let (v, t) = read_ply(ply.as_bytes()).expect("ply");
        assert_eq!(v, vec![[1.0, 0.0, 2.0], [4.0, 3.0, 5.0], [7.0, 6.0, 8.0]]);
        assert_eq!(t, vec![[0, 1, 2]]);
    }

    #[test]
    fn malformed_ply_is_an_error() {
        let good = binary_ply(false);
        assert!(read_ply(&good[..good.len() - 3]).is_err(), "truncated");
        assert!(read_ply(b"ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nend_header\n0\n").is_err());
        assert!(read_ply(b"ply\nformat ascii 1.0\nelement vertex 4000000000\nproperty float x\nproperty float y\nproperty float z\nend_header\n").is_err());
        let neg = "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0 1 0 0 0 1 0\n3 0 -1 2\n";
        let e = read_ply(neg.as_bytes()).expect_err("negative index");
        assert!(e.to_string().contains("-1"), "{e}");
        assert!(read_ply(b"plyx").is_err());
        let hollow = b"ply\nformat ascii 1.0\nelement nothing 4000000000\nend_header\n";
        assert_eq!(read_ply(hollow).expect("empty element").1.len(), 0);
        assert!(read_ply(b"").is_err());
    }
}
