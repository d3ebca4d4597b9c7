//! Interlayer lines: MSAC line fitting to edge pixels in sliding windows of the layer height.

use crate::config::LinesConfig;
use crate::pipeline::raster::DeviationMap;
use crate::plan::PrintPlan;
use image::GrayImage;

/// The boundary between filament `boundary` and `boundary + 1` (1-based), as a polyline in
/// face coordinates ([u, v] metres, u increasing, spanning the face width).
#[derive(Clone, Debug, PartialEq)]
pub struct InterlayerLine {
    pub boundary: u32,
    pub polyline: Vec<[f64; 2]>,
    /// v = slope * u + intercept of the fitted model.
    pub slope: f64,
    pub intercept: f64,
    pub inliers: usize,
}

pub fn paper_interlayers(
    edges: &GrayImage,
    map: &DeviationMap,
    plan: &PrintPlan,
    material_top: f64,
    config: &LinesConfig,
    warnings: &mut Vec<String>,
) -> Vec<InterlayerLine> {
    let _ = (edges, map, plan, material_top, config, warnings);
    unimplemented!("lines")
}
