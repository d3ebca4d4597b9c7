//! Edge-preserving smoothing of the deviation map (bilateral filter, Tomasi & Manduchi 1998).

use crate::core::pipeline::raster::DeviationImage;
use rayon::prelude::*;

/// One window offset with the base-2 log of its spatial weight.
#[derive(Clone, Copy, Debug)]
struct Tap {
    dx: usize,
    dy: usize,
    log2_spatial: f32,
}

/// Bilateral filter; NaN pixels neither receive nor give weight (they stay NaN).
///
/// The window is the disc of radius `ceil(2 * sigma_space_px)`; each neighbour weighs
/// `exp(-r^2 / (2 sigma_s^2) - (d - d0)^2 / (2 sigma_r^2))`. A non-positive or non-finite sigma
/// returns a copy.
///
/// The weight of a pixel pair is symmetric, so each is computed once, for the half of the disc
/// that lies below (or to the right, on the same row), and added to both pixels' sums: half the
/// exponentials, which dominate the cost. The loops run over whole rows per window offset so
/// that they vectorize, with a NaN frame around the image instead of bounds checks. Blocks of
/// rows run in parallel, each recomputing the pairs that reach into it from the `r` rows above
/// (a few per cent of the work), so no block waits for or writes into another.
pub fn bilateral(image: &DeviationImage, sigma_space_px: f32, sigma_range: f32) -> DeviationImage {
    bilateral_blocked(image, sigma_space_px, sigma_range, None)
}

/// [`bilateral`] in blocks of `rows_per_block` rows, or of [`block_rows`] if `None`.
fn bilateral_blocked(
    image: &DeviationImage,
    sigma_space_px: f32,
    sigma_range: f32,
    rows_per_block: Option<usize>,
) -> DeviationImage {
    let (w, h) = (image.width() as usize, image.height() as usize);
    let valid = |s: f32| s.is_finite() && s > 0.0;
    if !valid(sigma_space_px) || !valid(sigma_range) || w == 0 || h == 0 {
        return image.clone();
    }
    // A window larger than the image adds only NaN frame.
    let r = ((2.0 * sigma_space_px).ceil() as usize).min(w.max(h));
    let taps = half_disc_taps(r, sigma_space_px);
    let pw = w + 2 * r;
    let mut padded = vec![f32::NAN; pw * (h + 2 * r)];
    for (src, dst) in image.as_raw().chunks_exact(w).zip(padded[r * pw..].chunks_exact_mut(pw)) {
        dst[r..r + w].copy_from_slice(src);
    }
    let filter = Filter {
        padded: &padded,
        stride: pw,
        width: w,
        radius: r,
        taps: &taps,
        log2_range: range_log2_factor(sigma_range),
    };

    let block = rows_per_block.unwrap_or_else(|| block_rows(h, r, rayon::current_num_threads())).max(1);
    let mut out = image.clone();
    out.par_chunks_mut(block * w).enumerate().for_each(|(b, rows)| filter.block(b * block, rows));
    out
}

/// Rows per parallel block: a multiple of the thread count of blocks, so they share out
/// evenly, each at least eight windows tall, so the pairs it recomputes above itself stay a few
/// per cent of its work. An image too small for that is one block.
fn block_rows(h: usize, r: usize, threads: usize) -> usize {
    let threads = threads.max(1);
    let blocks = (h / min_block_rows(r) / threads * threads).max(1);
    h.div_ceil(blocks)
}

fn min_block_rows(r: usize) -> usize {
    (8 * r).max(32)
}

/// Offsets of the half disc of radius `r` that pairs each pixel with the neighbours after it
/// in row-major order: `dy > 0`, or `dy == 0` and `dx > 0` (the centre is left out: its
/// weight is 1). `dx` indexes the padded image (`0..=2r`, the pixel itself at `r`).
fn half_disc_taps(r: usize, sigma: f32) -> Vec<Tap> {
    let ri = r as i64;
    let inv_two_ss2 = 1.0 / (2.0 * sigma as f64 * sigma as f64);
    let mut taps = Vec::new();
    for dy in 0..=ri {
        for dx in -ri..=ri {
            let d2 = dx * dx + dy * dy;
            if (dy > 0 || dx > 0) && d2 <= ri * ri {
                let log2_spatial = (-(d2 as f64) * inv_two_ss2 * std::f64::consts::LOG2_E) as f32;
                taps.push(Tap { dx: (dx + ri) as usize, dy: dy as usize, log2_spatial });
            }
        }
    }
    taps
}

