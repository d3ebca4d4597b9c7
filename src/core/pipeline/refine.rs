//! Interlayers refined from coarse troughs to whole-groove matches with an uncertainty.
//!
//! For each interlayer: a template of its groove (both flanks and the neighbouring layers'
//! profiles, from the data) is built around the coarse track and centred on its flanks; every
//! band's evidence for every candidate centre is a whitened matched filter against it; a hidden
//! Markov model follows the groove across the bands. What is not a geometric definition comes
//! from the scan itself: the texture's correlation along v (the whitening filter) and along u
//! (how much one band counts), the noise level per groove, the fraction of bands without a
//! visible groove, and the smoothness of the interlayers (the random-walk step under which the
//! evidence of all grooves together is most probable).

use crate::core::pipeline::bands::Bands;
use crate::core::pipeline::groove::{self, StateGrid, Template, WHITEN_LAG};
use crate::core::pipeline::lopsided;
use crate::core::pipeline::noise;
use crate::core::pipeline::track::{self, TrackModel};
use rayon::prelude::*;

/// One interlayer to refine: its coarse position per band and how far to search around it.
#[derive(Clone, Debug)]
pub struct CoarseGroove {
    pub track: Vec<f64>,
    pub search: f64,
}

/// A refined interlayer: per band, the boundary's v, its 1-sigma and whether the groove was
/// visible there.
#[derive(Clone, Debug, PartialEq)]
pub struct RefinedGroove {
    pub v: Vec<f64>,
    pub sigma: Vec<f64>,
    pub seen: Vec<bool>,
    /// Groove contrast of the template (metres) and its half-width at half depth.
    pub depth: f64,
    pub half_width: f64,
    /// False where no template could be matched (too little of the window measured, no two
    /// flanks, no residual variance): `v` is then the coarse track, unseen everywhere, with
    /// half the search as its sigma.
    pub matched: bool,
}

/// What the refinement learnt about the scan (for logs and tests).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RefineModel {
    pub phi: [f64; 2],
    /// Bands per independent piece of texture along u.
    pub bands_per_texture: f64,
    pub step_sigma: f64,
    pub not_visible: f64,
    /// Tempering of each band's evidence (see [`TrackModel::weight`]).
    pub weight: f64,
}

/// Candidate slopes of an interlayer between bands (the random walk's step over the band width),
/// from practically rigid to more than a sprayed layer bends (0.25 is 14 degrees); the data pick
/// one. Doubling steps: a factor of two in smoothness is the resolution that matters.
const SLOPE_CANDIDATES: [f64; 8] = [0.002, 0.004, 0.008, 0.016, 0.032, 0.064, 0.128, 0.256];
/// Candidate centres every quarter pixel: finer than any posterior spread the map supports.
const STATES_PER_PIXEL: f64 = 4.0;
/// Bounds on the fraction of bands without a visible groove: no data can make a groove
/// certain everywhere, and beyond one half the "groove" is not the rule.
const NOT_VISIBLE_RANGE: [f64; 2] = [0.01, 0.5];

