//! Interlayers at the groove itself, from vertical deviation profiles (the paper's proposed
//! remedy for its fixed window): troughs of the profile are interlayers. Windows follow the
//! measured profile — each boundary is searched one planned layer height above the previous
//! *measured* one — and each boundary is tracked across the width by dynamic programming, so
//! varying heights, sag and bent ends do not shift the numbering, and spans where the groove
//! fades are bridged and flagged instead of invented.

use crate::core::config::ProfileConfig;
use crate::core::pipeline::bands::Bands;
use crate::core::pipeline::lines::InterlayerLine;
use crate::core::pipeline::msac;
use crate::core::pipeline::plan_spacing;
use crate::core::pipeline::raster::{DeviationImage, DeviationMap};
use crate::core::pipeline::refine::{self, CoarseGroove};
use crate::core::pipeline::relief;
use crate::core::pipeline::shared_groove;
use crate::core::pipeline::Interlayers;

/// Trough strength per band and row (row 0 = bottom of the face): how far the profile at a row
/// lies below the mean of its neighbours at several scales, in metres.
pub struct TroughMap {
    pub bands: usize,
    pub rows: usize,
    /// `strength[b * rows + r]`.
    pub strength: Vec<f32>,
    pub band_width_px: usize,
    pub pixel_size: f64,
}

impl TroughMap {
    pub fn band(&self, b: usize) -> &[f32] {
        &self.strength[b * self.rows..(b + 1) * self.rows]
    }
    fn band_centre_u(&self, b: usize, width_px: usize) -> f64 {
        let x0 = b * self.band_width_px;
        let x1 = ((b + 1) * self.band_width_px).min(width_px);
        0.5 * (x0 + x1) as f64 * self.pixel_size
    }
}

/// Median over each band's columns per row, then the multi-scale trough operator.
pub fn trough_map(image: &DeviationImage, pixel_size: f64, config: &ProfileConfig) -> TroughMap {
    use rayon::prelude::*;
    let (w, h) = (image.width() as usize, image.height() as usize);
    let band_width_px = ((config.band_width / pixel_size).round() as usize).clamp(1, w.max(1));
    let bands = w.div_ceil(band_width_px).max(1);
    let scales: Vec<usize> = config
        .groove_scales
        .iter()
        .map(|s| ((s / pixel_size).round() as usize).max(1))
        .filter(|&k| k < h / 2)
        .collect();
    let raw = image.as_raw();
    let strength: Vec<f32> = (0..bands)
        .into_par_iter()
        .flat_map_iter(|b| {
            let x0 = b * band_width_px;
            let x1 = (x0 + band_width_px).min(w);
            let mut buf = Vec::with_capacity(band_width_px);
            let profile: Vec<f32> = (0..h)
                .map(|r| {
                    let y = h - 1 - r;
                    buf.clear();
                    buf.extend(raw[y * w + x0..y * w + x1].iter().copied().filter(|d| d.is_finite()));
                    if buf.is_empty() {
                        return f32::NAN;
                    }
                    let mid = buf.len() / 2;
                    buf.select_nth_unstable_by(mid, f32::total_cmp);
                    buf[mid]
                })
                .collect();
            let scales = &scales;
            (0..h).map(move |r| trough_strength(&profile, r, scales))
        })
        .collect();
    TroughMap { bands, rows: h, strength, band_width_px, pixel_size }
}

fn trough_strength(profile: &[f32], r: usize, scales: &[usize]) -> f32 {
    let centre = profile[r];
    if !centre.is_finite() {
        return 0.0;
    }
    let (mut sum, mut n) = (0.0f32, 0u32);
    for &k in scales {
        let (Some(&below), Some(&above)) = (r.checked_sub(k).and_then(|i| profile.get(i)), profile.get(r + k)) else {
            continue;
        };
        if below.is_finite() && above.is_finite() {
            sum += 0.5 * (below + above) - centre;
            n += 1;
        }
    }
    if n == 0 {
        0.0
    } else {
        sum / n as f32
    }
}

/// Bands averaged to decide whether a boundary was seen at a band.
const SEEN_WINDOW: usize = 5;

/// A boundary found in the global profile, before tracking across the width.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GlobalBoundary {
    pub planned: usize,
    pub v: f64,
    pub strength: f64,
    /// No trough was strong enough: `v` is the prediction from the plan.
    pub predicted_only: bool,
}

