//! Spray texture: two-octave value noise on the face, scaled to a given RMS.
//!
//! Value noise is evaluated from a hash of lattice coordinates, so it needs no memory and is
//! the same whichever thread or ray asks.

/// Weight of the finer octave (half the lattice spacing) relative to the coarse one.
const FINE_WEIGHT: f64 = 0.5;
/// Largest slope of the quintic fade 6t^5 - 15t^4 + 10t^3.
const FADE_MAX_SLOPE: f64 = 1.875;

#[derive(Clone, Debug)]
pub struct Texture {
    seed: u64,
    inv_cell_x: f64,
    inv_cell_z: f64,
    /// Multiplies the raw noise so that its RMS is the requested amplitude.
    scale: f64,
}

fn mix(mut h: u64) -> u64 {
    h ^= h >> 33;
    h = h.wrapping_mul(0xff51_afd7_ed55_8ccd);
    h ^= h >> 33;
    h = h.wrapping_mul(0xc4ce_b9fe_1a85_ec53);
    h ^ (h >> 33)
}

/// Uniform value in [-1, 1] at an integer lattice point.
fn lattice(seed: u64, ix: i64, iz: i64) -> f64 {
    let h = mix(seed ^ mix((ix as u64).wrapping_mul(0x9e37_79b9_7f4a_7c15) ^ (iz as u64)));
    (h >> 11) as f64 * (2.0 / (1u64 << 53) as f64) - 1.0
}

fn fade(t: f64) -> f64 {
    t * t * t * (t * (t * 6.0 - 15.0) + 10.0)
}

fn value_noise(seed: u64, x: f64, z: f64) -> f64 {
    let (fx, fz) = (x.floor(), z.floor());
    let (ix, iz) = (fx as i64, fz as i64);
    let (tx, tz) = (fade(x - fx), fade(z - fz));
    let a = lattice(seed, ix, iz);
    let b = lattice(seed, ix + 1, iz);
    let c = lattice(seed, ix, iz + 1);
    let d = lattice(seed, ix + 1, iz + 1);
    let bottom = a + tx * (b - a);
    let top = c + tx * (d - c);
    bottom + tz * (top - bottom)
}

impl Texture {
    /// `correlation` is the coarse lattice spacing across z (the autocorrelation is ~0 beyond
    /// it); along x the spacing is `correlation * aspect`.
    pub fn new(seed: u64, amplitude: f64, correlation: f64, aspect: f64) -> Self {
        let mut texture =
            Self { seed, inv_cell_x: 1.0 / (correlation * aspect), inv_cell_z: 1.0 / correlation, scale: 1.0 };
        // Normalise on a fixed pseudo-random sample of the field: deterministic for a seed.
        let samples = 4096;
        let span = 200.0 * correlation;
        let sum_sq: f64 = (0..samples)
            .map(|i| {
                let h = mix(seed.wrapping_add(i as u64));
                let x = (h & 0xffff_ffff) as f64 / u32::MAX as f64 * span;
                let z = (h >> 32) as f64 / u32::MAX as f64 * span;
                texture.raw(x, z).powi(2)
            })
            .sum();
        let rms = (sum_sq / samples as f64).sqrt();
        texture.scale = if rms > 0.0 { amplitude / rms } else { 0.0 };
        texture
    }

    fn raw(&self, x: f64, z: f64) -> f64 {
        let (u, v) = (x * self.inv_cell_x, z * self.inv_cell_z);
        value_noise(self.seed, u, v) + FINE_WEIGHT * value_noise(self.seed ^ 0x5bd1_e995, 2.0 * u, 2.0 * v)
    }

    /// Texture height at face point (x, z).
    pub fn at(&self, x: f64, z: f64) -> f64 {
        self.scale * self.raw(x, z)
    }

    /// Bound on |texture|.
    pub fn max_abs(&self) -> f64 {
        self.scale * (1.0 + FINE_WEIGHT)
    }

    /// Bounds on |d/dx| and |d/dz| (a lattice step changes a value by at most 2).
    pub fn max_slopes(&self) -> (f64, f64) {
        let per_cell = self.scale * 2.0 * FADE_MAX_SLOPE * (1.0 + 2.0 * FINE_WEIGHT);
        (per_cell * self.inv_cell_x, per_cell * self.inv_cell_z)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rms_matches_amplitude_and_bounds_hold() {
        let t = Texture::new(7, 0.001, 0.01, 2.0);
        let mut sum_sq = 0.0;
        let mut max_abs: f64 = 0.0;
        let n = 20_000;
        for i in 0..n {
            let x = 0.37 + i as f64 * 1.3e-4;
            let z = 0.11 + (i % 97) as f64 * 7.1e-4;
            let v = t.at(x, z);
            sum_sq += v * v;
            max_abs = max_abs.max(v.abs());
            let (sx, sz) = t.max_slopes();
            let h = 1e-6;
            assert!(((t.at(x + h, z) - v) / h).abs() <= sx * 1.0001);
            assert!(((t.at(x, z + h) - v) / h).abs() <= sz * 1.0001);
        }
        let rms = (sum_sq / n as f64).sqrt();
        assert!((rms - 0.001).abs() < 0.0003, "rms {rms}");
        assert!(max_abs <= t.max_abs());
    }

    #[test]
    fn correlation_length_scales_the_field() {
        // Samples one lattice spacing apart are nearly uncorrelated, 1/10 apart strongly correlated.
        let t = Texture::new(3, 1.0, 0.02, 1.0);
        let corr = |lag: f64| {
            let (mut sab, mut saa) = (0.0, 0.0);
            for i in 0..5000 {
                let z = i as f64 * 0.0137;
                let a = t.at(0.5, z);
                sab += a * t.at(0.5, z + lag);
                saa += a * a;
            }
            sab / saa
        };
        assert!(corr(0.002) > 0.8, "{}", corr(0.002));
        assert!(corr(0.04).abs() < 0.25, "{}", corr(0.04));
    }
}
