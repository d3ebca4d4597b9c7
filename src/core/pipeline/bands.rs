//! Vertical profiles of the deviation map, one per band of columns: the raw material the groove
//! estimator matches its templates against. Only measured pixels count (hole-filled ones are
//! copies of their neighbours and would fake agreement); short runs of rows without a measured
//! pixel, as a scan sparser than the pixel grid leaves them, are bridged linearly and marked:
//! a bridged row fills a template and lets a band cover a groove's window, but it is no
//! measurement, so the matched filter takes no evidence and no noise estimate from it.

use crate::core::pipeline::raster::DeviationMap;

/// `values[b * rows + r]`: median deviation of band `b` at row `r` (row 0 = bottom of the face),
/// NaN where nothing was measured nearby.
#[derive(Clone, Debug)]
pub struct Bands {
    pub count: usize,
    pub rows: usize,
    pub band_width_px: usize,
    pub pixel_size: f64,
    pub values: Vec<f32>,
    /// Like `values`: true where the row was bridged (interpolated between measured rows), so
    /// it carries no measurement of its own.
    pub bridged: Vec<bool>,
}

impl Bands {
    /// Bands `band_width` wide across the map (the last one may be narrower).
    pub fn from_map(map: &DeviationMap, band_width: f64) -> Self {
        use rayon::prelude::*;
        let (w, h) = (map.image.width() as usize, map.image.height() as usize);
        let px = map.pixel_size;
        let band_width_px = ((band_width / px).round() as usize).clamp(1, w.max(1));
        let count = w.div_ceil(band_width_px).max(1);
        // Rows without a measured pixel are bridged over at most about two point spacings: the
        // gaps a scan sparser than the pixel grid leaves, not holes where the wall is missing.
        let spacing_px = if map.sampling.mean_spacing.is_finite() { map.sampling.mean_spacing / px } else { 1.0 };
        let max_gap = (2.0 * spacing_px).ceil().max(2.0) as usize;
        let raw = map.image.as_raw();
        let measured = map.measured.as_raw();
        let profiles: Vec<(Vec<f32>, Vec<bool>)> = (0..count)
            .into_par_iter()
            .map(|b| {
                let x0 = b * band_width_px;
                let x1 = (x0 + band_width_px).min(w);
                let mut buf = Vec::with_capacity(band_width_px);
                let mut profile: Vec<f32> = (0..h)
                    .map(|r| {
                        let y = h - 1 - r;
                        buf.clear();
                        for x in x0..x1 {
                            let d = raw[y * w + x];
                            if measured[y * w + x] != 0 && d.is_finite() {
                                buf.push(d);
                            }
                        }
                        median(&mut buf)
                    })
                    .collect();
                let before: Vec<bool> = profile.iter().map(|v| v.is_finite()).collect();
                bridge_short_gaps(&mut profile, max_gap);
                let bridged = profile.iter().zip(&before).map(|(v, was)| v.is_finite() && !was).collect();
                (profile, bridged)
            })
            .collect();
        let mut values = Vec::with_capacity(count * h);
        let mut bridged = Vec::with_capacity(count * h);
        for (v, b) in profiles {
            values.extend(v);
            bridged.extend(b);
        }
        Self { count, rows: h, band_width_px, pixel_size: px, values, bridged }
    }

    /// Per row of band `b`: bridged rather than measured.
    pub fn bridged_of(&self, b: usize) -> &[bool] {
        &self.bridged[b * self.rows..(b + 1) * self.rows]
    }

    pub fn band(&self, b: usize) -> &[f32] {
        &self.values[b * self.rows..(b + 1) * self.rows]
    }

    /// u of band `b`'s centre on a face `width_px` pixels wide.
    pub fn centre_u(&self, b: usize, width_px: usize) -> f64 {
        let x0 = b * self.band_width_px;
        let x1 = ((b + 1) * self.band_width_px).min(width_px);
        0.5 * (x0 + x1) as f64 * self.pixel_size
    }

