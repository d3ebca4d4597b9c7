//! Whether an interlayer stands out from the texture at all.
//!
//! Every detector finds *something* in any map: the strongest trough within a search window
//! is a trough even on a wall without layers. What tells a groove from texture is how much
//! stronger it is than the same statistic of texture alone, and that noise level is measured
//! on the scan itself, free of the grooves: the bands are split into alternating blocks, each
//! some texture correlation lengths wide, and the two halves' profiles compared. Their mean
//! carries groove plus texture, their half-difference texture only (with the same variance,
//! as the halves are independent), so the groove's significance is its strength over the
//! half-difference's spread. The spread is taken at mid-layer rows, where no groove is.

use crate::core::pipeline::lines::InterlayerLine;
use crate::core::pipeline::plan_spacing;
use crate::core::pipeline::profile::{GlobalBoundary, TroughMap};

/// Significance below which a boundary is taken as texture. Under texture alone the
/// significance is roughly standard normal at a row; the search window holds of the order of
/// ten independent rows, so a maximum beyond 5 has a chance below 1e-5, while a real groove
/// of the shallowest kind printed (2 mm under 2.5 mm texture) scores 10 or more on a
/// 0.35 m wall.
pub const MIN_SIGNIFICANCE: f64 = 5.0;

/// Confidence an interlayer may keep when it does not stand out from the texture.
pub const TEXTURE_CONFIDENCE: f64 = 0.2;

/// How far the boundaries stand out from the texture, and the texture's own spread.
#[derive(Clone, Debug, PartialEq)]
pub struct Significance {
    /// Per boundary, its strength over the texture's spread in the mean profile.
    pub z: Vec<f64>,
    /// Spread (1-sigma) of texture alone in a mean over `bands` bands.
    pub spread: f64,
    pub bands: usize,
}

/// Per boundary, its strength over the texture's spread in the mean profile (see the module
/// doc). `central` are the bands the global profile uses; `block` the bands per block (at
/// least two texture correlation lengths, so neighbouring blocks share little texture).
/// Returns None when the face is too narrow for two halves.
pub fn significance(
    troughs: &TroughMap,
    central: std::ops::Range<usize>,
    block: usize,
    boundaries: &[GlobalBoundary],
    material_top: f64,
) -> Option<Significance> {
    let block = block.max(1);
    let (mut even, mut odd): (Vec<usize>, Vec<usize>) = (Vec::new(), Vec::new());
    for b in central.clone() {
        if ((b - central.start) / block).is_multiple_of(2) {
            even.push(b);
        } else {
            odd.push(b);
        }
    }
    if even.is_empty() || odd.is_empty() {
        return None;
    }
    let px = troughs.pixel_size;
    // A trimmed mean, not the median: a groove visible over less than half of the width (a
    // long fade) still counts with the part where it is, while a few bands of clutter do not.
    let half = |bands: &[usize], r: usize| -> f64 {
        let mut v: Vec<f32> = bands.iter().map(|&b| troughs.band(b)[r]).filter(|x| x.is_finite()).collect();
        if v.is_empty() {
            return f64::NAN;
        }
        v.sort_unstable_by(f32::total_cmp);
        let trim = v.len() / 10;
        let kept = &v[trim..v.len() - trim];
        kept.iter().map(|&x| x as f64).sum::<f64>() / kept.len() as f64
    };
    // Mid-layer rows: the middle third between consecutive levels (bed, boundaries, top).
    let mut levels = vec![0.0];
    levels.extend(boundaries.iter().map(|g| g.v));
    levels.push(material_top);
    let mut differences = Vec::new();
    for w in levels.windows(2) {
        let third = (w[1] - w[0]) / 3.0;
        let r0 = ((w[0] + third) / px).ceil().max(0.0) as usize;
        let r1 = (((w[1] - third) / px).floor().max(0.0) as usize).min(troughs.rows.saturating_sub(1));
        for r in r0..=r1 {
            let d = 0.5 * (half(&even, r) - half(&odd, r));
            if d.is_finite() {
                differences.push(d.abs());
            }
        }
    }
    if differences.len() < 8 {
        return None;
    }
    let mid = differences.len() / 2;
    differences.select_nth_unstable_by(mid, f64::total_cmp);
    // Robust standard deviation; a floor of 1 um keeps noise-free synthetic maps finite.
    let spread = (1.4826 * differences[mid]).max(1e-6);
    let z = boundaries
        .iter()
        .map(|g| {
            let r = ((g.v / px - 0.5).round().max(0.0) as usize).min(troughs.rows.saturating_sub(1));
            0.5 * (half(&even, r) + half(&odd, r)) / spread
        })
        .collect();
    Some(Significance { z, spread, bands: central.len() })
}

