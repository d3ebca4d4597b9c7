//! Edge-preserving smoothing of the deviation map (bilateral filter, Tomasi & Manduchi 1998).

use crate::core::pipeline::raster::DeviationImage;
use rayon::prelude::*;

/// One window offset with the log of its spatial weight.
#[derive(Clone, Copy, Debug)]
struct Tap {
    dx: usize,
    dy: usize,
    log_spatial: f32,
}

/// Bilateral filter; NaN pixels neither receive nor give weight (they stay NaN).
///
/// The window is the disc of radius `ceil(2 * sigma_space_px)`; each neighbour weighs
/// `exp(-r^2 / (2 sigma_s^2) - (d - d0)^2 / (2 sigma_r^2))`. The loops run over whole rows per
/// window offset so that they vectorize, with a NaN frame around the image instead of bounds
/// checks. A non-positive or non-finite sigma returns a copy.
pub fn bilateral(image: &DeviationImage, sigma_space_px: f32, sigma_range: f32) -> DeviationImage {
    let (w, h) = (image.width() as usize, image.height() as usize);
    let valid = |s: f32| s.is_finite() && s > 0.0;
    if !valid(sigma_space_px) || !valid(sigma_range) || w == 0 || h == 0 {
        return image.clone();
    }
    // A window larger than the image adds only NaN frame.
    let r = ((2.0 * sigma_space_px).ceil() as usize).min(w.max(h));
    let taps = disc_taps(r, sigma_space_px);
    let inv_two_sr2 = 1.0 / (2.0 * sigma_range * sigma_range);

    let pw = w + 2 * r;
    let mut padded = vec![f32::NAN; pw * (h + 2 * r)];
    for (src, dst) in image.as_raw().chunks_exact(w).zip(padded[r * pw..].chunks_exact_mut(pw)) {
        dst[r..r + w].copy_from_slice(src);
    }

    let mut out = image.clone();
    out.par_chunks_mut(w).enumerate().for_each_init(
        || (vec![0f32; w], vec![0f32; w]),
        |(sum_w, sum_dv), (y, out_row)| {
            let center = &padded[(y + r) * pw + r..][..w];
            let window = Window { padded: &padded, stride: pw, taps: &taps, inv_two_sr2 };
            sum_rows(&window, y, center, sum_w, sum_dv);
            for (((o, &c), &sw), &sdv) in out_row.iter_mut().zip(center).zip(sum_w.iter()).zip(sum_dv.iter()) {
                // The centre tap (weight 1) keeps sw >= 1 wherever c is known.
                *o = if c.is_nan() { f32::NAN } else { c + sdv / sw };
            }
        },
    );
    out
}

/// Offsets of the disc of radius `r` (into the padded image, so always non-negative).
fn disc_taps(r: usize, sigma: f32) -> Vec<Tap> {
    let ri = r as i64;
    let inv_two_ss2 = 1.0 / (2.0 * sigma as f64 * sigma as f64);
    let mut taps = Vec::new();
    for dy in -ri..=ri {
        for dx in -ri..=ri {
            let d2 = dx * dx + dy * dy;
            if d2 <= ri * ri {
                let log_spatial = (-(d2 as f64) * inv_two_ss2) as f32;
                taps.push(Tap { dx: (dx + ri) as usize, dy: (dy + ri) as usize, log_spatial });
            }
        }
    }
    taps
}

/// What every row needs to sum its window.
struct Window<'a> {
    padded: &'a [f32],
    stride: usize,
    taps: &'a [Tap],
    inv_two_sr2: f32,
}

