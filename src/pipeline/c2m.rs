//! Cloud-to-model: scan points into the design frame, their signed distance to the design mesh,
//! and the crop to the scanned face. Output is structure-of-arrays in face coordinates.

use crate::config::C2mConfig;
use crate::design::DesignModel;
use crate::error::PipelineError;
use crate::geometry::{Face, Pose};

/// Points on the scanned face: face coordinates (u, v) and signed C2M distance d (metres,
/// positive outside the design, i.e. towards the scanner on the scanned face).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct FacePoints {
    pub u: Vec<f32>,
    pub v: Vec<f32>,
    pub d: Vec<f32>,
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

pub fn face_points(
    points: &[[f32; 3]],
    scanner_to_design: &Pose,
    design: &DesignModel,
    face: &Face,
    config: &C2mConfig,
) -> Result<(FacePoints, C2mStats), PipelineError> {
    let _ = (points, scanner_to_design, design, face, config);
    unimplemented!("c2m")
}