/// The global profile: per row, the median strength over the bands away from the wall ends
/// (where material bulks).
pub fn global_profile(troughs: &TroughMap, config: &ProfileConfig) -> Vec<f32> {
    let central: Vec<usize> = central_bands(troughs, config).collect();
    let mut buf = Vec::with_capacity(central.len());
    (0..troughs.rows)
        .map(|r| {
            buf.clear();
            buf.extend(central.iter().map(|&b| troughs.band(b)[r]));
            let mid = buf.len() / 2;
            buf.select_nth_unstable_by(mid, f32::total_cmp);
            buf[mid]
        })
        .collect()
}

/// The bands at least `end_margin` from either wall end.
pub fn central_bands(troughs: &TroughMap, config: &ProfileConfig) -> std::ops::Range<usize> {
    let margin = ((config.end_margin / (troughs.band_width_px as f64 * troughs.pixel_size)).round() as usize)
        .min(troughs.bands.saturating_sub(1) / 2);
    margin..troughs.bands - margin
}

/// Walks up from the bed: each boundary is searched around one planned layer height above the
/// previous measured boundary, the strongest trough weighted by a Gaussian prior on that
/// prediction wins. A window without a trough of `min_strength` leaves its boundary unseen,
/// one planned layer above the one below for the walk to go on from; once the walk is done,
/// unseen boundaries are placed between the seen ones around them, as the plan spaces them.
pub fn find_boundaries(
    profile: &[f32],
    pixel_size: f64,
    heights: &[f64],
    material_top: f64,
    config: &ProfileConfig,
) -> Vec<GlobalBoundary> {
    let mut found = Vec::new();
    let mut prev = 0.0;
    for k in 0..heights.len().saturating_sub(1) {
        let h = heights[k];
        let predicted = prev + h;
        // The next layer must fit below the material top: otherwise this is the top layer.
        if predicted + (1.0 - config.search) * heights[k + 1] > material_top {
            break;
        }
        let lo = (((prev + (1.0 - config.search) * h) / pixel_size).floor().max(0.0)) as usize;
        let hi =
            (((prev + (1.0 + config.search) * h) / pixel_size).ceil() as usize).min(profile.len().saturating_sub(1));
        let sigma = config.prior_sigma * h;
        let mut best: Option<(usize, f64)> = None;
        for (r, &strength) in profile.iter().enumerate().take(hi + 1).skip(lo) {
            let v = (r as f64 + 0.5) * pixel_size;
            let prior = (-0.5 * ((v - predicted) / sigma).powi(2)).exp();
            let score = strength as f64 * prior;
            if best.is_none_or(|(_, s)| score > s) {
                best = Some((r, score));
            }
        }
        let boundary = match best {
            Some((r, _)) if profile[r] as f64 >= config.min_strength => GlobalBoundary {
                planned: k,
                v: (r as f64 + 0.5 + parabolic_offset(profile, r)) * pixel_size,
                strength: profile[r] as f64,
                predicted_only: false,
            },
            _ => GlobalBoundary { planned: k, v: predicted, strength: 0.0, predicted_only: true },
        };
        prev = boundary.v;
        found.push(boundary);
    }
    let mut v: Vec<f64> = found.iter().map(|b| b.v).collect();
    let unseen: Vec<bool> = found.iter().map(|b| b.predicted_only).collect();
    plan_spacing::share_by_plan(&mut v, &unseen, heights, material_top);
    found.iter_mut().zip(v).for_each(|(b, v)| b.v = v);
    found
}

/// Sub-pixel peak position by a parabola through the peak row and its neighbours.
fn parabolic_offset(s: &[f32], r: usize) -> f64 {
    if r == 0 || r + 1 >= s.len() {
        return 0.0;
    }
    let (a, b, c) = (s[r - 1] as f64, s[r] as f64, s[r + 1] as f64);
    let denom = a - 2.0 * b + c;
    if denom >= -1e-12 {
        return 0.0;
    }
    (0.5 * (a - c) / denom).clamp(-0.5, 0.5)
}