    /// Band `b` at height v (metres), linear between row centres; NaN outside or next to a gap.
    pub fn at(&self, b: usize, v: f64) -> f32 {
        at(self.band(b), v / self.pixel_size - 0.5)
    }
}

/// A profile at fractional row `x`, linear between rows; NaN outside or next to a NaN.
pub fn at(profile: &[f32], x: f64) -> f32 {
    if x.is_nan() || x < 0.0 {
        return f32::NAN;
    }
    let i = x.floor() as usize;
    let t = (x - i as f64) as f32;
    match (profile.get(i), profile.get(i + 1)) {
        (Some(&a), Some(&b)) => a + (b - a) * t,
        (Some(&a), None) if t < 1e-6 => a,
        _ => f32::NAN,
    }
}

fn median(buf: &mut [f32]) -> f32 {
    if buf.is_empty() {
        return f32::NAN;
    }
    let mid = buf.len() / 2;
    buf.select_nth_unstable_by(mid, f32::total_cmp);
    if buf.len() % 2 == 1 {
        buf[mid]
    } else {
        let below = buf[..mid].iter().copied().fold(f32::NEG_INFINITY, f32::max);
        0.5 * (below + buf[mid])
    }
}

/// Runs of at most `max_gap` NaN rows between two finite rows become their linear interpolation.
fn bridge_short_gaps(profile: &mut [f32], max_gap: usize) {
    let mut last: Option<usize> = None;
    for i in 0..profile.len() {
        if !profile[i].is_finite() {
            continue;
        }
        if let Some(j) = last {
            let gap = i - j - 1;
            if gap > 0 && gap <= max_gap {
                let (a, b) = (profile[j], profile[i]);
                for (k, value) in profile.iter_mut().enumerate().take(i).skip(j + 1) {
                    let t = (k - j) as f32 / (i - j) as f32;
                    *value = a + (b - a) * t;
                }
            }
        }
        last = Some(i);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn short_gaps_are_bridged_long_ones_kept() {
        let n = f32::NAN;
        let mut p = vec![1.0, n, 3.0, n, n, n, 7.0];
        bridge_short_gaps(&mut p, 2);
        assert_eq!(&p[..3], &[1.0, 2.0, 3.0]);
        assert!(p[3].is_nan() && p[5].is_nan() && p[6] == 7.0);
    }

    #[test]
    fn bridged_rows_are_marked() {
        // 4 x 30 px, all measured but rows 10 (one row: bridged) and 20-27 (too long: a hole).
        let image = crate::core::pipeline::DeviationImage::from_fn(4, 30, |_, y| image::Luma([y as f32 * 1e-4]));
        let mut map = DeviationMap::fully_measured(image, 0.001);
        for x in 0..4 {
            for y in [10].into_iter().chain(20..28) {
                map.measured.put_pixel(x, 29 - y, image::Luma([0]));
            }
        }
        let bands = Bands::from_map(&map, 0.004);
        assert_eq!(bands.count, 1);
        let bridged: Vec<usize> = (0..30).filter(|&r| bands.bridged_of(0)[r]).collect();
        assert_eq!(bridged, [10]);
        // Image row 29 - r holds (29 - r) * 1e-4: row 10 halfway between rows 9 and 11.
        assert!((bands.band(0)[10] - 19.0e-4).abs() < 1e-7, "interpolated");
        assert!(bands.band(0)[24].is_nan());
    }

    #[test]
    fn interpolates_between_rows() {
        let p = [0.0, 1.0, f32::NAN];
        assert!((at(&p, 0.25) - 0.25).abs() < 1e-6);
        assert!(at(&p, 1.5).is_nan() && at(&p, -0.1).is_nan());
        assert_eq!(median(&mut [3.0, 1.0, 2.0, 10.0]), 2.5);
    }
}
