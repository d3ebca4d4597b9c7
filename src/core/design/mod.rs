//! The design model: a triangle mesh in metres in the design frame, loaded from STL, OBJ or PLY
//! bytes, with signed distance queries and the detection of the face the scanner looks at.

mod clearance;
mod face;
mod mesh_io;
mod ply;
mod validate;

pub use clearance::FaceClearance;
pub use face::PlanarFace;
pub use validate::MAX_EXTENT_M;

use crate::core::error::DesignError;
use crate::core::geometry::Face;
use parry3d::math::Vector;
use parry3d::query::PointQuery;
use parry3d::shape::{TriMesh, TriMeshFlags};
use validate::CleanMesh;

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

/// A closed, outward-oriented design mesh, ready for signed distance queries from many threads.
pub struct DesignModel {
    mesh: CleanMesh,
    faces: Vec<PlanarFace>,
    /// The query mesh stores f32 coordinates relative to this point (the bounding-box centre),
    /// so that designs placed far from the origin keep sub-micrometre resolution.
    centre: [f64; 3],
    query: TriMesh,
}

impl std::fmt::Debug for DesignModel {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "DesignModel({} vertices, {} triangles)", self.mesh.vertices.len(), self.mesh.triangles.len())
    }
}

impl DesignModel {
    /// Parses a mesh file's bytes and validates it as [`DesignModel::from_triangles`] does.
    pub fn from_bytes(bytes: &[u8], format: MeshFormat) -> Result<Self, DesignError> {
        let (vertices, triangles) = match format {
            MeshFormat::Stl => mesh_io::read_stl(bytes)?,
            MeshFormat::Obj => mesh_io::read_obj(bytes)?,
            MeshFormat::Ply => ply::read_ply(bytes)?,
        };
        Self::from_triangles(vertices, triangles)
    }

    /// Validates a mesh: finite coordinates, indices in range, at least one triangle with area,
    /// metres (largest extent at most [`MAX_EXTENT_M`]), closed and consistently oriented.
    /// Duplicate vertices are merged and zero-area triangles dropped; a surface wound inwards as
    /// a whole is flipped.
    pub fn from_triangles(vertices: Vec<[f64; 3]>, triangles: Vec<[u32; 3]>) -> Result<Self, DesignError> {
        let mesh = validate::clean(vertices, triangles)?;
        let (lo, hi) = validate::bounds(&mesh.vertices);
        let centre = [0, 1, 2].map(|k| (lo[k] + hi[k]) / 2.0);
        let local = mesh
            .vertices
            .iter()
            .map(|p| Vector::new((p[0] - centre[0]) as f32, (p[1] - centre[1]) as f32, (p[2] - centre[2]) as f32))
            .collect();
        // ORIENTED makes parry keep angle-weighted vertex and edge pseudo-normals (Baerentzen &
        // Aanaes), which give the correct inside test at edges and corners too.
        let query = TriMesh::with_flags(local, mesh.triangles.clone(), TriMeshFlags::ORIENTED)
            .map_err(|e| DesignError::Degenerate(format!("cannot index the mesh: {e:?}")))?;
        let faces = face::planar_faces(&mesh);
        Ok(Self { mesh, faces, centre, query })
    }

    /// Signed distance of a design-frame point: positive outside the material. NaN for a
    /// non-finite point.
    pub fn signed_distance(&self, p: [f32; 3]) -> f32 {
        self.signed_distance_f64(p.map(f64::from))
    }

    /// As [`DesignModel::signed_distance`], for a point given in f64 (no rounding before the
    /// shift to the mesh centre).
    pub fn signed_distance_f64(&self, p: [f64; 3]) -> f32 {
        if !p.iter().all(|c| c.is_finite()) {
            return f32::NAN;
        }
        self.signed_distance_centred(self.centred(p))
    }

    #[inline]
    pub(crate) fn signed_distance_centred(&self, q: Vector) -> f32 {
        let proj = self.query.project_local_point(q, false);
        let d = (q - proj.point).length();
        if proj.is_inside {
            -d
        } else {
            d
        }
    }

    /// The planar face whose outward side looks at the scanner: among near-vertical faces
    /// (|n.z| < 0.5) facing it, the one seen largest (area times cosine of the view angle).
    pub fn scanned_face(&self, scanner: [f64; 3]) -> Result<Face, DesignError> {
        face::scanned_face(&self.mesh, &self.faces, scanner)
    }

    /// Planar faces: edge-connected triangles within 1 degree and 1 mm of a common plane.
    pub fn planar_faces(&self) -> &[PlanarFace] {
        &self.faces
    }

    pub fn vertices(&self) -> &[[f64; 3]] {
        &self.mesh.vertices
    }
    pub fn triangles(&self) -> &[[u32; 3]] {
        &self.mesh.triangles
    }
}

/// An axis-aligned box as a closed, outward-oriented triangle mesh.
pub fn box_mesh(min: [f64; 3], max: [f64; 3]) -> (Vec<[f64; 3]>, Vec<[u32; 3]>) {
    mesh_io::box_mesh(min, max)
}

/// ASCII STL text of a mesh.
pub fn to_ascii_stl(vertices: &[[f64; 3]], triangles: &[[u32; 3]]) -> String {
    mesh_io::to_ascii_stl(vertices, triangles)
}

/// Binary STL bytes of a mesh (what the simulator ships as the design file).
pub fn to_binary_stl(vertices: &[[f64; 3]], triangles: &[[u32; 3]]) -> Vec<u8> {
    mesh_io::to_binary_stl(vertices, triangles)
}

#[cfg(test)]
mod tests;
