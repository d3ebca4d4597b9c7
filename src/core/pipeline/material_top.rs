//! The top of the printed material: per bin of u, the highest samples near it as an order
//! statistic, corrected for where the scanner saw the edge from (below it, the last scan row
//! under the edge; from above, the top's upper surface as well), with its 1-sigma.

use crate::core::pipeline::noise;
use crate::core::pipeline::raster::DeviationMap;

mod scatter;
use scatter::{top_scatter, TopScatter};

/// Top-of-material polylines are medians over bins of this width.
const TOP_STEP: f64 = 0.005;

/// Where the scan saw the top of the material from, so that the material top knows on which
/// side of its highest samples the true edge lies. Face coordinates, v the height on the face.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TopView {
    /// The scanner's (u, v, w), w its distance in front of the face plane.
    pub scanner: [f64; 3],
    /// How far behind the face plane samples are kept (`c2m.max_distance`): the depth of the
    /// material's top surface that a descending beam can show.
    pub crop_depth: f64,
}

impl TopView {
    /// A scanner `distance` in front of the face at height `height`, in front of u = 0.
    #[cfg(test)]
    pub fn from_front(distance: f64, height: f64, crop_depth: f64) -> Self {
        TopView { scanner: [0.0, height, distance], crop_depth }
    }

    /// Tangent of the angle by which the beam from the scanner to the face point (u, v)
    /// descends below the horizontal (negative where it rises; zero from straight above).
    fn descent(&self, u: f64, v: f64) -> f64 {
        let [su, sv, sw] = self.scanner;
        let horizontal = (su - u).hypot(sw);
        if horizontal > 0.0 {
            (sv - v) / horizontal
        } else {
            0.0
        }
    }
}

/// How far on either side of a bin's centre its highest samples are looked for: at least one
/// point spacing, so that the window holds a sample of every scan row (narrower, it may miss the
/// highest row and fall a whole spacing short), and at least half a bin.
fn half_window(spacing: f64) -> f64 {
    (0.5 * TOP_STEP).max(spacing)
}

/// Expected maximum of `n` independent standard normal samples (Tippett 1925): the integral of
/// x n phi(x) Phi(x)^(n-1), by the midpoint rule over [-8, 8] in steps of 1/256, with Phi
/// accumulated on the same grid. A top seen from above holds hundreds of samples per bin, so
/// no short table serves.
fn expected_max_of_normals(n: usize) -> f64 {
    if n <= 1 {
        return 0.0;
    }
    const STEP: f64 = 1.0 / 256.0;
    let density = |x: f64| (-0.5 * x * x).exp() / (2.0 * std::f64::consts::PI).sqrt();
    let (mut cdf, mut sum) = (0.0f64, 0.0f64);
    for i in 0..(16.0 / STEP) as usize {
        let x = -8.0 + (i as f64 + 0.5) * STEP;
        let p = density(x) * STEP;
        // Phi at the cell's middle: everything below plus half the cell.
        let phi = cdf + 0.5 * p;
        sum += x * n as f64 * p * phi.powi(n as i32 - 1);
        cdf += p;
    }
    sum
}

