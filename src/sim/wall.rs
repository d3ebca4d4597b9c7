//! The printed wall's scanned face: protrusion s(x, z) above the design plane (the surface is
//! y = -s), built on the true interlayer lines so that every groove bottom sits on its label.

use super::boundaries::{end_weights, gaussian, Boundaries};
use super::spec::{FadedGroove, SurfaceSpec, WallSpec};
use super::texture::Texture;
use crate::core::geometry::smoothstep;
use rand_chacha::ChaCha8Rng;
use std::f64::consts::{FRAC_PI_2, PI};

#[derive(Clone, Debug)]
pub struct WallModel {
    pub boundaries: Boundaries,
    pub length: f64,
    pub thickness: f64,
    surface: SurfaceSpec,
    end_zone: f64,
    /// Per-layer protrusion offsets (layer k at index k - 1).
    layer_offsets: Vec<f64>,
    /// Fade spans per boundary index (0 = bed, never faded).
    fades: Vec<Vec<FadedGroove>>,
    texture: Texture,
    /// Bounds on |ds/dx| and |ds/dz| for safe ray marching.
    pub slope_x: f64,
    pub slope_z: f64,
    /// Bounds on s over the face.
    pub s_min: f64,
    pub s_max: f64,
}

/// Groove cross-section at normalised distance r from its bottom: 1 at r = 0, 0 from r = 1.
/// Flat at 1 for r below `s.groove_flat`; between there and 1 a V (roundness 0) to cosine
/// (roundness 1) flank, raised to the power `s.groove_cusp`.
fn groove_shape(r: f64, s: &SurfaceSpec) -> f64 {
    if r >= 1.0 {
        return 0.0;
    }
    // Exact no-ops for the defaults, so walls without flats or cusps stay bit for bit the same.
    let r = if s.groove_flat > 0.0 { ((r - s.groove_flat) / (1.0 - s.groove_flat)).max(0.0) } else { r };
    let g = (1.0 - s.groove_roundness) * (1.0 - r) + s.groove_roundness * 0.5 * (1.0 + (PI * r).cos());
    if s.groove_cusp != 1.0 {
        g.powf(s.groove_cusp)
    } else {
        g
    }
}

/// The groove's half-widths (below, above) its interlayer: `groove_skew` splits the half-width
/// geometrically, so the mean of their logarithms stays the spec's. Exactly the half-width for
/// mirror-image grooves, so walls without skew stay bit for bit the same.
fn skewed_half_widths(s: &SurfaceSpec) -> (f64, f64) {
    if s.groove_skew == 1.0 {
        return (s.groove_half_width, s.groove_half_width);
    }
    let k = s.groove_skew.sqrt();
    (s.groove_half_width * k, s.groove_half_width / k)
}

/// How much of boundary contrast remains at x (1 = full groove, `residual` inside a fade).
fn contrast(fades: &[FadedGroove], x: f64) -> f64 {
    fades.iter().fold(1.0, |c: f64, f| {
        let inside = if x < f.start {
            if f.ramp > 0.0 {
                smoothstep(1.0 - (f.start - x) / f.ramp)
            } else {
                0.0
            }
        } else if x > f.end {
            if f.ramp > 0.0 {
                smoothstep(1.0 - (x - f.end) / f.ramp)
            } else {
                0.0
            }
        } else {
            1.0
        };
        c.min(1.0 - inside * (1.0 - f.residual))
    })
}

impl WallModel {
    pub fn generate(spec: &WallSpec, boundaries: Boundaries, rng: &mut ChaCha8Rng, texture_seed: u64) -> Self {
        let s = spec.surface.clone();
        let layer_offsets: Vec<f64> = (0..spec.layers).map(|_| s.layer_offset_noise * gaussian(rng)).collect();
        let mut fades = vec![Vec::new(); spec.layers + 1];
        for f in &spec.faded_grooves {
            if let Some(list) = fades.get_mut(f.interlayer) {
                list.push(f.clone());
            }
        }
        let texture = Texture::new(texture_seed, s.texture_amplitude, s.texture_correlation, s.texture_aspect);
        let mut model = Self {
            boundaries,
            length: spec.length,
            thickness: spec.thickness,
            surface: s,
            end_zone: spec.boundaries.end_zone,
            layer_offsets,
            fades,
            texture,
            slope_x: 0.0,
            slope_z: 0.0,
            s_min: 0.0,
            s_max: 0.0,
        };
        model.bound();
        model
    }