/// Refines every interlayer. `levels` are the coarse positions of the bed (0), every
/// interlayer, and the material top, so each groove's window reaches halfway to its neighbours.
pub fn refine(
    bands: &Bands,
    grooves: &[CoarseGroove],
    levels: &[f64],
    fade_fraction: f64,
) -> (Vec<RefinedGroove>, RefineModel) {
    let px = bands.pixel_size;
    let n = bands.count;
    let band_width = bands.band_width_px as f64 * px;
    let mut tracks: Vec<Vec<f64>> = grooves.iter().map(|g| g.track.clone()).collect();
    let windows: Vec<(usize, usize)> = (0..grooves.len())
        .map(|k| {
            // The groove owns the half of each adjacent layer nearer to it.
            let below = 0.5 * (levels[k + 1] - levels[k]);
            let above = 0.5 * (levels[k + 2] - levels[k + 1]);
            let px_of = |x: f64| ((x / px).floor() as usize).max(3);
            (px_of(below) + WHITEN_LAG, px_of(above))
        })
        .collect();
    let all = vec![true; n];
    let mut seen: Vec<Vec<bool>> = vec![all.clone(); grooves.len()];
    let mut templates: Vec<Option<Template>> = vec![None; grooves.len()];
    let mut grids: Vec<StateGrid> = Vec::new();
    let mut model = RefineModel::default();
    let mut result: Vec<RefinedGroove> = Vec::new();
    // The texture's correlation along u: from the flat middles of the layers, the same for
    // both passes (the residuals across bands are the fallback, see noise_model).
    let texture = texture_bands(bands, levels);
    for pass in 0..2 {
        // Templates centred on their flanks around the current tracks; after the first pass
        // only from bands where the groove was seen (when there are enough of them).
        let splits: Vec<groove::Splits> = tracks
            .par_iter_mut()
            .zip(templates.par_iter_mut())
            .enumerate()
            .map(|(k, (track, template))| {
                let (below, above) = windows[k];
                let use_band = if seen[k].iter().filter(|s| **s).count() * 4 >= n { &seen[k] } else { &all };
                let limit = grooves[k].search;
                if let Some(t) = centred_template(bands, track, use_band, below, above, limit) {
                    *template = Some(t);
                }
                groove::split_definitions(bands, track, use_band, below, above)
            })
            .collect();
        let shape_noise = groove::definition_noise(&splits);
        let value_noise = groove::value_noise(&splits);
        if pass == 0 {
            // Around the coarse track, not the centred one: the search distance bounds where
            // this groove may be, wherever a template's flanks pointed.
            grids = grooves.iter().map(|g| grid_around(&g.track, g.search, px)).collect();
            // The first noise estimate is taken at each band's own best match (the grooves in
            // parallel, each on its own: the same tracks on any number of threads).
            tracks = (0..grooves.len())
                .into_par_iter()
                .map(|k| match &templates[k] {
                    Some(t) => {
                        let llr = groove::log_likelihood_ratios(bands, t, &grids[k], [0.0, 0.0], 1.0);
                        best_per_band(&llr, &grids[k])
                    }
                    None => tracks[k].clone(),
                })
                .collect();
        }
        let raw_residuals = residual_rows(bands, &templates, &tracks, [0.0, 0.0]);
        let phi = noise::ar2(&noise::autocovariance(raw_residuals.iter().map(Vec::as_slice), 2));
        model = noise_model(bands, &templates, &tracks, phi, fade_fraction, texture);
        let prepared: Vec<Option<Prepared>> = (0..grooves.len())
            .into_par_iter()
            .map(|k| {
                let template = templates[k].clone()?;
                let sigma2 = groove_variance(bands, &template, &tracks[k], phi)?;
                let llr = groove::log_likelihood_ratios(bands, &template, &grids[k], phi, sigma2);
                Some(Prepared { template, grid: grids[k], llr })
            })
            .collect();
        // Evidence weight: one over the bands per independent piece of texture along u; then
        // the smoothness chosen for it. (A sandwich estimate from the evidence's own scatter was
        // tried on tuning seeds: it changed the smoothness the data chose and lowered
        // noisy_sparse's calibration from 81 to 77 %.)
        let weight = 1.0 / model.bands_per_texture;
        // The evidence does not depend on the step: prepared once per groove, for choosing the
        // step and for tracking.
        let unstepped = TrackModel { step_sigma: 0.0, weight, not_visible: model.not_visible };
        let evidence: Vec<Option<track::Evidence>> = prepared
            .par_iter()
            .map(|p| p.as_ref().map(|p| track::Evidence::new(&p.llr, &p.grid, &unstepped)))
            .collect();
        model.step_sigma = choose_step(&prepared, &evidence, band_width);
        model.weight = weight;
        // Where the deepest points, judged over the wall, can be trusted they are the
        // interlayers; elsewhere the flank midpoint, as uncertain as the definitions' spread
        // (Template::interlayer_move).
        let deepest: Vec<Option<groove::DeepestPoint>> =
            prepared.iter().map(|p| p.as_ref()?.template.deepest_offset(shape_noise[2], value_noise)).collect();
        let shifts = lopsided::interlayer_shifts(&deepest);
        result = prepared
            .par_iter()
            .zip(&evidence)
            .enumerate()
            .map(|(k, (p, e))| match (p, e) {
                (Some(p), Some(e)) => {
                    let t = track::track_evidence(e, &p.grid, model.step_sigma);
                    let seen = visible(bands, &p.template, &t.median, model.bands_per_texture, fade_fraction);
                    let (shift, shape) = p.template.interlayer_move(shifts[k], shape_noise);
                    RefinedGroove {
                        v: t.median.iter().map(|v| v + shift).collect(),
                        sigma: t.sigma.iter().map(|s| s.hypot(shape)).collect(),
                        seen,
                        depth: p.template.depth(),
                        half_width: p.template.half_width().unwrap_or(0.0),
                        matched: true,
                    }
                }
                _ => RefinedGroove {
                    v: tracks[k].clone(),
                    sigma: vec![0.5 * grooves[k].search; n],
                    seen: vec![false; n],
                    depth: 0.0,
                    half_width: 0.0,
                    matched: false,
                },
            })
            .collect();
        for (k, r) in result.iter().enumerate() {
            tracks[k] = r.v.clone();
            seen[k] = r.seen.clone();
        }
    }
    (result, model)
}

