//! Interlayers the scan does not show, placed between those it shows as the plan spaces them.
//!
//! A groove that has faded over the wall leaves its window holding only texture and its
//! neighbours' flanks; whatever a matched filter finds there is not this interlayer. What is
//! known about it is the plan: the layers between two interlayers the scan does show (or the
//! bed, or the material top) share the height measured between those as the plan shares it.
//! How far that can be trusted is measured on the same wall: the layers whose both interlayers
//! show tell how much a printed layer's thickness strays from its share of the plan.

use crate::core::pipeline::lines::InterlayerLine;
use crate::core::pipeline::msac;
use crate::core::pipeline::noise;

/// Places every run of unshown levels between the shown ones around it. `v[k]` is the
/// interlayer on top of layer `k` (0-based), `heights[k]` the planned thickness of layer `k`;
/// the bed (0) is below them all, and `top` (the material top, on top of layer `v.len()`)
/// above the last. One planned layer above the interlayer below would put all of a run's
/// surplus or shortfall on its last layer; sharing it is what the plan says.
pub fn share_by_plan(v: &mut [f64], unshown: &[bool], heights: &[f64], top: f64) {
    for run in runs(unshown) {
        let (below, above) = anchors(v, run.clone(), top);
        let planned: f64 = heights[run.start..=run.end].iter().sum();
        let scale = if planned > 0.0 && above > below { (above - below) / planned } else { 1.0 };
        let mut at = below;
        for j in run {
            at += heights[j] * scale;
            v[j] = at;
        }
    }
}

/// Maximal runs of consecutive `true` in `mask` (unshown levels here, bands elsewhere).
pub fn runs(mask: &[bool]) -> Vec<std::ops::Range<usize>> {
    let mut out = Vec::new();
    let mut k = 0;
    while k < mask.len() {
        if !mask[k] {
            k += 1;
            continue;
        }
        let end = (k..mask.len()).find(|&j| !mask[j]).unwrap_or(mask.len());
        out.push(k..end);
        k = end;
    }
    out
}

/// The shown levels around a run: the interlayer below it (or the bed) and above it (or `top`).
fn anchors(v: &[f64], run: std::ops::Range<usize>, top: f64) -> (f64, f64) {
    let below = if run.start > 0 { v[run.start - 1] } else { 0.0 };
    let above = if run.end < v.len() { v[run.end] } else { top };
    (below, above)
}

/// Places every `unshown` line (one per interlayer, bottom first, interlayer `k` on top of
/// planned layer `k`) between the shown lines around it, point by point, with the uncertainty
/// of that place: the anchors' own, and the layers' thickness scatter over the share of the
/// run (`thickness_scatter`). Where such a line's groove was still seen (outside its
/// bridged spans: a fade leaves the wall's ends), it keeps what it measured, and its offset
/// from the plan's place is carried across the spans between, as a bridge is; a line seen
/// nowhere is the plan's place, bridged over the whole width. Does nothing when no line is
/// shown, or when the lines do not share their points along u.
pub fn place_unshown(lines: &mut [InterlayerLine], unshown: &[bool], heights: &[f64], material_top: f64) {
    let points = lines.first().map_or(0, |l| l.polyline.len());
    let consistent = lines
        .iter()
        .enumerate()
        .all(|(k, l)| l.planned == k && l.polyline.len() == points && l.sigma.len() == points && k < heights.len());
    if points == 0
        || !consistent
        || lines.len() >= heights.len()
        || unshown.iter().all(|&u| u)
        || !unshown.iter().any(|&u| u)
    {
        return;
    }
    let medians: Vec<f64> = lines
        .iter()
        .map(|l| noise::upper_median(&mut l.polyline.iter().map(|p| p[1]).collect::<Vec<_>>()).unwrap_or(f64::NAN))
        .collect();
    let scatter = thickness_scatter(&medians, unshown, heights);
    // The plan's place and its sigma, per unshown line and point, from the lines as measured.
    let mut planned = vec![(Vec::new(), Vec::new()); lines.len()];
    for p in 0..points {
        let mut v: Vec<f64> = lines.iter().map(|l| l.polyline[p][1]).collect();
        share_by_plan(&mut v, unshown, heights, material_top);
        for run in runs(unshown) {
            let sigma_of = |k: usize| lines[k].sigma[p];
            let s_below = run.start.checked_sub(1).map_or(0.0, sigma_of);
            let s_above = if run.end < v.len() { sigma_of(run.end) } else { 0.0 };
            let layers = &heights[run.start..=run.end];
            let total: f64 = layers.iter().sum();
            let mut share = 0.0;
            for (i, j) in run.clone().enumerate() {
                share += layers[i];
                let f = if total > 0.0 { share / total } else { 0.5 };
                // A Brownian bridge over the run's layers: the thickness errors add up from
                // the interlayer below and are pinned by the one above.
                let bridge = scatter * scatter * total * f * (1.0 - f) / mean_height(layers);
                let anchor = ((1.0 - f) * s_below).powi(2) + (f * s_above).powi(2);
                planned[j].0.push(v[j]);
                planned[j].1.push((bridge + anchor).sqrt());
            }
        }
    }
    for (k, line) in lines.iter_mut().enumerate().filter(|(k, _)| unshown[*k]) {
        let (v, sigma) = &planned[k];
        let seen: Vec<bool> =
            line.polyline.iter().map(|p| !line.bridged.iter().any(|s| p[0] >= s[0] && p[0] <= s[1])).collect();
        let offsets = carried_offsets(&line.polyline, v, &seen);
        for p in 0..points {
            if !seen[p] {
                line.polyline[p][1] = v[p] + offsets[p];
                line.sigma[p] = sigma[p];
            }
        }
        let fit = msac::least_squares(&line.polyline).unwrap_or(msac::Line { slope: 0.0, intercept: medians[k] });
        (line.slope, line.intercept) = (fit.slope, fit.intercept);
        if !seen.iter().any(|&s| s) {
            line.bridged = vec![[line.polyline[0][0], line.polyline[points - 1][0]]];
        }
    }
}