/// Running sums of one row: weights and weighted differences, indexed like the padded image's
/// columns (a neighbour's column can reach `r` past either side).
#[derive(Clone, Debug)]
struct Sums {
    weight: Vec<f32>,
    weighted_diff: Vec<f32>,
}

impl Sums {
    fn new(len: usize) -> Self {
        Self { weight: vec![0.0; len], weighted_diff: vec![0.0; len] }
    }

    /// Back to just the centre tap: weight 1 (exp 0), no difference.
    fn reset(&mut self) {
        self.weight.fill(1.0);
        self.weighted_diff.fill(0.0);
    }
}

/// The two distinct rows `a` and `b` of `rows`, both mutable.
fn two_rows(rows: &mut [Sums], a: usize, b: usize) -> (&mut Sums, &mut Sums) {
    debug_assert_ne!(a, b);
    if a < b {
        let (lo, hi) = rows.split_at_mut(b);
        (&mut lo[a], &mut hi[0])
    } else {
        let (lo, hi) = rows.split_at_mut(a);
        (&mut hi[0], &mut lo[b])
    }
}

/// What every block needs to filter its rows.
struct Filter<'a> {
    padded: &'a [f32],
    stride: usize,
    width: usize,
    radius: usize,
    taps: &'a [Tap],
    /// `-log2(e) / (2 sigma_r^2)`: times the squared difference, the base-2 log of the range
    /// weight.
    log2_range: f32,
}

impl Filter<'_> {
    /// Image row `y` of the padded image from padded column `x`, one image width long.
    fn row(&self, y: usize, x: usize) -> &[f32] {
        &self.padded[(y + self.radius) * self.stride + x..][..self.width]
    }

    /// Filters image rows `y0..` into `out` (whole rows) with fused multiply-adds, 16 lanes
    /// wide where the CPU has AVX-512, 8 where it has AVX2 and FMA (the portable build targets
    /// SSE2 only). Every lane does the same operations in the same order, so the widths give
    /// the same bits.
    fn block(&self, y0: usize, out: &mut [f32]) {
        #[cfg(target_arch = "x86_64")]
        if std::is_x86_feature_detected!("avx512f")
            && std::is_x86_feature_detected!("avx2")
            && std::is_x86_feature_detected!("fma")
        {
            // SAFETY: the CPU supports AVX-512F, AVX2 and FMA, checked just above; the function
            // has no other requirement.
            unsafe { self.block_avx512(y0, out) };
            return;
        }
        #[cfg(target_arch = "x86_64")]
        if std::is_x86_feature_detected!("avx2") && std::is_x86_feature_detected!("fma") {
            // SAFETY: the CPU supports AVX2 and FMA, checked just above; the function has no
            // other requirement.
            unsafe { self.block_avx2(y0, out) };
            return;
        }
        self.block_portable::<false>(y0, out);
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    fn block_avx2(&self, y0: usize, out: &mut [f32]) {
        self.block_portable::<true>(y0, out);
    }

    /// The row loops in 512-bit vectors: a third less time than AVX2 on the 2000 x 1200 map of
    /// `bench speed` (BENCHMARKS.md).
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx512f,avx2,fma")]
    fn block_avx512(&self, y0: usize, out: &mut [f32]) {
        self.block_portable::<true>(y0, out);
    }

    /// Sweeps the source rows from `r` above the block to its last row, keeping the sums of the
    /// `r + 1` rows a source row's pairs reach in a ring. A row's sums are complete once it has
    /// been the source (every pair that reaches it from above came first), so it is written out
    /// then and its slot reused for the row `r + 1` below. Pairs that end above the block are
    /// skipped; those below it only serve the source row.
    ///
    /// `FUSED`: multiply-adds as one instruction (only where the CPU has FMA: elsewhere
    /// `mul_add` is a library call per element).
    #[inline(always)]
    fn block_portable<const FUSED: bool>(&self, y0: usize, out: &mut [f32]) {
        let (w, r) = (self.width, self.radius);
        let y1 = y0 + out.len() / w;
        let slots = r + 1;
        let mut ring = vec![Sums::new(self.stride); slots];
        ring.iter_mut().for_each(Sums::reset);
        let mut same_row = Sums::new(w);
        for y in y0.saturating_sub(r)..y1 {
            let center = self.row(y, r);
            for tap in self.taps.iter().filter(|t| y + t.dy >= y0) {
                let neighbour = self.row(y + tap.dy, tap.dx);
                let weigh = Weigh { center, neighbour, log2_spatial: tap.log2_spatial, log2_range: self.log2_range };
                if tap.dy == 0 {
                    let sums = &mut ring[y % slots];
                    weigh.add_to_row::<FUSED>(sums, r, tap.dx, &mut same_row);
                } else {
                    let (p, q) = two_rows(&mut ring, y % slots, (y + tap.dy) % slots);
                    weigh.add_to_rows::<FUSED>(p, r, q, tap.dx);
                }
            }
            let sums = &mut ring[y % slots];
            if y >= y0 {
                let out_row = &mut out[(y - y0) * w..][..w];
                let (sw, sdv) = (&sums.weight[r..r + w], &sums.weighted_diff[r..r + w]);
                for (((o, &c), &sw), &sdv) in out_row.iter_mut().zip(center).zip(sw).zip(sdv) {
                    // The centre tap (weight 1) keeps sw >= 1 wherever c is known.
                    *o = if c.is_nan() { f32::NAN } else { c + sdv / sw };
                }
            }
            sums.reset();
        }
    }
}