struct Prepared {
    template: Template,
    grid: StateGrid,
    llr: Vec<f32>,
}

/// The random-walk step under which all grooves' evidence together is most probable.
fn choose_step(prepared: &[Option<Prepared>], evidence: &[Option<track::Evidence>], band_width: f64) -> f64 {
    let evidence: Vec<(&track::Evidence, &StateGrid)> =
        prepared.iter().zip(evidence).filter_map(|(p, e)| Some((e.as_ref()?, &p.as_ref()?.grid))).collect();
    let steps = SLOPE_CANDIDATES.map(|slope| slope * band_width);
    // Every candidate of a groove in one task (the grooves in parallel), then summed in groove
    // order: a parallel sum's order follows the thread count, and the node must choose the
    // same step on any machine.
    let per_groove: Vec<Vec<f64>> =
        evidence.par_iter().map(|(e, grid)| track::log_likelihoods(e, grid, &steps)).collect();
    let mut best = (f64::NEG_INFINITY, steps[0]);
    for (i, &step) in steps.iter().enumerate() {
        let ll: f64 = per_groove.iter().map(|g| g[i]).sum();
        if ll > best.0 {
            best = (ll, step);
        }
    }
    best.1
}

/// Bands per independent piece of texture along u, measured where the grooves cannot
/// interfere: in the middle third of every layer, where the profile is flat so a bending
/// interlayer does not change it. The robust variogram across bands of those rows,
/// `g(d) = n + a (1 - exp(-d / L)) + c d^2` (n: noise of single bands, c: slow trends such as
/// end bulking), gives the texture's correlation length L in bands; one independent piece of
/// texture then spans `1 + 2 sum exp(-d / L)` bands.
fn texture_bands(bands: &Bands, levels: &[f64]) -> Option<f64> {
    let px = bands.pixel_size;
    let mut sequences: Vec<Vec<f64>> = Vec::new();
    for w in levels.windows(2) {
        let third = (w[1] - w[0]) / 3.0;
        let (r0, r1) = (((w[0] + third) / px).ceil() as usize, ((w[1] - third) / px).floor() as usize);
        for r in r0..=r1.min(bands.rows.saturating_sub(1)) {
            sequences.push((0..bands.count).map(|b| bands.band(b)[r] as f64).collect());
        }
    }
    let max_lag = (bands.count / 4).clamp(2, MAX_VARIOGRAM_LAG);
    let variogram = robust_variogram(&sequences, max_lag);
    let length = fit_variogram(&variogram)?;
    let r = (-1.0 / length).exp();
    Some((1.0 + r) / (1.0 - r))
}

/// Lags beyond this many bands say nothing more about texture (and cost time).
const MAX_VARIOGRAM_LAG: usize = 40;

/// Half the median squared difference of finite pairs at each lag 1..=max_lag, scaled to a
/// variance (the median of a chi-square with one degree of freedom is 0.455), and the number
/// of pairs; robust to bands whose best centre jumped to a texture dip.
fn robust_variogram(sequences: &[Vec<f64>], max_lag: usize) -> Vec<(f64, usize)> {
    (1..=max_lag)
        .into_par_iter()
        .map(|d| {
            let mut sq: Vec<f64> = sequences
                .iter()
                .flat_map(|s| s.windows(d + 1).map(|w| w[d] - w[0]))
                .filter(|x| x.is_finite())
                .map(|x| x * x)
                .collect();
            if sq.is_empty() {
                return (f64::NAN, 0);
            }
            let mid = sq.len() / 2;
            sq.select_nth_unstable_by(mid, f64::total_cmp);
            (0.5 * sq[mid] / 0.455, sq.len())
        })
        .collect()
}