    /// Conservative slope and value bounds, from the parameters rather than by sampling, so
    /// the ray marcher can never step over the surface.
    fn bound(&mut self) {
        let s = &self.surface;
        let b = &self.boundaries;
        let thinnest = b.min_thickness().max(1e-4);
        let spread = self.layer_offsets.iter().fold(0.0_f64, |m, o| m.max(o.abs()));
        let (below, above) = skewed_half_widths(s);
        let half_width = below.min(above).min(0.45 * thinnest);
        let top_round = s.top_round.min(0.5 * thinnest);
        let (tex_x, tex_z) = self.texture.max_slopes();
        // A flat bottom squeezes the flank into (1 - flat) of the half-width; the power p
        // multiplies the flank slope by at most p (the profile stays within [0, 1]).
        let flank =
            if s.groove_flat > 0.0 || s.groove_cusp != 1.0 { s.groove_cusp / (1.0 - s.groove_flat) } else { 1.0 };
        let profile = s.groove_depth / half_width * FRAC_PI_2 * flank
            + 4.0 * s.bulge / thinnest
            + s.top_drop / top_round * FRAC_PI_2
            + 1.5 * 2.0 * spread / (thinnest * s.layer_offset_blend.clamp(0.01, 1.0));
        let end = if self.end_zone > 0.0 { 2.0 * s.end_bulk / self.end_zone } else { 0.0 };
        let fade = self.fades.iter().flatten().fold(0.0_f64, |m, f| m.max(1.5 / f.ramp));
        let fade = fade * (s.groove_depth + s.bulge);
        self.slope_z = 1.1 * (profile + tex_z + s.lean.abs());
        // Boundaries move with x, dragging the whole profile along.
        self.slope_x = 1.1 * (profile * b.max_slope + tex_x + end + fade);
        let height = b.max_of(b.layers());
        let lean = (s.lean * height).abs();
        let tex = self.texture.max_abs();
        self.s_max = s.offset + spread + s.bulge + s.end_bulk + tex + lean;
        self.s_min = s.offset - spread - s.groove_depth - s.top_drop - tex - lean;
    }

    /// Protrusion of the face above the design plane at (x, z) with `printed` layers.
    pub fn protrusion(&self, x: f64, z: f64, printed: usize) -> f64 {
        let b = &self.boundaries;
        let k = b.layer_of(x, z, printed);
        let lower = b.at(k - 1, x);
        let upper = b.at(k, x);
        let thick = upper - lower;
        let tau = ((z - lower) / thick).clamp(0.0, 1.0);
        let s = &self.surface;
        let c_lo = if k > 1 { contrast(&self.fades[k - 1], x) } else { 1.0 };
        let c_hi = if k < printed { contrast(&self.fades[k], x) } else { 1.0 };

        let base = 1.0 - (2.0 * tau - 1.0).powi(2);
        let c_side = if tau < 0.5 { c_lo } else { c_hi };
        let mut h = s.bulge * (c_side * base + 1.0 - c_side);

        let thick_below = if k > 1 { lower - b.at(k - 2, x) } else { thick };
        // The groove at this layer's bottom lies above its interlayer, the one at its top below.
        let (skew_below, skew_above) = skewed_half_widths(s);
        let w_lo = skew_above.min(0.45 * thick.min(thick_below));
        h -= s.groove_depth * c_lo * groove_shape((z - lower) / w_lo, s);
        if k < printed {
            let thick_above = b.at(k + 1, x) - upper;
            let w_hi = skew_below.min(0.45 * thick.min(thick_above));
            h -= s.groove_depth * c_hi * groove_shape((upper - z) / w_hi, s);
        } else {
            let round = s.top_round.min(0.5 * thick);
            let r = ((z - (upper - round)) / round).clamp(0.0, 1.0);
            h -= s.top_drop * (1.0 - (FRAC_PI_2 * r).cos());
        }

        h += self.blended_offset(k, tau, printed);
        let (wl, wr) = end_weights(x, self.length, self.end_zone);
        h + s.offset + s.end_bulk * (wl + wr) + s.lean * z + self.texture.at(x, z)
    }

    /// Layer offset of layer k, blended halfway towards its neighbours at its boundaries so the
    /// face stays continuous, over `layer_offset_blend` of each half layer next to them; the
    /// bed and the top layer blend with nothing.
    fn blended_offset(&self, k: usize, tau: f64, printed: usize) -> f64 {
        let own = self.layer_offsets[k - 1];
        let blend = self.surface.layer_offset_blend.clamp(0.01, 1.0);
        if tau < 0.5 {
            let below = if k > 1 { self.layer_offsets[k - 2] } else { own };
            let edge = 0.5 * (own + below);
            edge + (own - edge) * smoothstep((2.0 * tau / blend).min(1.0))
        } else {
            let above = if k < printed { self.layer_offsets[k] } else { own };
            let edge = 0.5 * (own + above);
            own + (edge - own) * smoothstep((1.0 - (2.0 - 2.0 * tau) / blend).max(0.0))
        }
    }