/// Tracks one boundary across the bands: Viterbi over rows within `track` of the global
/// position, reward = band trough strength, penalty = smoothness * (row step)^2. Bands whose
/// strength at the chosen row is below `min_strength` are bridged linearly from their seen
/// neighbours; returns (u, v) per band and the seen flag.
pub fn track_boundary(
    troughs: &TroughMap,
    global_v: f64,
    half_window: f64,
    width_px: usize,
    config: &ProfileConfig,
) -> Vec<([f64; 2], bool)> {
    let px = troughs.pixel_size;
    let centre = (global_v / px - 0.5).round() as i64;
    let radius = (half_window / px).round().max(1.0) as i64;
    let lo = (centre - radius).max(0) as usize;
    let hi = ((centre + radius) as usize).min(troughs.rows.saturating_sub(1));
    if hi < lo {
        return Vec::new();
    }
    let states = hi - lo + 1;
    // Penalty per squared row step, in strength units (metres) per pixel^2.
    let beta = config.smoothness * px;
    let mut score = vec![0.0f64; states];
    let mut back = vec![0u32; troughs.bands * states];
    for b in 0..troughs.bands {
        let band = troughs.band(b);
        let mut next = vec![f64::NEG_INFINITY; states];
        for s in 0..states {
            let reward = band[lo + s] as f64;
            if b == 0 {
                next[s] = reward;
                continue;
            }
            let (mut best, mut arg) = (f64::NEG_INFINITY, 0);
            for (t, &prev) in score.iter().enumerate() {
                let step = s as f64 - t as f64;
                let value = prev - beta * step * step;
                if value > best {
                    best = value;
                    arg = t;
                }
            }
            next[s] = best + reward;
            back[b * states + s] = arg as u32;
        }
        score = next;
    }
    let mut s = score.iter().enumerate().max_by(|a, b| a.1.total_cmp(b.1)).map(|(i, _)| i).unwrap_or(0);
    let mut rows = vec![0usize; troughs.bands];
    for b in (0..troughs.bands).rev() {
        rows[b] = lo + s;
        s = back[b * states + s] as usize;
    }
    // A band counts as seen when the trough strength, averaged over its neighbours, reaches
    // min_strength and fade_fraction of this boundary's median strength: single bands of
    // texture neither break nor fake a groove, and a groove that fades is noticed even where
    // texture leaves a shallow dip.
    let strength: Vec<f64> = rows.iter().enumerate().map(|(b, &r)| troughs.band(b)[r] as f64).collect();
    let mut sorted = strength.clone();
    sorted.sort_by(f64::total_cmp);
    let typical = sorted.get(sorted.len() / 2).copied().unwrap_or(0.0);
    let threshold = config.min_strength.max(config.fade_fraction * typical);
    let half = SEEN_WINDOW / 2;
    let mut out: Vec<([f64; 2], bool)> = rows
        .iter()
        .enumerate()
        .map(|(b, &r)| {
            let window = &strength[b.saturating_sub(half)..(b + half + 1).min(strength.len())];
            let seen = window.iter().sum::<f64>() / window.len() as f64 >= threshold;
            let v = (r as f64 + 0.5 + parabolic_offset(troughs.band(b), r)) * px;
            ([troughs.band_centre_u(b, width_px), v], seen)
        })
        .collect();
    bridge_unseen(&mut out, global_v);
    out
}

/// Unseen bands get the linear interpolation of the nearest seen bands on either side.
fn bridge_unseen(points: &mut [([f64; 2], bool)], fallback: f64) {
    let seen: Vec<usize> = (0..points.len()).filter(|&i| points[i].1).collect();
    for i in 0..points.len() {
        if points[i].1 {
            continue;
        }
        let before = seen.iter().rev().find(|&&j| j < i).copied();
        let after = seen.iter().find(|&&j| j > i).copied();
        let u = points[i].0[0];
        points[i].0[1] = match (before, after) {
            (Some(a), Some(b)) => {
                let ([ua, va], [ub, vb]) = (points[a].0, points[b].0);
                va + (vb - va) * (u - ua) / (ub - ua)
            }
            (Some(a), None) => points[a].0[1],
            (None, Some(b)) => points[b].0[1],
            (None, None) => fallback,
        };
    }
}

/// Spans of u where a boundary was bridged rather than seen, at least `min_len` long.
pub fn unseen_spans(points: &[([f64; 2], bool)], band_width: f64, min_len: f64) -> Vec<[f64; 2]> {
    let mut spans = Vec::new();
    let mut start: Option<f64> = None;
    for (i, (p, seen)) in points.iter().enumerate() {
        let edge_lo = p[0] - 0.5 * band_width;
        match (seen, start) {
            (false, None) => start = Some(edge_lo.max(0.0)),
            (true, Some(s)) => {
                if edge_lo - s >= min_len {
                    spans.push([s, edge_lo]);
                }
                start = None;
            }
            _ => {}
        }
        if i + 1 == points.len() {
            if let Some(s) = start {
                let end = p[0] + 0.5 * band_width;
                if end - s >= min_len {
                    spans.push([s, end]);
                }
            }
        }
    }
    spans
}

