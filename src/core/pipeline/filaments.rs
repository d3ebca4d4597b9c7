//! Filaments: the regions between consecutive interlayer lines (the bed below the first, the top
//! of the printed material above the last), numbered bottom to top, with per-filament measures.

use crate::core::geometry::polyline_at;
use crate::core::pipeline::lines::InterlayerLine;
use crate::core::pipeline::material_top::{self, TopView};
use crate::core::pipeline::model::{Edge, FilamentFlag, FilamentMeasures};
use crate::core::pipeline::raster::DeviationMap;

#[derive(Clone, Debug, PartialEq)]
pub struct Filament {
    /// 1-based, bottom first.
    pub index: u32,
    pub lower: Vec<[f64; 2]>,
    pub upper: Vec<[f64; 2]>,
    /// 1-sigma uncertainty (metres) of each point of `lower` / `upper`; empty when the
    /// detector does not estimate one.
    pub lower_sigma: Vec<f64>,
    pub upper_sigma: Vec<f64>,
    pub measures: FilamentMeasures,
    /// The lower of its two edges' confidences (the bed and the material top are measured
    /// directly and count as 1).
    pub confidence: f64,
    /// 1-based planned layer: the one below the planned interlayer its upper line was found
    /// for (the top filament: the layer above the last line).
    pub planned_layer: u32,
    pub flags: Vec<FilamentFlag>,
}

/// One edge between filaments, as the filaments need it.
struct Boundary {
    polyline: Vec<[f64; 2]>,
    /// 1-sigma of v along u, as [u, sigma] points.
    sigma: Vec<[f64; 2]>,
    confidence: f64,
    bridged: Vec<[f64; 2]>,
}

impl Boundary {
    /// Sigma at each vertex of the polyline.
    fn sigma_at_vertices(&self) -> Vec<f64> {
        self.polyline.iter().map(|p| polyline_at(&self.sigma, p[0])).collect()
    }
}

pub fn between_lines(
    lines: &[InterlayerLine],
    map: &DeviationMap,
    material_top: f64,
    width: f64,
    view: &TopView,
) -> Vec<Filament> {
    // The bed is the face's bottom edge by construction: uncertain by the pixel it falls in.
    let pixel_sigma = map.pixel_size / 12f64.sqrt();
    let bed = Boundary {
        polyline: vec![[0.0, 0.0], [width, 0.0]],
        sigma: vec![[0.0, pixel_sigma], [width, pixel_sigma]],
        confidence: 1.0,
        bridged: Vec::new(),
    };
    let mut boundaries = vec![bed];
    boundaries.extend(lines.iter().map(|l| Boundary {
        polyline: l.polyline.clone(),
        sigma: l.polyline.iter().zip(&l.sigma).map(|(p, s)| [p[0], *s]).collect(),
        confidence: l.confidence,
        bridged: l.bridged.clone(),
    }));
    let (top, top_sigma) = material_top::polyline(map, material_top, width, view);
    boundaries.push(Boundary { polyline: top, sigma: top_sigma, confidence: 1.0, bridged: Vec::new() });
    // Boundaries never dip below the one beneath them, so filaments neither overlap nor invert;
    // each is raised once, and filament k's upper edge is exactly filament k+1's lower edge.
    // Where one is raised onto the other, it is as uncertain as the more uncertain of the two.
    for i in 1..boundaries.len() {
        let (raised, sigma) = at_least(&boundaries[i], &boundaries[i - 1]);
        boundaries[i].polyline = raised;
        boundaries[i].sigma = sigma;
    }
    boundaries
        .windows(2)
        .enumerate()
        .map(|(i, pair)| {
            let lower = pair[0].polyline.clone();
            let upper = pair[1].polyline.clone();
            let measures = measure(map, &lower, &upper);
            let mut flags = Vec::new();
            for (edge, spans) in [(Edge::Lower, &pair[0].bridged), (Edge::Upper, &pair[1].bridged)] {
                if !spans.is_empty() {
                    flags.push(FilamentFlag::Discontinuous { edge, spans: spans.clone() });
                }
            }
            let confidence = pair[0].confidence.min(pair[1].confidence);
            let planned_layer = planned_layer_of(lines, i) as u32 + 1;
            Filament {
                index: i as u32 + 1,
                lower_sigma: pair[0].sigma_at_vertices(),
                upper_sigma: pair[1].sigma_at_vertices(),
                lower,
                upper,
                measures,
                confidence,
                planned_layer,
                flags,
            }
        })
        .collect()
}

/// Planned layer (0-based) of filament `filament` (0-based): the planned interlayer its upper
/// line was found for; the top filament is the layer above the last line.
pub fn planned_layer_of(lines: &[InterlayerLine], filament: usize) -> usize {
    match lines.get(filament) {
        Some(line) => line.planned,
        None => lines.last().map_or(0, |l| l.planned + 1),
    }
}