/// The top of the material per bin of u, from the highest sample near the bin (its own v, not
/// its pixel's edge: [`DeviationMap::column_highest`]), within a window of at least one point
/// spacing on either side of the bin's centre, so that it holds a sample of every scan row
/// (narrower, the window may miss the highest row and fall a whole spacing short). That
/// sample is an order statistic of the scan, corrected for where it lies relative to the edge:
///
/// - Below the edge by the sampling gap. A beam that rises to the top (scanner below it) sees
///   only the face: the highest sample is the last scan row below the edge, which lies
///   anywhere within one row spacing s below it (the rows' phase against the edge is
///   arbitrary), so the gap is uniform on [0, s): mean s/2, 1-sigma s/sqrt(12). A beam that
///   descends by the angle e sees the material's top surface too, whose samples lie at the
///   edge's height: the row just above the edge at the face plane meets the top surface
///   (gap/tan e) behind it, inside the crop when the gap is below crop_depth tan e. So a
///   fraction p = min(1, crop_depth tan e / s) of the gaps is zero, the rest uniform as
///   before: mean (1-p) s/2, variance (1-p) s^2/3 - mean^2. The mean point spacing stands in
///   for the row spacing (a scanner steps equal angles in azimuth and elevation; dropouts make
///   it a little larger).
/// - Above the edge by the noise. The samples' v scatter by sigma_v (`top_scatter`: range
///   noise along a beam descending by e moves v by sigma_r sin e); of n samples competing for
///   the maximum (every sample of the window within the reach of the top's own samples below
///   it: half a spacing, the next row lying a spacing lower, or wider on a noisy top seen
///   steeply, see `top_scatter`; one per column of a rising beam's last row, several per
///   column where a descending beam's rows land on the top's upper surface) the highest lies
///   E[max of n normals] sigma_v above their common height on average, and scatters by less
///   than sigma_v about that.
///
/// The sigma is the gap's and the noise's together, the noise's whole sigma_v rather than the
/// smaller spread of a maximum: the lift also carries the error of the noise estimate itself.
/// Neighbouring bins' tops come from the same scan rows, so their errors are shared, not
/// averaged away. Where no sample is near a bin,
/// the map's top row stands in for it, uncertain by about the bin it should have come from.
pub fn polyline(map: &DeviationMap, material_top: f64, width: f64, view: &TopView) -> (Vec<[f64; 2]>, Vec<[f64; 2]>) {
    let columns = map.column_highest.len();
    let per_bin = ((TOP_STEP / map.pixel_size).round() as usize).max(1);
    let spacing = if map.sampling.mean_spacing.is_finite() { map.sampling.mean_spacing } else { 0.0 };
    let half_window = half_window(spacing);
    // Rows of a descending beam that land on the top's upper surface within the crop, per
    // column, in the middle of the wall.
    let rows_on_top =
        if spacing > 0.0 { view.crop_depth * view.descent(0.5 * width, material_top) / spacing } else { 0.0 };
    let TopScatter { sigma: scatter, reach } = top_scatter(map, spacing, rows_on_top);
    let bins: Vec<(f64, Vec<f64>)> = (0..columns.div_ceil(per_bin))
        .map(|b| {
            let in_bin = per_bin.min(columns - b * per_bin);
            let u = ((b * per_bin) as f64 + 0.5 * in_bin as f64) * map.pixel_size;
            // Columns whose centres lie within the window.
            let first = ((u - half_window) / map.pixel_size - 0.5).ceil().max(0.0) as usize;
            let last = (((u + half_window) / map.pixel_size - 0.5).floor().max(0.0) as usize).min(columns - 1);
            let window = map.column_highest.get(first..=last).unwrap_or(&[]);
            (u, window.iter().flatten().copied().collect())
        })
        .collect();
    // Never closer than the face's: where the noise was underestimated, samples of one row
    // would pass for two.
    let row_spacing = last_rows_spacing(&bins, view, scatter, spacing).map_or(spacing, |s| s.max(spacing));
    let mut highest: Vec<Option<f64>> =
        bins.iter().map(|(_, samples)| samples.iter().copied().reduce(f64::max)).collect();
    // Rows told apart from the noise (as for their spacing): a whole row off is no noise.
    if 3.0 * scatter <= 0.5 * spacing {
        replace_rows_off(&mut highest, row_spacing);
    }
    let mut polyline = Vec::new();
    let mut sigma = Vec::new();
    for ((u, samples), h) in bins.into_iter().zip(highest) {
        let (v, s) = match h {
            None => (material_top, TOP_STEP),
            Some(h) => {
                let tan_e = view.descent(u, h);
                // A rising beam's last rows: as far apart as measured there.
                let spacing = if tan_e < 0.0 { row_spacing } else { spacing };
                let seen_on_top = if spacing > 0.0 { (view.crop_depth * tan_e / spacing).clamp(0.0, 1.0) } else { 1.0 };
                let gap = (1.0 - seen_on_top) * 0.5 * spacing;
                let gap_variance = ((1.0 - seen_on_top) * spacing * spacing / 3.0 - gap * gap).max(0.0);
                // About h: a bin whose own highest was replaced may hold samples above it.
                let competing = samples.iter().filter(|&&v| v > h - reach && v <= h + reach).count();
                let lift = scatter * expected_max_of_normals(competing);
                (h + gap - lift, (gap_variance + scatter * scatter).sqrt())
            }
        };
        if u < width {
            polyline.push([u, v]);
            sigma.push([u, s]);
        }
    }
    if let (Some(&[_, v0]), Some(&[_, v1])) = (polyline.first(), polyline.last()) {
        polyline.insert(0, [0.0, v0]);
        polyline.push([width, v1]);
        let (s0, s1) = (sigma[0][1], sigma[sigma.len() - 1][1]);
        sigma.insert(0, [0.0, s0]);
        sigma.push([width, s1]);
    }
    (polyline, sigma)
}

