//! Placeholder until the renderer lands.
use crate::pipeline::DeviationMap;
pub fn render_deviation(map: &DeviationMap, _range: f64) -> image::RgbImage {
    image::RgbImage::new(map.image.width(), map.image.height())
}
pub fn draw_polyline(_img: &mut image::RgbImage, _map: &DeviationMap, _p: &[[f64; 2]], _c: [u8; 3]) {}