/// `upper` raised to at least `lower`, sampled at the vertices of both so that it holds between
/// vertices too; with its sigma at those vertices (the larger of the two where raised).
fn at_least(upper: &Boundary, lower: &Boundary) -> (Vec<[f64; 2]>, Vec<[f64; 2]>) {
    let mut us: Vec<f64> = upper.polyline.iter().chain(&lower.polyline).map(|p| p[0]).collect();
    us.sort_by(f64::total_cmp);
    us.dedup();
    let mut polyline = Vec::with_capacity(us.len());
    let mut sigma = Vec::with_capacity(us.len());
    for u in us {
        let (vu, vl) = (polyline_at(&upper.polyline, u), polyline_at(&lower.polyline, u));
        let su = polyline_at(&upper.sigma, u);
        let s = if vl > vu { su.max(polyline_at(&lower.sigma, u)) } else { su };
        polyline.push([u, vu.max(vl)]);
        sigma.push([u, s]);
    }
    (polyline, sigma)
}

fn measure(map: &DeviationMap, lower: &[[f64; 2]], upper: &[[f64; 2]]) -> FilamentMeasures {
    let (w, _) = map.image.dimensions();
    let mut thickness = Vec::with_capacity(w as usize);
    let mut centre_sum = 0.0;
    let mut deviations: Vec<f32> = Vec::new();
    let (mut pixels, mut measured) = (0usize, 0usize);
    for x in 0..w {
        let u = map.u_of(x as f64);
        let (lo, hi) = (polyline_at(lower, u), polyline_at(upper, u));
        thickness.push(hi - lo);
        centre_sum += 0.5 * (lo + hi);
        let y_top = map.y_of(hi).ceil().max(0.0) as u32;
        let y_bottom = (map.y_of(lo).floor().max(-1.0) as i64).min(map.image.height() as i64 - 1);
        for y in y_top as i64..=y_bottom {
            let y = y as u32;
            pixels += 1;
            if map.measured.get_pixel(x, y).0[0] != 0 {
                measured += 1;
            }
            let d = map.image.get_pixel(x, y).0[0];
            if d.is_finite() {
                deviations.push(d);
            }
        }
    }
    let n = thickness.len().max(1) as f64;
    let finite_or_zero = |x: f64| if x.is_finite() { x } else { 0.0 };
    let (mean, min, max, p95) = if deviations.is_empty() {
        (0.0, 0.0, 0.0, 0.0)
    } else {
        let mean = deviations.iter().map(|&d| d as f64).sum::<f64>() / deviations.len() as f64;
        let k = (deviations.len() * 95 / 100).min(deviations.len() - 1);
        let (_, p95, _) = deviations.select_nth_unstable_by(k, f32::total_cmp);
        let p95 = *p95 as f64;
        let min = deviations.iter().copied().fold(f32::INFINITY, f32::min) as f64;
        let max = deviations.iter().copied().fold(f32::NEG_INFINITY, f32::max) as f64;
        (mean, min, max, p95)
    };
    FilamentMeasures {
        mean_height: centre_sum / n,
        mean_thickness: thickness.iter().sum::<f64>() / n,
        min_thickness: finite_or_zero(thickness.iter().copied().fold(f64::INFINITY, f64::min)),
        max_thickness: finite_or_zero(thickness.iter().copied().fold(f64::NEG_INFINITY, f64::max)),
        deviation_mean: mean,
        deviation_min: min,
        deviation_max: max,
        deviation_p95: p95,
        coverage: if pixels > 0 { measured as f64 / pixels as f64 } else { 0.0 },
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn boundary(polyline: Vec<[f64; 2]>, sigma: f64) -> Boundary {
        let s = polyline.iter().map(|p| [p[0], sigma]).collect();
        Boundary { polyline, sigma: s, confidence: 1.0, bridged: Vec::new() }
    }

    #[test]
    fn raised_boundary_holds_between_vertices() {
        let lower = boundary(vec![[0.0, 0.03], [0.43, 0.03]], 0.002);
        let upper = boundary(vec![[0.0, 0.02], [0.43, 0.06]], 0.001);
        let (raised, sigma) = at_least(&upper, &lower);
        // Where raised onto the lower boundary it takes the larger sigma; elsewhere its own.
        assert_eq!(polyline_at(&sigma, 0.0), 0.002);
        assert_eq!(polyline_at(&sigma, 0.43), 0.001);
        let upper = upper.polyline;
        for k in 0..=43 {
            let u = k as f64 * 0.01;
            let want = polyline_at(&upper, u).max(0.03);
            assert!(polyline_at(&raised, u) >= 0.03 - 1e-12, "u {u}");
            assert!((polyline_at(&raised, u) - want).abs() < 0.011, "u {u}");
        }
    }
}