/// One window offset over a whole row: each pixel of `center` against the pixel of
/// `neighbour` at the same index.
struct Weigh<'a> {
    center: &'a [f32],
    neighbour: &'a [f32],
    log2_spatial: f32,
    log2_range: f32,
}

impl Weigh<'_> {
    /// Adds each pair's weight and weighted difference to the centre's sums in `p` (from
    /// column `pc`) and to the neighbour's in `q` (from column `qc`, with the difference's
    /// sign turned).
    #[inline(always)]
    fn add_to_rows<const FUSED: bool>(&self, p: &mut Sums, pc: usize, q: &mut Sums, qc: usize) {
        let w = self.center.len();
        let (p_w, p_dv) = (&mut p.weight[pc..pc + w], &mut p.weighted_diff[pc..pc + w]);
        let (q_w, q_dv) = (&mut q.weight[qc..qc + w], &mut q.weighted_diff[qc..qc + w]);
        for i in 0..w {
            let (weight, diff) = self.pair::<FUSED>(i);
            p_w[i] += weight;
            p_dv[i] = mul_add::<FUSED>(weight, diff, p_dv[i]);
            q_w[i] += weight;
            q_dv[i] = mul_add::<FUSED>(-weight, diff, q_dv[i]);
        }
    }

    /// [`Self::add_to_rows`] for a neighbour on the centre's own row: `q` would overlap `p`
    /// within a vector's reach, so the neighbours' share goes through `scratch` and is added
    /// in a second pass.
    #[inline(always)]
    fn add_to_row<const FUSED: bool>(&self, sums: &mut Sums, pc: usize, qc: usize, scratch: &mut Sums) {
        let w = self.center.len();
        {
            let (p_w, p_dv) = (&mut sums.weight[pc..pc + w], &mut sums.weighted_diff[pc..pc + w]);
            let (s_w, s_dv) = (&mut scratch.weight[..w], &mut scratch.weighted_diff[..w]);
            for i in 0..w {
                let (weight, diff) = self.pair::<FUSED>(i);
                let weighted = weight * diff;
                p_w[i] += weight;
                p_dv[i] += weighted;
                s_w[i] = weight;
                s_dv[i] = weighted;
            }
        }
        let (q_w, q_dv) = (&mut sums.weight[qc..qc + w], &mut sums.weighted_diff[qc..qc + w]);
        for (((q_w, q_dv), &s_w), &s_dv) in q_w.iter_mut().zip(q_dv).zip(&scratch.weight).zip(&scratch.weighted_diff) {
            *q_w += s_w;
            *q_dv -= s_dv;
        }
    }

    /// Weight and difference (neighbour minus centre) of pair `i`; both 0 if either is NaN.
    #[inline(always)]
    fn pair<const FUSED: bool>(&self, i: usize) -> (f32, f32) {
        let diff = self.neighbour[i] - self.center[i];
        let known = !diff.is_nan();
        let diff = if known { diff } else { 0.0 };
        let weight = exp2_neg::<FUSED>(mul_add::<FUSED>(diff * diff, self.log2_range, self.log2_spatial));
        (if known { weight } else { 0.0 }, diff)
    }
}