/// Where a groove that does not stand out over the wall still shows: per band, whether the
/// band lies in a run of `candidate` bands (where a matched filter saw something) whose mean
/// trough strength along `track` (v per band) stands out of the texture as a whole groove
/// must, [`MIN_SIGNIFICANCE`] times the spread of a mean over that many bands (the spread of
/// a mean over `n` bands is the wall's, scaled by the square root of the bands it was
/// measured on over `n`). A matched filter whose template holds only its neighbours' flanks
/// sees "the groove" along most of the wall; the troughs there are texture.
pub fn shows(troughs: &TroughMap, texture: &Significance, track: &[f64], candidate: &[bool]) -> Vec<bool> {
    let px = troughs.pixel_size;
    let mut out = vec![false; candidate.len()];
    for run in plan_spacing::runs(candidate) {
        let (b, end) = (run.start, run.end);
        let strengths: Vec<f64> = (b..end.min(troughs.bands))
            .filter_map(|j| {
                let r = ((track[j] / px - 0.5).round().max(0.0) as usize).min(troughs.rows.checked_sub(1)?);
                Some(troughs.band(j)[r] as f64).filter(|s| s.is_finite())
            })
            .collect();
        if !strengths.is_empty() {
            let mean = strengths.iter().sum::<f64>() / strengths.len() as f64;
            let spread = texture.spread * (texture.bands as f64 / strengths.len() as f64).sqrt();
            if mean >= MIN_SIGNIFICANCE * spread {
                out[b..end].iter_mut().for_each(|s| *s = true);
            }
        }
    }
    out
}

/// Per line, whether it does not stand out from the texture (no significance counts as not).
pub fn weak(lines: usize, significance: &[f64]) -> Vec<bool> {
    (0..lines).map(|i| significance.get(i).is_none_or(|&z| z.is_nan() || z < MIN_SIGNIFICANCE)).collect()
}

/// The face shows no layered relief when more than half of its interlayers are weak: the few
/// that reach the threshold are then as likely texture.
pub fn no_relief(weak: &[bool]) -> bool {
    2 * weak.iter().filter(|&&w| w).count() > weak.len()
}

