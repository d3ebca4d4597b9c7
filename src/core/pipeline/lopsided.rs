//! Lopsided grooves, judged over the whole wall. Where one flank of a groove is a stretched
//! copy of the other (a bead's rounded top under the next one's pressed underside), the beads
//! touch at the deepest point, not at the flanks' midpoint. One groove's deepest point is often
//! too flat, or too noisy, to place on its own; but the grooves of one wall are printed by the
//! same nozzle, material and spray angle, so their lopsidedness is alike, if not equal.
//!
//! So each groove's offset (deepest point minus flank midpoint) is taken as a draw around the
//! wall's own offset, with a spread between grooves that the data say (a random-effects model,
//! DerSimonian-Laird's moment estimate): where the grooves agree, each is placed by all of them;
//! where they differ, each by its own. Nothing here is tuned: the significance is
//! [`SIGNIFICANT`], each groove's noise comes from its template.

use crate::core::pipeline::groove::{DeepestPoint, SIGNIFICANT};

/// Fewest measured grooves from which the spread between grooves is estimated: below it each
/// groove stands alone. The uncertainty of the estimated spread, which each groove's variance
/// carries (see [`Wall::posterior`]), grows as 2 / (grooves - 3): with three it is unbounded.
const MIN_GROOVES: usize = 4;

/// Per groove, how far its interlayer moves from the flank midpoint and that move's 1-sigma,
/// where the lopsidedness stands [`SIGNIFICANT`] sigmas out of its noise; `None`
/// elsewhere (the flank midpoint stays, its shape sigma spanning the definitions).
/// `deepest[k]` is groove `k`'s deepest point, where it was measured
/// ([`crate::core::pipeline::groove::Template::deepest_offset`]). A groove judged alone has
/// its move debiased as the shape sigma is (`E[d²] = offset² + sigma²`); a pooled one is not,
/// its blend being shrunk towards the wall's mean already.
pub fn interlayer_shifts(deepest: &[Option<DeepestPoint>]) -> Vec<Option<(f64, f64)>> {
    let measured: Vec<(f64, f64)> =
        deepest.iter().flatten().filter(|&&p| usable(p)).map(|p| (p.offset, p.noise)).collect();
    let wall = Wall::of(&measured);
    deepest
        .iter()
        .map(|p| {
            let p = p.filter(|&p| usable(p))?;
            let (shift, var) = match &wall {
                Some(w) => w.posterior(p.offset, p.noise),
                None => {
                    let var = p.noise * p.noise;
                    (p.offset.signum() * (p.offset * p.offset - var).max(0.0).sqrt(), var)
                }
            };
            let sigma = var.sqrt();
            (shift.abs() > SIGNIFICANT * sigma).then_some((shift, sigma))
        })
        .collect()
}

fn usable(p: DeepestPoint) -> bool {
    p.offset.is_finite() && p.noise.is_finite() && p.noise > 0.0
}

/// The wall's lopsidedness: the mean offset, its variance, the variance of the grooves'
/// true offsets about it, and from how many grooves.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Wall {
    mean: f64,
    mean_var: f64,
    spread_var: f64,
    grooves: usize,
}

impl Wall {
    fn of(measured: &[(f64, f64)]) -> Option<Self> {
        if measured.len() < MIN_GROOVES {
            return None;
        }
        let weighted_mean = |w: &[f64]| {
            let sum: f64 = w.iter().sum();
            (measured.iter().zip(w).map(|((d, _), w)| w * d).sum::<f64>() / sum, sum)
        };
        let w: Vec<f64> = measured.iter().map(|(_, s)| 1.0 / (s * s)).collect();
        let (fixed, sw) = weighted_mean(&w);
        let q: f64 = measured.iter().zip(&w).map(|((d, _), w)| w * (d - fixed).powi(2)).sum();
        let sw2: f64 = w.iter().map(|w| w * w).sum();
        let spread_var = ((q - (measured.len() - 1) as f64) / (sw - sw2 / sw)).max(0.0);
        let w: Vec<f64> = measured.iter().map(|(_, s)| 1.0 / (s * s + spread_var)).collect();
        let (mean, sum) = weighted_mean(&w);
        // Noises so unequal that the moments cancel: no wall estimate, each groove alone.
        let wall = Self { mean, mean_var: 1.0 / sum, spread_var, grooves: measured.len() };
        [wall.mean, wall.mean_var, wall.spread_var].iter().all(|x| x.is_finite()).then_some(wall)
    }