/// Per point, the measured line's offset from the plan's place: as measured where it was
/// seen, linear in u between seen points, held beyond the outermost ones; zero when it was
/// seen nowhere.
fn carried_offsets(polyline: &[[f64; 2]], planned: &[f64], seen: &[bool]) -> Vec<f64> {
    let at: Vec<(f64, f64)> =
        (0..polyline.len()).filter(|&p| seen[p]).map(|p| (polyline[p][0], polyline[p][1] - planned[p])).collect();
    polyline
        .iter()
        .map(|q| {
            let u = q[0];
            let next = at.partition_point(|a| a.0 < u);
            match (next.checked_sub(1).map(|i| at[i]), at.get(next)) {
                (Some(a), Some(b)) if b.0 > a.0 => a.1 + (b.1 - a.1) * (u - a.0) / (b.0 - a.0),
                (Some(a), _) => a.1,
                (None, Some(b)) => b.1,
                (None, None) => 0.0,
            }
        })
        .collect()
}

fn mean_height(layers: &[f64]) -> f64 {
    (layers.iter().sum::<f64>() / layers.len().max(1) as f64).max(f64::MIN_POSITIVE)
}

/// How far one printed layer's thickness strays from its share of the plan (metres, 1-sigma),
/// measured on the layers whose both interlayers show (the bed counts; the top layer does not,
/// as its top is the material's rounded edge, not an interlayer): each thickness against the
/// plan scaled by the wall's median ratio of printed to planned thickness, robustly. With
/// fewer than three such layers nothing is measured, and a layer is taken as unknown anywhere
/// within its planned height (a uniform spread's sigma).
fn thickness_scatter(levels: &[f64], unshown: &[bool], heights: &[f64]) -> f64 {
    let mut pairs = Vec::new();
    for k in 0..levels.len() {
        let below_shown = k == 0 || !unshown[k - 1];
        if below_shown && !unshown[k] && heights[k] > 0.0 {
            let below = if k == 0 { 0.0 } else { levels[k - 1] };
            pairs.push((levels[k] - below, heights[k]));
        }
    }
    if pairs.len() < 3 {
        return mean_height(heights) / 12f64.sqrt();
    }
    let ratio = noise::upper_median(&mut pairs.iter().map(|(t, h)| t / h).collect::<Vec<_>>()).unwrap_or(f64::NAN);
    1.4826
        * noise::upper_median(&mut pairs.iter().map(|(t, h)| (t - ratio * h).abs()).collect::<Vec<_>>())
            .unwrap_or(f64::NAN)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn line(k: usize, v: &[f64], sigma: f64) -> InterlayerLine {
        let polyline: Vec<[f64; 2]> = v.iter().enumerate().map(|(i, &v)| [i as f64 * 0.1, v]).collect();
        InterlayerLine {
            boundary: k as u32 + 1,
            sigma: vec![sigma; polyline.len()],
            polyline,
            slope: 0.0,
            intercept: v.first().copied().unwrap_or(0.0),
            inliers: v.len(),
            planned: k,
            confidence: 1.0,
            bridged: Vec::new(),
        }
    }

    #[test]
    fn runs_share_the_measured_height_as_planned() {
        // Printed 10 % thin: 1 and 4 shown, 2 and 3 share the 135 mm between them.
        let mut v = [0.045, 0.0, 0.0, 0.180];
        share_by_plan(&mut v, &[false, true, true, false], &[0.05; 5], 0.225);
        for (got, want) in v.iter().zip([0.045, 0.090, 0.135, 0.180]) {
            assert!((got - want).abs() < 1e-9, "{v:?}");
        }
        // A run at the top ends at the material top.
        let mut v = [0.05, 0.0];
        share_by_plan(&mut v, &[false, true], &[0.05, 0.05, 0.10], 0.20);
        assert!((v[1] - 0.10).abs() < 1e-9, "{v:?}");
    }

    #[test]
    fn an_unshown_line_follows_its_neighbours_point_by_point_and_says_how_sure() {
        // Five layers of 40 mm, printed with a few mm of scatter; interlayer 3 unshown, its
        // neighbours tilted. At each point it sits halfway between them (equal planned
        // layers), and its sigma holds the scatter over the run and the anchors' sigmas.
        let levels = [0.041, 0.079, 0.0, 0.163, 0.200];
        let tilt = 0.004;
        let mut lines: Vec<InterlayerLine> =
            levels.iter().enumerate().map(|(k, &v)| line(k, &[v, v + tilt, v + 2.0 * tilt], 0.0005)).collect();
        lines[2] = line(2, &[0.05, 0.15, 0.09], 0.0001);
        lines[2].bridged = vec![[0.0, 0.2]];
        let unshown = [false, false, true, false, false];
        place_unshown(&mut lines, &unshown, &[0.04; 6], 0.24);
        for (p, point) in lines[2].polyline.iter().enumerate() {
            let want = 0.5 * (0.079 + 0.163) + p as f64 * tilt;
            assert!((point[1] - want).abs() < 1e-9, "{:?}", lines[2].polyline);
        }
        // Thickness errors of the shown layers: 41, 38, 37 mm against 40 scaled by 0.975.
        let scatter = thickness_scatter(&[0.041, 0.079, 0.12, 0.163, 0.200], &unshown, &[0.04; 6]);
        assert!(scatter > 0.0005 && scatter < 0.003, "{scatter}");
        let sigma = lines[2].sigma[0];
        let want = (scatter * scatter * 0.08 * 0.25 / 0.04 + 2.0 * (0.5f64 * 0.0005).powi(2)).sqrt();
        assert!((sigma - want).abs() < 1e-12, "{sigma} {want}");
        assert_eq!(lines[2].bridged, vec![[0.0, 0.2]]);
        assert!(lines.iter().enumerate().filter(|(k, _)| *k != 2).all(|(_, l)| l.bridged.is_empty()));
        assert!((lines[2].slope - tilt / 0.1).abs() < 1e-9);
    }

    #[test]
    fn an_offset_seen_at_the_ends_is_carried_between_them() {
        let polyline: Vec<[f64; 2]> = (0..5).map(|i| [i as f64 * 0.1, 0.0]).collect();
        let mut measured = polyline.clone();
        (measured[0][1], measured[4][1]) = (0.003, 0.005);
        let offsets = carried_offsets(&measured, &[0.0; 5], &[true, false, false, false, true]);
        for (got, want) in offsets.iter().zip([0.003, 0.0035, 0.004, 0.0045, 0.005]) {
            assert!((got - want).abs() < 1e-12, "{offsets:?}");
        }
        let held = carried_offsets(&measured, &[0.0; 5], &[true, false, false, false, false]);
        assert!(held.iter().all(|o| (o - 0.003).abs() < 1e-12), "{held:?}");
        assert!(carried_offsets(&polyline, &[0.0; 5], &[false; 5]).iter().all(|&o| o == 0.0));
    }

    #[test]
    fn nothing_shown_leaves_the_lines_alone() {
        let mut lines = vec![line(0, &[0.04, 0.05], 0.001), line(1, &[0.08, 0.09], 0.001)];
        let before = lines.clone();
        place_unshown(&mut lines, &[true, true], &[0.04; 3], 0.12);
        assert_eq!(lines, before);
        // Lines without points (a face narrower than one band) stay as they are too.
        let mut empty = vec![line(0, &[], 0.001), line(1, &[], 0.001)];
        let before = empty.clone();
        place_unshown(&mut empty, &[false, true], &[0.04; 3], 0.12);
        assert_eq!(empty, before);
    }
}
