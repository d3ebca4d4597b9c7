//! The design model: a triangle mesh in metres in the design frame, loaded from STL, OBJ or PLY
//! bytes, with signed distance queries and the detection of the face the scanner looks at.

use crate::error::DesignError;
use crate::geometry::Face;

/// Mesh file formats we read.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MeshFormat {
    Stl,
    Obj,
    Ply,
}

impl MeshFormat {
    /// From a file name's extension (case-insensitive).
    pub fn from_path(path: &str) -> Result<Self, DesignError> {
        let ext = path.rsplit('.').next().unwrap_or_default().to_ascii_lowercase();
        match ext.as_str() {
            "stl" => Ok(Self::Stl),
            "obj" => Ok(Self::Obj),
            "ply" => Ok(Self::Ply),
            _ => Err(DesignError::UnknownFormat { what: path.to_string() }),
        }
    }
}

pub struct DesignModel {
    vertices: Vec<[f64; 3]>,
    triangles: Vec<[u32; 3]>,
}

impl std::fmt::Debug for DesignModel {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "DesignModel({} vertices, {} triangles)", self.vertices.len(), self.triangles.len())
    }
}

impl DesignModel {
    pub fn from_bytes(bytes: &[u8], format: MeshFormat) -> Result<Self, DesignError> {
        let _ = (bytes, format);
        unimplemented!("design")
    }

    pub fn from_triangles(vertices: Vec<[f64; 3]>, triangles: Vec<[u32; 3]>) -> Result<Self, DesignError> {
        Ok(Self { vertices, triangles })
    }

    /// Signed distance of a design-frame point: positive outside the material.
    pub fn signed_distance(&self, p: [f32; 3]) -> f32 {
        let _ = p;
        unimplemented!("design")
    }

    /// The planar face whose outward side looks at the scanner.
    pub fn scanned_face(&self, scanner: [f64; 3]) -> Result<Face, DesignError> {
        let _ = scanner;
        unimplemented!("design")
    }

    pub fn vertices(&self) -> &[[f64; 3]] {
        &self.vertices
    }
    pub fn triangles(&self) -> &[[u32; 3]] {
        &self.triangles
    }
}

/// An axis-aligned box as a closed, outward-oriented triangle mesh.
pub fn box_mesh(min: [f64; 3], max: [f64; 3]) -> (Vec<[f64; 3]>, Vec<[u32; 3]>) {
    let _ = (min, max);
    unimplemented!("design")
}

/// Binary STL bytes of a mesh (what the simulator ships as the design file).
pub fn to_binary_stl(vertices: &[[f64; 3]], triangles: &[[u32; 3]]) -> Vec<u8> {
    let _ = (vertices, triangles);
    unimplemented!("design")
}
