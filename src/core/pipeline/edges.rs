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
    let data = image.as_raw();
    let scale = (1.0 / (8.0 * pixel_size)) as f32;
    let magnitude = magnitudes(data, w, h, scale);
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
            // Few pixels get here, so their direction is worked out again rather than stored
            // for every pixel.
            let (a, b) = match direction(data, w, i, scale) {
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

/// Sobel gradient of a 3x3 neighbourhood (rows top to bottom), times `scale`, and whether it
/// exists: any non-finite value among the nine makes the sums or the centre non-finite.
#[inline(always)]
fn sobel(n: [[f32; 3]; 3], scale: f32) -> (f32, f32, bool) {
    let [[a, b, c], [d, e, f], [g, hh, k]] = n;
    let gx = (c + 2.0 * f + k) - (a + 2.0 * d + g);
    let gy = (g + 2.0 * hh + k) - (a + 2.0 * b + c);
    (gx * scale, gy * scale, gx.is_finite() && gy.is_finite() && e.is_finite())
}

/// Sobel gradient magnitude per pixel, scaled to a slope; zero where the 3x3 neighbourhood is
/// not all known or not inside the image. Branch-free over slices cut to one length, so the
/// row loop vectorizes.
fn magnitudes(data: &[f32], w: usize, h: usize, scale: f32) -> Vec<f32> {
    let mut magnitude = vec![0f32; w * h];
    let n = w - 2;
    magnitude.par_chunks_mut(w).enumerate().skip(1).take(h - 2).for_each(|(y, mag)| {
        // Row dy, shifted by dx: the neighbour (dx - 1, dy - 1) of output pixel 1 + i at i.
        let at = |dy: usize, dx: usize| &data[(y + dy - 1) * w + dx..][..n];
        let [u0, u1, u2, m0, m1, m2, d0, d1, d2] =
            [at(0, 0), at(0, 1), at(0, 2), at(1, 0), at(1, 1), at(1, 2), at(2, 0), at(2, 1), at(2, 2)];
        for (i, out) in mag[1..w - 1].iter_mut().enumerate() {
            let (gx, gy, known) = sobel([[u0[i], u1[i], u2[i]], [m0[i], m1[i], m2[i]], [d0[i], d1[i], d2[i]]], scale);
            let m = (gx * gx + gy * gy).sqrt();
            *out = if known { m } else { 0.0 };
        }
    });
    magnitude
}

/// The quantized gradient direction at interior pixel `i`; horizontal where there is no
/// gradient (as its magnitude is then zero, this only matters for a threshold of zero).
fn direction(data: &[f32], w: usize, i: usize, scale: f32) -> Direction {
    let at = |j: usize| [data[j - 1], data[j], data[j + 1]];
    let (gx, gy, known) = sobel([at(i - w), at(i), at(i + w)], scale);
    if !known {
        return Direction::Horizontal;
    }
    // tan(22.5 deg) and tan(67.5 deg) bound the four sectors.
    let (t1, t2) = (0.414_213_57_f32, 2.414_213_6_f32);
    let (ax, ay) = (gx.abs(), gy.abs());
    if ay <= t1 * ax {
        Direction::Horizontal
    } else if ay >= t2 * ax {
        Direction::Vertical
    } else if (gx > 0.0) == (gy > 0.0) {
        Direction::Diagonal
    } else {
        Direction::AntiDiagonal
    }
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