/// Bins whose highest sample lies a whole row (more than half of `row_spacing`) from the
/// median of the bins within `ROWS_OFF_REACH` on either side take that median instead. The
/// top of the material does not rise or fall by a row within that reach, so such a bin lost
/// its last row (a dropout, or a mixed return at the edge blended into the background and
/// cropped: on our simulator a third of the top rows, a sixth of the bins) or holds a sample
/// that is not of the material (a mixed return of a beam passing over the edge, blended
/// towards the wall, lies above it). A median keeps the steps where the top crosses a row,
/// which a lost row would otherwise pass for. Runs of more than `ROWS_OFF_REACH` such bins (a
/// dropout patch) are left as they are.
fn replace_rows_off(highest: &mut [Option<f64>], row_spacing: f64) {
    let reach = (ROWS_OFF_REACH / TOP_STEP).round() as usize;
    let original = highest.to_vec();
    for (b, h) in highest.iter_mut().enumerate() {
        let Some(own) = *h else { continue };
        let mut around: Vec<f64> =
            original[b.saturating_sub(reach)..(b + reach + 1).min(original.len())].iter().flatten().copied().collect();
        if let Some(median) = noise::upper_median(&mut around) {
            if (own - median).abs() > 0.5 * row_spacing {
                *h = Some(median);
            }
        }
    }
}

/// How far along u on either side a bin's highest is compared with its neighbours': two bins,
/// a median of five. A stray or lost sample spoils the bins whose windows hold it, those
/// within a spacing of it: two, at most three on the sparse scans that lose rows. Chosen on
/// tuning seeds 1-30 of noisy_sparse (top within 2 sigma 98.4 %; 15 to 40 mm 98.5-98.7 %)
/// because wider reaches cost sagging tops up to six points on seeds 1-8: a sag's curvature
/// over the reach passes for a row.
const ROWS_OFF_REACH: f64 = 0.01;

/// How far apart the last scan rows under the top lie, where a rising beam sees them: the
/// median over bins of the drop from a bin's highest sample to the highest of the next row
/// below (the first sample more than three noises lower, samples of one row scatter by the
/// noise, and within `MAX_TOP_REACH` spacings). Not the face's mean spacing: a top that
/// rounds off away from the face spreads the rows that hit it (a beam with slope k across a
/// surface receding with slope p: by k / (k - p)), and the edge's gap grows with them. None where the rows cannot be told apart (three
/// noises past half a spacing) or fewer than `MIN_ROW_BINS` bins show two rows.
fn last_rows_spacing(bins: &[(f64, Vec<f64>)], view: &TopView, scatter: f64, spacing: f64) -> Option<f64> {
    let apart = 3.0 * scatter;
    if spacing.is_nan() || spacing <= 0.0 || apart > 0.5 * spacing {
        return None;
    }
    let mut drops: Vec<f64> = bins
        .iter()
        .filter_map(|(u, samples)| {
            let h = samples.iter().copied().reduce(f64::max)?;
            if view.descent(*u, h) >= 0.0 {
                return None;
            }
            // Within the raster's reach: further down lie other beams' samples, not the next row.
            let below = |v: f64| v < h - apart && v >= h - MAX_TOP_REACH * spacing;
            let next = samples.iter().copied().filter(|&v| below(v)).reduce(f64::max)?;
            Some(h - next)
        })
        .collect();
    if drops.len() < MIN_ROW_BINS {
        return None;
    }
    noise::upper_median(&mut drops)
}

/// Bins that must show two rows for their spacing to stand in for the face's: a median of
/// fewer is one dropout away from a whole row.
const MIN_ROW_BINS: usize = 8;

