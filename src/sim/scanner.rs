//! TLS sampling: a regular azimuth/elevation grid cast into the scene, then range and angle
//! noise, mixed pixels at range jumps, dropouts, NaN points and intensity.

use super::boundaries::gaussian;
use super::scene::{Object, Scene};
use super::spec::ScannerSpec;
use crate::core::geometry::Pose;
use nalgebra::{Point3, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

/// Neighbouring returns this far apart in range can blend into a mixed pixel.
const MIXED_PIXEL_JUMP: f64 = 0.05;

/// The scanner's angular grid, in its own frame (azimuth about its z, elevation above its xy
/// plane); row 0 is the highest elevation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Grid {
    pub azimuth0: f64,
    pub elevation_top: f64,
    pub step: f64,
    pub columns: usize,
    pub rows: usize,
}

fn angles(q: &Vector3<f64>) -> (f64, f64) {
    (q.y.atan2(q.x), q.z.atan2((q.x * q.x + q.y * q.y).sqrt()))
}

fn wrap(a: f64) -> f64 {
    (a + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU) - std::f64::consts::PI
}

impl Grid {
    /// The grid covering `corners` (wall-frame points), with the angular step that gives
    /// `spacing` at range `range`.
    pub fn covering(pose: &Pose, corners: &[Point3<f64>], centre: &Point3<f64>, spacing: f64) -> Self {
        let local = |p: &Point3<f64>| pose.inverse_transform_point(p).coords;
        let c = local(centre);
        let step = spacing / c.norm();
        let (az_c, _) = angles(&c);
        let (mut az_lo, mut az_hi, mut el_lo, mut el_hi) = (0.0_f64, 0.0_f64, f64::INFINITY, f64::NEG_INFINITY);
        for p in corners {
            let (az, el) = angles(&local(p));
            let rel = wrap(az - az_c);
            az_lo = az_lo.min(rel);
            az_hi = az_hi.max(rel);
            el_lo = el_lo.min(el);
            el_hi = el_hi.max(el);
        }
        Self {
            azimuth0: az_c + az_lo,
            elevation_top: el_hi,
            step,
            columns: ((az_hi - az_lo) / step).ceil() as usize + 1,
            rows: ((el_hi - el_lo) / step).ceil() as usize + 1,
        }
    }

    /// Unit direction of grid cell (column, row) in the scanner frame, with an angular error.
    pub fn direction(&self, column: f64, row: f64) -> Vector3<f64> {
        let az = self.azimuth0 + column * self.step;
        let el = self.elevation_top - row * self.step;
        Vector3::new(el.cos() * az.cos(), el.cos() * az.sin(), el.sin())
    }

    /// Fractional (column, row) of a scanner-frame direction.
    pub fn cell_of(&self, q: &Vector3<f64>) -> (f64, f64) {
        let (az, el) = angles(q);
        (wrap(az - self.azimuth0) / self.step, (self.elevation_top - el) / self.step)
    }

    pub fn rays(&self) -> usize {
        self.rows * self.columns
    }
}

/// A circular region of the grid without returns.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Patch {
    pub column: f64,
    pub row: f64,
    pub radius: f64,
}

/// What one ray saw before measurement errors.
#[derive(Clone, Copy, Debug)]
struct RayHit {
    /// Range; NaN when nothing was hit.
    t: f32,
    cos: f32,
    reflectance: f32,
}

const NO_HIT: RayHit = RayHit { t: f32::NAN, cos: 0.0, reflectance: 0.0 };

fn reflectance(object: Object) -> f32 {
    match object {
        Object::Face | Object::WallEnd | Object::WallTop => 0.45,
        Object::Floor => 0.3,
        Object::Plate => 0.5,
        Object::Background => 0.6,
        Object::Clutter => 0.75,
    }
}

/// Independent, reproducible random stream per (seed, row, purpose).
fn row_rng(seed: u64, row: usize, purpose: u64) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(((row as u64) << 8) | purpose);
    rng
}

