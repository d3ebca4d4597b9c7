//! The scene a ray can hit: the printed wall (face height field, ends, rounded top), the floor,
//! a background wall and clutter boxes; first hit along a ray.

use super::wall::WallModel;
use nalgebra::Vector3;

/// What a ray hit.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Object {
    Face,
    WallEnd,
    WallTop,
    Floor,
    /// The bed plate the wall stands on.
    Plate,
    Background,
    Clutter,
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hit {
    /// Range along the (unit) ray.
    pub t: f64,
    pub object: Object,
    /// |cos| of the incidence angle.
    pub cos_incidence: f64,
}

/// An axis-aligned box.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Aabb {
    pub min: [f64; 3],
    pub max: [f64; 3],
}

impl Aabb {
    /// Entry and exit range of the ray, and the axis through which it enters.
    pub fn slab(&self, o: &Vector3<f64>, d: &Vector3<f64>) -> Option<(f64, f64, usize)> {
        let (mut t0, mut t1, mut axis) = (0.0_f64, f64::INFINITY, 0);
        for a in 0..3 {
            if d[a].abs() < 1e-15 {
                if o[a] < self.min[a] || o[a] > self.max[a] {
                    return None;
                }
                continue;
            }
            let inv = 1.0 / d[a];
            let (mut near, mut far) = ((self.min[a] - o[a]) * inv, (self.max[a] - o[a]) * inv);
            if near > far {
                std::mem::swap(&mut near, &mut far);
            }
            if near > t0 {
                t0 = near;
                axis = a;
            }
            t1 = t1.min(far);
        }
        (t0 <= t1).then_some((t0, t1, axis))
    }
}

/// Sphere-tracing stops when this close outside the material.
const HIT_TOLERANCE: f64 = 1e-6;
/// Below this inside-ness the tracer also tries secant steps.
const NEAR: f64 = 1e-3;
/// Secant steps may cross features thinner than this along the ray (far below the footprint
/// of a laser beam); safe steps cross nothing.
pub const SKIP: f64 = 3e-4;
/// Shortest step, so rays running along the surface do not stall.
const MIN_STEP: f64 = 2e-5;
const MAX_STEPS: usize = 200;

pub struct Scene<'a> {
    pub wall: &'a WallModel,
    pub printed: usize,
    pub floor: bool,
    pub background_y: Option<f64>,
    pub clutter: Vec<Aabb>,
    /// The slab under the wall (its top at z = 0); the floor lies at its bottom.
    pub plate: Option<Aabb>,
    /// Bounds of the wall solid: x in [0, L], y in [-s_max, T], z in [0, top_max].
    bounds: Aabb,
    top_slope: f64,
}

impl<'a> Scene<'a> {
    pub fn new(
        wall: &'a WallModel,
        printed: usize,
        floor: bool,
        background_y: Option<f64>,
        clutter: Vec<Aabb>,
    ) -> Self {
        let top = wall.boundaries.max_of(printed);
        let bounds = Aabb { min: [0.0, -wall.s_max, 0.0], max: [wall.length, wall.thickness, top] };
        let top_slope = wall.boundaries.max_slope;
        Self { wall, printed, floor, background_y, clutter, plate: None, bounds, top_slope }
    }

    /// The same scene with the wall standing on `plate`: the floor drops to the plate's bottom.
    pub fn with_plate(mut self, plate: Option<Aabb>) -> Self {
        self.plate = plate;
        self
    }

    /// Height of the floor: the bottom of the bed plate, or the bed itself.
    fn floor_z(&self) -> f64 {
        self.plate.map_or(0.0, |p| p.min[2])
    }

    /// First hit along the unit ray o + t d within (0, t_max].
    pub fn cast(&self, o: &Vector3<f64>, d: &Vector3<f64>, t_max: f64) -> Option<Hit> {
        let mut best: Option<Hit> = None;
        let mut consider = |hit: Hit| {
            if hit.t > 0.0 && hit.t <= t_max && best.is_none_or(|b| hit.t < b.t) {
                best = Some(hit);
            }
        };
        if self.floor && d.z < 0.0 {
            let t = if self.plate.is_some() { (self.floor_z() - o.z) / d.z } else { -o.z / d.z };
            consider(Hit { t, object: Object::Floor, cos_incidence: -d.z });
        }
        if let Some((t0, _, axis)) = self.plate.and_then(|p| p.slab(o, d)) {
            consider(Hit { t: t0, object: Object::Plate, cos_incidence: d[axis].abs() });
        }
        if let Some(y) = self.background_y {
            if d.y > 0.0 {
                consider(Hit { t: (y - o.y) / d.y, object: Object::Background, cos_incidence: d.y });
            }
        }
        for b in &self.clutter {
            if let Some((t0, _, axis)) = b.slab(o, d) {
                consider(Hit { t: t0, object: Object::Clutter, cos_incidence: d[axis].abs() });
            }
        }
        let limit = best.map_or(t_max, |b| b.t);
        if let Some(hit) = self.trace_wall(o, d, limit) {
            best = Some(hit);
        }
        best
    }

