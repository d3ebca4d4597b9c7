//! Interlayer lines, the paper's way: the edge pixels inside a window of the planned layer
//! height around each planned interlayer are fitted with one MSAC line; the line's inliers,
//! joined along u, are the interlayer edge that follows the filament contour.

use crate::core::config::LinesConfig;
use crate::core::pipeline::msac::{self, Line};
use crate::core::pipeline::noise;
use crate::core::pipeline::raster::DeviationMap;
use crate::core::pipeline::{FaceContext, Interlayers};
use image::GrayImage;

/// The boundary between filament `boundary` and `boundary + 1` (1-based, counted among the
/// lines found, bottom first), as a polyline in face coordinates ([u, v] metres, u increasing,
/// spanning the face width).
#[derive(Clone, Debug, PartialEq)]
pub struct InterlayerLine {
    pub boundary: u32,
    pub polyline: Vec<[f64; 2]>,
    /// 1-sigma uncertainty of each polyline point's v (metres).
    pub sigma: Vec<f64>,
    /// v = slope * u + intercept of the fitted model.
    pub slope: f64,
    pub intercept: f64,
    pub inliers: usize,
    /// Index (0-based) of the planned interlayer whose window produced the line.
    pub planned: usize,
    /// Fraction of the width where the interlayer was seen (0..1).
    pub confidence: f64,
    /// Spans [u0, u1] where it was not seen and the line was bridged (discontinuous groove).
    pub bridged: Vec<[f64; 2]>,
}

/// Interlayers steeper than this are not horizontal print paths.
const MAX_SLOPE: f64 = 0.3;
/// Polyline vertices are the median of the inliers over bins of this width.
const POLYLINE_STEP: f64 = 0.005;

/// Edge pixels as face coordinates.
pub fn edge_points(edges: &GrayImage, map: &DeviationMap) -> Vec<[f64; 2]> {
    let mut out = Vec::new();
    for (x, y, p) in edges.enumerate_pixels() {
        if p.0[0] != 0 {
            out.push([map.u_of(x as f64), map.v_of(y as f64)]);
        }
    }
    out
}

/// The paper's interlayer detection. Windows are centred on the planned interlayers (tops of all
/// planned layers below the material top) and as tall as the planned layer height there.
pub fn paper_interlayers(
    edges: &GrayImage,
    map: &DeviationMap,
    face: &FaceContext<'_>,
    config: &LinesConfig,
) -> Interlayers {
    let (plan, material_top, width) = (face.plan, face.material_top, face.width);
    let mut warnings = Vec::new();
    let mut points = edge_points(edges, map);
    points.sort_by(|a, b| a[1].total_cmp(&b[1]));
    let mut lines = Vec::new();
    for k in 0..plan.layer_count().saturating_sub(1) {
        let z = plan.layer_tops[k];
        let half = 0.5 * 0.5 * (plan.layer_height(k) + plan.layer_height(k + 1));
        if z + half > material_top {
            break;
        }
        let lo = points.partition_point(|p| p[1] < z - half);
        let hi = points.partition_point(|p| p[1] < z + half);
        let window = &points[lo..hi];
        let seed = config.seed.wrapping_add(k as u64);
        let fit = msac::fit_line(window, config.msac_threshold, config.msac_iterations, MAX_SLOPE, seed);
        let Some(fit) = fit else {
            warnings.push(format!("no edges in the window of planned interlayer {} (z = {:.3} m)", k + 1, z));
            continue;
        };
        let inliers: Vec<[f64; 2]> = fit.inliers.iter().map(|&i| window[i]).collect();
        let coverage = column_coverage(&inliers, map.pixel_size, width);
        if coverage < config.min_inlier_fraction {
            warnings.push(format!(
                "interlayer {} (z = {:.3} m): line inliers cover {:.0}% of the width, below lines.min_inlier_fraction {:.0}%",
                k + 1,
                z,
                coverage * 100.0,
                config.min_inlier_fraction * 100.0
            ));
            continue;
        }
        let polyline = contour_polyline(&inliers, &fit.line, width);
        // The paper gives no uncertainty: the scatter of the line's inliers about it stands in
        // (not calibrated; the profile method's sigmas are).
        let scatter = rms_distance(&inliers, &fit.line);
        lines.push(InterlayerLine {
            boundary: lines.len() as u32 + 1,
            sigma: vec![scatter; polyline.len()],
            polyline,
            slope: fit.line.slope,
            intercept: fit.line.intercept,
            inliers: inliers.len(),
            planned: k,
            confidence: coverage,
            bridged: gaps(&inliers, width, config.min_gap_length),
        });
    }
    Interlayers { lines, warnings }
}

