//! The print plan: layer heights taken from the printing path (`nav_msgs/Path` in the design
//! frame). Each layer's poses share one nozzle height z; that z is the planned top of the layer,
//! so the planned interlayer between layers k and k+1 lies at layer k's z and the difference of
//! consecutive z is the layer height the paper's sliding window uses.

use crate::core::error::PipelineError;
use serde::{Deserialize, Serialize};

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PrintPlan {
    /// Planned top of each layer in metres above the bed, strictly increasing, bottom first.
    pub layer_tops: Vec<f64>,
}

impl PrintPlan {
    /// Groups path positions by z (poses within `tolerance` of a layer's first pose belong to
    /// it) and keeps one height per layer, in path order sorted bottom to top.
    pub fn from_path_heights(z: &[f64], tolerance: f64) -> Result<Self, PipelineError> {
        let mut heights: Vec<f64> = z.iter().copied().filter(|z| z.is_finite()).collect();
        heights.sort_by(f64::total_cmp);
        let mut layer_tops: Vec<f64> = Vec::new();
        let mut group: Vec<f64> = Vec::new();
        for h in heights {
            if group.first().is_some_and(|first| h - first > tolerance) {
                layer_tops.push(group.iter().sum::<f64>() / group.len() as f64);
                group.clear();
            }
            group.push(h);
        }
        if !group.is_empty() {
            layer_tops.push(group.iter().sum::<f64>() / group.len() as f64);
        }
        layer_tops.retain(|z| *z > 0.0);
        if layer_tops.is_empty() {
            return Err(PipelineError::EmptyPlan);
        }
        Ok(Self { layer_tops })
    }

    /// The plan in face coordinates: heights measured from the face's bottom edge (v = 0) along
    /// its up axis, so a design whose bed is not at z = 0 (or a leaning face) still lines up.
    pub fn on_face(&self, face: &crate::core::geometry::Face) -> Self {
        let up = face.v_axis[2];
        let scale = if up.abs() > 1e-6 { 1.0 / up } else { 1.0 };
        Self { layer_tops: self.layer_tops.iter().map(|z| (z - face.origin[2]) * scale).collect() }
    }

    /// Planned thickness of layer `k` (0-based): its top minus the one below (the bed for k = 0).
    pub fn layer_height(&self, k: usize) -> f64 {
        let below = if k == 0 { 0.0 } else { self.layer_tops[k - 1] };
        self.layer_tops[k] - below
    }

    pub fn layer_count(&self) -> usize {
        self.layer_tops.len()
    }

    /// Median planned layer height: the paper's window size.
    pub fn nominal_layer_height(&self) -> f64 {
        let mut h: Vec<f64> = (0..self.layer_count()).map(|k| self.layer_height(k)).collect();
        h.sort_by(f64::total_cmp);
        h[h.len() / 2]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn groups_poses_by_height() {
        let z = [0.058, 0.058, 0.1165, 0.116, 0.175, 0.175, 0.175];
        let plan = PrintPlan::from_path_heights(&z, 0.005).expect("plan");
        assert_eq!(plan.layer_count(), 3);
        assert!((plan.layer_tops[1] - 0.11625).abs() < 1e-9);
        assert!((plan.layer_height(0) - 0.058).abs() < 1e-9);
        assert!((plan.nominal_layer_height() - 0.05825).abs() < 1e-9);
    }

    #[test]
    fn plan_moves_onto_a_face_whose_bed_is_not_at_zero() {
        let plan = PrintPlan { layer_tops: vec![0.56, 0.62] };
        let face = crate::core::geometry::Face {
            origin: [0.0, 0.0, 0.5],
            u_axis: [1.0, 0.0, 0.0],
            v_axis: [0.0, 0.0, 1.0],
            normal: [0.0, -1.0, 0.0],
            width: 0.43,
            height: 0.12,
        };
        let on = plan.on_face(&face);
        assert!((on.layer_tops[0] - 0.06).abs() < 1e-12 && (on.layer_tops[1] - 0.12).abs() < 1e-12);
    }

    #[test]
    fn empty_path_is_an_error() {
        assert_eq!(PrintPlan::from_path_heights(&[], 0.005), Err(PipelineError::EmptyPlan));
        assert_eq!(PrintPlan::from_path_heights(&[f64::NAN, 0.0], 0.005), Err(PipelineError::EmptyPlan));
    }
}