/// `a * b + c`, fused when `FUSED`.
#[inline(always)]
fn mul_add<const FUSED: bool>(a: f32, b: f32, c: f32) -> f32 {
    if FUSED {
        a.mul_add(b, c)
    } else {
        a * b + c
    }
}

/// `-log2(e) / (2 sigma_r^2)`, the factor that turns a squared difference into the base-2 log
/// of its range weight (in f64, then rounded once).
fn range_log2_factor(sigma_range: f32) -> f32 {
    (-std::f64::consts::LOG2_E / (2.0 * sigma_range as f64 * sigma_range as f64)) as f32
}

/// 2^t for t <= 0 (clamped below at -125, where it is ~2e-38), relative error below 3e-7.
///
/// The weights' exponent is taken in base 2 (the factors folded into the taps and the range
/// factor), which saves the multiplication by log2(e) here. Branch-free so the row loops
/// vectorize; std's exp2 is a libm call per element.
#[inline(always)]
fn exp2_neg<const FUSED: bool>(t: f32) -> f32 {
    // Adding 1.5 * 2^23 rounds to the nearest integer, which then sits in the low mantissa bits.
    const ROUND: f32 = 12_582_912.0;
    // Minimax for 2^f on [-0.5, 0.5] in relative error (Remez, 7.5e-8 before f32 rounding;
    // Horner in f32 adds up to about 1.5e-7).
    const C: [f32; 6] = [1.000_000_1, 0.693_146_94, 0.240_221_2, 0.055_507_13, 0.009_675_541, 0.001_327_647_2];
    let t = if t > -125.0 { t } else { -125.0 };
    let shifted = t + ROUND;
    let n = shifted - ROUND;
    let f = t - n; // in [-0.5, 0.5], exact
    let int = (shifted.to_bits() as i32).wrapping_sub(ROUND.to_bits() as i32);
    let m = mul_add::<FUSED>;
    let p = m(f, m(f, m(f, m(f, m(f, C[5], C[4]), C[3]), C[2]), C[1]), C[0]);
    // Times 2^int by adding int to the exponent field (an integer add, not a multiply): p lies
    // in [0.70, 1.42], so for int >= -125 the result stays a normal number.
    f32::from_bits((p.to_bits() as i32).wrapping_add(int << 23) as u32)
}

#[cfg(test)]
mod tests {
    use super::*;
    use image::Luma;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// Textbook bilateral filter in f64 with std's exp and explicit bounds checks.
    fn naive(image: &DeviationImage, sigma_s: f64, sigma_r: f64) -> DeviationImage {
        let (w, h) = (image.width() as i64, image.height() as i64);
        let r = (2.0 * sigma_s).ceil() as i64;
        DeviationImage::from_fn(w as u32, h as u32, |x, y| {
            let c = image.get_pixel(x, y)[0] as f64;
            if c.is_nan() {
                return Luma([f32::NAN]);
            }
            let (mut sw, mut sv) = (0.0, 0.0);
            for dy in -r..=r {
                for dx in -r..=r {
                    let (nx, ny) = (x as i64 + dx, y as i64 + dy);
                    if dx * dx + dy * dy > r * r || nx < 0 || ny < 0 || nx >= w || ny >= h {
                        continue;
                    }
                    let n = image.get_pixel(nx as u32, ny as u32)[0] as f64;
                    if n.is_nan() {
                        continue;
                    }
                    let wgt = (-((dx * dx + dy * dy) as f64) / (2.0 * sigma_s * sigma_s)
                        - (n - c).powi(2) / (2.0 * sigma_r * sigma_r))
                        .exp();
                    sw += wgt;
                    sv += wgt * n;
                }
            }
            Luma([(sv / sw) as f32])
        })
    }