/// Root-mean-square vertical distance of points from a line.
fn rms_distance(points: &[[f64; 2]], line: &Line) -> f64 {
    if points.is_empty() {
        return 0.0;
    }
    (points.iter().map(|p| (p[1] - line.at(p[0])).powi(2)).sum::<f64>() / points.len() as f64).sqrt()
}

/// Fraction of the face's pixel columns that hold at least one point.
fn column_coverage(points: &[[f64; 2]], pixel_size: f64, width: f64) -> f64 {
    let columns = (width / pixel_size).ceil().max(1.0) as usize;
    let mut seen = vec![false; columns];
    for p in points {
        let c = ((p[0] / pixel_size) as usize).min(columns - 1);
        seen[c] = true;
    }
    seen.iter().filter(|s| **s).count() as f64 / columns as f64
}

/// Spans of u at least `min_len` long without any inlier: there the line model bridges.
pub fn gaps(inliers: &[[f64; 2]], width: f64, min_len: f64) -> Vec<[f64; 2]> {
    let mut us: Vec<f64> = inliers.iter().map(|p| p[0]).collect();
    us.sort_by(f64::total_cmp);
    let mut spans = Vec::new();
    let mut last = 0.0;
    for u in us.into_iter().chain(std::iter::once(width)) {
        if u - last >= min_len {
            spans.push([last, u]);
        }
        last = u;
    }
    spans
}

/// Joins inliers along u: the median v of the inliers in each bin, the line model at the face
/// ends and across bins without inliers, so the polyline follows the contour where it was seen.
pub fn contour_polyline(inliers: &[[f64; 2]], line: &Line, width: f64) -> Vec<[f64; 2]> {
    let bins = (width / POLYLINE_STEP).ceil().max(1.0) as usize;
    let mut by_bin: Vec<Vec<f64>> = vec![Vec::new(); bins];
    for p in inliers {
        let b = ((p[0] / POLYLINE_STEP) as usize).min(bins - 1);
        by_bin[b].push(p[1]);
    }
    let mut polyline = vec![[0.0, line.at(0.0)]];
    for (b, vs) in by_bin.iter_mut().enumerate() {
        let u = (b as f64 + 0.5) * POLYLINE_STEP;
        if u >= width {
            break;
        }
        let v = noise::upper_median(vs).unwrap_or_else(|| line.at(u));
        polyline.push([u, v]);
    }
    if polyline.last().is_some_and(|p| p[0] < width) {
        polyline.push([width, line.at(width)]);
    }
    polyline
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn polyline_follows_inliers_and_spans_the_width() {
        let line = Line { slope: 0.0, intercept: 0.1 };
        let inliers: Vec<[f64; 2]> = (0..100).map(|i| [i as f64 * 0.002, 0.1 + 0.001]).collect();
        let poly = contour_polyline(&inliers, &line, 0.43);
        assert_eq!(poly[0], [0.0, 0.1]);
        assert_eq!(poly.last().map(|p| p[0]), Some(0.43));
        // Bins with inliers take their v; bins beyond them fall back to the model.
        assert!((poly[1][1] - 0.101).abs() < 1e-12);
        assert!((poly[poly.len() - 2][1] - 0.1).abs() < 1e-12);
        assert!(poly.windows(2).all(|w| w[0][0] < w[1][0]));
    }

    #[test]
    fn gaps_are_spans_without_inliers() {
        let pts: Vec<[f64; 2]> = (0..100).filter(|i| !(40..60).contains(i)).map(|i| [i as f64 * 0.001, 0.0]).collect();
        let spans = gaps(&pts, 0.1, 0.01);
        assert_eq!(spans.len(), 1);
        assert!((spans[0][0] - 0.039).abs() < 1e-9 && (spans[0][1] - 0.060).abs() < 1e-9, "{spans:?}");
        assert_eq!(gaps(&[], 0.1, 0.01), vec![[0.0, 0.1]]);
    }

    #[test]
    fn coverage_counts_columns() {
        let pts: Vec<[f64; 2]> = (0..50).map(|i| [i as f64 * 0.001 + 0.0005, 0.0]).collect();
        assert!((column_coverage(&pts, 0.001, 0.1) - 0.5).abs() < 1e-12);
    }
}