/// Joins spans separated by less than `min_gap`: a groove glimpsed for a few bands inside a
/// faded stretch does not split it.
pub fn merge_spans(spans: Vec<[f64; 2]>, min_gap: f64) -> Vec<[f64; 2]> {
    let mut out: Vec<[f64; 2]> = Vec::with_capacity(spans.len());
    for span in spans {
        match out.last_mut() {
            Some(last) if span[0] - last[1] <= min_gap + 1e-9 => last[1] = span[1],
            _ => out.push(span),
        }
    }
    out
}

/// The interlayers of the global profile alone (no tracking): where the grooves are on
/// average, walked up from the bed with the planned thicknesses `heights`.
pub fn coarse_interlayers(
    smoothed: &DeviationImage,
    pixel_size: f64,
    heights: &[f64],
    material_top: f64,
    config: &ProfileConfig,
) -> Vec<GlobalBoundary> {
    let troughs = trough_map(smoothed, pixel_size, config);
    let profile = global_profile(&troughs, config);
    find_boundaries(&profile, pixel_size, heights, material_top, config)
}

/// One boundary followed across the bands, within `track` of its layer's height `h` around
/// its place in the global profile. A boundary without a trough there has nothing to follow:
/// tracked, it would follow the texture and its neighbours' flanks, and the refinement's
/// search would start from wherever they led. It stays where it was placed.
fn coarse_groove(
    troughs: &TroughMap,
    g: &GlobalBoundary,
    h: f64,
    width_px: usize,
    config: &ProfileConfig,
) -> CoarseGroove {
    let search = config.track * h;
    if g.predicted_only {
        return CoarseGroove { track: vec![g.v; troughs.bands], search };
    }
    let tracked = track_boundary(troughs, g.v, search, width_px, config);
    CoarseGroove { track: tracked.iter().map(|t| t.0[1]).collect(), search }
}