/// Non-negative least squares `g(d) = n + a (1 - exp(-d / L)) + c d^2` over a grid of L,
/// weighted by the pairs per lag; returns the L of the best fit (None when no fit has a > 0).
fn fit_variogram(variogram: &[(f64, usize)]) -> Option<f64> {
    let points: Vec<(f64, f64, f64)> = variogram
        .iter()
        .enumerate()
        .filter(|(_, (y, n))| y.is_finite() && *n > 0)
        .map(|(k, &(y, n))| ((k + 1) as f64, y, n as f64))
        .collect();
    let mut best: Option<(f64, f64)> = None;
    // Correlation lengths from a quarter band to 64 bands, a quarter octave apart.
    for i in 0..=32 {
        let length = 0.25 * 2f64.powf(i as f64 / 4.0);
        let basis = |d: f64| [1.0, 1.0 - (-d / length).exp(), d * d];
        let Some((sse, coef)) = nnls3(&points, &basis) else { continue };
        if coef[1] > 0.0 && best.is_none_or(|b| sse < b.0) {
            best = Some((sse, length));
        }
    }
    best.map(|b| b.1)
}

/// Weighted non-negative least squares with three basis functions, by trying every subset of
/// them (eight small solves): returns the residual and the coefficients.
fn nnls3(points: &[(f64, f64, f64)], basis: &dyn Fn(f64) -> [f64; 3]) -> Option<(f64, [f64; 3])> {
    let mut best: Option<(f64, [f64; 3])> = None;
    for mask in 1u8..8 {
        let idx: Vec<usize> = (0..3).filter(|i| mask & (1 << i) != 0).collect();
        let k = idx.len();
        let mut ata = nalgebra::DMatrix::<f64>::zeros(k, k);
        let mut atb = nalgebra::DVector::<f64>::zeros(k);
        for &(d, y, w) in points {
            let f = basis(d);
            for (a, &i) in idx.iter().enumerate() {
                atb[a] += w * f[i] * y;
                for (b, &j) in idx.iter().enumerate() {
                    ata[(a, b)] += w * f[i] * f[j];
                }
            }
        }
        let Some(x) = ata.lu().solve(&atb) else { continue };
        if x.iter().any(|&v| v < 0.0) {
            continue;
        }
        let mut coef = [0.0; 3];
        for (a, &i) in idx.iter().enumerate() {
            coef[i] = x[a];
        }
        let sse: f64 = points
            .iter()
            .map(|&(d, y, w)| {
                let f = basis(d);
                w * (y - f[0] * coef[0] - f[1] * coef[1] - f[2] * coef[2]).powi(2)
            })
            .sum();
        if best.is_none_or(|b| sse < b.0) {
            best = Some((sse, coef));
        }
    }
    best
}

/// A template around `track`, whose centre is moved onto the groove's flank midpoint (the track
/// moves with it); two rounds, since the template sharpens as the alignment improves. The
/// track moves at most `limit` in all: where a groove is faded, the only flanks in its window
/// may be a neighbour's, and following them would stack two interlayers on one groove.
fn centred_template(
    bands: &Bands,
    track: &mut [f64],
    use_band: &[bool],
    below: usize,
    above: usize,
    limit: f64,
) -> Option<Template> {
    let mut moved = 0.0f64;
    for _ in 0..2 {
        let t = groove::template(bands, track, use_band, below, above)?;
        let c = (moved + t.centre()?).clamp(-limit, limit) - moved;
        moved += c;
        track.iter_mut().for_each(|v| *v += c);
    }
    groove::template(bands, track, use_band, below, above)
}

/// Candidate centres: the coarse track's range widened by the search distance.
fn grid_around(track: &[f64], search: f64, px: f64) -> StateGrid {
    let lo = track.iter().copied().fold(f64::INFINITY, f64::min) - search;
    let hi = track.iter().copied().fold(f64::NEG_INFINITY, f64::max) + search;
    let step = px / STATES_PER_PIXEL;
    if hi.is_nan() || lo.is_nan() || hi <= lo {
        return StateGrid { v0: 0.0, step, states: 1 };
    }
    StateGrid { v0: lo, step, states: ((hi - lo) / step).ceil() as usize + 1 }
}

fn best_per_band(llr: &[f32], grid: &StateGrid) -> Vec<f64> {
    llr.chunks(grid.states.max(1))
        .map(|row| {
            let s = row.iter().enumerate().max_by(|a, b| a.1.total_cmp(b.1)).map_or(0, |(s, _)| s);
            grid.v(s)
        })
        .collect()
}

