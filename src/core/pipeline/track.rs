//! A groove followed across the wall: a hidden Markov model over candidate centres, one step
//! per band. The prior is a random walk whose step size is chosen by the data (the one under
//! which the observed evidence is most probable), each band's evidence is its matched-filter
//! likelihood, tempered by how many bands share one piece of texture, and mixed with a "groove
//! not visible here" outcome so that a band without a groove neither pulls the track nor breaks
//! it. Forward-backward gives every band a posterior over the centre: its median is the
//! boundary, its spread the uncertainty, and across fades the posterior is the bridge between
//! the ends that were seen (linear in the mean, widest in the middle).

use crate::core::pipeline::groove::StateGrid;

/// The prior and the likelihood weights of one tracking run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TrackModel {
    /// Standard deviation of the centre's change from one band to the next (metres).
    pub step_sigma: f64,
    /// Tempering of each band's log-likelihood: the fraction of a band that is independent
    /// evidence (1 / bands per texture correlation length).
    pub weight: f64,
    /// Prior probability that a band does not show the groove.
    pub not_visible: f64,
}

/// Per band: the posterior median and 1-sigma of the centre; and the log marginal likelihood.
#[derive(Clone, Debug, PartialEq)]
pub struct Track {
    pub median: Vec<f64>,
    pub sigma: Vec<f64>,
    pub log_likelihood: f64,
}

/// Normalised Gaussian weights over state offsets -r..=r.
fn kernel(step_sigma: f64, grid_step: f64) -> Vec<f64> {
    let s = (step_sigma / grid_step).max(0.25);
    // Four standard deviations hold all but 6e-5 of the mass.
    let r = (4.0 * s).ceil() as i64;
    let mut k: Vec<f64> = (-r..=r).map(|d| (-0.5 * (d as f64 / s).powi(2)).exp()).collect();
    let total: f64 = k.iter().sum();
    k.iter_mut().for_each(|w| *w /= total);
    k
}

/// Outputs of [`convolve`] summed together (two vector registers of f64 on AVX2).
const LANES: usize = 8;

/// `out[s] = sum_i k[i] x[s + i - r]` over the terms inside `x` (r: the kernel's radius), each
/// sum in increasing `i`. Where the whole kernel lies inside `x`, eight outputs are summed
/// together (each still in increasing `i`, so the bits are the same): the forward passes that
/// choose the smoothness spend most of their time here.
fn convolve(x: &[f64], k: &[f64], out: &mut [f64]) {
    let r = k.len() / 2;
    let n = x.len();
    let edge = |s: usize| {
        // Kernel taps whose x index s + i - r lies in 0..n.
        let lo = r.saturating_sub(s);
        let hi = k.len().min(n + r - s);
        k[lo..hi].iter().zip(&x[s + lo - r..s + hi - r]).fold(0.0, |acc, (w, v)| acc + w * v)
    };
    // Outputs r..n-r see the whole kernel.
    let inner = r..n.saturating_sub(r).max(r);
    let mut s = 0;
    while s < out.len() {
        if inner.contains(&s) && s + LANES <= inner.end {
            out[s..s + LANES].copy_from_slice(&weighted_lanes(k, &x[s - r..s - r + k.len() + LANES - 1]));
            s += LANES;
        } else {
            out[s] = edge(s);
            s += 1;
        }
    }
}

/// `sum_i k[i] x[i + l]` for the lanes l, in increasing `i`; `x` holds `k.len() + LANES - 1`
/// values. Written out with AVX2 vectors where the CPU has them (the portable build targets
/// SSE2, and the compiler leaves this reduction scalar); without FMA, so each lane rounds as
/// the portable loop does.
fn weighted_lanes(k: &[f64], x: &[f64]) -> [f64; LANES] {
    assert_eq!(x.len(), k.len() + LANES - 1, "values for every lane");
    #[cfg(target_arch = "x86_64")]
    if std::is_x86_feature_detected!("avx2") {
        // SAFETY: AVX2 is available (checked just above) and the length was checked.
        return unsafe { weighted_lanes_avx2(k, x) };
    }
    weighted_lanes_portable(k, x)
}