/// The adaptive detector: coarse troughs walked up from the bed and tracked across the width,
/// then refined by whole-groove matching ([`refine`]); each line carries its per-point sigma
/// and the spans where it was bridged. `heights[k]` is the planned thickness of layer k.
#[allow(clippy::too_many_arguments)]
pub fn profile_interlayers(
    map: &DeviationMap,
    smoothed: &DeviationImage,
    heights: &[f64],
    material_top: f64,
    width: f64,
    config: &ProfileConfig,
) -> Interlayers {
    use rayon::prelude::*;
    let pixel_size = map.pixel_size;
    let width_px = smoothed.width() as usize;
    let troughs = trough_map(smoothed, pixel_size, config);
    let profile = global_profile(&troughs, config);
    let boundaries = find_boundaries(&profile, pixel_size, heights, material_top, config);
    if boundaries.is_empty() {
        return Interlayers::default();
    }
    let band_width = troughs.band_width_px as f64 * pixel_size;
    // One Viterbi per boundary, independent of the others: in parallel, collected in order.
    let coarse: Vec<CoarseGroove> =
        boundaries.par_iter().map(|g| coarse_groove(&troughs, g, heights[g.planned], width_px, config)).collect();
    let mut levels = vec![0.0];
    levels.extend(boundaries.iter().map(|g| g.v));
    levels.push(material_top);
    let bands = Bands::from_map(map, config.band_width);
    let (refined, model) = refine::refine(&bands, &coarse, &levels, config.fade_fraction);
    // One that came onto its neighbour's groove measured the neighbour: not shown anywhere.
    let on_neighbours = shared_groove::on_neighbours(&levels[1..=boundaries.len()], &refined);
    let off_groove: Vec<bool> =
        (0..boundaries.len()).map(|i| on_neighbours.iter().any(|f| f.interlayer == i)).collect();
    // Blocks two texture pieces wide, so that neighbouring blocks share little texture, but at
    // least four blocks across (a correlation length estimated beyond a quarter of the wall is
    // no estimate).
    let central = central_bands(&troughs, config);
    let block = ((2.0 * model.bands_per_texture).ceil() as usize).clamp(1, (central.len() / 4).max(1));
    let significance = relief::significance(&troughs, central, block, &boundaries, material_top);
    // A groove that does not stand out over the wall gives its window's texture and its
    // neighbours' flanks, not its interlayer, except where it still shows on its own: the
    // plan places it between those that do (unless the face shows no layered relief at all).
    let weak = significance.as_ref().map(|s| relief::weak(boundaries.len(), &s.z));
    let placed = weak.as_ref().is_some_and(|w| !relief::no_relief(w) && w.iter().any(|&w| w));
    let mut out = Vec::with_capacity(boundaries.len());
    let mut not_visible = Vec::new();
    for (i, (g, r)) in boundaries.iter().zip(&refined).enumerate() {
        // One without a trough in the profile that the plan places as a weak one is named
        // once, in the weak ones' warning (which says where it went).
        if g.predicted_only && !(placed && weak.as_ref().is_some_and(|w| w[i])) {
            not_visible.push(i + 1);
        }
        let shown = match (&significance, &weak) {
            _ if off_groove[i] => vec![false; r.seen.len()],
            (Some(z), Some(weak)) if placed && weak[i] => relief::shows(&troughs, z, &r.v, &r.seen),
            _ => r.seen.clone(),
        };
        let tracked: Vec<([f64; 2], bool)> =
            (0..bands.count).map(|b| ([bands.centre_u(b, width_px), r.v[b]], shown[b])).collect();
        let seen = shown.iter().filter(|s| **s).count();
        let mut polyline = Vec::with_capacity(tracked.len() + 2);
        let mut sigma = Vec::with_capacity(tracked.len() + 2);
        for (b, t) in tracked.iter().enumerate() {
            if t.0[0] < width {
                polyline.push(t.0);
                sigma.push(r.sigma[b]);
            }
        }
        if let (Some(&[_, v0]), Some(&[_, v1])) = (polyline.first(), polyline.last()) {
            let (s0, s1) = (sigma[0], sigma[sigma.len() - 1]);
            polyline.insert(0, [0.0, v0]);
            sigma.insert(0, s0);
            polyline.push([width, v1]);
            sigma.push(s1);
        }
        let fit = msac::least_squares(&polyline).unwrap_or(msac::Line { slope: 0.0, intercept: g.v });
        let mut spans = merge_spans(unseen_spans(&tracked, band_width, band_width), config.min_fade_length);
        spans.retain(|s| s[1] - s[0] >= config.min_fade_length);
        out.push(InterlayerLine {
            boundary: i as u32 + 1,
            polyline,
            sigma,
            slope: fit.slope,
            intercept: fit.intercept,
            inliers: seen,
            planned: g.planned,
            confidence: seen as f64 / tracked.len().max(1) as f64,
            bridged: spans,
        });
    }
    let mut warnings = Vec::new();
    let mut unshown = off_groove;
    if let (true, Some(weak)) = (placed, &weak) {
        unshown.iter_mut().zip(weak).for_each(|(u, &w)| *u |= w);
    }
    if unshown.iter().any(|&u| u) {
        plan_spacing::place_unshown(&mut out, &unshown, heights, material_top);
    }
    if let Some(z) = &significance {
        warnings.extend(relief::cap_confidences(&mut out, &z.z, placed));
    }
    warnings.extend(shared_groove::warning(&on_neighbours));
    let unmatched: Vec<String> =
        refined.iter().enumerate().filter(|(_, r)| !r.matched).map(|(i, _)| (i + 1).to_string()).collect();
    if !unmatched.is_empty() {
        warnings.push(format!(
            "interlayer(s) {}: no groove template could be matched (no band measured half of the groove's window, or an unmeasured stretch reaches the window's end, or no two flanks cross half its depth, or too few measured rows give its noise); left at the profile's coarse track, confidence 0, sigma half the search",
            unmatched.join(", ")
        ));
    }
    if !not_visible.is_empty() {
        let list: Vec<String> = not_visible.iter().map(|k| k.to_string()).collect();
        warnings.push(format!(
            "interlayer(s) {} not visible in the profile; placed between the seen ones around them as the plan spaces them",
            list.join(", ")
        ));
    }
    Interlayers { lines: out, warnings }
}

#[cfg(test)]
mod tests {
    use super::*;
    use image::Luma;

