//! Per-pixel medians of the point distances: a two-level counting sort (points into bands of
//! rows, then pixels within a band) so that every pass stays cache-friendly and runs in parallel.

use crate::core::pipeline::c2m::FacePoints;
use rayon::prelude::*;

/// Per-pixel result of binning, row-major, row 0 at the top of the face.
pub struct Binned {
    /// Median distance, NaN where no point fell.
    pub values: Vec<f32>,
    /// 255 where at least one point fell.
    pub measured: Vec<u8>,
    /// Number of points per image row.
    pub row_points: Vec<u64>,
}

/// Points handled by one task of the first pass.
const CHUNK: usize = 1 << 20;
/// Target pixels per band: its counters and distances stay in L2.
const BAND_PIXELS: usize = 1 << 15;

/// One first-pass chunk: its points as (pixel index within the band, distance), grouped by band.
struct Chunk {
    band_start: Vec<u32>,
    entries: Vec<(u32, f32)>,
}

pub fn bin_points(points: &FacePoints, px: f64, width: usize, height: usize) -> Binned {
    let n_pix = width * height;
    let mut out = Binned { values: vec![f32::NAN; n_pix], measured: vec![0; n_pix], row_points: vec![0; height] };
    if n_pix == 0 {
        return out;
    }
    let band_rows = (BAND_PIXELS / width).clamp(1, height);
    let band_len = band_rows * width;
    let band_of_row: Vec<u32> = (0..height).map(|y| (y / band_rows) as u32).collect();

    let n = points.u.len().min(points.v.len()).min(points.d.len());
    let (us, vs, ds) = (&points.u[..n], &points.v[..n], &points.d[..n]);
    let geometry = Geometry { inv_px: 1.0 / px, width, height, width_f: width as f64, height_f: height as f64 };
    let chunks: Vec<Chunk> = us
        .par_chunks(CHUNK)
        .zip(vs.par_chunks(CHUNK))
        .zip(ds.par_chunks(CHUNK))
        .map(|((u, v), d)| split_into_bands(u, v, d, &geometry, &band_of_row, band_rows))
        .collect();

    let rows = out.values.par_chunks_mut(band_len).zip(out.measured.par_chunks_mut(band_len));
    let rows = rows.zip(out.row_points.par_chunks_mut(band_rows)).enumerate();
    rows.for_each_init(
        || (Vec::new(), Vec::new()),
        |(offsets, sorted), (band, ((values, measured), row_points))| {
            let parts = chunks.iter().filter_map(|c| {
                let (a, b) = (c.band_start[band] as usize, c.band_start[band + 1] as usize);
                c.entries.get(a..b)
            });
            band_medians(parts, width, values, measured, row_points, offsets, sorted);
        },
    );
    out
}

struct Geometry {
    inv_px: f64,
    width: usize,
    height: usize,
    width_f: f64,
    height_f: f64,
}

impl Geometry {
    /// Pixel (x, y) of a point, None outside the image or for non-finite values.
    #[inline]
    fn pixel(&self, u: f32, v: f32, d: f32) -> Option<(usize, usize)> {
        let x = u as f64 * self.inv_px;
        let yb = v as f64 * self.inv_px;
        // The comparisons also reject NaN coordinates.
        let inside = d.is_finite() && x >= 0.0 && x < self.width_f && yb >= 0.0 && yb < self.height_f;
        inside.then(|| (x as usize, self.height - 1 - yb as usize))
    }
}

/// Groups a chunk of points by band; `band_of_row` avoids an integer division per point.
fn split_into_bands(us: &[f32], vs: &[f32], ds: &[f32], g: &Geometry, band_of_row: &[u32], band_rows: usize) -> Chunk {
    let n_bands = band_of_row.last().map_or(0, |&b| b as usize + 1);
    // The pixel is recomputed in the second loop rather than stored: cheaper than the memory
    // traffic of a key array.
    let pixels = || us.iter().zip(vs).zip(ds).filter_map(|((&u, &v), &d)| Some((g.pixel(u, v, d)?, d)));
    let mut band_start = vec![0u32; n_bands + 1];
    for ((_, y), _) in pixels() {
        if let Some(c) = band_of_row.get(y).and_then(|&b| band_start.get_mut(b as usize + 1)) {
            *c += 1;
        }
    }
    for b in 0..n_bands {
        band_start[b + 1] += band_start[b];
    }
    let mut cursor = band_start.clone();
    let mut entries = vec![(0u32, 0f32); band_start[n_bands] as usize];
    for ((x, y), d) in pixels() {
        let Some(&band) = band_of_row.get(y) else { continue };
        let local = (y - band as usize * band_rows) * g.width + x;
        if let Some(c) = cursor.get_mut(band as usize) {
            if let Some(e) = entries.get_mut(*c as usize) {
                *e = (local as u32, d);
            }
            *c += 1;
        }
    }
    Chunk { band_start, entries }
}

/// Counting sort of one band's entries by pixel, then the median of each pixel.
fn band_medians<'a>(
    parts: impl Iterator<Item = &'a [(u32, f32)]> + Clone,
    width: usize,
    values: &mut [f32],
    measured: &mut [u8],
    row_points: &mut [u64],
    offsets: &mut Vec<u32>,
    sorted: &mut Vec<f32>,
) {
    let len = values.len();
    offsets.clear();
    offsets.resize(len + 1, 0);
    for part in parts.clone() {
        for &(i, _) in part {
            if let Some(c) = offsets.get_mut(i as usize + 1) {
                *c += 1;
            }
        }
    }
    for i in 0..len {
        offsets[i + 1] += offsets[i];
    }
    sorted.clear();
    sorted.resize(offsets[len] as usize, 0.0);
    let mut cursor = offsets[..len].to_vec();
    for part in parts {
        for &(i, d) in part {
            if let Some(c) = cursor.get_mut(i as usize) {
                if let Some(s) = sorted.get_mut(*c as usize) {
                    *s = d;
                }
                *c += 1;
            }
        }
    }
    for (i, (value, m)) in values.iter_mut().zip(measured.iter_mut()).enumerate() {
        let (a, b) = (offsets[i] as usize, offsets[i + 1] as usize);
        if b > a {
            *value = median(&mut sorted[a..b]);
            *m = 255;
        }
    }
    for (r, count) in row_points.iter_mut().enumerate() {
        *count = (offsets[((r + 1) * width).min(len)] - offsets[(r * width).min(len)]) as u64;
    }
}

/// Median of a non-empty slice of finite values (mean of the two middle ones for an even
/// count); reorders the slice.
pub fn median(ds: &mut [f32]) -> f32 {
    // Most pixels hold a handful of points; skip the general selection for them.
    match *ds {
        [a] => return a,
        [a, b] => return 0.5 * (a + b),
        [a, b, c] => return a.max(b).min(a.min(b).max(c)),
        _ => {}
    }
    let n = ds.len();
    let k = n / 2;
    let (lower, mid, _) = ds.select_nth_unstable_by(k, f32::total_cmp);
    let mid = *mid;
    if n % 2 == 1 {
        mid
    } else {
        let below = lower.iter().copied().fold(f32::NEG_INFINITY, f32::max);
        0.5 * (below + mid)
    }
}