    fn random_map(rng: &mut ChaCha8Rng, w: u32, h: u32, nan_fraction: f64) -> DeviationImage {
        DeviationImage::from_fn(w, h, |_, y| {
            // Steps every 7 rows (filament-like) plus noise.
            let step = if (y / 7) % 2 == 0 { 0.004 } else { -0.003 };
            let v = step + rng.random_range(-0.002f32..0.002);
            Luma([if rng.random_bool(nan_fraction) { f32::NAN } else { v }])
        })
    }

    #[test]
    fn exp2_neg_is_accurate() {
        for i in 0..125_000 {
            let t = -(i as f32) * 1e-3;
            for got in [exp2_neg::<false>(t), exp2_neg::<true>(t)] {
                let (got, want) = (got as f64, (t as f64).exp2());
                assert!(((got - want) / want).abs() < 3e-7, "2^{t} = {got}, want {want}");
            }
        }
        assert!(exp2_neg::<false>(-1e30) >= 0.0 && exp2_neg::<false>(-1e30) < 1e-37);
        assert!(exp2_neg::<true>(f32::NEG_INFINITY) < 1e-37);
        assert!(exp2_neg::<true>(f32::NAN) < 1e-37);
    }

    #[test]
    fn pair_weights_are_accurate() {
        // The whole weight against f64: exp(-r^2 / (2 sigma_s^2) - d^2 / (2 sigma_r^2)). On top
        // of exp2_neg's 3e-7, the exponent is formed in f32 from the difference, its square,
        // the range factor and a fused add: four roundings of up to 6e-8 of it each, so up to
        // 2.5e-7 |x| (as before the base-2 exponent; it only matters for weights near 1, where
        // |x| is small).
        let (sigma_s, sigma_r) = (3.0f32, 0.002f32);
        let taps = half_disc_taps(6, sigma_s);
        let center = vec![0.001f32; 2000];
        let neighbour: Vec<f32> = (0..2000).map(|i| 0.001 + (i as f32 - 1000.0) * 2e-5).collect();
        for tap in &taps {
            let weigh = Weigh {
                center: &center,
                neighbour: &neighbour,
                log2_spatial: tap.log2_spatial,
                log2_range: range_log2_factor(sigma_r),
            };
            let (dx, dy) = (tap.dx as f64 - 6.0, tap.dy as f64);
            for i in 0..center.len() {
                let d = neighbour[i] as f64 - center[i] as f64;
                let x = -(dx * dx + dy * dy) / (2.0 * 9.0) - d * d / (2.0 * sigma_r as f64 * sigma_r as f64);
                if x < -87.0 {
                    continue;
                }
                for (got, got_d) in [weigh.pair::<false>(i), weigh.pair::<true>(i)] {
                    assert_eq!(got_d as f64, (neighbour[i] - center[i]) as f64);
                    let want = x.exp();
                    assert!(
                        ((got as f64 - want) / want).abs() < 3e-7 + 2.5e-7 * x.abs(),
                        "exp({x}) = {got}, want {want}"
                    );
                }
            }
        }
    }