    /// A wall of `n` layers whose boundaries are at `tops`, V grooves of `depth`, flat elsewhere.
    fn grooved(width: u32, tops: &[f64], depth: f32, px: f64, fade: Option<(usize, f64, f64)>) -> DeviationImage {
        grooved_textured(width, tops, depth, 0.004, px, fade, 0.0)
    }

    /// As [`grooved`], with V grooves of half-width `half` and a smooth texture of amplitude
    /// `texture` (a sum of two incommensurate waves across u and v).
    fn grooved_textured(
        width: u32,
        tops: &[f64],
        depth: f32,
        half: f64,
        px: f64,
        fade: Option<(usize, f64, f64)>,
        texture: f64,
    ) -> DeviationImage {
        let height_v = *tops.last().expect("tops");
        let h = (height_v / px).ceil() as u32;
        DeviationImage::from_fn(width, h, |x, y| {
            let v = (h as f64 - y as f64 - 0.5) * px;
            let u = (x as f64 + 0.5) * px;
            let wave = (u / 0.011 + v / 0.007).sin() + (u / 0.017 - v / 0.013 + 1.0).sin();
            let mut d = 0.004f32 + (0.5 * texture * wave) as f32;
            for (k, &t) in tops[..tops.len() - 1].iter().enumerate() {
                let faded = fade.is_some_and(|(fk, u0, u1)| fk == k && u >= u0 && u <= u1);
                let dist = ((v - t).abs() / half).min(1.0) as f32;
                if !faded {
                    d -= depth * (1.0 - dist);
                }
            }
            Luma([d])
        })
    }

    #[test]
    fn finds_boundaries_despite_plan_mismatch() {
        // Actual layers vary +-20 % around a plan of uniform 58 mm layers.
        let actual = [0.050, 0.115, 0.165, 0.232, 0.280, 0.338];
        let heights = [0.058; 6];
        let map = DeviationMap::fully_measured(grooved(200, &actual, 0.003, 0.001, None), 0.001);
        let found = profile_interlayers(&map, &map.image, &heights, 0.338, 0.2, &ProfileConfig::default());
        let (lines, warnings) = (found.lines, found.warnings);
        assert_eq!(lines.len(), 5, "{warnings:?}");
        for (line, truth) in lines.iter().zip(&actual) {
            for p in &line.polyline {
                assert!((p[1] - truth).abs() < 0.001, "boundary {} at {:?}, truth {truth}", line.boundary, p);
            }
            assert!(line.bridged.is_empty() && line.confidence == 1.0, "{} {:?}", line.confidence, line.bridged);
        }
    }

    #[test]
    fn a_groove_whose_window_nothing_measured_is_named_unmatched() {
        // Four 58 mm layers; nothing measured from 35 mm below interlayer 2 to 35 mm above it,
        // more than its whole window (half a layer each way), across the whole width.
        let actual = [0.058, 0.116, 0.174, 0.232];
        let mut image = grooved(300, &actual, 0.003, 0.001, None);
        let h = image.height();
        for y in 0..h {
            let v = (h as f64 - y as f64 - 0.5) * 0.001;
            if (v - 0.116).abs() < 0.035 {
                for x in 0..300 {
                    image.put_pixel(x, y, Luma([f32::NAN]));
                }
            }
        }
        let map = DeviationMap::fully_measured(image, 0.001);
        let found = profile_interlayers(&map, &map.image, &[0.058; 4], 0.232, 0.3, &ProfileConfig::default());
        let unmatched: Vec<&String> =
            found.warnings.iter().filter(|w| w.contains("no groove template could be matched")).collect();
        assert_eq!(unmatched.len(), 1, "{:?}", found.warnings);
        let named = unmatched[0].split(':').next().unwrap_or("");
        assert!(named.contains('2'), "{named}");
        let second = &found.lines[1];
        assert_eq!(second.confidence, 0.0, "an unmatched interlayer is not shown as seen");
    }

    #[test]
    fn faded_groove_is_bridged_and_flagged() {
        let actual = [0.058, 0.116, 0.174];
        let heights = [0.058; 3];
        let map = DeviationMap::fully_measured(grooved(300, &actual, 0.003, 0.001, Some((1, 0.1, 0.2))), 0.001);
        let lines = profile_interlayers(&map, &map.image, &heights, 0.174, 0.3, &ProfileConfig::default()).lines;
        assert_eq!(lines.len(), 2);
        let (line, spans) = (&lines[1], &lines[1].bridged);
        assert!(line.polyline.iter().all(|p| (p[1] - 0.116).abs() < 0.001));
        assert!(line.confidence < 0.75 && line.confidence > 0.55, "{}", line.confidence);
        assert_eq!(spans.len(), 1, "{spans:?}");
        assert!(spans[0][0] > 0.09 && spans[0][0] < 0.115 && spans[0][1] > 0.185 && spans[0][1] < 0.21, "{spans:?}");
    }