    /// A groove's offset given its own measurement `d ± s` and the wall's: the precision-weighted
    /// blend, and its variance. That counts the wall mean's own uncertainty and, after Morris
    /// (1983, empirical Bayes), the uncertainty of the blend's weight, which comes from an
    /// estimated spread: about `2 / (grooves - 3)` of the weight squared, times how far the
    /// groove lies from the mean. Without that term a wall of ten grooves is placed within
    /// ±1 sigma for well under the 68 % it should be.
    fn posterior(&self, d: f64, s: f64) -> (f64, f64) {
        let s2 = s * s;
        let to_wall = s2 / (s2 + self.spread_var);
        let estimate = to_wall * self.mean + (1.0 - to_wall) * d;
        let weight_var = 2.0 / (self.grooves - 3) as f64 * to_wall * to_wall;
        (estimate, (1.0 - to_wall) * s2 + to_wall * to_wall * self.mean_var + weight_var * (d - self.mean).powi(2))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_distr::{Distribution, Normal};

    fn measured(offset: f64, noise: f64) -> Option<DeepestPoint> {
        Some(DeepestPoint { offset, noise })
    }

    #[test]
    fn grooves_alike_place_each_other() {
        // Twenty grooves 1.5 mm lopsided, each measured with a 1.2 mm noise: none stands out
        // alone (1.25 of its sigmas); together they place most, to well under that noise
        // (0.27 mm if the spread between grooves were known to be 0; it is estimated, and the
        // grooves far from the wall's mean carry that estimate's uncertainty).
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        let noise = Normal::new(0.0, 1.2e-3).expect("normal");
        let offsets: Vec<Option<DeepestPoint>> =
            (0..20).map(|_| measured(1.5e-3 + noise.sample(&mut rng), 1.2e-3)).collect();
        let shifts: Vec<(f64, f64)> = interlayer_shifts(&offsets).into_iter().flatten().collect();
        assert!(shifts.len() >= 14, "{shifts:?}");
        for &(shift, sigma) in &shifts {
            assert!((shift - 1.5e-3).abs() < 3.0 * sigma && sigma < 1.0e-3, "{shift} {sigma}");
        }
        let mean_error = shifts.iter().map(|s| (s.0 - 1.5e-3).abs()).sum::<f64>() / shifts.len() as f64;
        assert!(mean_error < 0.6e-3, "{mean_error}");
        // One groove alone says nothing.
        assert_eq!(interlayer_shifts(&offsets[..1]), vec![None]);
    }

    #[test]
    fn pooled_sigmas_cover_the_errors_they_claim() {
        // Walls of ten grooves whose true offsets scatter about the wall's own, each measured
        // with its noise: the blend's 2-sigma must cover about 95 % of its errors whatever the
        // spread between grooves against the noise. Where the grooves are all alike it covers
        // more (the spread, estimated, cannot be told from a small one); without the weight's
        // uncertainty it covers 85 % where the spread is near the noise.
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let unit = Normal::new(0.0, 1.0).expect("normal");
        for spread in [0.0, 0.3e-3, 0.8e-3, 2.0e-3] {
            let (mut one, mut two, mut n) = (0, 0, 0);
            for _ in 0..2000 {
                let noise: Vec<f64> = (0..10).map(|k| 0.5e-3 + 0.1e-3 * k as f64).collect();
                let truth: Vec<f64> = (0..10).map(|_| 1.5e-3 + spread * unit.sample(&mut rng)).collect();
                let seen: Vec<(f64, f64)> =
                    truth.iter().zip(&noise).map(|(t, s)| (t + s * unit.sample(&mut rng), *s)).collect();
                let wall = Wall::of(&seen).expect("ten grooves");
                for ((d, s), t) in seen.iter().zip(&truth) {
                    let (estimate, var) = wall.posterior(*d, *s);
                    let error = (estimate - t).abs();
                    one += usize::from(error <= var.sqrt());
                    two += usize::from(error <= 2.0 * var.sqrt());
                    n += 1;
                }
            }
            let (one, two) = (one as f64 / n as f64, two as f64 / n as f64);
            assert!((0.63..=0.9).contains(&one) && (0.91..=0.995).contains(&two), "spread {spread}: {one} {two}");
        }
    }

    #[test]
    fn noises_too_unequal_to_pool_leave_each_groove_alone() {
        let offsets = [measured(1e-3, 1e-3), measured(-1e-3, 1e-3), measured(5e-3, 1e-12)];
        let alone: Vec<Option<(f64, f64)>> = offsets.iter().map(|o| interlayer_shifts(&[*o])[0]).collect();
        assert_eq!(interlayer_shifts(&offsets), alone);
        assert!(alone[2].is_some());
    }

    #[test]
    fn mirror_image_grooves_stay_at_their_flanks() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(2);
        let noise = Normal::new(0.0, 0.8e-3).expect("normal");
        let mut moved = 0;
        for _ in 0..200 {
            let offsets: Vec<Option<DeepestPoint>> =
                (0..15).map(|_| measured(noise.sample(&mut rng), 0.8e-3)).collect();
            moved += interlayer_shifts(&offsets).iter().filter(|s| s.is_some()).count();
        }
        // About one wall in twenty by chance (its 15 grooves together), not more.
        assert!(moved <= 15 * 20, "{moved}");
    }

    #[test]
    fn grooves_that_differ_keep_their_own() {
        // Half the grooves 3 mm one way, half 3 mm the other, each known to 0.2 mm: the spread
        // between grooves is large, so each follows its own measurement.
        let offsets: Vec<Option<DeepestPoint>> =
            (0..10).map(|k| measured(if k % 2 == 0 { 3e-3 } else { -3e-3 }, 0.2e-3)).collect();
        for (o, s) in offsets.iter().zip(interlayer_shifts(&offsets)) {
            let (shift, sigma) = s.expect("significant alone");
            let d = o.expect("measured").offset;
            assert!((shift - d).abs() < 0.05e-3 && sigma < 0.25e-3, "{shift} {d} {sigma}");
        }
        // An unmeasured groove gets nothing; the others are unchanged by it.
        let mut with_gap = offsets.clone();
        with_gap.push(None);
        with_gap.push(measured(f64::NAN, 0.2e-3));
        let shifts = interlayer_shifts(&with_gap);
        assert_eq!(shifts[10..], [None, None]);
        assert_eq!(shifts[..10], interlayer_shifts(&offsets)[..]);
    }
}
