//! Rasterization of face points into the deviation map (pixel = C2M distance, image = face),
//! with the sampling check and hole filling.

use crate::core::config::RasterConfig;
use crate::core::error::PipelineError;
use crate::core::geometry::Face;
use crate::core::pipeline::c2m::FacePoints;
use image::{ImageBuffer, Luma};

mod bin;
mod fill;
pub mod foreign;
pub mod pixel;

/// Maps larger than this are refused: a wrong pixel size or face would otherwise exhaust memory.
pub const MAX_PIXELS: f64 = 50.0e6;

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
    /// Top of the printed material (v of the top edge of the highest row measured at least
    /// `min_row_coverage` times as densely as a typical material row, edge points included),
    /// None without data. Above the face's height where the print rose above the design.
    pub material_top: Option<f64>,
    /// Per column, the v of the top edge of the highest pixel that the material reaches: a
    /// face point, a filled pixel, or a point nearest the design's top or ends
    /// ([`FacePoints::edge`]); None where the column has none.
    pub column_top: Vec<Option<f64>>,
    /// Per column, the v of the highest sample in it (a face point or an edge point) and of
    /// every other sample within four point spacings below it, highest first: the samples' own
    /// coordinates, not their pixels' edges, for the order statistics of the material top.
    /// Several where a descending beam sees the top's upper surface (its samples all lie at
    /// the top's height), one where a rising beam's last row is the highest; empty where no
    /// sample fell in the column (a filled pixel is no sample).
    pub column_highest: Vec<Vec<f64>>,
    /// Objects standing proud of the wall behind a step (a hose, a bar, a tool), masked out of
    /// the map before it was filled ([`foreign`]).
    pub foreign: foreign::Foreign,
}

