//! What the map's texture and noise look like, estimated from the residuals of the groove fit:
//! how strongly consecutive rows are correlated (an AR(2) model along v, used to whiten the
//! profiles before matching) and over how many bands the residuals stay correlated along u (so
//! that neighbouring bands are not counted as independent evidence).

/// Autocovariance at lags 0..=max_lag, pooled over sequences with NaN gaps (only pairs of
/// finite values count). Sequences are taken as zero-mean (they are fit residuals).
pub fn autocovariance<'a>(sequences: impl Iterator<Item = &'a [f64]>, max_lag: usize) -> Vec<f64> {
    let sequences: Vec<&[f64]> = sequences.collect();
    (0..=max_lag).map(|lag| lag_covariance(&sequences, lag)).collect()
}

/// The pooled autocovariance at one lag (see [`autocovariance`]).
fn lag_covariance(sequences: &[&[f64]], lag: usize) -> f64 {
    let (mut sum, mut count) = (0.0, 0usize);
    for s in sequences.iter().filter(|s| s.len() > lag) {
        for (a, b) in s.iter().zip(&s[lag..]) {
            if a.is_finite() && b.is_finite() {
                sum += a * b;
                count += 1;
            }
        }
    }
    if count > 0 {
        sum / count as f64
    } else {
        0.0
    }
}

/// [`integrated_correlation`] of the sequences' [`autocovariance`] up to `max_lag`, computing
/// only the lags it reads (up to the first autocorrelation that is not positive): the same
/// value, without the long tail of lags that a wide wall would otherwise cost.
pub fn integrated_correlation_of(sequences: &[&[f64]], max_lag: usize) -> f64 {
    let c0 = lag_covariance(sequences, 0);
    if c0.is_nan() || c0 <= 0.0 {
        return 1.0;
    }
    let mut sum = 0.0;
    for lag in 1..=max_lag {
        let r = lag_covariance(sequences, lag) / c0;
        if r <= 0.0 {
            break;
        }
        sum += r;
    }
    (1.0 + 2.0 * sum).max(1.0)
}

/// AR(2) coefficients by Yule-Walker from an autocovariance, kept inside the stationary region;
/// zero when the sequences carry no usable variance.
pub fn ar2(acov: &[f64]) -> [f64; 2] {
    let c0 = acov.first().copied().unwrap_or(0.0);
    if c0.is_nan() || c0 <= 0.0 || acov.len() < 3 {
        return [0.0, 0.0];
    }
    let (r1, r2) = (acov[1] / c0, acov[2] / c0);
    let det = 1.0 - r1 * r1;
    if det <= 1e-9 {
        return [r1.clamp(-0.99, 0.99), 0.0];
    }
    let phi1 = r1 * (1.0 - r2) / det;
    let phi2 = (r2 - r1 * r1) / det;
    // Stationarity triangle of AR(2): |phi2| < 1, phi2 + phi1 < 1, phi2 - phi1 < 1 (kept a
    // little inside so the whitening filter never divides by nothing).
    let phi2 = phi2.clamp(-0.98, 0.98);
    let phi1 = phi1.clamp(phi2 - 0.98, 0.98 - phi2);
    [phi1, phi2]
}

/// How many lags of a sequence carry the same information: 1 + 2 * sum of the autocorrelations
/// up to the first one that is not positive (Geyer's initial positive sequence), at least 1.
pub fn integrated_correlation(acov: &[f64]) -> f64 {
    let c0 = acov.first().copied().unwrap_or(0.0);
    if c0.is_nan() || c0 <= 0.0 {
        return 1.0;
    }
    let mut sum = 0.0;
    for c in &acov[1..] {
        let r = c / c0;
        if r <= 0.0 {
            break;
        }
        sum += r;
    }
    (1.0 + 2.0 * sum).max(1.0)
}

/// The upper median (the middle element, or the higher of the two middle ones), reordering
/// `values`; None when empty. The refinement's robust statistics take the element itself,
/// never an average of two, so that the same data give the same bits in any order.
pub fn upper_median(values: &mut [f64]) -> Option<f64> {
    if values.is_empty() {
        return None;
    }
    let mid = values.len() / 2;
    values.select_nth_unstable_by(mid, f64::total_cmp);
    Some(values[mid])
}

/// Robust variance of zero-mean residuals: the squared MAD-scale of the finite values (None
/// with fewer than eight; zero for residuals that are exactly zero).
pub fn robust_variance(values: impl Iterator<Item = f64>) -> Option<f64> {
    let mut abs: Vec<f64> = values.filter(|v| v.is_finite()).map(f64::abs).collect();
    if abs.len() < 8 {
        return None;
    }
    let mid = abs.len() / 2;
    abs.select_nth_unstable_by(mid, f64::total_cmp);
    // 1.4826 * MAD is the standard deviation of a Gaussian.
    let s = 1.4826 * abs[mid];
    Some(s * s)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    #[test]
    fn recovers_an_ar2_process() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let (p1, p2) = (1.2, -0.4);
        let mut x = vec![0.0f64; 20000];
        for i in 2..x.len() {
            let e: f64 = rng.random_range(-1.0..1.0);
            x[i] = p1 * x[i - 1] + p2 * x[i - 2] + e;
        }
        let acov = autocovariance(std::iter::once(&x[100..]), 4);
        let [a, b] = ar2(&acov);
        assert!((a - p1).abs() < 0.03 && (b - p2).abs() < 0.03, "{a} {b}");
        assert!(integrated_correlation(&acov) > 3.0);
    }

    #[test]
    fn lazy_integrated_correlation_equals_the_full_one() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let seqs: Vec<Vec<f64>> = (0..30)
            .map(|k| {
                let mut x = 0.0;
                (0..(40 + k * 7))
                    .map(|i| {
                        x = 0.8 * x + rng.random_range(-1.0..1.0);
                        if i % 11 == 3 {
                            f64::NAN
                        } else {
                            x
                        }
                    })
                    .collect()
            })
            .collect();
        let refs: Vec<&[f64]> = seqs.iter().map(Vec::as_slice).collect();
        for max_lag in [1, 5, 60, 400] {
            let full = integrated_correlation(&autocovariance(refs.iter().copied(), max_lag));
            let lazy = integrated_correlation_of(&refs, max_lag);
            assert_eq!(full.to_bits(), lazy.to_bits(), "max_lag {max_lag}: {full} vs {lazy}");
        }
        assert!(integrated_correlation_of(&refs, 60) > 3.0);
    }

    #[test]
    fn white_noise_is_independent() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(4);
        let x: Vec<f64> = (0..5000).map(|_| rng.random_range(-1.0..1.0)).collect();
        let acov = autocovariance(std::iter::once(x.as_slice()), 6);
        // Each sample autocorrelation of 5000 white samples has a standard deviation of 0.014;
        // up to six of them may add by chance.
        let tau = integrated_correlation(&acov);
        assert!(tau < 1.25, "{tau}");
        let [a, b] = ar2(&acov);
        assert!(a.abs() < 0.05 && b.abs() < 0.05);
        let v = robust_variance(x.iter().copied()).unwrap();
        // Uniform(-1, 1): variance 1/3; the MAD scale of a uniform is 0.74.
        assert!((v - 0.5 * 0.5 * 1.4826 * 1.4826).abs() < 0.05, "{v}");
        assert!(robust_variance([f64::NAN; 20].into_iter()).is_none());
    }
}
