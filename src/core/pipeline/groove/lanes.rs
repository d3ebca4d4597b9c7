//! The matched filter's inner loops for four neighbouring states at once: the sums over a
//! window of `w[i] x[i + l]` and friends for lanes `l` in 0..4. Written out with AVX2 vectors
//! where the CPU has them (the portable build targets SSE2 only, and the compiler leaves these
//! four-lane reductions scalar); AVX2 without FMA, so every lane's products and sums round
//! exactly as the portable code's, term by term in increasing `i`.

use super::Sums;

/// States computed together (one vector register of f64 on AVX2).
pub(super) const LANES: usize = 4;

/// Rows of one band as the lane kernels read them: the whitened value (0 where none), and
/// whether the row counts as coverage (has a value) and as evidence (has a measured value).
pub(super) struct Rows {
    pub x: Vec<f64>,
    pub cover: Vec<f64>,
    pub evidence: Vec<f64>,
}

impl Rows {
    pub fn new(whitened: &[f64], bridged: &[bool]) -> Self {
        let n = whitened.len();
        let (mut x, mut cover, mut evidence) = (Vec::with_capacity(n), Vec::with_capacity(n), Vec::with_capacity(n));
        for (r, &p) in whitened.iter().enumerate() {
            let finite = p.is_finite();
            x.push(if finite { p } else { 0.0 });
            cover.push(if finite { 1.0 } else { 0.0 });
            evidence.push(if finite && !bridged.get(r).copied().unwrap_or(false) { 1.0 } else { 0.0 });
        }
        Self { x, cover, evidence }
    }
}

/// Sum over i of `w[i] x[i + l]` and `w[i] x[i + l] g[i]`, for a window whose rows all count.
/// `x` holds at least `w.len() + LANES - 1` rows.
pub(super) fn clean(w: &[f64], g: &[f64], x: &[f64]) -> ([f64; LANES], [f64; LANES]) {
    assert!(g.len() == w.len() && x.len() + 1 >= w.len() + LANES, "rows for every lane");
    #[cfg(target_arch = "x86_64")]
    if std::is_x86_feature_detected!("avx2") {
        // SAFETY: AVX2 is available (checked just above) and the lengths were checked.
        return unsafe { clean_avx2(w, g, x) };
    }
    clean_portable(w, g, x)
}

