//! Pictures of a scan's result: the deviation map in a diverging colour map, with edges and
//! interlayer polylines drawn over it (the paper's Figure 4/5 view); [`figure`] the same map
//! with scales, layer numbers and a colour bar; [`plots`] the report's charts. Pure: values and
//! images in, images (or PNG bytes) out.

pub mod figure;
pub mod font;
pub mod plots;

use crate::core::pipeline::DeviationMap;
use image::{GrayImage, Rgb, RgbImage};

/// A picture could not be drawn or encoded; the text says what plotters or the encoder said.
#[derive(Debug, thiserror::Error)]
#[error("cannot draw the picture: {0}")]
pub struct RenderError(pub String);

impl RenderError {
    fn plot(e: impl std::fmt::Display) -> Self {
        Self(e.to_string())
    }
}

/// The PNG file of an image, in memory (for embedding in the report).
pub fn png_bytes(img: &RgbImage) -> Result<Vec<u8>, RenderError> {
    let mut out = std::io::Cursor::new(Vec::new());
    img.write_to(&mut out, image::ImageFormat::Png).map_err(RenderError::plot)?;
    Ok(out.into_inner())
}

/// Colour of unknown pixels (NaN): mid grey, distinct from any deviation.
pub const UNKNOWN: [u8; 3] = [128, 128, 128];

/// The deviation map as colours: blue behind the design, white on it, red proud of it, clamped
/// at +-`range` metres. A non-positive or non-finite range falls back to the largest |deviation|.
pub fn render_deviation(map: &DeviationMap, range: f64) -> RgbImage {
    let image = &map.image;
    let range = if range.is_finite() && range > 0.0 {
        range as f32
    } else {
        let max = image.iter().filter(|v| v.is_finite()).fold(0f32, |m, v| m.max(v.abs()));
        if max > 0.0 {
            max
        } else {
            1e-3
        }
    };
    let mut out = RgbImage::new(image.width(), image.height());
    for (o, &d) in out.pixels_mut().zip(image.iter()) {
        *o = Rgb(deviation_colour(d, range));
    }
    out
}

/// Diverging white-centred colour of one deviation.
fn deviation_colour(d: f32, range: f32) -> [u8; 3] {
    if d.is_nan() {
        return UNKNOWN;
    }
    let t = (d / range).clamp(-1.0, 1.0);
    let fade = ((1.0 - t.abs()) * 255.0).round() as u8;
    if t < 0.0 {
        [fade, fade, 255]
    } else {
        [255, fade, fade]
    }
}

/// Paints every nonzero pixel of `edges` in `color` (over the common extent of both images).
pub fn overlay_edges(img: &mut RgbImage, edges: &GrayImage, color: [u8; 3]) {
    let (w, h) = (img.width().min(edges.width()), img.height().min(edges.height()));
    for y in 0..h {
        for x in 0..w {
            if edges.get_pixel(x, y)[0] != 0 {
                img.put_pixel(x, y, Rgb(color));
            }
        }
    }
}

/// Draws a polyline given in face coordinates ([u, v] metres) onto a picture of `map`, two
/// pixels wide so it stays visible on a 1 mm map. Segments are clipped to the image; non-finite
/// vertices break the line.
pub fn draw_polyline(img: &mut RgbImage, map: &DeviationMap, polyline: &[[f64; 2]], color: [u8; 3]) {
    let to_px = |p: &[f64; 2]| [map.x_of(p[0]), map.y_of(p[1])];
    for pair in polyline.windows(2) {
        let (a, b) = (to_px(&pair[0]), to_px(&pair[1]));
        if let Some((a, b)) = clip(a, b, img.width() as f64, img.height() as f64) {
            draw_segment(img, a, b, color);
        }
    }
}

/// Liang-Barsky clipping of segment a-b to pixel centres in [0, w-1] x [0, h-1].
fn clip(a: [f64; 2], b: [f64; 2], w: f64, h: f64) -> Option<([f64; 2], [f64; 2])> {
    if !(a.iter().chain(&b).all(|c| c.is_finite())) || w < 1.0 || h < 1.0 {
        return None;
    }
    let d = [b[0] - a[0], b[1] - a[1]];
    let (mut t0, mut t1) = (0.0f64, 1.0f64);
    for (p, q) in [(-d[0], a[0]), (d[0], w - 1.0 - a[0]), (-d[1], a[1]), (d[1], h - 1.0 - a[1])] {
        if p == 0.0 {
            if q < 0.0 {
                return None;
            }
        } else {
            let t = q / p;
            if p < 0.0 {
                t0 = t0.max(t);
            } else {
                t1 = t1.min(t);
            }
        }
    }
    (t0 <= t1).then(|| ([a[0] + t0 * d[0], a[1] + t0 * d[1]], [a[0] + t1 * d[0], a[1] + t1 * d[1]]))
}