/// How far below a column's highest the window of its top's samples may reach, in spacings
/// (the raster keeps that many). A cap, not a scale of the surface: the face's rows below the
/// edge lie a spacing apart, so it lets at most four of them per column into a window that
/// only widens where more than five rows land on the top. Raised from two when a top with
/// noise 0.6 × the spacing (29 rows per column, `a_steep_view_onto_the_top_sees_many_rows_per_column`)
/// still came out 1.5 noises (0.9 mm) high: its samples spread over about five noises.
pub const MAX_TOP_REACH: f64 = 4.0;

#[cfg(test)]
mod tests {
    use super::*;
    use crate::core::geometry::polyline_at;

    /// A map of `columns` 1 mm columns whose highest samples are `highest`, scanned every
    /// `spacing`, the pixel tops as the raster would set them (the top edge of the sample's pixel).
    fn top_map(highest: Vec<Option<f64>>, spacing: f64) -> DeviationMap {
        let image = crate::core::pipeline::DeviationImage::from_pixel(highest.len() as u32, 80, image::Luma([0.0]));
        let mut map = DeviationMap::fully_measured(image, 0.001);
        map.sampling.mean_spacing = spacing;
        map.column_top = highest.iter().map(|h| h.map(|h| (h / 0.001).ceil() * 0.001)).collect();
        map.column_highest = highest.into_iter().map(|h| h.into_iter().collect()).collect();
        map
    }

    /// Mean error against `truth` and the fraction of points within two sigma of it.
    fn errors(top: &[[f64; 2]], sigma: &[[f64; 2]], truth: impl Fn(f64) -> f64) -> (f64, f64) {
        let inner: Vec<(f64, f64)> = top
            .iter()
            .zip(sigma)
            .filter(|(p, _)| p[0] > 0.0 && p[0] < 0.4)
            .map(|(p, s)| (p[1] - truth(p[0]), s[1]))
            .collect();
        let mean = inner.iter().map(|e| e.0).sum::<f64>() / inner.len() as f64;
        let within = inner.iter().filter(|e| e.0.abs() <= 2.0 * e.1).count() as f64 / inner.len() as f64;
        (mean, within)
    }

    #[test]
    fn a_rising_beam_leaves_the_top_half_a_spacing_above_the_highest_row() {
        // Scan rows every 4 mm; the true top rises by one spacing across the wall, so the
        // highest row's gap below it takes every value in [0, 4 mm). One scan column every
        // 4 mm. Seen from below, the top is half a spacing above the highest row on average.
        let s = 0.004;
        let truth = |u: f64| 0.06 + s * u / 0.4;
        let highest = (0..400)
            .map(|x| {
                let u = (x as f64 + 0.5) * 0.001;
                (x % 4 == 0).then(|| (truth(u) / s).floor() * s)
            })
            .collect();
        let map = top_map(highest, s);
        let below = TopView::from_front(3.0, 0.0, 0.05);
        let (top, sigma) = polyline(&map, 0.06, 0.4, &below);
        let (bias, within) = errors(&top, &sigma, truth);
        // The highest pixels' top edges (the former estimator) fall 1.5 mm short on average.
        assert!(bias.abs() < 2e-4, "bias {bias}");
        assert!(within > 0.9, "within 2 sigma {within}");
        let want = s / 12f64.sqrt();
        assert!(sigma.iter().all(|p| (p[1] - want).abs() < 1e-9), "{sigma:?} vs {want}");
        let (old, _) = errors(
            &map.column_top
                .iter()
                .enumerate()
                .filter_map(|(x, t)| t.map(|t| [(x as f64 + 0.5) * 0.001, t]))
                .collect::<Vec<_>>(),
            &vec![[0.0, 1.0]; 100],
            truth,
        );
        assert!(old < -1e-3, "pixel tops {old}");
    }

    #[test]
    fn a_top_that_rounds_off_spreads_the_last_rows_and_their_gap() {
        // The face is scanned every 4 mm, but the last rows under the top hit a corner that
        // recedes from the face, 8 mm apart; the true top rises by 8 mm across the wall. The
        // face's spacing would put the top 2 mm above the highest row on average; the rows'
        // own spacing puts it 4 mm above, as it is.
        let (face, rows) = (0.004, 0.008);
        let truth = |u: f64| 0.06 + rows * u / 0.4;
        let highest = (0..400)
            .map(|x| {
                let u = (x as f64 + 0.5) * 0.001;
                let last = (truth(u) / rows).floor() * rows;
                if x % 4 == 0 {
                    vec![last, last - rows]
                } else {
                    Vec::new()
                }
            })
            .collect();
        let mut map = top_map(vec![None; 400], face);
        map.column_highest = highest;
        let below = TopView::from_front(3.0, 0.0, 0.05);
        let (top, sigma) = polyline(&map, 0.06, 0.4, &below);
        let (bias, within) = errors(&top, &sigma, truth);
        assert!(bias.abs() < 4e-4, "bias {bias}");
        assert!(within > 0.9, "within 2 sigma {within}");
        let want = rows / 12f64.sqrt();
        assert!(sigma.iter().all(|p| (p[1] - want).abs() < 1e-9), "{sigma:?} vs {want}");
    }

