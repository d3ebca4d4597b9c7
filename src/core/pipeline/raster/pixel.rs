//! The pixel a scan can fill.
//!
//! A pixel much finer than the scan's point spacing holds no measurement of its own: the map is
//! then mostly interpolation, and every stage after it pays for pixels that carry nothing. So
//! the pixel may grow with the spacing, to `pixel_spacing_fraction` of it, never below the
//! configured `pixel_size`. The spacing is measured before the map exists, on a coarse grid of
//! counts over the face: cells a few spacings wide, the typical full cell's count.

use crate::core::config::RasterConfig;
use crate::core::pipeline::c2m::FacePoints;
use rayon::prelude::*;

/// Coarse cells hold at least this many points when full (the count's own scatter, one over
/// its square root, is then below a third, and the spacing's below a sixth).
const MIN_CELL_POINTS: f64 = 9.0;
/// The first cell side tried, in pixels, and the most the side doubles before giving up (8 mm
/// doubled 8 times is 2 m: a scan sparser than that is no scan of a wall).
const FIRST_CELL_PX: f64 = 8.0;
const MAX_DOUBLINGS: usize = 8;

/// The pixel side for these face points: `config.pixel_size`, grown to
/// `config.pixel_spacing_fraction` of the mean point spacing where the scan is sparser.
pub fn pixel_size(points: &FacePoints, width: f64, height: f64, config: &RasterConfig) -> f64 {
    let px = config.pixel_size;
    if config.pixel_spacing_fraction <= 0.0 {
        return px;
    }
    match mean_spacing(points, width, height, FIRST_CELL_PX * px) {
        Some(spacing) => px.max(config.pixel_spacing_fraction * spacing),
        None => px,
    }
}

/// Mean point spacing over the face (metres): `cell / sqrt(n)` where n is the mean count of
/// the full cells, those holding at least half the median count of the occupied ones (cells at
/// the material's edges, the top and the ends, hold fewer). The cell doubles until full cells
/// hold nine points (`MIN_CELL_POINTS`). None without points or on a degenerate face.
pub fn mean_spacing(points: &FacePoints, width: f64, height: f64, first_cell: f64) -> Option<f64> {
    if points.u.is_empty() || !(width > 0.0 && height > 0.0 && first_cell > 0.0) {
        return None;
    }
    let mut cell = first_cell;
    for _ in 0..=MAX_DOUBLINGS {
        let counts = cell_counts(points, width, height, cell);
        let mut occupied: Vec<u32> = counts.into_iter().filter(|&c| c > 0).collect();
        if occupied.is_empty() {
            return None;
        }
        let mid = occupied.len() / 2;
        let median = *occupied.select_nth_unstable(mid).1;
        let full: Vec<u32> = occupied.into_iter().filter(|&c| 2 * c >= median).collect();
        let mean = full.iter().map(|&c| c as f64).sum::<f64>() / full.len().max(1) as f64;
        if mean >= MIN_CELL_POINTS {
            return Some(cell / mean.sqrt());
        }
        cell *= 2.0;
    }
    None
}

/// Points per cell of side `cell` over the face rectangle (points outside it are not counted).
fn cell_counts(points: &FacePoints, width: f64, height: f64, cell: f64) -> Vec<u32> {
    let nx = (width / cell).ceil().max(1.0) as usize;
    let ny = (height / cell).ceil().max(1.0) as usize;
    let index = |u: f32, v: f32| -> Option<usize> {
        let (x, y) = (f64::from(u) / cell, f64::from(v) / cell);
        (x >= 0.0 && y >= 0.0 && (x as usize) < nx && (y as usize) < ny).then(|| y as usize * nx + x as usize)
    };
    points
        .u
        .par_chunks(1 << 16)
        .zip(points.v.par_chunks(1 << 16))
        .fold(
            || vec![0u32; nx * ny],
            |mut counts, (us, vs)| {
                for (&u, &v) in us.iter().zip(vs) {
                    if let Some(i) = index(u, v) {
                        counts[i] += 1;
                    }
                }
                counts
            },
        )
        .reduce(
            || vec![0u32; nx * ny],
            |mut a, b| {
                a.iter_mut().zip(b).for_each(|(a, b)| *a += b);
                a
            },
        )
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A grid of points `spacing` apart over `w` × `h`, with a ragged top (every other column
    /// stops early), as a wall's scan has.
    fn grid(spacing: f64, w: f64, h: f64) -> FacePoints {
        let (mut u, mut v) = (Vec::new(), Vec::new());
        let (nx, ny) = ((w / spacing) as usize, (h / spacing) as usize);
        for i in 0..nx {
            let top = if i % 2 == 0 { ny } else { ny * 9 / 10 };
            for j in 0..top {
                u.push(((i as f64 + 0.5) * spacing) as f32);
                v.push(((j as f64 + 0.5) * spacing) as f32);
            }
        }
        let d = vec![0.0; u.len()];
        FacePoints { u, v, d, edge: Vec::new() }
    }

    #[test]
    fn the_spacing_is_measured_from_the_points() {
        for spacing in [0.0008, 0.002, 0.0045, 0.03] {
            let s = mean_spacing(&grid(spacing, 1.2, 0.8), 1.2, 0.9, 0.008).expect("spacing");
            assert!((s / spacing - 1.0).abs() < 0.08, "{s} for {spacing}");
        }
        let empty = FacePoints { u: Vec::new(), v: Vec::new(), d: Vec::new(), edge: Vec::new() };
        assert_eq!(mean_spacing(&empty, 1.0, 1.0, 0.008), None);
    }

    #[test]
    fn the_pixel_grows_with_a_sparse_scan_only() {
        let config = RasterConfig { pixel_spacing_fraction: 0.5, ..RasterConfig::default() };
        // Dense: the configured 1 mm.
        assert_eq!(pixel_size(&grid(0.0012, 1.0, 0.5), 1.0, 0.5, &config), 0.001);
        // 4 mm spacing: a 2 mm pixel.
        let px = pixel_size(&grid(0.004, 1.0, 0.5), 1.0, 0.5, &config);
        assert!((px - 0.002).abs() < 0.0002, "{px}");
        // Off: the configured pixel whatever the scan.
        let off = RasterConfig { pixel_spacing_fraction: 0.0, ..config };
        assert_eq!(pixel_size(&grid(0.004, 1.0, 0.5), 1.0, 0.5, &off), 0.001);
    }
}