/// Bresenham between two in-image points; each point also paints its neighbour across the line.
fn draw_segment(img: &mut RgbImage, a: [f64; 2], b: [f64; 2], color: [u8; 3]) {
    let (mut x, mut y) = (a[0].round() as i64, a[1].round() as i64);
    let (x1, y1) = (b[0].round() as i64, b[1].round() as i64);
    let (dx, dy) = ((x1 - x).abs(), -(y1 - y).abs());
    let (sx, sy) = (if x < x1 { 1 } else { -1 }, if y < y1 { 1 } else { -1 });
    // Mostly horizontal lines thicken downwards, mostly vertical ones to the right.
    let thick = if dx >= -dy { (0, 1) } else { (1, 0) };
    let mut err = dx + dy;
    let (w, h) = (img.width() as i64, img.height() as i64);
    let mut put = |x: i64, y: i64| {
        if x >= 0 && y >= 0 && x < w && y < h {
            img.put_pixel(x as u32, y as u32, Rgb(color));
        }
    };
    loop {
        put(x, y);
        put(x + thick.0, y + thick.1);
        if x == x1 && y == y1 {
            break;
        }
        let e2 = 2 * err;
        if e2 >= dy {
            err += dy;
            x += sx;
        }
        if e2 <= dx {
            err += dx;
            y += sy;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::core::pipeline::{DeviationImage, Sampling};
    use image::Luma;

    fn map(w: u32, h: u32, f: impl Fn(u32, u32) -> f32) -> DeviationMap {
        let sampling = Sampling {
            mean_spacing: 0.001,
            pixel_size: 0.001,
            measured_fraction: 1.0,
            filled_pixels: 0,
            unfilled_pixels: 0,
            sufficient: true,
        };
        DeviationMap {
            image: DeviationImage::from_fn(w, h, |x, y| Luma([f(x, y)])),
            measured: GrayImage::new(w, h),
            pixel_size: 0.001,
            sampling,
            material_top: Some(h as f64 * 0.001),
            column_top: vec![Some(h as f64 * 0.001); w as usize],
            column_highest: vec![vec![h as f64 * 0.001]; w as usize],
            foreign: Default::default(),
        }
    }

    #[test]
    fn colours_diverge_from_white_and_clamp() {
        let values = [-0.01, -0.005, 0.0, 0.005, 0.01, 0.5, f32::NAN];
        let m = map(values.len() as u32, 1, |x, _| values[x as usize]);
        let img = render_deviation(&m, 0.01);
        let px = |x: u32| img.get_pixel(x, 0).0;
        assert_eq!(px(0), [0, 0, 255]);
        assert_eq!(px(1), [128, 128, 255]);
        assert_eq!(px(2), [255, 255, 255]);
        assert_eq!(px(3), [255, 128, 128]);
        assert_eq!(px(4), [255, 0, 0]);
        assert_eq!(px(5), [255, 0, 0]);
        assert_eq!(px(6), UNKNOWN);
        // Invalid range: scaled by the largest |deviation| (0.5 here).
        assert_eq!(render_deviation(&m, f64::NAN).get_pixel(5, 0).0, [255, 0, 0]);
    }

    #[test]
    fn polyline_lands_on_the_pixels_of_its_face_coordinates() {
        let m = map(100, 50, |_, _| 0.0);
        let mut img = RgbImage::new(100, 50);
        // v = 20.5 mm is the centre of row 50 - 20 - 1 = 29; drawn beyond both ends of the face.
        draw_polyline(&mut img, &m, &[[-0.05, 0.0205], [0.02, 0.0205], [0.2, 0.0205]], [0, 255, 0]);
        for x in 0..100 {
            assert_eq!(img.get_pixel(x, 29).0, [0, 255, 0], "x {x}");
            assert_eq!(img.get_pixel(x, 30).0, [0, 255, 0], "x {x}");
        }
        let painted = img.pixels().filter(|p| p.0 != [0, 0, 0]).count();
        assert_eq!(painted, 200);
        // Off-image, non-finite and degenerate polylines paint nothing and do not panic.
        let mut img = RgbImage::new(100, 50);
        draw_polyline(&mut img, &m, &[[0.0, 1.0], [0.1, 1.0]], [0, 255, 0]);
        draw_polyline(&mut img, &m, &[[f64::NAN, 0.0], [0.1, 1e300]], [0, 255, 0]);
        draw_polyline(&mut img, &m, &[[0.01, 0.01]], [0, 255, 0]);
        assert!(img.pixels().all(|p| p.0 == [0, 0, 0]));
    }

    #[test]
    fn diagonal_segment_is_connected() {
        let m = map(20, 20, |_, _| 0.0);
        let mut img = RgbImage::new(20, 20);
        draw_polyline(&mut img, &m, &[[0.0005, 0.0195], [0.0195, 0.0005]], [9, 9, 9]);
        for i in 0..20 {
            assert_eq!(img.get_pixel(i, i).0, [9, 9, 9]);
        }
    }

    #[test]
    fn edges_overlay_in_colour() {
        let m = map(4, 3, |_, _| 0.0);
        let mut img = render_deviation(&m, 0.01);
        let mut edges = GrayImage::new(5, 2);
        edges.put_pixel(1, 1, Luma([255]));
        edges.put_pixel(4, 0, Luma([255]));
        overlay_edges(&mut img, &edges, [0, 0, 0]);
        assert_eq!(img.get_pixel(1, 1).0, [0, 0, 0]);
        assert_eq!(img.pixels().filter(|p| p.0 == [0, 0, 0]).count(), 1);
    }
}