impl DeviationMap {
    /// A map in which every pixel was measured at one point per pixel: synthetic images in tests.
    #[cfg(test)]
    pub fn fully_measured(image: DeviationImage, pixel_size: f64) -> Self {
        let (w, h) = image.dimensions();
        DeviationMap {
            measured: image::GrayImage::from_pixel(w, h, image::Luma([255])),
            sampling: Sampling {
                mean_spacing: pixel_size,
                pixel_size,
                measured_fraction: 1.0,
                filled_pixels: 0,
                unfilled_pixels: 0,
                sufficient: true,
            },
            material_top: Some(h as f64 * pixel_size),
            column_top: vec![Some(h as f64 * pixel_size); w as usize],
            column_highest: vec![vec![h as f64 * pixel_size]; w as usize],
            foreign: Default::default(),
            image,
            pixel_size,
        }
    }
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

/// Builds the deviation map of `face` from its points.
///
/// Each pixel takes the median C2M distance of its points: a robust statistic, so a few mixed
/// pixels or stray returns at filament grooves do not smear the edges Canny has to find.
///
/// `max_void` is the tallest run of unmeasured rows (metres) the wall may have below its top:
/// anything measured above a taller one stands apart from the wall ([`foreign::Detached`]).
pub fn rasterize(
    points: &FacePoints,
    face: &Face,
    config: &RasterConfig,
    max_void: f64,
) -> Result<DeviationMap, PipelineError> {
    let px = config.pixel_size;
    let (width, height) = image_size(face, px)?;
    let bin::Binned { mut values, mut measured, row_points } = bin::bin_points(points, px, width, height);
    let mut foreign = foreign::mask(&mut values, &mut measured, width, px);

    // Where the material is: measured pixels and the pixels of edge points (a top that recedes
    // from the face plane), for the top of the material only. Edge points may lie above the
    // face (material printed higher than the design), so this mask has `extra` rows on top.
    let reach = points.edge.iter().map(|e| f64::from(e[1])).fold(face.height, f64::max);
    let extra = (((reach - face.height) / px).ceil().max(0.0) as usize).min(height);
    let tall = height + extra;
    let mut material = vec![0u8; extra * width];
    material.extend_from_slice(&measured);
    mark_edges(&points.edge, px, width, tall, &mut material);
    let max_void_rows = (max_void / px).ceil().max(1.0) as usize;
    // The median deviation of the measured pixels in mask rows `rows` (`extra` of them have none).
    let level = |rows: std::ops::Range<usize>| {
        let (a, b) = (rows.start.saturating_sub(extra).min(height), rows.end.saturating_sub(extra).min(height));
        let mut v: Vec<f32> = values[a * width..b * width].iter().copied().filter(|x| x.is_finite()).collect();
        Some(foreign::median(&mut v)).filter(|m| m.is_finite())
    };
    let rows = material_rows(&material, width, config.min_row_coverage, max_void_rows, level);
    let top_in_mask = rows.map(|r| r.top);
    let material_top = top_in_mask.map(|y| (tall - y) as f64 * px);
    let top_row = top_in_mask.map(|y| y.saturating_sub(extra));
    // What stands above a void is no material: out of the map, the mask and the top's samples,
    // from halfway up the void (the wall's own sparse top rows stay below it).
    let mut ceiling = f64::INFINITY;
    if let Some(TopRows { top, detached: Some(void) }) = rows {
        material[..void.middle * width].fill(0);
        let cut = void.middle.saturating_sub(extra) * width;
        values[..cut].fill(f32::NAN);
        measured[..cut].fill(0);
        let v = |y: usize| (tall - y) as f64 * px;
        ceiling = v(void.middle);
        let lowest = v(void.lowest + 1);
        let step = void.step.map(f64::from);
        foreign.detached = Some(foreign::Detached { v: [lowest, v(void.highest)], gap: lowest - v(top), step });
    }
    let mut sampling = sampling(&row_points, &measured, width, top_row, px);

    if let Some(y0) = top_row {
        let max_fill_px = if config.max_fill_distance.is_finite() { config.max_fill_distance / px } else { f64::MAX };
        let counts = fill::fill_holes(&mut values, &measured, width, height, y0, max_fill_px);
        sampling.filled_pixels = counts.filled;
        sampling.unfilled_pixels = counts.unfilled;
    }

    let column_top = (0..width)
        .map(|x| {
            (0..tall)
                .find(|&y| material[y * width + x] != 0 || (y >= extra && values[(y - extra) * width + x].is_finite()))
                .map(|y| (tall - y) as f64 * px)
        })
        .collect();
    // As far below its highest as the top's own samples are looked for.
    let spacing = if sampling.mean_spacing.is_finite() { sampling.mean_spacing } else { px };
    let reach = crate::core::pipeline::material_top::MAX_TOP_REACH * spacing;
    let column_highest = column_highest(points, px, width, reach, ceiling);
    let image = to_image(width, height, values, f32::NAN);
    let measured = to_image(width, height, measured, 0u8);
    Ok(DeviationMap { image, measured, pixel_size: px, sampling, material_top, column_top, column_highest, foreign })
}

/// Per column of `width` pixels of size `px`, the v of the highest face or edge point in it
/// below `ceiling` and of every other within `reach` below it, highest first: two passes (the
/// highest, then its neighbours), each over chunks of the face points in parallel (a serial
/// pass over millions of points would cost the raster a third more) and then over the few
/// edge points.
fn column_highest(points: &FacePoints, px: f64, width: usize, reach: f64, ceiling: f64) -> Vec<Vec<f64>> {
    use rayon::prelude::*;
    const CHUNK: usize = 1 << 16;
    let column = |u: f32, v: f32| {
        let (x, v) = (u as f64 / px, v as f64);
        // The comparisons also reject NaN coordinates.
        (x >= 0.0 && x < width as f64 && v.is_finite() && v < ceiling).then_some((x as usize, v))
    };
    let face = |start: usize| {
        let end = (start + CHUNK).min(points.u.len());
        (start..end).filter(|&i| points.d[i].is_finite()).filter_map(|i| column(points.u[i], points.v[i]))
    };
    let edge = || points.edge.iter().filter_map(|e| column(e[0], e[1]));
    let starts: Vec<usize> = (0..points.u.len()).step_by(CHUNK).collect();

    let mut highest = starts
        .par_iter()
        .fold(
            || vec![f64::NEG_INFINITY; width],
            |mut acc, &start| {
                face(start).for_each(|(x, v)| acc[x] = acc[x].max(v));
                acc
            },
        )
        .reduce(
            || vec![f64::NEG_INFINITY; width],
            |mut a, b| {
                a.iter_mut().zip(b).for_each(|(a, b)| *a = a.max(b));
                a
            },
        );
    edge().for_each(|(x, v)| highest[x] = highest[x].max(v));

    let near_of = |acc: &mut Vec<Vec<f64>>, (x, v): (usize, f64)| {
        if v >= highest[x] - reach {
            acc[x].push(v);
        }
    };
    let mut near = starts
        .par_iter()
        .fold(
            || vec![Vec::new(); width],
            |mut acc, &start| {
                face(start).for_each(|s| near_of(&mut acc, s));
                acc
            },
        )
        .reduce(
            || vec![Vec::new(); width],
            |mut a, b| {
                a.iter_mut().zip(b).for_each(|(a, b)| a.extend(b));
                a
            },
        );
    edge().for_each(|s| near_of(&mut near, s));
    for column in &mut near {
        column.sort_by(|a, b| b.total_cmp(a));
    }
    near
}

/// Sets the pixel of every edge point inside a `width` x `height` mask (row 0 at the top).
fn mark_edges(edge: &[[f32; 2]], px: f64, width: usize, height: usize, mask: &mut [u8]) {
    for &[u, v] in edge {
        let (x, yb) = (u as f64 / px, v as f64 / px);
        // The comparisons also reject NaN coordinates.
        if x >= 0.0 && x < width as f64 && yb >= 0.0 && yb < height as f64 {
            mask[(height - 1 - yb as usize) * width + x as usize] = 255;
        }
    }
}

/// Image size covering the face; the small tolerance keeps 0.43 m / 1 mm at 430 pixels, not 431.
/// Extents within a thousandth of a pixel of a whole count (f32 STL coordinates) round down.
fn image_size(face: &Face, px: f64) -> Result<(usize, usize), PipelineError> {
    let cells = |extent: f64| if extent > 0.0 { (extent / px - 1e-3).ceil().max(1.0) } else { 0.0 };
    let (w, h) = (cells(face.width), cells(face.height));
    let too_large = || PipelineError::RasterTooLarge {
        width: w as usize,
        height: h as usize,
        pixel_size_mm: px * 1e3,
        face_w: face.width,
        face_h: face.height,
    };
    // Also refuses NaN sizes and non-positive pixel sizes (negative or NaN cells).
    if !(px > 0.0 && w * h <= MAX_PIXELS && w >= 0.0 && h >= 0.0) {
        return Err(too_large());
    }
    Ok((w as usize, h as usize))
}

fn to_image<P: image::Primitive>(width: usize, height: usize, data: Vec<P>, fill: P) -> ImageBuffer<Luma<P>, Vec<P>> {
    let (w, h) = (width as u32, height as u32);
    // The buffer always has width * height elements; the fallback only keeps this panic-free.
    ImageBuffer::from_raw(w, h, data).unwrap_or_else(|| ImageBuffer::from_pixel(w, h, Luma([fill])))
}

/// The material's rows in a mask of `width` pixels per row (row 0 at the top).
#[derive(Clone, Copy, Debug, PartialEq)]
struct TopRows {
    /// The material top: the highest material row below which no void lies.
    top: usize,
    /// Where material rows lie above a void: the row halfway up the void, and the lowest and
    /// highest rows with data above it.
    detached: Option<Void>,
}

/// A void above the material top ([`TopRows`]), in mask rows, and where it is shorter than
/// `max_void_rows`, the step between the levels above and below it that set them apart.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Void {
    middle: usize,
    lowest: usize,
    highest: usize,
    step: Option<f32>,
}