/// Every band's residual window of every groove (for the correlation along v).
fn residual_rows(bands: &Bands, templates: &[Option<Template>], at: &[Vec<f64>], phi: [f64; 2]) -> Vec<Vec<f64>> {
    templates
        .par_iter()
        .zip(at)
        .filter_map(|(t, v)| Some((t.as_ref()?, v)))
        .flat_map_iter(|(t, v)| v.iter().enumerate().map(move |(b, &v)| groove::residuals(bands, b, t, v, phi)))
        .collect()
}

/// Residual noise floor (metres): 0.01 mm, ten times below the range noise of the best
/// terrestrial scanners, so it never changes a real scan; it keeps the evidence finite on
/// noise-free synthetic maps, where the residuals are exactly zero.
const NOISE_FLOOR: f64 = 1e-5;

/// Variance of one groove's whitened residuals at the bands' best matches.
fn groove_variance(bands: &Bands, t: &Template, at: &[f64], phi: [f64; 2]) -> Option<f64> {
    let values: Vec<Vec<f64>> =
        at.par_iter().enumerate().map(|(b, &v)| groove::residuals(bands, b, t, v, phi)).collect();
    noise::robust_variance(values.into_iter().flatten()).map(|v| v.max(NOISE_FLOOR * NOISE_FLOOR))
}

/// Bands per texture piece (`texture`, from [`texture_bands`]; when the layers' middles gave
/// none, the correlation across bands of the residuals at the same offset from the groove
/// centre) and the fraction of bands where the groove is not visible.
fn noise_model(
    bands: &Bands,
    templates: &[Option<Template>],
    at: &[Vec<f64>],
    phi: [f64; 2],
    fade_fraction: f64,
    texture: Option<f64>,
) -> RefineModel {
    let mut sequences: Vec<Vec<f64>> = Vec::new();
    let (mut faded, mut total) = (0usize, 0usize);
    for (t, v) in templates.iter().zip(at) {
        let Some(t) = t else { continue };
        if texture.is_none() {
            let per_band: Vec<Vec<f64>> =
                v.par_iter().enumerate().map(|(b, &v)| groove::residuals(bands, b, t, v, phi)).collect();
            let len = per_band.first().map_or(0, Vec::len);
            for j in 0..len {
                sequences.push(per_band.iter().map(|r| r.get(j).copied().unwrap_or(f64::NAN)).collect());
            }
        }
        let amplitudes: Vec<Option<f64>> =
            v.par_iter().enumerate().map(|(b, &v)| groove::amplitude(bands, b, t, v)).collect();
        for a in amplitudes.into_iter().flatten() {
            total += 1;
            if a < fade_fraction {
                faded += 1;
            }
        }
    }
    // Correlation beyond a quarter of the wall cannot be told from the groove's own shape.
    let max_lag = (bands.count / 4).max(1);
    let bands_per_texture = texture.unwrap_or_else(|| {
        let refs: Vec<&[f64]> = sequences.iter().map(Vec::as_slice).collect();
        noise::integrated_correlation_of(&refs, max_lag)
    });
    let not_visible = if total > 0 { faded as f64 / total as f64 } else { NOT_VISIBLE_RANGE[1] };
    RefineModel {
        phi,
        bands_per_texture,
        step_sigma: 0.0,
        not_visible: not_visible.clamp(NOT_VISIBLE_RANGE[0], NOT_VISIBLE_RANGE[1]),
        weight: 1.0,
    }
}

/// Bands where the groove's amplitude, averaged over one texture correlation length, reaches
/// `fade_fraction` of the template's.
fn visible(bands: &Bands, t: &Template, track: &[f64], bands_per_texture: f64, fade_fraction: f64) -> Vec<bool> {
    let amp: Vec<Option<f64>> = track.par_iter().enumerate().map(|(b, &v)| groove::amplitude(bands, b, t, v)).collect();
    let half = (0.5 * bands_per_texture).round().max(1.0) as usize;
    (0..amp.len())
        .map(|b| {
            let w = &amp[b.saturating_sub(half)..(b + half + 1).min(amp.len())];
            let (sum, count) = w.iter().flatten().fold((0.0, 0usize), |(s, c), a| (s + a, c + 1));
            count > 0 && sum / count as f64 >= fade_fraction
        })
        .collect()
}
