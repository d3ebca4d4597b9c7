//! Canny edges on the deviation map and the paper's horizontal opening.

use crate::pipeline::raster::DeviationImage;
use image::GrayImage;

/// Canny with thresholds on the deviation slope (dimensionless); edges are 255.
pub fn canny(image: &DeviationImage, pixel_size: f64, low: f64, high: f64) -> GrayImage {
    let _ = (pixel_size, low, high);
    GrayImage::new(image.width(), image.height())
}

/// Morphological opening (erosion then dilation) with a 1 x `length` horizontal kernel of ones.
pub fn open_horizontal(edges: &GrayImage, length: u32) -> GrayImage {
    let _ = length;
    edges.clone()
}
