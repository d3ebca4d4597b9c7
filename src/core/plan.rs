//! The print plan: layer heights taken from the printing path (`nav_msgs/Path` in the design
//! frame). Each layer's poses share one height z, but what that z is differs between cells: the
//! nozzle tip at the layer top, the layer's centre, or a tool centre point some standoff above
//! the material. So the path gives the number of layers and their heights (differences of
//! consecutive z), and the constant offset between the path's z and the layer tops is a
//! [`ZReference`]: assumed (`top`, `centre`, an explicit offset) or estimated from the scan
//! (`auto`). Once resolved, layer k's top is `z_k - offset` and the planned interlayer between
//! layers k and k+1 lies there.

use crate::core::error::PipelineError;
use serde::{Deserialize, Serialize};

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PrintPlan {
    /// Height of each layer in metres, strictly increasing, bottom first: the path's z as
    /// received, or the planned layer tops above the bed once the reference is resolved
    /// ([`PrintPlan::shifted`]).
    pub layer_tops: Vec<f64>,
}

/// What the path's z of a layer is, relative to that layer's top.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ZReference {
    /// Estimated from the scan (the offset that aligns the path's interlayers with the grooves).
    Auto,
    /// The path's z is the layer top.
    Top,
    /// The path's z is the layer's centre (half a nominal layer below its top).
    Centre,
    /// The path's z lies this far above the layer top (metres; negative: below it).
    Offset(f64),
}

impl ZReference {
    /// From `plan.z_reference`: `auto`, `top`, `centre`, or the offset itself in metres (path z
    /// minus layer top, e.g. `0.1` for a tool centre point 100 mm above the material).
    pub fn from_config(value: &str) -> Option<Self> {
        match value.trim() {
            "auto" => Some(Self::Auto),
            "top" => Some(Self::Top),
            "centre" | "center" => Some(Self::Centre),
            number => number.parse::<f64>().ok().filter(|c| c.is_finite()).map(Self::Offset),
        }
    }

    /// For logs and diagnostics: the offset the plan was placed with, and where it came from.
    pub fn describe(&self, offset: f64) -> String {
        let source = match self {
            Self::Auto => "estimated from the scan",
            Self::Top => "plan.z_reference top",
            Self::Centre => "plan.z_reference centre",
            Self::Offset(_) => "plan.z_reference",
        };
        format!("path z {:+.1} mm from the layer tops ({source})", offset * 1e3)
    }

    /// The offset (path z minus layer top) this reference fixes; None for `Auto`.
    pub fn fixed_offset(&self, plan: &PrintPlan) -> Option<f64> {
        match *self {
            Self::Auto => None,
            Self::Top => Some(0.0),
            Self::Centre => Some(-0.5 * plan.nominal_step()),
            Self::Offset(c) => Some(c),
        }
    }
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
        // Poses at or below the bed's height are moves on the bed, not layers.
        layer_tops.retain(|z| *z > 0.0);
        if layer_tops.is_empty() {
            return Err(PipelineError::EmptyPlan);
        }
        Ok(Self { layer_tops })
    }

    /// The plan in face coordinates: heights measured from the face's bottom edge (v = 0) along
    /// its up axis, so a design whose bed is not at z = 0 (or a leaning face) still lines up.
    pub fn on_face(&self, face: &crate::core::geometry::Face) -> Self {
        Self { layer_tops: self.layer_tops.iter().map(|&z| face.v_of_height(z)).collect() }
    }

    /// The plan with every height lowered by `offset`: path heights to layer tops.
    pub fn shifted(&self, offset: f64) -> Self {
        Self { layer_tops: self.layer_tops.iter().map(|z| z - offset).collect() }
    }

    /// Median difference of consecutive heights: the nominal layer height, whatever the path's
    /// reference. A single layer has no difference: its own height then.
    pub fn nominal_step(&self) -> f64 {
        let mut steps: Vec<f64> = self.layer_tops.windows(2).map(|w| w[1] - w[0]).collect();
        if steps.is_empty() {
            return self.layer_tops.first().copied().unwrap_or(0.0);
        }
        steps.sort_by(f64::total_cmp);
        steps[steps.len() / 2]
    }

    /// Planned thickness of every layer when the first one is `first` thick: the rest are the
    /// differences of consecutive heights, so no reference is needed for them.
    pub fn thicknesses(&self, first: f64) -> Vec<f64> {
        std::iter::once(first).chain(self.layer_tops.windows(2).map(|w| w[1] - w[0])).take(self.layer_count()).collect()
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
        let face = crate::core::geometry::Face::planar(
            [0.0, 0.0, 0.5],
            [1.0, 0.0, 0.0],
            [0.0, 0.0, 1.0],
            [0.0, -1.0, 0.0],
            0.43,
            0.12,
        );
        let on = plan.on_face(&face);
        assert!((on.layer_tops[0] - 0.06).abs() < 1e-12 && (on.layer_tops[1] - 0.12).abs() < 1e-12);
    }

    #[test]
    fn empty_path_is_an_error() {
        assert_eq!(PrintPlan::from_path_heights(&[], 0.005), Err(PipelineError::EmptyPlan));
        assert_eq!(PrintPlan::from_path_heights(&[f64::NAN, 0.0], 0.005), Err(PipelineError::EmptyPlan));
    }

    #[test]
    fn references_fix_the_offset() {
        let plan = PrintPlan { layer_tops: vec![0.13, 0.19, 0.25] };
        assert_eq!(ZReference::from_config("auto"), Some(ZReference::Auto));
        assert_eq!(ZReference::from_config("0.1"), Some(ZReference::Offset(0.1)));
        assert_eq!(ZReference::from_config("-0.025"), Some(ZReference::Offset(-0.025)));
        assert_eq!(ZReference::from_config("middle"), None);
        assert_eq!(ZReference::from_config("NaN"), None);
        assert_eq!(ZReference::Auto.fixed_offset(&plan), None);
        assert!((ZReference::Centre.fixed_offset(&plan).unwrap_or(0.0) + 0.03).abs() < 1e-12);
        let tops = plan.shifted(0.07);
        assert!((tops.layer_tops[0] - 0.06).abs() < 1e-12);
        let t = plan.thicknesses(0.05);
        assert!((t[0] - 0.05).abs() < 1e-12 && (t[2] - 0.06).abs() < 1e-12 && t.len() == 3);
    }
}
