//! Canny edges on the deviation map and the paper's horizontal opening.

use crate::core::pipeline::raster::DeviationImage;
use image::GrayImage;
use rayon::prelude::*;

/// Gradient direction quantized to the neighbour pair that non-maximum suppression compares.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Direction {
    /// Gradient along x: compare left and right.
    Horizontal,
    /// Gradient along y: compare above and below.
    Vertical,
    /// Gradient along (1, 1) in image coordinates (y down).
    Diagonal,
    /// Gradient along (1, -1).
    AntiDiagonal,
}

/// Canny with thresholds on the deviation slope (dimensionless); edges are 255.
///
/// The Sobel response is divided by `8 * pixel_size`, so thresholds read as metres of deviation
/// per metre of face whatever the pixel size. Wherever the 3x3 neighbourhood holds a NaN (or
/// leaves the image) there is no gradient, so the border of unknown data never becomes an edge.
/// No Gaussian pre-blur: the bilateral filter already denoised the map.
pub fn canny(image: &DeviationImage, pixel_size: f64, low: f64, high: f64) -> GrayImage {
    let (w, h) = (image.width() as usize, image.height() as usize);
    let mut edges = GrayImage::new(w as u32, h as u32);
    if w < 3 || h < 3 || pixel_size.is_nan() || pixel_size <= 0.0 || low.is_nan() || high.is_nan() {
        return edges;
    }
    let (magnitude, direction) = gradients(image.as_raw(), w, h, (1.0 / (8.0 * pixel_size)) as f32);
    let (low, high) = (low as f32, high as f32);

    // Non-maximum suppression: 2 = strong, 1 = weak candidate, 0 = none.
    let mut class = vec![0u8; w * h];
    class.par_chunks_mut(w).enumerate().skip(1).take(h - 2).for_each(|(y, row)| {
        for (x, c) in row.iter_mut().enumerate().skip(1).take(w - 2) {
            let i = y * w + x;
            let m = magnitude[i];
            if m < low {
                continue;
            }
            let (a, b) = match direction[i] {
                Direction::Horizontal => (i - 1, i + 1),
                Direction::Vertical => (i - w, i + w),
                Direction::Diagonal => (i - w - 1, i + w + 1),
                Direction::AntiDiagonal => (i - w + 1, i + w - 1),
            };
            // Strict on one side, so a plateau of two equal maxima keeps exactly one.
            if m > magnitude[a] && m >= magnitude[b] {
                *c = if m >= high { 2 } else { 1 };
            }
        }
    });
    hysteresis(&mut class, w, h);
    for (e, &c) in edges.iter_mut().zip(&class) {
        *e = if c == 2 { 255 } else { 0 };
    }
    edges
}

/// Sobel gradient magnitude (scaled to a slope) and quantized direction per pixel; zero where
/// the 3x3 neighbourhood is not all known or not inside the image.
fn gradients(data: &[f32], w: usize, h: usize, scale: f32) -> (Vec<f32>, Vec<Direction>) {
    let mut magnitude = vec![0f32; w * h];
    let mut direction = vec![Direction::Horizontal; w * h];
    // tan(22.5 deg) and tan(67.5 deg) bound the four sectors.
    let (t1, t2) = (0.414_213_57_f32, 2.414_213_6_f32);
    magnitude.par_chunks_mut(w).zip(direction.par_chunks_mut(w)).enumerate().skip(1).take(h - 2).for_each(
        |(y, (mag, dir))| {
            let (up, mid, down) =
                (&data[(y - 1) * w..y * w], &data[y * w..(y + 1) * w], &data[(y + 1) * w..(y + 2) * w]);
            for x in 1..w - 1 {
                let (a, b, c) = (up[x - 1], up[x], up[x + 1]);
                let (d, f) = (mid[x - 1], mid[x + 1]);
                let (g, hh, k) = (down[x - 1], down[x], down[x + 1]);
                let gx = (c + 2.0 * f + k) - (a + 2.0 * d + g);
                let gy = (g + 2.0 * hh + k) - (a + 2.0 * b + c);
                // Any NaN among the nine (the centre included) makes the sums or the centre NaN.
                if !(gx.is_finite() && gy.is_finite() && mid[x].is_finite()) {
                    continue;
                }
                let (gx, gy) = (gx * scale, gy * scale);
                mag[x] = (gx * gx + gy * gy).sqrt();
                let (ax, ay) = (gx.abs(), gy.abs());
                dir[x] = if ay <= t1 * ax {
                    Direction::Horizontal
                } else if ay >= t2 * ax {
                    Direction::Vertical
                } else if (gx > 0.0) == (gy > 0.0) {
                    Direction::Diagonal
                } else {
                    Direction::AntiDiagonal
                };
            }
        },
    );
    (magnitude, direction)
}

/// Promotes weak pixels 8-connected to strong ones (flood fill from every strong pixel).
fn hysteresis(class: &mut [u8], w: usize, h: usize) {
    let mut stack: Vec<usize> = class.iter().enumerate().filter(|(_, &c)| c == 2).map(|(i, _)| i).collect();
    while let Some(i) = stack.pop() {
        let (x, y) = (i % w, i / w);
        for ny in y.saturating_sub(1)..(y + 2).min(h) {
            for nx in x.saturating_sub(1)..(x + 2).min(w) {
                let j = ny * w + nx;
                if class[j] == 1 {
                    class[j] = 2;
                    stack.push(j);
                }
            }
        }
    }
}

/// Morphological opening (erosion then dilation) with a 1 x `length` horizontal kernel of ones.
///
/// Outside the image counts as background, so the result is exactly the pixels of horizontal
/// runs of at least `length` edge pixels: computed that way, in one pass per row. Any nonzero
/// input is an edge; output is 0 / 255. `length` 0 or 1 keeps every edge.
pub fn open_horizontal(edges: &GrayImage, length: u32) -> GrayImage {
    let (w, h) = edges.dimensions();
    let mut out = GrayImage::new(w, h);
    let (w, min_run) = (w as usize, (length as usize).max(1));
    if w == 0 {
        return out;
    }
    out.par_chunks_mut(w).zip(edges.par_chunks(w)).for_each(|(dst, src)| {
        let mut x = 0;
        while x < w {
            if src[x] == 0 {
                x += 1;
                continue;
            }
            let start = x;
            while x < w && src[x] != 0 {
                x += 1;
            }
            if x - start >= min_run {
                dst[start..x].fill(255);
            }
        }
    });
    out
}

#[cfg(test)]
mod tests;
