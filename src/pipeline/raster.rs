//! Rasterization of face points into the deviation map (pixel = C2M distance, image = face),
//! with the sampling check and hole filling.

use crate::config::RasterConfig;
use crate::error::PipelineError;
use crate::geometry::Face;
use crate::pipeline::c2m::FacePoints;
use image::{ImageBuffer, Luma};

/// Deviation in metres per pixel; NaN where nothing is known. Row 0 is the top of the face.
pub type DeviationImage = ImageBuffer<Luma<f32>, Vec<f32>>;

/// The deviation map of a face. Pixel (x, y) covers u in [x, x+1) * pixel_size and
/// v in [h-1-y, h-y) * pixel_size, h the image height: its centre is
/// `u = (x + 0.5) * pixel_size`, `v = (h - y - 0.5) * pixel_size`.
#[derive(Clone, Debug)]
pub struct DeviationMap {
    pub image: DeviationImage,
    /// 255 where at least one point fell in the pixel, 0 where the value was filled or is unknown.
    pub measured: image::GrayImage,
    pub pixel_size: f64,
    pub sampling: Sampling,
    /// Top of the printed material (v of the highest row whose coverage reaches
    /// `min_row_coverage`), None when no row does.
    pub material_top: Option<f64>,
}

impl DeviationMap {
    pub fn u_of(&self, x: f64) -> f64 {
        (x + 0.5) * self.pixel_size
    }
    pub fn v_of(&self, y: f64) -> f64 {
        (self.image.height() as f64 - y - 0.5) * self.pixel_size
    }
    pub fn x_of(&self, u: f64) -> f64 {
        u / self.pixel_size - 0.5
    }
    pub fn y_of(&self, v: f64) -> f64 {
        self.image.height() as f64 - v / self.pixel_size - 0.5
    }
}

/// The sampling condition: is the scan dense enough for the pixel size?
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Sampling {
    /// Mean point spacing on the material region, sqrt(area / points).
    pub mean_spacing: f64,
    pub pixel_size: f64,
    /// Fraction of material pixels that received a point.
    pub measured_fraction: f64,
    pub filled_pixels: usize,
    pub unfilled_pixels: usize,
    /// Nyquist-style condition: spacing no larger than the pixel.
    pub sufficient: bool,
}

impl Sampling {
    pub fn describe(&self) -> String {
        format!(
            "scan too sparse for the pixel size: mean point spacing {:.2} mm > pixel size {:.2} mm, {:.0}% of pixels measured; {} pixels filled by interpolation",
            self.mean_spacing * 1e3,
            self.pixel_size * 1e3,
            self.measured_fraction * 100.0,
            self.filled_pixels
        )
    }
}

pub fn rasterize(points: &FacePoints, face: &Face, config: &RasterConfig) -> Result<DeviationMap, PipelineError> {
    let _ = (points, face, config);
    unimplemented!("raster")
}
