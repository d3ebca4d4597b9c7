//! Planned layer tops and the actual interlayer lines b_k(x) (groove bottoms), tabulated over x.
//!
//! The table is the ground truth: the surface model and the labels both interpolate it, so
//! what the labels say is exactly where the grooves are.

use super::spec::WallSpec;
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;

/// Target spacing of the table nodes along x.
const NODE_SPACING: f64 = 5e-4;
/// Waviness modes per boundary.
const WAVE_MODES: usize = 3;
/// No layer gets thinner than this fraction of its planned height.
const MIN_THICKNESS_FRACTION: f64 = 0.3;

#[derive(Clone, Debug)]
pub struct Boundaries {
    /// Planned top of each layer, bottom first (z_1..z_N).
    pub planned_tops: Vec<f64>,
    length: f64,
    dx: f64,
    /// Node i holds b_0..b_N at x = i * dx (stride N + 1); b_0 = 0 is the bed.
    data: Vec<f64>,
    stride: usize,
    /// Largest |db_k/dx| over the table.
    pub max_slope: f64,
}

/// Which end zone weighs in at x: (left weight, right weight).
pub fn end_weights(x: f64, length: f64, zone: f64) -> (f64, f64) {
    if zone <= 0.0 {
        return (0.0, 0.0);
    }
    let left = (1.0 - x / zone).max(0.0);
    let right = (1.0 - (length - x) / zone).max(0.0);
    (left * left, right * right)
}

/// Planned layer tops: nominal heights with the planned variation, accumulated from the bed.
pub fn planned_tops(spec: &WallSpec, rng: &mut ChaCha8Rng) -> Vec<f64> {
    let mut z = 0.0;
    (0..spec.layers)
        .map(|_| {
            let u: f64 = rng.random_range(-1.0..=1.0);
            z += spec.layer_height * (1.0 + spec.planned_variation * u);
            z
        })
        .collect()
}

/// A standard normal draw.
pub fn gaussian(rng: &mut ChaCha8Rng) -> f64 {
    rng.sample(StandardNormal)
}

struct Wave {
    amplitude: f64,
    wavenumber: f64,
    phase: f64,
}

fn random_waves(spec: &WallSpec, rng: &mut ChaCha8Rng) -> Vec<Wave> {
    let b = &spec.boundaries;
    let amplitude = b.waviness * (2.0 / WAVE_MODES as f64).sqrt();
    (0..WAVE_MODES)
        .map(|_| {
            let wavelength = rng.random_range(b.waviness_wavelength[0]..=b.waviness_wavelength[1]);
            Wave {
                amplitude,
                wavenumber: std::f64::consts::TAU / wavelength,
                phase: rng.random_range(0.0..std::f64::consts::TAU),
            }
        })
        .collect()
}

impl Boundaries {
    pub fn generate(spec: &WallSpec, rng: &mut ChaCha8Rng) -> Self {
        let planned = planned_tops(spec, rng);
        let b = &spec.boundaries;
        let n = planned.len();
        let total = planned.last().copied().unwrap_or(spec.layer_height);
        let nodes = (spec.length / NODE_SPACING).ceil().max(1.0) as usize;
        let dx = spec.length / nodes as f64;
        let xs: Vec<f64> = (0..=nodes).map(|i| i as f64 * dx).collect();
        let stride = n + 1;
        let mut data = vec![0.0; xs.len() * stride];
        let inherit = b.waviness_inheritance;
        let fresh = (1.0 - inherit * inherit).sqrt();
        let mut wave = vec![0.0; xs.len()];
        let mut walk = 0.0;
        for k in 1..=n {
            let planned_below = if k == 1 { 0.0 } else { planned[k - 2] };
            walk += b.thickness_noise * gaussian(rng);
            let sag = b.sag_top * (planned[k - 1] / total).powf(b.sag_exponent);
            let level = planned[k - 1] + walk - sag;
            let waves = random_waves(spec, rng);
            let (bend_left, bend_right) = (b.end_bend * gaussian(rng), b.end_bend * gaussian(rng));
            let min_thickness = MIN_THICKNESS_FRACTION * (planned[k - 1] - planned_below);
            for (i, &x) in xs.iter().enumerate() {
                let own: f64 = waves.iter().map(|w| w.amplitude * (w.wavenumber * x + w.phase).sin()).sum();
                wave[i] = inherit * wave[i] + fresh * own;
                let (wl, wr) = end_weights(x, spec.length, b.end_zone);
                let value = level + wave[i] + bend_left * wl + bend_right * wr;
                let below = data[i * stride + k - 1];
                data[i * stride + k] = value.max(below + min_thickness);
            }
        }
        let mut max_slope: f64 = 0.0;
        for i in 0..nodes {
            for k in 1..stride {
                let d = (data[(i + 1) * stride + k] - data[i * stride + k]).abs() / dx;
                max_slope = max_slope.max(d);
            }
        }
        Self { planned_tops: planned, length: spec.length, dx, data, stride, max_slope }
    }

    pub fn layers(&self) -> usize {
        self.stride - 1
    }

    /// Planned top of the last layer: the design height H.
    pub fn design_height(&self) -> f64 {
        self.planned_tops.last().copied().unwrap_or(0.0)
    }

    /// Node index and interpolation weight of x (clamped to the wall).
    fn locate(&self, x: f64) -> (usize, f64) {
        let nodes = self.data.len() / self.stride - 1;
        let f = (x / self.dx).clamp(0.0, nodes as f64);
        let i = (f as usize).min(nodes.saturating_sub(1));
        (i, f - i as f64)
    }

    /// b_k(x) for k in 0..=N.
    pub fn at(&self, k: usize, x: f64) -> f64 {
        let (i, t) = self.locate(x);
        let lo = self.data[i * self.stride + k];
        let hi = self.data[(i + 1) * self.stride + k];
        lo + t * (hi - lo)
    }

    /// The layer k in 1..=n containing height z at x (clamped to the printed material).
    pub fn layer_of(&self, x: f64, z: f64, printed: usize) -> usize {
        let (i, t) = self.locate(x);
        let a = &self.data[i * self.stride..(i + 1) * self.stride];
        let b = &self.data[(i + 1) * self.stride..(i + 2) * self.stride];
        // First k with b_k(x) > z, searched over 1..=printed.
        let (mut lo, mut hi) = (1, printed);
        while lo < hi {
            let mid = (lo + hi) / 2;
            if a[mid] + t * (b[mid] - a[mid]) > z {
                hi = mid;
            } else {
                lo = mid + 1;
            }
        }
        lo
    }

    /// Thinnest layer anywhere (exact: interpolation is linear between nodes).
    pub fn min_thickness(&self) -> f64 {
        self.data
            .chunks_exact(self.stride)
            .flat_map(|c| c.windows(2).map(|w| w[1] - w[0]))
            .fold(f64::INFINITY, f64::min)
    }

    /// Highest value b_k takes along the wall.
    pub fn max_of(&self, k: usize) -> f64 {
        self.data.iter().skip(k).step_by(self.stride).fold(f64::NEG_INFINITY, |m, &v| m.max(v))
    }

    /// Lowest value b_k takes along the wall.
    pub fn min_of(&self, k: usize) -> f64 {
        self.data.iter().skip(k).step_by(self.stride).fold(f64::INFINITY, |m, &v| m.min(v))
    }

    pub fn length(&self) -> f64 {
        self.length
    }
}
