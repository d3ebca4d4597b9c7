//! How far the samples near the top of the material scatter in v: the noise whose maximum the
//! material top is, estimated from the samples themselves.

use super::{expected_max_of_normals, half_window, MAX_TOP_REACH};
use crate::core::pipeline::noise;
use crate::core::pipeline::raster::DeviationMap;

/// How far single samples near the top scatter in v, and how far below a highest sample the
/// others of its surface reach.
pub(super) struct TopScatter {
    pub sigma: f64,
    pub reach: f64,
}

/// The noise of the very samples whose maximum is the top, whatever moves them (range noise
/// along a beam that descends or rises, pointing noise, a rough top). Three estimates, tried in
/// turn, for the ways a top is seen:
///
/// - Where columns hold three or more samples near their highest (a descending beam's rows on
///   the top's upper surface, all at its height), their scatter about each column's mean,
///   pooled. "Near" is half a spacing; where `rows_on_top` (a column's rows landing on the top
///   surface) are many, it widens to reach three sigmas of the last estimate below the
///   samples' middle, at most four spacings: a noisy top's samples spread further than half a
///   spacing, and a window that cut them off would see only their upper tail. (With few rows
///   on top, a wider window would take in the face's rows below the edge as often as the
///   top's own, and read their gap as noise.)
/// - Otherwise each column's highest is one sample of a row under the top, and the same row
///   of the next scan column, about a spacing along u, holds another: [`across_columns`].
/// - Where too few columns pair up, the rows' drops down each column about their median:
///   [`along_columns`].
///
/// (A range noise from the C2M scatter on the face would need the beam's angle on top, and on
/// our simulator it came out at about half the simulated range noise on walls seen from
/// above.) Sigma zero only where there are too few samples for any of the three.
pub(super) fn top_scatter(map: &DeviationMap, spacing: f64, rows_on_top: f64) -> TopScatter {
    let mut reach = 0.5 * spacing;
    let mut found = None;
    let rounds = if rows_on_top >= MANY_ROWS_ON_TOP { TOP_REACH_ROUNDS } else { 1 };
    for _ in 0..rounds {
        let Some((sigma, per_column)) = within_columns(map, reach) else { break };
        found = Some(TopScatter { sigma, reach });
        // A column's highest of m samples stands E[max of m] sigmas above their middle; the
        // window reaches three sigmas below that.
        let wider = ((expected_max_of_normals(per_column) + 3.0) * sigma).clamp(0.5 * spacing, MAX_TOP_REACH * spacing);
        if wider <= reach {
            break;
        }
        reach = wider;
    }
    if let Some(found) = found {
        return found;
    }
    let near = near_top(map, spacing);
    let sigma = across_columns(map, &near, spacing).or_else(|| along_columns(map, &near, spacing)).unwrap_or(0.0);
    TopScatter { sigma, reach: 0.5 * spacing }
}

/// Rounds of widening the window of a top's own samples (each round at most triples it).
const TOP_REACH_ROUNDS: usize = 4;

/// Rows on the top per column from which its window may widen: then at most one in six of the
/// near samples is the face's last row, which a median-based scale shrugs off.
const MANY_ROWS_ON_TOP: f64 = 5.0;

/// The pooled scatter of the samples within `reach` of their column's highest about the
/// column's mean, from columns with three or more such samples (two could be the top's first
/// row and the face's last one, a gap apart rather than a noise), and how many such samples a
/// column holds on average; None from too few.
fn within_columns(map: &DeviationMap, reach: f64) -> Option<(f64, usize)> {
    let mut deviations = Vec::new();
    let mut columns = 0usize;
    for column in &map.column_highest {
        let Some(&h) = column.first() else { continue };
        let near: Vec<f64> = column.iter().copied().filter(|&v| v > h - reach).collect();
        if near.len() < 3 {
            continue;
        }
        columns += 1;
        let mean = near.iter().sum::<f64>() / near.len() as f64;
        // Deviations from a mean of m samples are sqrt((m - 1) / m) of the samples' own scatter.
        let scale = (near.len() as f64 / (near.len() - 1) as f64).sqrt();
        deviations.extend(near.iter().map(|v| (v - mean) * scale));
    }
    if deviations.len() < MIN_TOP_DEVIATIONS {
        return None;
    }
    let per_column = deviations.len() / columns;
    noise::robust_variance(deviations.into_iter()).map(|v| (v.sqrt(), per_column))
}