    #[test]
    fn matches_naive_reference() {
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        for (w, h, sigma_s, sigma_r, nan) in
            [(40, 30, 1.5, 0.002, 0.0), (23, 17, 3.0, 0.001, 0.1), (5, 3, 4.0, 0.01, 0.3), (64, 9, 0.4, 0.003, 0.02)]
        {
            let img = random_map(&mut rng, w, h, nan);
            let fast = bilateral(&img, sigma_s, sigma_r);
            let slow = naive(&img, sigma_s as f64, sigma_r as f64);
            for (a, b) in fast.pixels().zip(slow.pixels()) {
                let (a, b) = (a[0], b[0]);
                assert_eq!(a.is_nan(), b.is_nan());
                if !a.is_nan() {
                    assert!((a - b).abs() < 1e-8, "{w}x{h} s={sigma_s}: {a} vs {b}");
                }
            }
        }
    }

    /// A padded `w` x `h` image of noise (a tenth NaN) for a window of radius `r`, and the taps
    /// of a spatial sigma `sigma_s`.
    fn noise_input(seed: u64, w: usize, h: usize, r: usize, sigma_s: f32) -> (Vec<f32>, Vec<Tap>) {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let padded = (0..(w + 2 * r) * (h + 2 * r))
            .map(|_| if rng.random_bool(0.1) { f32::NAN } else { rng.random_range(-0.01..0.01) })
            .collect();
        (padded, half_disc_taps(r, sigma_s))
    }

    fn filter<'a>(padded: &'a [f32], taps: &'a [Tap], w: usize, r: usize, sigma_r: f32) -> Filter<'a> {
        Filter { padded, stride: w + 2 * r, width: w, radius: r, taps, log2_range: range_log2_factor(sigma_r) }
    }

    #[test]
    fn dispatched_rows_match_portable_rows() {
        let (w, h, r) = (37usize, 11usize, 3usize);
        let (padded, taps) = noise_input(8, w, h, r, 1.4);
        let filter = filter(&padded, &taps, w, r, 0.002);
        // From row 4, so the block also recomputes the pairs reaching in from above.
        let (mut fast, mut portable) = (vec![0.0; w * (h - 4)], vec![0.0; w * (h - 4)]);
        filter.block(4, &mut fast);
        filter.block_portable::<false>(4, &mut portable);
        // Fused multiply-adds round once where the portable code rounds twice.
        for (fast, portable) in fast.iter().zip(&portable) {
            assert_eq!(fast.is_nan(), portable.is_nan());
            if !portable.is_nan() {
                assert!((fast - portable).abs() <= 1e-5 * portable.abs().max(1e-6), "{fast} vs {portable}");
            }
        }
    }