fn clean_portable(w: &[f64], g: &[f64], x: &[f64]) -> ([f64; LANES], [f64; LANES]) {
    let (mut p, mut pg) = ([0.0; LANES], [0.0; LANES]);
    for (i, (&wi, &gi)) in w.iter().zip(g).enumerate() {
        for l in 0..LANES {
            let wp = wi * x[i + l];
            p[l] += wp;
            pg[l] += wp * gi;
        }
    }
    (p, pg)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn clean_avx2(w: &[f64], g: &[f64], x: &[f64]) -> ([f64; LANES], [f64; LANES]) {
    use std::arch::x86_64::*;
    let (mut p, mut pg) = (_mm256_setzero_pd(), _mm256_setzero_pd());
    for i in 0..w.len() {
        // SAFETY: i + LANES <= x.len(), checked by the caller.
        let xs = unsafe { _mm256_loadu_pd(x.as_ptr().add(i)) };
        let wp = _mm256_mul_pd(_mm256_set1_pd(w[i]), xs);
        p = _mm256_add_pd(p, wp);
        pg = _mm256_add_pd(pg, _mm256_mul_pd(wp, _mm256_set1_pd(g[i])));
    }
    let (mut po, mut pgo) = ([0.0; LANES], [0.0; LANES]);
    // SAFETY: both arrays hold LANES f64.
    unsafe {
        _mm256_storeu_pd(po.as_mut_ptr(), p);
        _mm256_storeu_pd(pgo.as_mut_ptr(), pg);
    }
    (po, pgo)
}

/// All the sums of [`Sums`] for a window with rows that do not count: each row's weight is
/// multiplied by its coverage or evidence flag (1 or 0), so a row that counts adds exactly
/// what the row-by-row sum adds and one that does not adds zero. `rows` start at the window's
/// first row and hold at least `w.len() + LANES - 1` of them.
pub(super) fn masked(w: &[f64], g: &[f64], rows: &Rows, start: usize) -> [Sums; LANES] {
    let end = start + w.len() + LANES - 1;
    assert!(g.len() == w.len() && end <= rows.x.len(), "rows for every lane");
    let (x, c, e) = (&rows.x[start..end], &rows.cover[start..end], &rows.evidence[start..end]);
    #[cfg(target_arch = "x86_64")]
    if std::is_x86_feature_detected!("avx2") {
        // SAFETY: AVX2 is available (checked just above) and the lengths were checked.
        return unsafe { masked_avx2(w, g, x, c, e) };
    }
    masked_portable(w, g, x, c, e)
}

fn masked_portable(w: &[f64], g: &[f64], x: &[f64], c: &[f64], e: &[f64]) -> [Sums; LANES] {
    let mut out = [Sums::default(); LANES];
    for (i, (&wi, &gi)) in w.iter().zip(g).enumerate() {
        for (l, s) in out.iter_mut().enumerate() {
            let wm = wi * e[i + l];
            s.coverage += wi * c[i + l];
            s.n += wm;
            s.p += wm * x[i + l];
            s.g += wm * gi;
            s.pg += wm * x[i + l] * gi;
            s.gg += wm * gi * gi;
        }
    }
    out
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn masked_avx2(w: &[f64], g: &[f64], x: &[f64], c: &[f64], e: &[f64]) -> [Sums; LANES] {
    use std::arch::x86_64::*;
    let z = _mm256_setzero_pd();
    let (mut cov, mut n, mut p, mut sg, mut pg, mut gg) = (z, z, z, z, z, z);
    for i in 0..w.len() {
        let (wi, gi) = (_mm256_set1_pd(w[i]), _mm256_set1_pd(g[i]));
        // SAFETY: i + LANES <= the slices' length, checked by the caller.
        let (xs, cs, es) = unsafe {
            (_mm256_loadu_pd(x.as_ptr().add(i)), _mm256_loadu_pd(c.as_ptr().add(i)), _mm256_loadu_pd(e.as_ptr().add(i)))
        };
        let wm = _mm256_mul_pd(wi, es);
        cov = _mm256_add_pd(cov, _mm256_mul_pd(wi, cs));
        n = _mm256_add_pd(n, wm);
        let wx = _mm256_mul_pd(wm, xs);
        p = _mm256_add_pd(p, wx);
        let wg = _mm256_mul_pd(wm, gi);
        sg = _mm256_add_pd(sg, wg);
        pg = _mm256_add_pd(pg, _mm256_mul_pd(wx, gi));
        gg = _mm256_add_pd(gg, _mm256_mul_pd(wg, gi));
    }
    let mut v = [[0.0; LANES]; 6];
    // SAFETY: every array holds LANES f64.
    unsafe {
        for (dst, src) in v.iter_mut().zip([cov, n, p, sg, pg, gg]) {
            _mm256_storeu_pd(dst.as_mut_ptr(), src);
        }
    }
    std::array::from_fn(|l| Sums { coverage: v[0][l], n: v[1][l], p: v[2][l], g: v[3][l], pg: v[4][l], gg: v[5][l] })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn vector_and_portable_kernels_agree_bit_for_bit() {
        let len = 37;
        let w: Vec<f64> = (0..len).map(|i| ((i as f64) * 0.31).sin().abs()).collect();
        let g: Vec<f64> = (0..len).map(|i| ((i as f64) * 0.17).cos() * 1e-3).collect();
        let whitened: Vec<f64> =
            (0..len + 10).map(|r| if r % 11 == 3 { f64::NAN } else { ((r as f64) * 0.7).sin() * 2e-3 }).collect();
        let bridged: Vec<bool> = (0..len + 10).map(|r| r % 7 == 5).collect();
        let rows = Rows::new(&whitened, &bridged);
        let end = 2 + len + LANES - 1;
        let (x, c, e) = (&rows.x[2..end], &rows.cover[2..end], &rows.evidence[2..end]);
        assert_eq!(masked(&w, &g, &rows, 2), masked_portable(&w, &g, x, c, e));
        assert_eq!(clean(&w, &g, &rows.x[2..]), clean_portable(&w, &g, &rows.x[2..]));
    }
}