    /// Signed inside-ness of the wall solid at p (>= 0 inside) and which constraint binds.
    /// `cheap` skips the face term when another term already rules the point far outside.
    fn inside(&self, p: &Vector3<f64>, cheap_bound: f64) -> (f64, Object) {
        let w = self.wall;
        let x = p.x.clamp(0.0, w.length);
        let top = w.top(x, self.printed) - p.z;
        let ends = p.x.min(w.length - p.x);
        let back = w.thickness - p.y;
        let mut value = top;
        let mut object = Object::WallTop;
        if ends < value {
            value = ends;
            object = Object::WallEnd;
        }
        value = value.min(back).min(p.z);
        let front_bound = p.y + w.s_max;
        if value.min(front_bound) < cheap_bound {
            return (value.min(front_bound), Object::Face);
        }
        let front = p.y + w.protrusion(x, p.z.max(0.0), self.printed);
        if front < value {
            (front, Object::Face)
        } else {
            (value, object)
        }
    }

    /// Marches the ray through the wall's bounding box with steps that cannot cross the
    /// surface (Lipschitz bound of the inside-ness), then refines the crossing by secant steps.
    fn trace_wall(&self, o: &Vector3<f64>, d: &Vector3<f64>, t_limit: f64) -> Option<Hit> {
        let (t_in, t_out, _) = self.bounds.slab(o, d)?;
        if t_in > t_limit {
            return None;
        }
        let t_end = t_out.min(t_limit);
        let w = self.wall;
        let lip_face = d.y.abs() + w.slope_x * d.x.abs() + w.slope_z * d.z.abs();
        let lip = lip_face.max(d.x.abs()).max(d.z.abs() + self.top_slope * d.x.abs()).max(d.y.abs()) * 1.0001;
        let mut t = t_in;
        let (mut f, _) = self.inside(&(o + d * t), -NEAR);
        let mut prev: Option<(f64, f64)> = None;
        for _ in 0..MAX_STEPS {
            if f >= -HIT_TOLERANCE {
                return Some(self.hit_at(o, d, t));
            }
            // Nothing lies within `radius` of an outside point. Near the surface, secant steps
            // may reach a little further (by at most `SKIP`), and no step is shorter than
            // `MIN_STEP`, so grazing rays do not stall.
            let radius = -f / lip;
            let mut step = radius.max(MIN_STEP);
            if f > -NEAR {
                if let Some((tp, fp)) = prev.filter(|&(_, fp)| f > fp) {
                    let secant = -f * (t - tp) / (f - fp);
                    step = secant.clamp(step, step.max(SKIP));
                }
            }
            let next = (t + step).min(t_end);
            let (fn_, _) = self.inside(&(o + d * next), -NEAR);
            if fn_ >= 0.0 {
                return Some(self.refine(o, d, (t, f), (next, fn_)));
            }
            if next >= t_end {
                return None;
            }
            prev = Some((t, f));
            t = next;
            f = fn_;
        }
        // Still grazing the surface after all steps: the beam touches it here.
        (f > -NEAR).then(|| self.hit_at(o, d, t))
    }

    /// Illinois regula falsi on a bracket (outside, inside).
    fn refine(&self, o: &Vector3<f64>, d: &Vector3<f64>, mut a: (f64, f64), mut b: (f64, f64)) -> Hit {
        let mut side = 0;
        for _ in 0..40 {
            if b.0 - a.0 < HIT_TOLERANCE {
                break;
            }
            let t = (a.0 * b.1 - b.0 * a.1) / (b.1 - a.1);
            let (f, _) = self.inside(&(o + d * t), f64::NEG_INFINITY);
            if f >= 0.0 {
                b = (t, f);
                if side == 1 {
                    a.1 *= 0.5;
                }
                side = 1;
            } else {
                a = (t, f);
                if side == -1 {
                    b.1 *= 0.5;
                }
                side = -1;
            }
        }
        self.hit_at(o, d, b.0)
    }

