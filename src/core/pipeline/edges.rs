//! Canny edges on the deviation map and the paper's horizontal opening.

use crate::core::pipeline::raster::DeviationImage;
use image::GrayImage;
use rayon::prelude::*;

/// Canny with thresholds on the deviation slope (dimensionless); edges are 255.
///
/// The Sobel response is divided by `8 * pixel_size`, so thresholds read as metres of deviation
/// per metre of face whatever the pixel size. Wherever the 3x3 neighbourhood holds a NaN (or
/// leaves the image) there is no gradient, so the border of unknown data never becomes an edge.
/// No Gaussian pre-blur: the bilateral filter already denoised the map.
pub fn canny(image: &DeviationImage, pixel_size: f64, low: f64, high: f64) -> GrayImage {
    let (w, h) = (image.width() as usize, image.height() as usize);
    if w < 3 || h < 3 || pixel_size.is_nan() || pixel_size <= 0.0 || low.is_nan() || high.is_nan() {
        return GrayImage::new(w as u32, h as u32);
    }
    let data = image.as_raw();
    let scale = (1.0 / (8.0 * pixel_size)) as f32;
    let magnitude = magnitudes(data, w, h, scale);
    let (low, high) = (low as f32, high as f32);

    // Non-maximum suppression: 2 = strong, 1 = weak candidate, 0 = none.
    let mut class = vec![0u8; w * h];
    class.par_chunks_mut(w).enumerate().skip(1).take(h - 2).for_each(|(y, row)| {
        suppress_row(data, &magnitude, w, y, scale, [low, high], &mut row[1..w - 1]);
    });
    hysteresis(&mut class, w, h);
    let mut edges = class;
    edges.par_iter_mut().for_each(|c| *c = if *c == 2 { 255 } else { 0 });
    GrayImage::from_raw(w as u32, h as u32, edges).unwrap_or_else(|| GrayImage::new(w as u32, h as u32))
}

/// Non-maximum suppression of interior row `y` into `out` (its pixels 1 to w - 2): a pixel at
/// or above `low` that is a maximum along its gradient's direction is 1, or 2 from `high`.
/// Branch-free over slices cut to one length, so the loop vectorizes: the direction is
/// worked out for every pixel and the compared neighbours picked by selects. A pixel without
/// a gradient has magnitude 0, which never exceeds its neighbour, so it is never kept.
fn suppress_row(
    data: &[f32],
    magnitude: &[f32],
    w: usize,
    y: usize,
    scale: f32,
    [low, high]: [f32; 2],
    out: &mut [u8],
) {
    let n = w - 2;
    let [u0, u1, u2, m0, m1, m2, d0, d1, d2] = neighbourhood(data, w, y);
    let [up_l, up, up_r, left, centre, right, down_l, down, down_r] = neighbourhood(magnitude, w, y);
    // tan(22.5 deg) and tan(67.5 deg) bound the four sectors.
    let (t1, t2) = (0.414_213_57_f32, 2.414_213_6_f32);
    for (i, c) in out[..n].iter_mut().enumerate() {
        let (gx, gy, _) = sobel([[u0[i], u1[i], u2[i]], [m0[i], m1[i], m2[i]], [d0[i], d1[i], d2[i]]], scale);
        let (ax, ay) = (gx.abs(), gy.abs());
        let horizontal = ay <= t1 * ax;
        let vertical = !horizontal && ay >= t2 * ax;
        let diagonal = (gx > 0.0) == (gy > 0.0);
        let (a, b) = if horizontal {
            (left[i], right[i])
        } else if vertical {
            (up[i], down[i])
        } else if diagonal {
            (up_l[i], down_r[i])
        } else {
            (up_r[i], down_l[i])
        };
        let m = centre[i];
        // Strict on one side, so a plateau of two equal maxima keeps exactly one.
        let kept = m >= low && m > a && m >= b;
        *c = u8::from(kept) * (1 + u8::from(m >= high));
    }
}

/// The 3x3 neighbourhood of interior row `y`'s pixels 1 to w - 2 as nine slices, rows top to
/// bottom: slice `3 dy + dx` holds at `i` the neighbour (dx - 1, dy - 1) of pixel 1 + i, so a
/// loop over `i` reads each one sequentially and vectorizes.
#[inline(always)]
fn neighbourhood(v: &[f32], w: usize, y: usize) -> [&[f32]; 9] {
    let n = w - 2;
    let at = |dy: usize, dx: usize| &v[(y + dy - 1) * w + dx..][..n];
    [at(0, 0), at(0, 1), at(0, 2), at(1, 0), at(1, 1), at(1, 2), at(2, 0), at(2, 1), at(2, 2)]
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
    magnitude.par_chunks_mut(w).enumerate().skip(1).take(h - 2).for_each(|(y, mag)| {
        let [u0, u1, u2, m0, m1, m2, d0, d1, d2] = neighbourhood(data, w, y);
        for (i, out) in mag[1..w - 1].iter_mut().enumerate() {
            let (gx, gy, known) = sobel([[u0[i], u1[i], u2[i]], [m0[i], m1[i], m2[i]], [d0[i], d1[i], d2[i]]], scale);
            let m = (gx * gx + gy * gy).sqrt();
            *out = if known { m } else { 0.0 };
        }
    });
    magnitude
}

/// Promotes weak pixels 8-connected to strong ones. Only interior pixels are ever classed
/// (the suppression leaves the border 0), so every neighbour of one is inside the image. The
/// flood starts from the weak pixels touching a strong one, found row by row in parallel with
/// a loop that vectorizes, not from every strong pixel: on a noisy map the strong pixels
/// outnumber the weak ones that reach them many times over.
fn hysteresis(class: &mut [u8], w: usize, h: usize) {
    if w < 3 || h < 3 {
        return;
    }
    let n = w - 2;
    let grid: &[u8] = class;
    // Row r shifted by dx: the neighbour column dx - 1 of interior pixel 1 + i at i.
    let at = |r: usize, dx: usize| &grid[r * w + dx..][..n];
    let seeds: Vec<Vec<usize>> = (1..h - 1)
        .into_par_iter()
        .map(|y| {
            let rows = [
                at(y - 1, 0),
                at(y - 1, 1),
                at(y - 1, 2),
                at(y, 0),
                at(y, 2),
                at(y + 1, 0),
                at(y + 1, 1),
                at(y + 1, 2),
            ];
            let centre = at(y, 1);
            let mut near = vec![0u8; n];
            for r in rows {
                for (m, &c) in near.iter_mut().zip(r) {
                    *m |= c;
                }
            }
            (0..n).filter(|&i| centre[i] == 1 && near[i] & 2 != 0).map(|i| y * w + 1 + i).collect()
        })
        .collect();
    let mut stack: Vec<usize> = seeds.concat();
    for &i in &stack {
        class[i] = 2;
    }
    let offsets = [w + 1, w, w - 1, 1];
    while let Some(i) = stack.pop() {
        for j in offsets.iter().flat_map(|&o| [i - o, i + o]) {
            if class[j] == 1 {
                class[j] = 2;
                stack.push(j);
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