    #[test]
    fn a_descending_beam_sees_the_top_and_its_noise() {
        // Seen from above (beams descending by 18 degrees, 50 mm of the top surface kept) every
        // column's highest sample lies on the top itself, 60 mm, with 0.5 mm of noise in v:
        // no gap, but the maximum of a window's samples is lifted by the noise.
        use rand::SeedableRng;
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let noise = 0.0005;
        let highest: Vec<Option<f64>> = (0..400)
            .map(|_| Some(0.06 + noise * rand::Rng::sample::<f64, _>(&mut rng, rand_distr::StandardNormal)))
            .collect();
        let map = top_map(highest.clone(), 0.004);
        let above = TopView::from_front(3.0, 1.0, 0.05);
        let (top, sigma) = polyline(&map, 0.06, 0.4, &above);
        let (bias, within) = errors(&top, &sigma, |_| 0.06);
        assert!(bias.abs() < 0.3 * noise, "bias {bias}");
        assert!(within > 0.85, "within 2 sigma {within}");
        // The scatter is measured from the samples: about the noise.
        assert!(sigma.iter().all(|p| (p[1] / noise - 1.0).abs() < 0.2), "{sigma:?}");
        // Uncorrected, the maximum of a window (nine samples) stands more than a noise above it.
        let raw = (4..396).map(|x| highest[x - 4..=x + 4].iter().flatten().copied().fold(f64::MIN, f64::max));
        assert!(raw.map(|h| h - 0.06).sum::<f64>() / 392.0 > noise);
        // Seen from below, the same samples would be taken for the last row under the top.
        let (top, _) = polyline(&map, 0.06, 0.4, &TopView::from_front(3.0, 0.0, 0.05));
        let (bias, _) = errors(&top, &sigma, |_| 0.06);
        assert!(bias > 0.5e-3, "bias {bias}");
    }

    #[test]
    fn a_steep_view_onto_the_top_sees_many_rows_per_column() {
        // Beams descending by 30 degrees onto a top 60 mm high, 50 mm of it kept: about 29
        // scan rows 1 mm apart land on the top surface in every 1 mm column, each sample at
        // the top's height with 0.6 mm of noise in v (range noise along the beam), and one
        // face row somewhere below the edge. The maximum of a window's ~90 samples stands
        // about 2.5 noises above the top: the lift must count every sample, and the noise must
        // come from the samples, not from the columns' maxima (which scatter less).
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        let (noise, spacing) = (0.0006, 0.001);
        let view = TopView::from_front(3.0, 0.06 + 3.0 * 30f64.to_radians().tan(), 0.05);
        let rows = (0.05 * 30f64.to_radians().tan() / spacing) as usize;
        let mut map = top_map(vec![Some(0.0); 400], spacing);
        map.column_highest = (0..400)
            .map(|_| {
                let face_row = 0.06 - spacing * rng.random::<f64>();
                let mut column: Vec<f64> =
                    (0..rows).map(|_| 0.06 + noise * rng.sample::<f64, _>(rand_distr::StandardNormal)).collect();
                column.push(face_row);
                column.sort_by(|a, b| b.total_cmp(a));
                let h = column[0];
                column.retain(|&v| v >= h - MAX_TOP_REACH * spacing);
                column
            })
            .collect();
        let (top, sigma) = polyline(&map, 0.06, 0.4, &view);
        let (bias, within) = errors(&top, &sigma, |_| 0.06);
        assert!(bias.abs() < 0.5 * noise, "bias {bias}");
        assert!(within > 0.85, "within 2 sigma {within}");
        let highest = map.column_highest.iter().map(|c| c[0]).sum::<f64>() / 400.0;
        assert!(highest - 0.06 > 2.0 * noise, "the columns' maxima stand {} above", highest - 0.06);
    }