    /// Outward unit normal of the face at (x, z) (pointing to -y, towards the scanner).
    pub fn normal(&self, x: f64, z: f64, printed: usize) -> [f64; 3] {
        let h = 2e-4;
        let s0 = self.protrusion(x, z, printed);
        let sx = (self.protrusion(x + h, z, printed) - s0) / h;
        let sz = (self.protrusion(x, z + h, printed) - s0) / h;
        let norm = (sx * sx + 1.0 + sz * sz).sqrt();
        [-sx / norm, -1.0 / norm, -sz / norm]
    }

    /// Top of the printed material b_n(x).
    pub fn top(&self, x: f64, printed: usize) -> f64 {
        self.boundaries.at(printed, x)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::presets;
    use rand::SeedableRng;

    fn model(spec: &WallSpec) -> WallModel {
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let b = Boundaries::generate(spec, &mut rng);
        WallModel::generate(spec, b, &mut rng, 9)
    }

    fn mid(m: &WallModel, k: usize, x: f64) -> f64 {
        0.5 * (m.boundaries.at(k - 1, x) + m.boundaries.at(k, x))
    }

    #[test]
    fn groove_bottom_is_lower_than_mid_layer() {
        let mut spec = presets::nominal();
        spec.faded_grooves.clear();
        spec.surface.texture_amplitude = 0.0;
        let expected = spec.surface.groove_depth + spec.surface.bulge;
        for offsets in [0.0, 0.0015] {
            spec.surface.layer_offset_noise = offsets;
            let m = model(&spec);
            let n = spec.layers;
            for i in 0..=43 {
                let x = spec.length * i as f64 / 43.0;
                for k in 1..n {
                    let z = m.boundaries.at(k, x);
                    let groove = m.protrusion(x, z, n);
                    let (below, above) = (m.protrusion(x, mid(&m, k, x), n), m.protrusion(x, mid(&m, k + 1, x), n));
                    assert!(below > groove && above > groove, "x {x} k {k}: groove {groove} mids {below} {above}");
                    if offsets == 0.0 {
                        assert!((below - groove - expected).abs() < 2e-4, "x {x} k {k}: {}", below - groove);
                    }
                    // The groove bottom is a local minimum of the vertical profile.
                    for dz in [-1e-3, -1e-4, 1e-4, 1e-3] {
                        assert!(m.protrusion(x, z + dz, n) > groove, "x {x} k {k} dz {dz}");
                    }
                }
            }
        }
    }

    #[test]
    fn groove_is_lower_on_average_with_texture() {
        let spec = presets::nominal();
        let m = model(&spec);
        let n = spec.layers;
        let (mut groove, mut mid, mut count) = (0.0, 0.0, 0.0);
        for k in 1..n {
            for i in 0..200 {
                let x = spec.length * (i as f64 + 0.5) / 200.0;
                groove += m.protrusion(x, m.boundaries.at(k, x), n);
                mid += m.protrusion(x, 0.5 * (m.boundaries.at(k, x) + m.boundaries.at(k + 1, x)), n);
                count += 1.0;
            }
        }
        let gap = (mid - groove) / count;
        let expected = spec.surface.groove_depth + spec.surface.bulge;
        assert!((gap - expected).abs() < 0.3 * expected, "gap {gap} expected {expected}");
    }

    #[test]
    fn faded_groove_loses_its_contrast() {
        let spec = presets::faded();
        let m = model(&spec);
        let n = spec.layers;
        let f = &spec.faded_grooves[0];
        let x = 0.5 * (f.start + f.end);
        let k = f.interlayer;
        let at = |z: f64| m.protrusion(x, z, n) - m.texture.at(x, z);
        let depth_faded = at(0.5 * (m.boundaries.at(k, x) + m.boundaries.at(k + 1, x))) - at(m.boundaries.at(k, x));
        assert!(depth_faded < 0.6 * spec.surface.bulge + 0.2 * spec.surface.groove_depth, "{depth_faded}");
    }

    #[test]
    fn flat_bottom_and_cusp_shape_the_groove() {
        let mut s = presets::nominal().surface;
        s.groove_roundness = 0.0;
        s.groove_flat = 0.4;
        s.groove_cusp = 2.0;
        for i in 0..=100 {
            let r = i as f64 / 100.0;
            let want = if r <= 0.4 { 1.0 } else { ((1.0 - r) / 0.6).powi(2) };
            assert!((groove_shape(r, &s) - want).abs() < 1e-12, "r {r}");
        }
        assert_eq!(groove_shape(1.2, &s), 0.0);
        // The defaults are the V-to-cosine profile unchanged.
        let d = presets::nominal().surface;
        let r: f64 = 0.3;
        let want = (1.0 - d.groove_roundness) * (1.0 - r) + d.groove_roundness * 0.5 * (1.0 + (PI * r).cos());
        assert_eq!(groove_shape(r, &d), want);
    }

    #[test]
    fn a_skewed_groove_is_wider_on_one_side_and_deepest_at_its_interlayer() {
        let mut spec = presets::nominal();
        spec.faded_grooves.clear();
        spec.surface.texture_amplitude = 0.0;
        spec.surface.layer_offset_noise = 0.0;
        spec.surface.bulge = 0.0;
        spec.surface.groove_roundness = 0.0;
        spec.surface.groove_skew = 2.0;
        spec.surface.lean = 0.0;
        spec.surface.end_bulk = 0.0;
        let m = model(&spec);
        let n = spec.layers;
        let x = 0.5 * spec.length;
        let k = n / 2;
        let z = m.boundaries.at(k, x);
        let bottom = m.protrusion(x, z, n);
        // A V of half-width w sqrt(2) below and w / sqrt(2) above: at a depth fraction f the
        // face has risen f of the depth at f w sqrt(2) below and at f w / sqrt(2) above.
        let w = spec.surface.groove_half_width;
        let d = spec.surface.groove_depth;
        for f in [0.25, 0.5, 0.75] {
            let below = m.protrusion(x, z - f * w * 2f64.sqrt(), n) - bottom;
            let above = m.protrusion(x, z + f * w / 2f64.sqrt(), n) - bottom;
            assert!((below - f * d).abs() < 1e-9 && (above - f * d).abs() < 1e-9, "f {f}: {below} {above}");
        }
        for dz in [-1e-3, -1e-4, 1e-4, 1e-3] {
            assert!(m.protrusion(x, z + dz, n) > bottom, "dz {dz}");
        }
        // The ray marcher's bounds cover the steeper flank.
        assert!(m.slope_z >= d / (w / 2f64.sqrt()), "{} < {}", m.slope_z, d / (w / 2f64.sqrt()));
    }

    #[test]
    fn stepped_layers_stand_at_their_own_offsets_up_to_the_interlayer() {
        let mut spec = presets::nominal();
        spec.surface.texture_amplitude = 0.0;
        spec.surface.layer_offset_noise = 0.005;
        spec.surface.layer_offset_blend = 0.2;
        let m = model(&spec);
        let x = 0.5 * spec.length;
        for k in 2..spec.layers {
            let (lower, upper) = (m.boundaries.at(k - 1, x), m.boundaries.at(k, x));
            let own = m.layer_offsets[k - 1];
            // Beyond a fifth of each half layer from its interlayers the layer keeps its own
            // offset; at an interlayer it is halfway to its neighbour's.
            for tau in [0.15, 0.3, 0.5, 0.7, 0.85] {
                assert!((m.blended_offset(k, tau, spec.layers) - own).abs() < 1e-12, "layer {k} at {tau}");
            }
            let edge = 0.5 * (own + m.layer_offsets[k - 2]);
            assert!((m.blended_offset(k, 0.0, spec.layers) - edge).abs() < 1e-12);
            assert!(upper > lower);
        }
    }

    #[test]
    fn slope_and_value_bounds_hold() {
        let mut flat = presets::planned_variation();
        flat.surface.groove_flat = 0.8;
        flat.surface.groove_cusp = 2.5;
        flat.surface.groove_half_width = 0.015;
        let mut stepped = presets::nominal();
        stepped.surface.layer_offset_noise = 0.006;
        stepped.surface.layer_offset_blend = 0.1;
        for spec in [presets::nominal(), presets::sag_and_bulking(), presets::faded(), flat, stepped] {
            let m = model(&spec);
            let n = spec.layers;
            let h = 1e-5;
            let top = m.boundaries.max_of(n);
            for i in 0..4000 {
                let x = spec.length * ((i * 7919) % 4000) as f64 / 4000.0;
                let z = top * ((i * 104_729) % 3989) as f64 / 3989.0;
                let s = m.protrusion(x, z, n);
                assert!(s >= m.s_min && s <= m.s_max, "{s} outside [{}, {}]", m.s_min, m.s_max);
                if x + h <= spec.length {
                    assert!(((m.protrusion(x + h, z, n) - s) / h).abs() <= m.slope_x, "x slope at {x} {z}");
                }
                assert!(((m.protrusion(x, z + h, n) - s) / h).abs() <= m.slope_z, "z slope at {x} {z}");
            }
        }
    }
}