    /// Five 46 mm layers planned, printed with their tops at `actual`: wide grooves (10 mm
    /// half-width) under texture, interlayer 2 faded from `from` to the end of the 0.36 m wall.
    fn second_interlayer_faded(actual: &[f64; 5], from: f64) -> Interlayers {
        let image = grooved_textured(360, actual, 0.0025, 0.010, 0.001, Some((1, from, 0.36)), 0.0007);
        let map = DeviationMap::fully_measured(image, 0.001);
        let found = profile_interlayers(&map, &map.image, &[0.046; 5], 0.230, 0.36, &ProfileConfig::default());
        assert_eq!(found.lines.len(), 4, "{:?}", found.warnings);
        found
    }

    #[test]
    fn a_groove_faded_everywhere_is_placed_as_planned_not_on_its_neighbour() {
        // Wide grooves (10 mm half-width) under texture; interlayer 2 is gone over the whole
        // width, so its window holds only its neighbours' flanks. Matched there, it ended
        // 14 mm off; the plan puts it halfway between interlayers 1 and 3, bridged over the
        // whole width.
        let actual = [0.046, 0.092, 0.138, 0.184, 0.230];
        let found = second_interlayer_faded(&actual, 0.0);
        let faded = &found.lines[1];
        assert!(faded.confidence <= 0.2, "{}", faded.confidence);
        for p in &faded.polyline {
            assert!((p[1] - 0.092).abs() < 0.001, "faded interlayer at {p:?}, planned 0.092");
        }
        assert_eq!(faded.bridged, vec![[0.0, 0.36]]);
        assert!(faded.sigma.iter().all(|s| *s > 0.0), "{:?}", faded.sigma);
        // Said once, with why: it does not stand out, and where it was placed.
        let about: Vec<&String> = found.warnings.iter().filter(|w| w.contains("interlayer(s) 2")).collect();
        assert!(about.len() == 1 && about[0].contains("placed between those that do"), "{:?}", found.warnings);
        for (line, truth) in found.lines.iter().zip(&actual).filter(|(l, _)| l.boundary != 2) {
            let off = line.polyline.iter().map(|p| (p[1] - truth).abs()).fold(0.0, f64::max);
            assert!(off < 0.002, "interlayer {} off by {off}", line.boundary);
        }
    }

    #[test]
    fn a_groove_faded_over_most_of_the_wall_keeps_where_it_still_shows() {
        // As above, but interlayer 2 is 4 mm above the plan's share and still shows over the
        // first 80 mm: there it stays where it is, and beyond it keeps its offset from the
        // plan's place (which alone would be 4 mm low).
        let found = second_interlayer_faded(&[0.046, 0.096, 0.138, 0.184, 0.230], 0.08);
        let faded = &found.lines[1];
        let off = faded.polyline.iter().map(|p| (p[1] - 0.096).abs()).fold(0.0, f64::max);
        assert!(off < 0.0015, "faded interlayer {:?}", faded.polyline);
        assert_eq!(faded.bridged.len(), 1, "{:?}", faded.bridged);
        assert!(faded.bridged[0][0] > 0.06 && faded.bridged[0][0] < 0.12, "{:?}", faded.bridged);
    }

    #[test]
    fn unseen_boundaries_share_the_height_measured_around_them() {
        // Layers printed 10 % thinner than the plan's 50 mm; interlayers 2 and 3 left no
        // trough. Between the seen 1 and 4 they share 135 mm as the plan shares its 150 mm,
        // instead of sitting 50 mm above the one below (5 and 10 mm too high).
        let px = 0.001;
        let mut profile = vec![0.0f32; 240];
        for r in [45, 180] {
            profile[r] = 0.002;
        }
        let found = find_boundaries(&profile, px, &[0.05; 5], 0.225, &ProfileConfig::default());
        let v: Vec<f64> = found.iter().map(|b| b.v).collect();
        let unseen: Vec<bool> = found.iter().map(|b| b.predicted_only).collect();
        assert_eq!(unseen, [false, true, true, false], "{found:?}");
        for (got, want) in v.iter().zip([0.0455, 0.0905, 0.1355, 0.1805]) {
            assert!((got - want).abs() < 0.0005, "{v:?}");
        }
    }