fn weighted_lanes_portable(k: &[f64], x: &[f64]) -> [f64; LANES] {
    let mut acc = [0.0; LANES];
    for (i, &w) in k.iter().enumerate() {
        for (l, a) in acc.iter_mut().enumerate() {
            *a += w * x[i + l];
        }
    }
    acc
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn weighted_lanes_avx2(k: &[f64], x: &[f64]) -> [f64; LANES] {
    use std::arch::x86_64::*;
    let (mut a0, mut a1) = (_mm256_setzero_pd(), _mm256_setzero_pd());
    for (i, &w) in k.iter().enumerate() {
        let w = _mm256_set1_pd(w);
        // SAFETY: i + LANES <= x.len(), checked by the caller.
        let (x0, x1) = unsafe { (_mm256_loadu_pd(x.as_ptr().add(i)), _mm256_loadu_pd(x.as_ptr().add(i + 4))) };
        a0 = _mm256_add_pd(a0, _mm256_mul_pd(w, x0));
        a1 = _mm256_add_pd(a1, _mm256_mul_pd(w, x1));
    }
    let mut out = [0.0; LANES];
    // SAFETY: out holds LANES = 8 f64.
    unsafe {
        _mm256_storeu_pd(out.as_mut_ptr(), a0);
        _mm256_storeu_pd(out.as_mut_ptr().add(4), a1);
    }
    out
}

/// Emission of every state of band `b`, divided by exp(scale): returns the scale.
fn emission_of(llr: &[f32], model: &TrackModel, out: &mut [f64]) -> f64 {
    let peak = llr.iter().map(|&l| model.weight * l as f64).fold(0.0f64, f64::max);
    let floor = model.not_visible * (-peak).exp();
    for (o, &l) in out.iter_mut().zip(llr) {
        *o = (1.0 - model.not_visible) * (model.weight * l as f64 - peak).exp() + floor;
    }
    peak
}

/// Every band's emission over the states (scaled per band) and the scales' logarithms: what
/// forward-backward needs of the evidence, computed once for all candidate step sizes.
pub struct Evidence {
    states: usize,
    emission: Vec<f64>,
    scale: Vec<f64>,
}

impl Evidence {
    /// `llr[b * grid.states + s]` from [`crate::core::pipeline::groove::log_likelihood_ratios`],
    /// weighted and mixed with "not visible" as `model` says.
    pub fn new(llr: &[f32], grid: &StateGrid, model: &TrackModel) -> Self {
        let n = grid.states;
        let bands = llr.len().checked_div(n).unwrap_or(0);
        let mut emission = vec![0.0; bands * n];
        let scale = (0..bands)
            .map(|b| emission_of(&llr[b * n..(b + 1) * n], model, &mut emission[b * n..(b + 1) * n]))
            .collect();
        Self { states: n, emission, scale }
    }

    fn bands(&self) -> usize {
        self.scale.len()
    }
}

/// Forward-backward over the bands; `llr[b * grid.states + s]` from
/// [`crate::core::pipeline::groove::log_likelihood_ratios`]. (The refinement prepares the
/// evidence once for choosing the step and for tracking, so only tests call this.)
#[cfg(test)]
pub fn track(llr: &[f32], grid: &StateGrid, model: &TrackModel) -> Track {
    track_evidence(&Evidence::new(llr, grid, model), grid, model.step_sigma)
}

/// The log marginal likelihood of the evidence under a random-walk step of `step_sigma`: the
/// forward pass alone, all that choosing the step needs (the same value [`track_evidence`]
/// returns).
#[cfg(test)]
pub fn log_likelihood(evidence: &Evidence, grid: &StateGrid, step_sigma: f64) -> f64 {
    log_likelihoods(evidence, grid, &[step_sigma])[0]
}

/// The evidence's log-likelihood under each of `steps`, each forward pass run once per
/// distinct kernel: steps below a quarter of the grid step all get the narrowest kernel (see
/// `kernel`), so the stiffest candidates of the refinement are one pass, not three. The same
/// bits as one call per step.
pub fn log_likelihoods(evidence: &Evidence, grid: &StateGrid, steps: &[f64]) -> Vec<f64> {
    if evidence.bands() == 0 || evidence.states == 0 {
        return vec![0.0; steps.len()];
    }
    let mut done: Vec<(Vec<f64>, f64)> = Vec::with_capacity(steps.len());
    steps
        .iter()
        .map(|&step| {
            let k = kernel(step, grid.step);
            if let Some((_, ll)) = done.iter().find(|(seen, _)| *seen == k) {
                return *ll;
            }
            let ll = forward(evidence, &k, |_, _| {});
            done.push((k, ll));
            ll
        })
        .collect()
}

/// The scaled forward pass: hands each band's filtered distribution to `keep` and returns the
/// log marginal likelihood.
fn forward(evidence: &Evidence, k: &[f64], mut keep: impl FnMut(usize, &[f64])) -> f64 {
    let n = evidence.states;
    let mut a = vec![0.0; n];
    let mut pred = vec![1.0 / n as f64; n];
    let mut log_likelihood = 0.0;
    for b in 0..evidence.bands() {
        for ((a, p), e) in a.iter_mut().zip(&pred).zip(&evidence.emission[b * n..(b + 1) * n]) {
            *a = p * e;
        }
        let c: f64 = a.iter().sum();
        let c = c.max(f64::MIN_POSITIVE);
        a.iter_mut().for_each(|x| *x /= c);
        log_likelihood += evidence.scale[b] + c.ln();
        keep(b, &a);
        convolve(&a, k, &mut pred);
    }
    log_likelihood
}

/// Forward-backward over prepared evidence with a random-walk step of `step_sigma`.
pub fn track_evidence(evidence: &Evidence, grid: &StateGrid, step_sigma: f64) -> Track {
    let n = evidence.states;
    let bands = evidence.bands();
    if bands == 0 || n == 0 {
        return Track { median: Vec::new(), sigma: Vec::new(), log_likelihood: 0.0 };
    }
    let e = |b: usize| &evidence.emission[b * n..(b + 1) * n];
    let k = kernel(step_sigma, grid.step);
    let mut alpha = vec![0.0; bands * n];
    let log_likelihood = forward(evidence, &k, |b, a| alpha[b * n..(b + 1) * n].copy_from_slice(a));
    // Backward pass: beta_b = K^T (e_{b+1} * beta_{b+1}); the kernel is symmetric.
    let mut beta = vec![1.0; n];
    let mut tmp = vec![0.0; n];
    let mut median = vec![0.0; bands];
    let mut sigma = vec![0.0; bands];
    let mut post = vec![0.0; n];
    for b in (0..bands).rev() {
        for s in 0..n {
            post[s] = alpha[b * n + s] * beta[s];
        }
        let (m, sd) = summarise(&post, grid);
        median[b] = m;
        sigma[b] = sd;
        if b > 0 {
            for ((t, e), beta) in tmp.iter_mut().zip(e(b)).zip(&beta) {
                *t = e * beta;
            }
            convolve(&tmp, &k, &mut beta);
            let c: f64 = beta.iter().sum();
            let c = c.max(f64::MIN_POSITIVE);
            beta.iter_mut().for_each(|x| *x /= c);
        }
    }
    Track { median, sigma, log_likelihood }
}

/// Posterior median and 1-sigma (a quarter of the central 95.45 % interval, the 2-sigma range
/// of a Gaussian, so that heavy tails widen it honestly). Each state's mass is spread evenly
/// over its grid cell.
fn summarise(post: &[f64], grid: &StateGrid) -> (f64, f64) {
    let total: f64 = post.iter().sum();
    if total.is_nan() || total <= 0.0 {
        let mid = grid.v(grid.states / 2);
        return (mid, grid.step * grid.states as f64 / 12f64.sqrt());
    }
    let quantile = |q: f64| {
        let target = q * total;
        let mut acc = 0.0;
        for (s, &p) in post.iter().enumerate() {
            if acc + p >= target && p > 0.0 {
                let t = (target - acc) / p;
                return grid.v(s) + (t - 0.5) * grid.step;
            }
            acc += p;
        }
        grid.v(grid.states - 1) + 0.5 * grid.step
    };
    let median = quantile(0.5);
    let spread = 0.25 * (quantile(0.977_25) - quantile(0.022_75));
    // A posterior inside one grid cell is still uncertain by the cell (uniform: step / sqrt 12).
    (median, spread.max(grid.step / 12f64.sqrt()))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid() -> StateGrid {
        StateGrid { v0: 0.0, step: 0.00025, states: 81 }
    }

    /// Gaussian log-likelihood around `centre` per band with precision 1 / sd^2.
    fn llr_for(centres: &[Option<f64>], sd: f64) -> Vec<f32> {
        let g = grid();
        centres
            .iter()
            .flat_map(|c| {
                (0..g.states).map(move |s| match c {
                    Some(c) => (-0.5 * ((g.v(s) - c) / sd).powi(2) + 10.0) as f32,
                    None => 0.0,
                })
            })
            .collect()
    }

    #[test]
    fn the_convolution_equals_the_direct_sums_bit_for_bit() {
        for (n, sigma) in [(3, 0.1), (9, 2.0), (50, 0.5), (61, 3.0), (203, 5.1)] {
            let x: Vec<f64> = (0..n).map(|i| ((i * 7919) % 101) as f64 / 101.0 + 1e-3 * i as f64).collect();
            let k = kernel(sigma, 1.0);
            let r = k.len() / 2;
            let mut got = vec![f64::NAN; n];
            convolve(&x, &k, &mut got);
            for (s, g) in got.iter().enumerate() {
                let mut want = 0.0;
                for (i, w) in k.iter().enumerate() {
                    if let Some(v) = (s + i).checked_sub(r).and_then(|j| x.get(j)) {
                        want += w * v;
                    }
                }
                assert_eq!(g.to_bits(), want.to_bits(), "n {n}, sigma {sigma}, state {s}");
            }
        }
    }

    #[test]
    fn vector_and_portable_lanes_agree_bit_for_bit() {
        let k = kernel(2.7, 1.0);
        let x: Vec<f64> = (0..k.len() + LANES - 1).map(|i| ((i * 31) % 17) as f64 / 17.0 + 1e-9 * i as f64).collect();
        let (fast, portable) = (weighted_lanes(&k, &x), weighted_lanes_portable(&k, &x));
        assert_eq!(fast.map(f64::to_bits), portable.map(f64::to_bits));
    }

    #[test]
    fn bridges_a_gap_linearly_and_widens_there() {
        let mut centres: Vec<Option<f64>> = (0..40).map(|b| Some(0.005 + 0.0001 * b as f64)).collect();
        for c in centres.iter_mut().take(30).skip(10) {
            *c = None;
        }
        let model = TrackModel { step_sigma: 0.0003, weight: 1.0, not_visible: 0.01 };
        let t = track(&llr_for(&centres, 0.0005), &grid(), &model);
        for b in 0..40 {
            let truth = 0.005 + 0.0001 * b as f64;
            assert!((t.median[b] - truth).abs() < 5e-4, "band {b}: {} vs {truth}", t.median[b]);
        }
        assert!(t.sigma[20] > 2.0 * t.sigma[5], "{} {}", t.sigma[20], t.sigma[5]);
    }

    #[test]
    fn the_forward_pass_alone_gives_the_same_likelihood() {
        let centres: Vec<Option<f64>> = (0..50).map(|b| (b % 9 != 4).then_some(0.008 + 0.00005 * b as f64)).collect();
        let llr = llr_for(&centres, 0.0007);
        let model = TrackModel { step_sigma: 0.0, weight: 0.4, not_visible: 0.05 };
        let evidence = Evidence::new(&llr, &grid(), &model);
        for step in [0.00005, 0.0004, 0.003] {
            let full = track_evidence(&evidence, &grid(), step).log_likelihood;
            assert_eq!(full.to_bits(), log_likelihood(&evidence, &grid(), step).to_bits(), "step {step}");
        }
    }

    #[test]
    fn steps_sharing_a_kernel_share_a_pass_with_the_same_bits() {
        let centres: Vec<Option<f64>> = (0..50).map(|b| (b % 7 != 3).then_some(0.008 + 0.00004 * b as f64)).collect();
        let llr = llr_for(&centres, 0.0007);
        let model = TrackModel { step_sigma: 0.0, weight: 0.4, not_visible: 0.05 };
        let evidence = Evidence::new(&llr, &grid(), &model);
        // The first three are below a quarter of the grid step: one kernel.
        let q = grid().step;
        let steps = [0.01 * q, 0.05 * q, 0.2 * q, 0.3 * q, 1.5 * q, 6.0 * q];
        let all = log_likelihoods(&evidence, &grid(), &steps);
        for (&step, ll) in steps.iter().zip(&all) {
            let alone = forward(&evidence, &kernel(step, grid().step), |_, _| {});
            assert_eq!(ll.to_bits(), alone.to_bits(), "step {step}");
        }
        assert_eq!(all[0].to_bits(), all[2].to_bits());
        assert_ne!(all[2].to_bits(), all[3].to_bits());
    }

    #[test]
    fn data_prefer_their_own_smoothness() {
        // A straight groove: a stiff prior explains it better than a loose one.
        let centres: Vec<Option<f64>> = (0..60).map(|_| Some(0.01)).collect();
        let llr = llr_for(&centres, 0.001);
        let run = |step| track(&llr, &grid(), &TrackModel { step_sigma: step, weight: 1.0, not_visible: 0.01 });
        assert!(run(0.0001).log_likelihood > run(0.002).log_likelihood);
    }
}