/// Offsets (in units of the spot's sigma, a quarter of its 1/e² diameter) and weights of the
/// rays that sample one laser spot: its centre and two rings of six, the outer ring turned by
/// 30 degrees to fill the gaps. Each ray stands for the beam's power in its annulus (radii
/// 0-0.5, 0.5-1.5 and beyond 1.5 sigma: 1 - e^(-r²/2) between them), so the pattern spreads as
/// the Gaussian does (second moment 1.86 sigma² against 2), not as its peak-weighted samples.
fn spot_pattern() -> [([f64; 2], f64); 13] {
    let below = |r: f64| 1.0 - (-0.5 * r * r).exp();
    let mut out = [([0.0, 0.0], below(0.5)); 13];
    for k in 0..6 {
        for (ring, radius, power) in [(0usize, 1.0f64, below(1.5) - below(0.5)), (1, 2.0, 1.0 - below(1.5))] {
            let a = (k as f64 + 0.5 * ring as f64) * std::f64::consts::FRAC_PI_3;
            out[1 + ring * 6 + k] = ([radius * a.cos(), radius * a.sin()], power / 6.0);
        }
    }
    out
}

/// The range a spot of `diameter` measures around the beam `d` that hit at range `t`: the
/// intensity-weighted mean over the rays of [`spot_pattern`] that land on the same surface
/// (within [`MIXED_PIXEL_JUMP`] of it; across a range jump the mixed pixels model the blend).
fn spot_range(
    scene: &Scene<'_>,
    origin: &Vector3<f64>,
    d: &Vector3<f64>,
    t: f64,
    diameter: f64,
    max_range: f64,
) -> f64 {
    // Two directions across the beam.
    let a = if d.z.abs() < 0.9 { Vector3::z() } else { Vector3::x() };
    let e1 = d.cross(&a).normalize();
    let e2 = d.cross(&e1);
    let sigma = 0.25 * diameter / t;
    let (mut sum, mut weight) = (0.0, 0.0);
    for ([x, y], w) in spot_pattern() {
        let ray = (d + (e1 * x + e2 * y) * sigma).normalize();
        // Range along the central beam, so the spot's own tilt does not add to it.
        if let Some(h) = scene.cast(origin, &ray, max_range) {
            let along = h.t * ray.dot(d);
            if (along - t).abs() <= MIXED_PIXEL_JUMP {
                sum += w * along;
                weight += w;
            }
        }
    }
    if weight > 0.0 {
        sum / weight
    } else {
        t
    }
}

/// Casts every ray of the grid: the true first hits along slightly mis-pointed beams, each
/// averaged over its laser spot where the spec gives it one.
fn cast_all(scene: &Scene<'_>, pose: &Pose, grid: &Grid, spec: &ScannerSpec, seed: u64) -> Vec<RayHit> {
    let origin = pose.translation.vector;
    let mut hits = vec![NO_HIT; grid.rays()];
    hits.par_chunks_mut(grid.columns).enumerate().for_each(|(row, out)| {
        let mut rng = row_rng(seed, row, 1);
        for (column, hit) in out.iter_mut().enumerate() {
            let (dc, dr) = if spec.angular_noise > 0.0 {
                let s = spec.angular_noise / grid.step;
                (s * gaussian(&mut rng), s * gaussian(&mut rng))
            } else {
                (0.0, 0.0)
            };
            let d = pose.rotation * grid.direction(column as f64 + dc, row as f64 + dr);
            if let Some(h) = scene.cast(&origin, &d, spec.max_range) {
                let t = if spec.beam_diameter > 0.0 {
                    spot_range(scene, &origin, &d, h.t, spec.beam_diameter, spec.max_range)
                } else {
                    h.t
                };
                *hit = RayHit { t: t as f32, cos: h.cos_incidence as f32, reflectance: reflectance(h.object) };
            }
        }
    });
    hits
}