    #[test]
    fn the_same_interlayers_on_any_number_of_threads() {
        // The node runs on whatever cores the cell's PC has: every parallel step must combine
        // its parts in a fixed order, so the boundaries and their sigmas are the same bits.
        let actual = [0.046, 0.092, 0.138, 0.184, 0.230];
        let image = grooved_textured(360, &actual, 0.0025, 0.006, 0.001, Some((2, 0.1, 0.25)), 0.0007);
        let map = DeviationMap::fully_measured(image, 0.001);
        let run = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().expect("pool");
            pool.install(|| profile_interlayers(&map, &map.image, &[0.046; 5], 0.230, 0.36, &ProfileConfig::default()))
        };
        let bits = |found: &Interlayers| -> Vec<u64> {
            found
                .lines
                .iter()
                .flat_map(|l| l.polyline.iter().map(|p| p[1]).chain(l.sigma.iter().copied()))
                .map(f64::to_bits)
                .collect()
        };
        let one = bits(&run(1));
        assert!(!one.is_empty());
        for threads in [2, 3, 5] {
            assert_eq!(bits(&run(threads)), one, "{threads} threads");
        }
    }

    #[test]
    fn an_unseen_boundary_is_not_tracked_onto_its_neighbour() {
        // A groove at 58 mm and nothing at the 46 mm where an unseen boundary was placed, well
        // within its tracking window (0.3 of a 46 mm layer): tracked, it would move onto it.
        let px = 0.001;
        let img = DeviationImage::from_fn(300, 120, |_, y| {
            let v = (120.0 - y as f64 - 0.5) * px;
            Luma([-(0.003 * (1.0 - ((v - 0.058).abs() / 0.004).min(1.0))) as f32])
        });
        let cfg = ProfileConfig::default();
        let troughs = trough_map(&img, px, &cfg);
        let at = |predicted_only| GlobalBoundary { planned: 0, v: 0.046, strength: 0.0, predicted_only };
        let unseen = coarse_groove(&troughs, &at(true), 0.046, 300, &cfg);
        assert!(unseen.track.iter().all(|&v| v == 0.046), "{:?}", unseen.track);
        let seen = coarse_groove(&troughs, &at(false), 0.046, 300, &cfg);
        assert!(seen.track.iter().all(|&v| (v - 0.058).abs() < 0.001), "{:?}", seen.track);
    }

    #[test]
    fn tracks_a_sloped_boundary() {
        let px = 0.001;
        let img = DeviationImage::from_fn(300, 120, |x, y| {
            let v = (120.0 - y as f64 - 0.5) * px;
            let u = (x as f64 + 0.5) * px;
            let b = 0.058 + 0.02 * u; // 6 mm rise over the width
            Luma([-(0.003 * (1.0 - ((v - b).abs() / 0.004).min(1.0))) as f32])
        });
        let cfg = ProfileConfig::default();
        let t = trough_map(&img, px, &cfg);
        let track = track_boundary(&t, 0.061, 0.02, 300, &cfg);
        for (p, seen) in &track {
            assert!(*seen);
            assert!((p[1] - (0.058 + 0.02 * p[0])).abs() < 0.0007, "{p:?}");
        }
    }

    #[test]
    fn close_spans_merge() {
        let merged = merge_spans(vec![[0.0, 0.1], [0.12, 0.2], [0.3, 0.4]], 0.025);
        assert_eq!(merged, vec![[0.0, 0.2], [0.3, 0.4]]);
    }

    #[test]
    fn spans_of_unseen_bands() {
        let pts: Vec<([f64; 2], bool)> =
            (0..10).map(|i| ([i as f64 * 0.01 + 0.005, 0.0], !(3..6).contains(&i))).collect();
        let spans = unseen_spans(&pts, 0.01, 0.02);
        assert_eq!(spans.len(), 1);
        assert!((spans[0][0] - 0.03).abs() < 1e-12 && (spans[0][1] - 0.06).abs() < 1e-12, "{spans:?}");
        assert!(unseen_spans(&pts, 0.01, 0.05).is_empty());
    }
}
