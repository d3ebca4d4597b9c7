//! Per-cell clearance of a face: how far in front of or behind the face a point may be while the
//! face itself stays its nearest design feature, so C2M can skip the mesh query there.

use super::DesignModel;
use crate::core::geometry::Face;
use parry3d::math::Vector;
use parry3d::query::PointQuery;
use parry3d::shape::TriMesh;
use rayon::prelude::*;

/// Slack for the f32 mesh coordinates.
const EPS_M: f64 = 1e-5;

/// A grid over the face's (u, v) rectangle. For a point whose plane projection falls in a cell
/// with clearance `s` and whose height above the plane is `|w| < s`, the nearest design point is
/// its projection onto the face, so its signed distance is exactly `w`.
#[derive(Clone, Debug, Default)]
pub struct FaceClearance {
    cell: f64,
    inv_cell: f64,
    nu: usize,
    nv: usize,
    safe: Vec<f32>,
}

impl FaceClearance {
    /// Zero outside the grid (no shortcut).
    #[inline]
    pub fn safe_depth(&self, u: f64, v: f64) -> f64 {
        // Truncation is floor here (both are non-negative), and avoids a libm call per point.
        let (i, j) = ((u * self.inv_cell) as usize, (v * self.inv_cell) as usize);
        if u >= 0.0 && v >= 0.0 && i < self.nu && j < self.nv {
            self.safe[j * self.nu + i] as f64
        } else {
            0.0
        }
    }

    /// Side of one grid cell (metres on the face).
    pub fn cell_size(&self) -> f64 {
        self.cell
    }

    /// Fraction of cells where the shortcut applies at all (diagnostics and tests).
    pub fn coverage(&self) -> f64 {
        if self.safe.is_empty() {
            return 0.0;
        }
        self.safe.iter().filter(|&&s| s > 0.0).count() as f64 / self.safe.len() as f64
    }
}

impl DesignModel {
    /// Builds the clearance grid of `face` with cells of about `cell` metres (coarser when the
    /// face is huge, so the grid stays below ~40k cells). A face that is not one of the model's
    /// planar faces gets an empty grid: every point then takes the exact query.
    pub fn face_clearance(&self, face: &Face, cell: f64) -> FaceClearance {
        let Some(planar) = super::face::matching(&self.faces, face) else {
            return FaceClearance::default();
        };
        let cell = cell.max((face.width * face.height / 40_000.0).sqrt()).max(1e-4);
        let nu = (face.width / cell).ceil().max(1.0) as usize;
        let nv = (face.height / cell).ceil().max(1.0) as usize;
        let mut on_face = vec![false; self.mesh.triangles.len()];
        for &t in &planar.triangles {
            on_face[t as usize] = true;
        }
        let pick = |keep: bool| -> Option<TriMesh> {
            let tris: Vec<[u32; 3]> =
                self.mesh.triangles.iter().zip(&on_face).filter(|(_, &f)| f == keep).map(|(t, _)| *t).collect();
            TriMesh::new(self.query.vertices().to_vec(), tris).ok()
        };
        let (Some(own), Some(others)) = (pick(true), pick(false)) else {
            return FaceClearance::default();
        };
        let half_diag = cell * std::f64::consts::FRAC_1_SQRT_2;
        let safe = (0..nu * nv)
            .into_par_iter()
            .map(|c| {
                let (i, j) = (c % nu, c / nu);
                let p = self.centred(face.to_design((i as f64 + 0.5) * cell, (j as f64 + 0.5) * cell).into());
                let inside = (own.project_local_point(p, false).point - p).length() as f64 <= EPS_M;
                let clear = (others.project_local_point(p, false).point - p).length() as f64 - half_diag - 2.0 * EPS_M;
                // Triangle inequality: the other features are at least clear - |w| away.
                if inside && clear > 0.0 {
                    (clear / 2.0) as f32
                } else {
                    0.0
                }
            })
            .collect();
        FaceClearance { cell, inv_cell: 1.0 / cell, nu, nv, safe }
    }

    /// A design-frame point in the f32 frame of the query mesh.
    #[inline]
    pub(crate) fn centred(&self, p: [f64; 3]) -> Vector {
        let c = self.centre;
        Vector::new((p[0] - c[0]) as f32, (p[1] - c[1]) as f32, (p[2] - c[2]) as f32)
    }
}