    #[test]
    fn vector_widths_give_the_same_bits() {
        #[cfg(target_arch = "x86_64")]
        {
            let fma = std::is_x86_feature_detected!("fma");
            if !(fma && std::is_x86_feature_detected!("avx512f") && std::is_x86_feature_detected!("avx2")) {
                eprintln!("this CPU lacks AVX-512F or AVX2: nothing to compare");
                return;
            }
            // Wider than a 16-lane vector and not a multiple of one, so both widths also run
            // their remainder loops.
            let (w, h, r) = (101usize, 23usize, 4usize);
            let (padded, taps) = noise_input(9, w, h, r, 1.9);
            let filter = filter(&padded, &taps, w, r, 0.003);
            let (mut wide, mut narrow) = (vec![0.0f32; w * (h - 5)], vec![0.0f32; w * (h - 5)]);
            // SAFETY: both features were detected above.
            unsafe {
                filter.block_avx512(5, &mut wide);
                filter.block_avx2(5, &mut narrow);
            }
            let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(&wide), bits(&narrow));
        }
    }

    #[test]
    fn blocks_of_any_height_give_the_same_bits() {
        // Every row sums the same pairs in the same order whichever block it falls in, so block
        // edges show up as any difference at all.
        let mut rng = ChaCha8Rng::seed_from_u64(12);
        for (w, h, sigma_s, nan) in [(31, 40, 2.0, 0.05), (9, 25, 1.2, 0.3), (20, 7, 3.0, 0.0)] {
            let img = random_map(&mut rng, w, h, nan);
            let whole = bilateral_blocked(&img, sigma_s, 0.002, Some(h as usize));
            for block in [1, 2, 3, 5, 6, 13] {
                let blocked = bilateral_blocked(&img, sigma_s, 0.002, Some(block));
                for (a, b) in blocked.pixels().zip(whole.pixels()) {
                    assert_eq!(a[0].to_bits(), b[0].to_bits(), "{w}x{h} blocks of {block}: {} vs {}", a[0], b[0]);
                }
            }
        }
    }

    #[test]
    fn block_heights_share_out_the_rows() {
        for (h, r, threads) in [(1, 6, 2), (95, 6, 2), (96, 6, 2), (430, 6, 2), (1700, 6, 2), (1685, 6, 3), (50, 40, 8)]
        {
            let block = block_rows(h, r, threads);
            let blocks = h.div_ceil(block);
            assert!(block <= h && block >= min_block_rows(r).min(h), "{h} rows, r {r}: block {block}");
            if h >= threads * min_block_rows(r) {
                assert!(blocks >= threads, "{h} rows, r {r}, {threads} threads: {blocks} blocks");
            }
        }
    }

    #[test]
    fn preserves_steps_and_smooths_noise() {
        let mut rng = ChaCha8Rng::seed_from_u64(9);
        let img = DeviationImage::from_fn(60, 60, |_, y| {
            Luma([if y < 30 { 0.0 } else { 0.01 } + rng.random_range(-0.0005f32..0.0005)])
        });
        let out = bilateral(&img, 3.0, 0.002);
        // Rows next to the 10 mm step keep their level (no blur across the edge)...
        for x in 0..60 {
            assert!(out.get_pixel(x, 29)[0].abs() < 0.0005);
            assert!((out.get_pixel(x, 30)[0] - 0.01).abs() < 0.0005);
        }
        // ...while the noise within each side shrinks.
        let spread = |im: &DeviationImage| {
            let row: Vec<f32> = (10..50).map(|x| im.get_pixel(x, 15)[0]).collect();
            row.iter().fold(f32::MIN, |a, &b| a.max(b)) - row.iter().fold(f32::MAX, |a, &b| a.min(b))
        };
        assert!(spread(&out) < 0.4 * spread(&img), "{} vs {}", spread(&out), spread(&img));
    }

    #[test]
    fn nan_stays_nan_and_gives_no_weight() {
        let mut img = DeviationImage::from_pixel(9, 9, Luma([0.001]));
        img.put_pixel(4, 4, Luma([f32::NAN]));
        let out = bilateral(&img, 2.0, 0.01);
        assert!(out.get_pixel(4, 4)[0].is_nan());
        assert!(out.pixels().filter(|p| !p[0].is_nan()).all(|p| (p[0] - 0.001).abs() < 1e-9));
    }

    #[test]
    fn zero_or_invalid_sigma_copies() {
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let img = random_map(&mut rng, 8, 8, 0.1);
        for (s, r) in [(0.0, 0.002), (f32::NAN, 0.002), (2.0, 0.0), (-1.0, 0.002)] {
            let out = bilateral(&img, s, r);
            assert!(out.pixels().zip(img.pixels()).all(|(a, b)| a[0].to_bits() == b[0].to_bits()));
        }
        assert_eq!(bilateral(&DeviationImage::new(0, 0), 2.0, 0.002).dimensions(), (0, 0));
    }

    /// Not a test of speed (no assertion): prints the times on a realistic map, for tuning. The
    /// machine is shared, so it runs several times and prints each, the fastest and the median.
    #[test]
    #[ignore]
    fn timing_2000x1700() {
        let mut rng = ChaCha8Rng::seed_from_u64(2);
        let img = random_map(&mut rng, 2000, 1700, 0.01);
        let mut ms: Vec<f64> = (0..7)
            .map(|_| {
                let t = std::time::Instant::now();
                let out = bilateral(&img, 3.0, 0.002);
                std::hint::black_box(out);
                t.elapsed().as_secs_f64() * 1e3
            })
            .collect();
        let runs = ms.iter().map(|t| format!("{t:.1}")).collect::<Vec<_>>().join(" ");
        ms.sort_by(f64::total_cmp);
        eprintln!("bilateral 2000x1700 sigma 3 px, ms: {runs}; min {:.1}, median {:.1}", ms[0], ms[3]);
    }
}