/// Caps the confidence of every line that does not stand out from the texture, and of all of
/// them when the face shows no layered relief ([`no_relief`]). `placed` says the weak ones were
/// placed by the plan between the others ([`crate::core::pipeline::plan_spacing`]), for the
/// warning. Returns the warnings to give.
pub fn cap_confidences(lines: &mut [InterlayerLine], significance: &[f64], placed: bool) -> Vec<String> {
    let weak_mask = weak(lines.len(), significance);
    let weak: Vec<usize> = (0..lines.len()).filter(|&i| weak_mask[i]).collect();
    if weak.is_empty() {
        return Vec::new();
    }
    let no_relief = no_relief(&weak_mask);
    for (i, line) in lines.iter_mut().enumerate() {
        if no_relief || weak_mask[i] {
            line.confidence = line.confidence.min(TEXTURE_CONFIDENCE);
        }
    }
    let best = significance.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    if no_relief {
        vec![format!(
            "no layered relief on the face: {} of {} interlayers do not stand out from the texture (strongest {best:.1} times the texture's spread, {MIN_SIGNIFICANCE} needed); every confidence capped at {TEXTURE_CONFIDENCE}",
            weak.len(),
            lines.len()
        )]
    } else {
        let list: Vec<String> = weak.iter().map(|&i| lines[i].boundary.to_string()).collect();
        let placement = if placed { "; placed between those that do, as the plan spaces them" } else { "" };
        vec![format!(
            "interlayer(s) {} do not stand out from the texture (below {MIN_SIGNIFICANCE} times its spread); their confidence is capped at {TEXTURE_CONFIDENCE}{placement}",
            list.join(", ")
        )]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    /// A trough map of `bands` bands: texture of standard deviation `noise` (independent per
    /// band) plus a trough of `depth` at each of `grooves` (rows).
    fn troughs(bands: usize, rows: usize, grooves: &[usize], depth: f32, noise: f32, seed: u64) -> TroughMap {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let mut strength = Vec::with_capacity(bands * rows);
        for _ in 0..bands {
            for r in 0..rows {
                let groove = grooves.iter().any(|&g| g.abs_diff(r) <= 1);
                let n: f32 = (0..12).map(|_| rng.random_range(-0.5f32..0.5)).sum::<f32>() * noise;
                strength.push(n + if groove { depth } else { 0.0 });
            }
        }
        TroughMap { bands, rows, strength, band_width_px: 5, pixel_size: 0.001 }
    }

    fn boundary(row: usize) -> GlobalBoundary {
        GlobalBoundary { planned: 0, v: (row as f64 + 0.5) * 0.001, strength: 0.0, predicted_only: false }
    }

    #[test]
    fn grooves_stand_out_and_texture_does_not() {
        let rows = [50, 100, 150];
        let bounds: Vec<GlobalBoundary> = rows.iter().map(|&r| boundary(r)).collect();
        let grooved = troughs(80, 200, &rows, 0.002, 0.001, 1);
        let z = significance(&grooved, 0..80, 2, &bounds, 0.2).expect("significance").z;
        assert!(z.iter().all(|&z| z > 3.0 * MIN_SIGNIFICANCE), "{z:?}");
        // Texture only: the strongest of the rows around each boundary, as a detector picks it.
        let flat = troughs(80, 200, &[], 0.0, 0.001, 2);
        let picked: Vec<GlobalBoundary> = rows
            .iter()
            .map(|&c| {
                let best = (c - 10..c + 10)
                    .max_by(|&a, &b| {
                        let m = |r: usize| (0..80).map(|b| flat.band(b)[r]).sum::<f32>();
                        m(a).total_cmp(&m(b))
                    })
                    .expect("rows");
                boundary(best)
            })
            .collect();
        let z = significance(&flat, 0..80, 2, &picked, 0.2).expect("significance").z;
        assert!(z.iter().all(|&z| z < MIN_SIGNIFICANCE), "{z:?}");
    }

    #[test]
    fn a_groove_shows_only_where_its_troughs_stand_out() {
        // Texture everywhere; a groove at row 100 only in bands 0-19 of 80. A matched filter
        // "saw" it in bands 0-19 and, on its neighbours' flanks, in bands 40-69.
        let mut t = troughs(80, 200, &[], 0.0, 0.001, 4);
        for b in 0..20 {
            for r in 99..=101 {
                t.strength[b * 200 + r] += 0.002;
            }
        }
        let texture = significance(&t, 0..80, 2, &[boundary(100), boundary(150)], 0.2).expect("significance");
        let candidate: Vec<bool> = (0..80).map(|b| b < 20 || (40..70).contains(&b)).collect();
        let track = vec![0.1005; 80];
        let shown = shows(&t, &texture, &track, &candidate);
        assert!(shown[..20].iter().all(|&s| s), "{shown:?}");
        assert!(shown[20..].iter().all(|&s| !s), "{shown:?}");
    }

    #[test]
    fn one_block_is_not_enough() {
        let t = troughs(4, 100, &[], 0.0, 0.001, 3);
        assert!(significance(&t, 0..4, 8, &[boundary(50)], 0.1).is_none());
    }
}