/// Range of a neighbour across a range jump, if any (for mixed pixels).
fn jump_neighbour(hits: &[RayHit], grid: &Grid, row: usize, column: usize) -> Option<f32> {
    let t = hits[row * grid.columns + column].t;
    let mut candidates = [None; 4];
    if column > 0 {
        candidates[0] = Some(row * grid.columns + column - 1);
    }
    if column + 1 < grid.columns {
        candidates[1] = Some(row * grid.columns + column + 1);
    }
    if row > 0 {
        candidates[2] = Some((row - 1) * grid.columns + column);
    }
    if row + 1 < grid.rows {
        candidates[3] = Some((row + 1) * grid.columns + column);
    }
    candidates.into_iter().flatten().map(|i| hits[i].t).find(|n| (n - t).abs() as f64 > MIXED_PIXEL_JUMP)
}

/// Measures the hits: points (x, y, z, intensity) in the scanner frame, row by row.
pub fn scan(
    scene: &Scene<'_>,
    pose: &Pose,
    grid: &Grid,
    spec: &ScannerSpec,
    patches: &[Patch],
    seed: u64,
) -> Vec<[f32; 4]> {
    let hits = cast_all(scene, pose, grid, spec, seed);
    let rows: Vec<Vec<[f32; 4]>> = (0..grid.rows)
        .into_par_iter()
        .map(|row| {
            let mut rng = row_rng(seed, row, 2);
            let mut out = Vec::with_capacity(grid.columns);
            for column in 0..grid.columns {
                let hit = hits[row * grid.columns + column];
                if hit.t.is_nan() {
                    continue;
                }
                // Draw every random number for every return, so one knob does not reshuffle the others.
                let (u_drop, u_mix, u_nan): (f64, f64, f64) = (rng.random(), rng.random(), rng.random());
                let (blend, noise, speckle): (f64, f64, f64) = (rng.random(), gaussian(&mut rng), gaussian(&mut rng));
                let in_patch = patches
                    .iter()
                    .any(|p| (column as f64 - p.column).powi(2) + (row as f64 - p.row).powi(2) <= p.radius * p.radius);
                if in_patch || u_drop < spec.dropout_fraction {
                    continue;
                }
                if u_nan < spec.nan_fraction {
                    out.push([f32::NAN, f32::NAN, f32::NAN, 0.0]);
                    continue;
                }
                let mut t = hit.t as f64;
                if u_mix < spec.mixed_pixel_fraction {
                    if let Some(n) = jump_neighbour(&hits, grid, row, column) {
                        t += blend * (n as f64 - t);
                    }
                }
                t += spec.range_noise * noise;
                let p = grid.direction(column as f64, row as f64) * t;
                let falloff = 8.0 / (8.0 + t);
                let intensity =
                    hit.reflectance as f64 * (0.2 + 0.8 * hit.cos as f64) * falloff * (1.0 + 0.05 * speckle);
                out.push([p.x as f32, p.y as f32, p.z as f32, intensity.clamp(0.0, 1.0) as f32]);
            }
            out
        })
        .collect();
    rows.concat()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_spot_pattern_holds_the_beams_power_and_spread() {
        let pattern = spot_pattern();
        let total: f64 = pattern.iter().map(|p| p.1).sum();
        assert!((total - 1.0).abs() < 1e-12, "{total}");
        // Centred, and per axis about the Gaussian's sigma (1.86 of 2 in the second moment).
        let moment = |f: fn([f64; 2]) -> f64| pattern.iter().map(|(o, w)| w * f(*o)).sum::<f64>();
        assert!(moment(|o| o[0]).abs() < 1e-12 && moment(|o| o[1]).abs() < 1e-12);
        let (xx, yy) = (moment(|o| o[0] * o[0]), moment(|o| o[1] * o[1]));
        assert!((xx - yy).abs() < 1e-12 && (xx - 0.93).abs() < 0.01, "{xx} {yy}");
    }
}