/// Samples about their columns' means that make the within-column scatter the estimate (a
/// robust scale from fewer is itself uncertain by more than a quarter).
const MIN_TOP_DEVIATIONS: usize = 32;

/// Per column, its highest sample where that lies near the top: within the raster's reach
/// (`MAX_TOP_REACH` spacings, as far down as the top's own samples are kept) of the highest
/// sample within a window of the material top's (a spacing on either side, so that it holds a
/// sample of every scan row). A scan column that leans across the pixel columns leaves in
/// most of them only samples from far down the face, seen along other beams, with another
/// noise; None there and where the column holds no sample.
fn near_top(map: &DeviationMap, spacing: f64) -> Vec<Option<f64>> {
    let highest: Vec<Option<f64>> = map.column_highest.iter().map(|c| c.first().copied()).collect();
    let reach = (half_window(spacing) / map.pixel_size).floor() as usize;
    (0..highest.len())
        .map(|x| {
            let h = highest[x]?;
            let window = &highest[x.saturating_sub(reach)..(x + reach + 1).min(highest.len())];
            let top = window.iter().flatten().copied().fold(h, f64::max);
            (h >= top - MAX_TOP_REACH * spacing).then_some(h)
        })
        .collect()
}

/// The noise of single samples from pairs in the same scan row: each column's highest sample
/// near the top and the highest of the first column after it, at most a spacing and a pixel
/// further along u (the next scan column: the spacing on the face, plus a pixel for the
/// rounding of both samples' u to their columns), that lies within half a spacing of it (the
/// same row; the next row lies a spacing lower). The robust scale of their differences over
/// sqrt(2); None from fewer than eight pairs (`noise::robust_variance`).
///
/// Not only adjacent columns: on a scan sparser than the pixels, a scan column crosses the
/// pixel columns at a slant when the scanner is rolled or pitched a little, so the pixel
/// column next to one that holds the last row's sample holds samples from far down the face
/// (on one wall, 374 columns with a sample each and not one adjacent pair in the same row).
pub(super) fn across_columns(map: &DeviationMap, near: &[Option<f64>], spacing: f64) -> Option<f64> {
    // Half a pixel of slack on either sample; a pixel at least, the nearest column there is.
    let pair_reach = ((spacing + map.pixel_size) / map.pixel_size + 1e-9).floor().max(1.0) as usize;
    let mut differences = Vec::new();
    for (x, h) in near.iter().enumerate() {
        let Some(h) = *h else { continue };
        let after = near.iter().skip(x + 1).take(pair_reach).flatten();
        if let Some(other) = after.copied().find(|&o| (o - h).abs() < 0.5 * spacing) {
            differences.push(other - h);
        }
    }
    noise::robust_variance(differences.into_iter()).map(|v| (0.5 * v).sqrt())
}

/// The noise of single samples from the rows' drops down the columns near the top: each drop
/// from one sample to the next lower one between half a spacing and one and a half (the next
/// row: nearer is the same row of another scan column in the pixel column, further a row
/// lost), about the median drop (the rows' local spacing), by the robust scale over sqrt(2).
/// An upper bound: the rows under a top that rounds off drift apart (by a tenth of their
/// spacing over four rows on our simulator), and that drift reads as noise. None from fewer
/// than eight drops.
pub(super) fn along_columns(map: &DeviationMap, near: &[Option<f64>], spacing: f64) -> Option<f64> {
    let mut drops: Vec<f64> = map
        .column_highest
        .iter()
        .zip(near)
        .filter(|(_, h)| h.is_some())
        .flat_map(|(column, _)| column.windows(2).map(|pair| pair[0] - pair[1]))
        .filter(|&d| d > 0.5 * spacing && d < 1.5 * spacing)
        .collect();
    let median = noise::upper_median(&mut drops)?;
    noise::robust_variance(drops.into_iter().map(|d| d - median)).map(|v| (0.5 * v).sqrt())
}
