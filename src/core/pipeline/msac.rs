//! MSAC line fitting (Torr & Zisserman 2000): RANSAC whose hypotheses are scored by the
//! truncated quadratic cost sum(min(r^2, T^2)) instead of the inlier count, so among
//! hypotheses with equal support the one that fits its inliers tighter wins.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// A line v = slope * u + intercept (interlayers are near-horizontal, so this form is safe).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Line {
    pub slope: f64,
    pub intercept: f64,
}

impl Line {
    pub fn at(&self, u: f64) -> f64 {
        self.slope * u + self.intercept
    }

    /// Perpendicular distance of a point to the line.
    pub fn distance(&self, p: [f64; 2]) -> f64 {
        (self.at(p[0]) - p[1]).abs() / (1.0 + self.slope * self.slope).sqrt()
    }

    fn through(a: [f64; 2], b: [f64; 2]) -> Option<Self> {
        let du = b[0] - a[0];
        if du.abs() < 1e-12 {
            return None;
        }
        let slope = (b[1] - a[1]) / du;
        Some(Self { slope, intercept: a[1] - slope * a[0] })
    }
}

/// The MSAC cost of a line over points.
pub fn msac_cost(line: &Line, points: &[[f64; 2]], threshold: f64) -> f64 {
    let t2 = threshold * threshold;
    points.iter().map(|p| line.distance(*p).powi(2).min(t2)).sum()
}

/// Ordinary least squares v on u; None when the u values do not spread.
pub fn least_squares(points: &[[f64; 2]]) -> Option<Line> {
    let n = points.len() as f64;
    if points.len() < 2 {
        return None;
    }
    let mu = points.iter().map(|p| p[0]).sum::<f64>() / n;
    let mv = points.iter().map(|p| p[1]).sum::<f64>() / n;
    let (mut suu, mut suv) = (0.0, 0.0);
    for p in points {
        suu += (p[0] - mu) * (p[0] - mu);
        suv += (p[0] - mu) * (p[1] - mv);
    }
    if suu < 1e-18 {
        return None;
    }
    let slope = suv / suu;
    Some(Line { slope, intercept: mv - slope * mu })
}

#[derive(Clone, Debug, PartialEq)]
pub struct Fit {
    pub line: Line,
    pub inliers: Vec<usize>,
    pub cost: f64,
}

/// Fits a line by MSAC: `iterations` two-point hypotheses (slopes beyond `max_slope` are not
/// interlayers and are skipped), the cheapest refined by least squares on its inliers.
pub fn fit_line(points: &[[f64; 2]], threshold: f64, iterations: u32, max_slope: f64, seed: u64) -> Option<Fit> {
    if points.len() < 2 {
        return None;
    }
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut best: Option<(Line, f64)> = None;
    for _ in 0..iterations {
        let i = rng.random_range(0..points.len());
        let j = rng.random_range(0..points.len());
        let Some(line) = Line::through(points[i], points[j]) else { continue };
        if line.slope.abs() > max_slope {
            continue;
        }
        let cost = msac_cost(&line, points, threshold);
        if best.is_none_or(|(_, c)| cost < c) {
            best = Some((line, cost));
        }
    }
    let (mut line, _) = best?;
    // Two refinement rounds: least squares on the inliers, then inliers of the refined line.
    for _ in 0..2 {
        let inliers: Vec<[f64; 2]> = points.iter().copied().filter(|p| line.distance(*p) < threshold).collect();
        match least_squares(&inliers) {
            Some(refined) if refined.slope.abs() <= max_slope => line = refined,
            _ => break,
        }
    }
    let inliers: Vec<usize> = (0..points.len()).filter(|&k| line.distance(points[k]) < threshold).collect();
    let cost = msac_cost(&line, points, threshold);
    Some(Fit { line, inliers, cost })
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::Rng;

    fn noisy_line(seed: u64, n: usize, outliers: usize) -> (Line, Vec<[f64; 2]>) {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let truth = Line { slope: rng.random_range(-0.05..0.05), intercept: rng.random_range(0.1..0.2) };
        let mut pts: Vec<[f64; 2]> = (0..n)
            .map(|_| {
                let u = rng.random_range(0.0..0.43);
                [u, truth.at(u) + rng.random_range(-0.0005..0.0005)]
            })
            .collect();
        for _ in 0..outliers {
            pts.push([rng.random_range(0.0..0.43), rng.random_range(0.08..0.22)]);
        }
        (truth, pts)
    }

    /// The naive reference: every pair of points is a hypothesis.
    fn exhaustive_best_cost(points: &[[f64; 2]], threshold: f64, max_slope: f64) -> f64 {
        let mut best = f64::INFINITY;
        for a in points {
            for b in points {
                if let Some(l) = Line::through(*a, *b) {
                    if l.slope.abs() <= max_slope {
                        best = best.min(msac_cost(&l, points, threshold));
                    }
                }
            }
        }
        best
    }

    #[test]
    fn recovers_line_among_outliers() {
        for seed in 0..20 {
            let (truth, pts) = noisy_line(seed, 200, 150);
            let fit = fit_line(&pts, 0.002, 300, 0.3, seed).expect("fit");
            for u in [0.0, 0.2, 0.43] {
                assert!((fit.line.at(u) - truth.at(u)).abs() < 0.001, "seed {seed} u {u}");
            }
            assert!(fit.inliers.len() >= 200);
        }
    }

    #[test]
    fn msac_matches_exhaustive_reference_cost() {
        for seed in 0..5 {
            let (_, pts) = noisy_line(100 + seed, 60, 40);
            let fit = fit_line(&pts, 0.002, 500, 0.3, seed).expect("fit");
            let reference = exhaustive_best_cost(&pts, 0.002, 0.3);
            // Least-squares refinement may only improve on the best sampled hypothesis; random
            // sampling must come within 10 % of the exhaustive optimum.
            assert!(fit.cost <= reference * 1.1 + 1e-12, "seed {seed}: {} vs {}", fit.cost, reference);
        }
    }

    #[test]
    fn msac_prefers_tighter_fit_over_equal_count() {
        // Two parallel bands with equal counts; the tight one must win under MSAC's cost.
        let mut pts = Vec::new();
        for k in 0..100 {
            let u = k as f64 * 0.004;
            pts.push([u, 0.1 + if k % 2 == 0 { 0.0001 } else { -0.0001 }]);
            pts.push([u, 0.105 + if k % 2 == 0 { 0.0015 } else { -0.0015 }]);
        }
        let fit = fit_line(&pts, 0.002, 400, 0.3, 7).expect("fit");
        assert!((fit.line.at(0.2) - 0.1).abs() < 0.0005, "{:?}", fit.line);
    }

    #[test]
    fn degenerate_inputs_give_none() {
        assert!(fit_line(&[], 0.002, 10, 0.3, 1).is_none());
        assert!(fit_line(&[[0.1, 0.1]], 0.002, 10, 0.3, 1).is_none());
        assert!(fit_line(&[[0.1, 0.1], [0.1, 0.2]], 0.002, 10, 0.3, 1).is_none());
    }
}