    #[test]
    fn a_sparse_scan_leaning_across_the_columns_still_measures_the_noise() {
        // Scan columns every 4 mm that lean across the 1 mm pixel columns: the column holding
        // a scan column's last row under the top (0.3 mm of noise in v) is flanked by columns
        // whose highest samples lie 50, 100 and 150 mm down the face, so no two adjacent columns' highest
        // samples are of one row. The noise must still come out, and the sigma cover the top.
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(13);
        let (s, noise) = (0.004, 0.0003);
        let truth = |u: f64| 0.1 + s * u / 0.4;
        let highest: Vec<Option<f64>> = (0..400)
            .map(|x| {
                let u = (x as f64 + 0.5) * 0.001;
                let last = (truth(u) / s).floor() * s + noise * rng.sample::<f64, _>(rand_distr::StandardNormal);
                Some(last - 0.05 * (x % 4) as f64)
            })
            .collect();
        let adjacent = highest.windows(2).filter(|p| (p[1].unwrap() - p[0].unwrap()).abs() < 0.5 * s).count();
        assert_eq!(adjacent, 0);
        let map = top_map(highest, s);
        let found = top_scatter(&map, s, 0.0).sigma;
        assert!((found / noise - 1.0).abs() < 0.3, "noise {found}");
        let (top, sigma) = polyline(&map, 0.1, 0.4, &TopView::from_front(3.0, 0.0, 0.05));
        let (bias, within) = errors(&top, &sigma, truth);
        assert!(bias.abs() < 4e-4, "bias {bias}");
        assert!(within > 0.9, "within 2 sigma {within}");
        let gap_only = s / 12f64.sqrt();
        assert!(sigma.iter().all(|p| p[1] > gap_only * 1.001), "{sigma:?}");
    }

    #[test]
    fn a_bin_that_lost_its_last_row_takes_its_neighbours() {
        // The rising beam's scan of `a_rising_beam_leaves_the_top_half_a_spacing_above_the_highest_row`,
        // but two neighbouring scan columns in every fifteen lost their last row (a dropout,
        // a mixed return cropped), so the bins that see only them stand a whole spacing low,
        // and one scan column in forty holds a stray return 3 mm above the top.
        let s = 0.004;
        let truth = |u: f64| 0.06 + s * u / 0.4;
        let highest = (0..400)
            .map(|x| {
                let u = (x as f64 + 0.5) * 0.001;
                let last = (truth(u) / s).floor() * s;
                match (x % 4 == 0, (x / 4) % 15, (x / 4) % 40) {
                    (false, ..) => None,
                    (true, _, 20) => Some(truth(u) + 0.003),
                    (true, 7 | 8, _) => Some(last - s),
                    (true, ..) => Some(last),
                }
            })
            .collect();
        let map = top_map(highest, s);
        let (top, sigma) = polyline(&map, 0.06, 0.4, &TopView::from_front(3.0, 0.0, 0.05));
        let (bias, within) = errors(&top, &sigma, truth);
        assert!(bias.abs() < 3e-4, "bias {bias}");
        assert!(within > 0.95, "within 2 sigma {within}");
    }

    #[test]
    fn expected_maxima_of_normals_match_tippetts_values() {
        for (n, want) in [(1, 0.0), (2, 0.5642), (5, 1.1630), (10, 1.5388), (16, 1.7660), (100, 2.5076), (1000, 3.2414)]
        {
            let got = expected_max_of_normals(n);
            assert!((got - want).abs() < 2e-4, "n {n}: {got}, want {want}");
        }
    }

    #[test]
    fn a_bin_without_samples_takes_the_map_top() {
        let mut highest = vec![Some(0.05); 400];
        highest[100..120].iter_mut().for_each(|h| *h = None);
        let map = top_map(highest, 0.001);
        let (top, sigma) = polyline(&map, 0.07, 0.4, &TopView::from_front(3.0, 0.0, 0.05));
        assert!((polyline_at(&top, 0.11) - 0.07).abs() < 1e-12, "{top:?}");
        assert_eq!(polyline_at(&sigma, 0.11), TOP_STEP);
        assert!((polyline_at(&top, 0.3) - 0.0505).abs() < 1e-12);
    }
}