/// The material top. A material row is one whose measured count reaches `min_coverage` times
/// that of a typical material row (the 90th percentile of rows with data): relative, so that
/// a sparse scan whose rows are only a quarter measured still has a material top. Walking up
/// from the lowest material row, the top is the last one before a void: a run of rows without
/// material taller than `max_void_rows` and than twice the usual gap between material rows
/// (in a sparse scan, the scan lines' spacing). Material rests on material, so what lies
/// above a void (a print head or a hose above an unfinished wall) is something else. A
/// shorter void (more than twice the usual gap) can be the shadow of something across the
/// face, with the wall going on above it; what lies above it is something else when it holds
/// less of the scan than the wall below and stands apart from the wall's rows below by more
/// than a printed surface can step ([`foreign::MIN_STEP`]; `level` gives the median deviation
/// over a range of rows), as a print head or a bar held a layer above the material does.
fn material_rows(
    measured: &[u8],
    width: usize,
    min_coverage: f64,
    max_void_rows: usize,
    level: impl Fn(std::ops::Range<usize>) -> Option<f32>,
) -> Option<TopRows> {
    if width == 0 {
        return None;
    }
    let counts: Vec<usize> = measured.chunks(width).map(|row| row.iter().filter(|&&m| m != 0).count()).collect();
    let mut with_data: Vec<usize> = counts.iter().copied().filter(|&c| c > 0).collect();
    if with_data.is_empty() {
        return None;
    }
    let k = (with_data.len() * 9 / 10).min(with_data.len() - 1);
    let (_, typical, _) = with_data.select_nth_unstable(k);
    let needed = min_coverage * *typical as f64;
    // Material rows from the bottom up.
    let rows: Vec<usize> = (0..counts.len()).rev().filter(|&y| counts[y] > 0 && counts[y] as f64 >= needed).collect();
    let mut gaps: Vec<usize> = rows.windows(2).map(|w| w[0] - w[1]).collect();
    let usual = if gaps.is_empty() {
        1
    } else {
        let mid = gaps.len() / 2;
        *gaps.select_nth_unstable(mid).1
    };
    let longest = max_void_rows.max(2 * usual);
    let mut top = *rows.first()?;
    // Above the void: every row up from it; below: as many of the wall's rows as the void is
    // tall. Only what holds less of the scan than the wall below it can be something else on
    // top of the wall (the rows below the lowest wall row may be floor, which is not the wall
    // either, but lies below it).
    let apart = |y: usize, top: usize| {
        let (above, below) = (counts[..=y].iter().sum::<usize>(), counts[y + 1..].iter().sum::<usize>());
        if above >= below {
            return None;
        }
        let step = level(0..y + 1)? - level(top..top + (top - y))?;
        (step.abs() > foreign::MIN_STEP).then_some(step)
    };
    for &y in &rows[1..] {
        let void = top - y - 1;
        let step = if void > longest { None } else { (void > 2 * usual).then(|| apart(y, top)).flatten() };
        if void > longest || step.is_some() {
            let middle = (top + y) / 2;
            let with_data = |y: &usize| counts[*y] > 0;
            let lowest = (0..middle).rev().find(with_data).unwrap_or(y);
            let highest = (0..middle).find(with_data).unwrap_or(y);
            return Some(TopRows { top, detached: Some(Void { middle, lowest, highest, step }) });
        }
        top = y;
    }
    Some(TopRows { top, detached: None })
}

/// Sampling statistics over the material region (all rows from the material top down).
fn sampling(row_points: &[u64], measured: &[u8], width: usize, top_row: Option<usize>, px: f64) -> Sampling {
    let (mean_spacing, measured_fraction) = match top_row {
        Some(y0) => {
            let region = &measured[y0 * width..];
            let points = row_points[y0..].iter().sum::<u64>() as f64;
            let area = region.len() as f64 * px * px;
            let spacing = if points > 0.0 { (area / points).sqrt() } else { f64::INFINITY };
            let fraction = region.iter().filter(|&&m| m != 0).count() as f64 / region.len().max(1) as f64;
            (spacing, fraction)
        }
        None => (f64::INFINITY, 0.0),
    };
    Sampling {
        mean_spacing,
        pixel_size: px,
        measured_fraction,
        filled_pixels: 0,
        unfilled_pixels: 0,
        sufficient: mean_spacing <= px,
    }
}

#[cfg(test)]
mod tests;