    fn hit_at(&self, o: &Vector3<f64>, d: &Vector3<f64>, t: f64) -> Hit {
        let p = o + d * t;
        let (_, object) = self.inside(&p, f64::NEG_INFINITY);
        let cos_incidence = match object {
            Object::Face => {
                let n = self.wall.normal(p.x.clamp(0.0, self.wall.length), p.z.max(0.0), self.printed);
                (n[0] * d.x + n[1] * d.y + n[2] * d.z).abs()
            }
            Object::WallEnd => d.x.abs(),
            _ => d.z.abs(),
        };
        Hit { t, object, cos_incidence }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::boundaries::Boundaries;
    use crate::sim::presets;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// First point along the ray inside the wall, by tiny fixed steps.
    fn naive_first_hit(scene: &Scene<'_>, o: &Vector3<f64>, d: &Vector3<f64>, step: f64) -> Option<f64> {
        let (t_in, t_out, _) = scene.bounds.slab(o, d)?;
        let mut t = t_in;
        while t <= t_out {
            if scene.inside(&(o + d * t), f64::NEG_INFINITY).0 >= 0.0 {
                return Some(t);
            }
            t += step;
        }
        None
    }

    #[test]
    fn wall_trace_matches_reference_implementation() {
        let mut spec = presets::planned_variation();
        spec.layers = 6;
        spec.surface.groove_roundness = 0.0;
        spec.surface.groove_depth = 0.006;
        spec.surface.groove_half_width = 0.004;
        spec.surface.texture_amplitude = 0.002;
        spec.surface.texture_correlation = 0.004;
        let mut rng = ChaCha8Rng::seed_from_u64(21);
        let b = Boundaries::generate(&spec, &mut rng);
        let wall = WallModel::generate(&spec, b, &mut rng, 4);
        let top = wall.boundaries.max_of(spec.layers);
        let step = 2e-5;
        let mut hits = 0;
        for printed in [spec.layers, 3] {
            let scene = Scene::new(&wall, printed, false, None, Vec::new());
            // Scanners far and near, low and high, so some rays graze grooves, ends and the top.
            for origin in [Vector3::new(0.2, -3.0, 1.0), Vector3::new(0.5, -0.4, 0.05), Vector3::new(-0.3, -0.5, 0.6)] {
                for _ in 0..150 {
                    let target = Vector3::new(rng.random_range(-0.02..0.45), 0.0, rng.random_range(0.0..top + 0.02));
                    let d = (target - origin).normalize();
                    let fast = scene.trace_wall(&origin, &d, f64::INFINITY).map(|h| h.t);
                    let naive = naive_first_hit(&scene, &origin, &d, step);
                    // Fast may only pass over a run of material thinner than SKIP.
                    let thin_run = |n: f64| {
                        let mut e = n;
                        while scene.inside(&(origin + d * e), f64::NEG_INFINITY).0 >= 0.0 {
                            e += step;
                        }
                        e - n < SKIP
                    };
                    match (fast, naive) {
                        (Some(f), Some(n)) => {
                            assert!(
                                f <= n + 1e-6 || thin_run(n),
                                "ray from {origin:?} to {target:?}: fast {f} naive {n}"
                            );
                            let at = scene.inside(&(origin + d * f), f64::NEG_INFINITY).0;
                            assert!(at.abs() < 1e-5 && f > n - 1e-3, "ray to {target:?}: F {at} at {f}, naive {n}");
                            hits += 1;
                        }
                        (None, Some(n)) => assert!(thin_run(n), "ray from {origin:?} to {target:?}: missed {n}"),
                        (Some(f), None) => {
                            let at = scene.inside(&(origin + d * f), f64::NEG_INFINITY).0;
                            assert!(at.abs() < 1e-5, "ray to {target:?}: F {at} at {f}, naive none");
                        }
                        (None, None) => {}
                    }
                }
            }
        }
        assert!(hits > 500, "{hits} hits");
    }

    #[test]
    fn nearest_object_wins() {
        let spec = presets::nominal();
        let mut rng = ChaCha8Rng::seed_from_u64(2);
        let b = Boundaries::generate(&spec, &mut rng);
        let wall = WallModel::generate(&spec, b, &mut rng, 4);
        let clutter = vec![Aabb { min: [-1.0, -1.0, 0.0], max: [-0.5, -0.5, 0.5] }];
        let scene = Scene::new(&wall, spec.layers, true, Some(3.2), clutter);
        let o = Vector3::new(0.2, -3.0, 1.0);
        let at = |p: Vector3<f64>| scene.cast(&o, &(p - o).normalize(), 30.0).map(|h| h.object);
        assert_eq!(at(Vector3::new(0.2, 0.0, 0.8)), Some(Object::Face));
        assert_eq!(at(Vector3::new(1.0, 0.0, 0.8)), Some(Object::Background));
        assert_eq!(at(Vector3::new(0.2, -1.5, 0.0)), Some(Object::Floor));
        assert_eq!(at(Vector3::new(-0.75, -0.75, 0.25)), Some(Object::Clutter));
        assert_eq!(at(Vector3::new(0.2, 0.1, 2.5)), Some(Object::Background));
        // Far beyond the background: nothing within range.
        assert_eq!(scene.cast(&o, &Vector3::new(0.0, 1.0, 0.0), 2.0), None);
    }
}