/// Sums weights and weighted differences of output row `y` over the window, 8 lanes wide with
/// fused multiply-adds where the CPU has AVX2 and FMA (the portable build targets SSE2 only).
fn sum_rows(win: &Window<'_>, y: usize, center: &[f32], sw: &mut [f32], sdv: &mut [f32]) {
    #[cfg(target_arch = "x86_64")]
    if std::is_x86_feature_detected!("avx2") && std::is_x86_feature_detected!("fma") {
        // SAFETY: the CPU supports AVX2 and FMA, checked just above; the function has no other
        // requirement.
        unsafe { sum_rows_avx2(win, y, center, sw, sdv) };
        return;
    }
    sum_rows_portable::<false>(win, y, center, sw, sdv);
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn sum_rows_avx2(win: &Window<'_>, y: usize, center: &[f32], sw: &mut [f32], sdv: &mut [f32]) {
    sum_rows_portable::<true>(win, y, center, sw, sdv);
}

/// `FUSED`: multiply-adds as one instruction (only where the CPU has FMA: elsewhere `mul_add`
/// is a library call per element).
#[inline(always)]
fn sum_rows_portable<const FUSED: bool>(win: &Window<'_>, y: usize, center: &[f32], sw: &mut [f32], sdv: &mut [f32]) {
    sw.fill(0.0);
    sdv.fill(0.0);
    let w = center.len();
    for tap in win.taps {
        let neighbour = &win.padded[(y + tap.dy) * win.stride + tap.dx..][..w];
        accumulate::<FUSED>(center, neighbour, tap.log_spatial, win.inv_two_sr2, sw, sdv);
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

/// Adds one window offset's weights and weighted differences for a whole row.
#[inline(always)]
fn accumulate<const FUSED: bool>(
    center: &[f32],
    neighbour: &[f32],
    log_spatial: f32,
    inv_two_sr2: f32,
    sw: &mut [f32],
    sdv: &mut [f32],
) {
    for (((&c, &n), w), dv) in center.iter().zip(neighbour).zip(sw.iter_mut()).zip(sdv.iter_mut()) {
        let diff = n - c;
        let known = !diff.is_nan();
        let diff = if known { diff } else { 0.0 };
        let weight = exp_neg::<FUSED>(mul_add::<FUSED>(-diff * diff, inv_two_sr2, log_spatial));
        let weight = if known { weight } else { 0.0 };
        *w += weight;
        *dv = mul_add::<FUSED>(weight, diff, *dv);
    }
}

/// exp(x) for x <= 0 (clamped below at -87, where it is ~1e-38), relative error below 1e-6 + 1e-7 |x| (mostly the f32 rounding of x * log2 e).
/// Branch-free so the row loops vectorize; std's exp is a libm call per element.
#[inline(always)]
fn exp_neg<const FUSED: bool>(x: f32) -> f32 {
    const LOG2E: f32 = std::f32::consts::LOG2_E;
    // Adding 1.5 * 2^23 rounds to the nearest integer, which then sits in the low mantissa bits.
    const ROUND: f32 = 12_582_912.0;
    let x = if x > -87.0 { x } else { -87.0 };
    let t = x * LOG2E;
    let shifted = t + ROUND;
    let n = shifted - ROUND;
    let f = t - n; // in [-0.5, 0.5]
    let int = (shifted.to_bits() as i32).wrapping_sub(ROUND.to_bits() as i32);
    // 2^f by its Taylor series in f * ln 2, to degree 6.
    let g = f * std::f32::consts::LN_2;
    let m = mul_add::<FUSED>;
    let p = m(g, m(g, m(g, m(g, m(g, m(g, 1.0 / 720.0, 1.0 / 120.0), 1.0 / 24.0), 1.0 / 6.0), 0.5), 1.0), 1.0);
    p * f32::from_bits((int.wrapping_add(127) as u32) << 23)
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
    fn exp_neg_is_accurate() {
        for i in 0..=86_000 {
            let x = -(i as f32) * 1e-3;
            for got in [exp_neg::<false>(x), exp_neg::<true>(x)] {
                let (got, want) = (got as f64, (x as f64).exp());
                assert!(((got - want) / want).abs() < 1e-6 + 1e-7 * x.abs() as f64, "exp({x}) = {got}, want {want}");
            }
        }
        assert!(exp_neg::<false>(-1e30) >= 0.0 && exp_neg::<false>(-1e30) < 1e-37);
        assert!(exp_neg::<true>(f32::NEG_INFINITY) < 1e-37);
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

    #[test]
    fn dispatched_rows_match_portable_rows() {
        let mut rng = ChaCha8Rng::seed_from_u64(8);
        let (w, r) = (37usize, 3usize);
        let padded: Vec<f32> = (0..(w + 2 * r) * (2 * r + 1))
            .map(|_| if rng.random_bool(0.1) { f32::NAN } else { rng.random_range(-0.01..0.01) })
            .collect();
        let taps = disc_taps(r, 1.4);
        let win = Window { padded: &padded, stride: w + 2 * r, taps: &taps, inv_two_sr2: 1.0 / (2.0 * 0.002 * 0.002) };
        let center = &padded[r * (w + 2 * r) + r..][..w];
        let (mut a, mut b, mut c, mut d) = (vec![0.0; w], vec![0.0; w], vec![0.0; w], vec![0.0; w]);
        sum_rows(&win, 0, center, &mut a, &mut b);
        sum_rows_portable::<false>(&win, 0, center, &mut c, &mut d);
        // Fused multiply-adds round once where the portable code rounds twice.
        for (fast, portable) in a.iter().zip(&c).chain(b.iter().zip(&d)) {
            assert!((fast - portable).abs() <= 1e-5 * portable.abs().max(1e-6), "{fast} vs {portable}");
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

    /// Not a test of speed (no assertion): prints the time on a realistic map, for tuning.
    #[test]
    #[ignore]
    fn timing_2000x1700() {
        let mut rng = ChaCha8Rng::seed_from_u64(2);
        let img = random_map(&mut rng, 2000, 1700, 0.01);
        let t = std::time::Instant::now();
        let out = bilateral(&img, 3.0, 0.002);
        eprintln!("bilateral 2000x1700 sigma 3 px: {:?} ({})", t.elapsed(), out.get_pixel(5, 5)[0]);
    }
}
