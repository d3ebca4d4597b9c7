//! Registration refinement from the print bed: the floor around the wall is the plane the design
//! stands on, so a robust plane fit to the scan's floor points corrects the scanner pose's
//! height, pitch and roll — the parts of a misregistration that move interlayers on the face.
//! Yaw and horizontal offsets are not observable from the bed and are left alone.

use crate::core::config::RegistrationConfig;
use crate::core::geometry::Pose;
use nalgebra::{Matrix3, Point3, Translation3, UnitQuaternion, Vector3};

/// What the bed fit found and whether it was applied.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub struct BedFit {
    pub points: usize,
    /// Angle between the fitted bed normal and the design's up axis.
    pub tilt_deg: f64,
    /// Height of the fitted bed under the wall's centre, relative to the design bed.
    pub offset: f64,
    pub applied: bool,
    /// Why it was not applied, when it was not.
    pub note: Option<String>,
}

/// The design's footprint (x/y box) and bed height.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Footprint {
    pub min: [f64; 2],
    pub max: [f64; 2],
    pub bed_z: f64,
}

impl Footprint {
    pub fn of_vertices(vertices: &[[f64; 3]]) -> Self {
        let mut fp = Footprint { min: [f64::INFINITY; 2], max: [f64::NEG_INFINITY; 2], bed_z: f64::INFINITY };
        for v in vertices {
            for (i, &x) in v.iter().take(2).enumerate() {
                fp.min[i] = fp.min[i].min(x);
                fp.max[i] = fp.max[i].max(x);
            }
            fp.bed_z = fp.bed_z.min(v[2]);
        }
        fp
    }

    /// Horizontal distance from the footprint box (0 inside).
    fn distance(&self, x: f64, y: f64) -> f64 {
        let dx = (self.min[0] - x).max(x - self.max[0]).max(0.0);
        let dy = (self.min[1] - y).max(y - self.max[1]).max(0.0);
        (dx * dx + dy * dy).sqrt()
    }

    fn centre(&self) -> [f64; 2] {
        [0.5 * (self.min[0] + self.max[0]), 0.5 * (self.min[1] + self.max[1])]
    }
}

/// Least squares z = a + b x + c y.
fn fit_plane(points: &[[f64; 3]]) -> Option<[f64; 3]> {
    let mut ata = Matrix3::zeros();
    let mut atb = Vector3::zeros();
    for p in points {
        let row = Vector3::new(1.0, p[0], p[1]);
        ata += row * row.transpose();
        atb += row * p[2];
    }
    let x = ata.lu().solve(&atb)?;
    Some([x[0], x[1], x[2]])
}

/// A plane `z = a + b x + c y` over a strip of points: sloped along the strip's length (the
/// major axis of the points' horizontal spread) where that slope stands `SLOPE_SIGNIFICANCE`
/// standard errors out of zero, level across it. Across a strip a few centimetres wide the
/// slope is set by what is systematic there (the toe's spatter on one side, mixed returns at
/// the plate's edge on the other) more than by the surface; along it, over the wall's length,
/// it is the surface's.
fn fit_along_strip(points: &[[f64; 3]]) -> Option<[f64; 3]> {
    if points.len() < 3 {
        return None;
    }
    let n = points.len() as f64;
    let (mx, my, mz) = points.iter().fold((0.0, 0.0, 0.0), |(x, y, z), p| (x + p[0] / n, y + p[1] / n, z + p[2] / n));
    let offset = |p: &[f64; 3]| nalgebra::Vector2::new(p[0] - mx, p[1] - my);
    let spread = points.iter().fold(nalgebra::Matrix2::zeros(), |m, p| m + offset(p) * offset(p).transpose());
    let axes = spread.symmetric_eigen();
    let major = if axes.eigenvalues[0] >= axes.eigenvalues[1] { 0 } else { 1 };
    let (axis, sxx) = (axes.eigenvectors.column(major).into_owned(), axes.eigenvalues[major]);
    if sxx <= 0.0 {
        return Some([mz, 0.0, 0.0]);
    }
    let slope = points.iter().map(|p| axis.dot(&offset(p)) * (p[2] - mz)).sum::<f64>() / sxx;
    let dof = (points.len() - 2).max(1) as f64;
    let sigma2 = points.iter().map(|p| (p[2] - mz - slope * axis.dot(&offset(p))).powi(2)).sum::<f64>() / dof;
    let kept = if slope.abs() >= SLOPE_SIGNIFICANCE * (sigma2 / sxx).sqrt() { slope } else { 0.0 };
    let (b, c) = (kept * axis.x, kept * axis.y);
    // The level is the median, not the mean: returns mixed between the plate's edge and the
    // floor below it lie on one side of the top only, and would pull a mean down.
    let mut level: Vec<f64> = points.iter().map(|p| p[2] - b * p[0] - c * p[1]).collect();
    let mid = level.len() / 2;
    level.select_nth_unstable_by(mid, f64::total_cmp);
    Some([level[mid], b, c])
}

/// Standard errors a slope must stand out of zero to be applied: three, the usual bar for
/// telling a systematic effect from noise.
const SLOPE_SIGNIFICANCE: f64 = 3.0;

/// Scan points looked at for the bed, at most: every k-th point of a larger scan. A TLS scan of
/// a wall puts about a tenth of its points on the floor around it, so this leaves some 25 000
/// bed points, which know the plane's height to σ/√N, under 0.01 mm for any scanner's noise,
/// and each 10 mm ring ([`RING`]) hundreds of points; a pass over every point of a 5 M-point
/// scan costs the registration 60-100 ms and changes nothing that can be measured on the face.
/// Every k-th point in the message's order spreads over the whole scan, whether its points come
/// row by row or column by column (a stride that divides a row keeps every k-th column).
const BED_SAMPLE: usize = 250_000;

/// Points a sample's fit must rest on (after the support's edge and the robust refits) to
/// stand in for the whole scan's; with fewer (a scan that shows little floor, a bed plate
/// narrower than the floor around it) every point is looked at: twenty times the default
/// `registration.bed_min_points`, so that the sample alone never leaves a fit short of points.
const SAMPLE_MIN_BED_POINTS: usize = 10_000;

/// Floor points near the bed plane around the wall, among every `stride`-th point, in the
/// design frame as `pose` places them, each with its horizontal distance from the footprint.
fn bed_candidates_every(
    points: &[[f32; 3]],
    stride: usize,
    pose: &Pose,
    footprint: &Footprint,
    config: &RegistrationConfig,
) -> Vec<([f64; 3], f64)> {
    use rayon::prelude::*;
    let m = pose.to_homogeneous();
    // In parallel, in the points' order (the fit does not depend on it, the tests' bits do).
    points
        .par_iter()
        .step_by(stride)
        .filter_map(|p| {
            let q = m.transform_point(&Point3::new(p[0] as f64, p[1] as f64, p[2] as f64));
            let d = footprint.distance(q.x, q.y);
            let near_bed = (q.z - footprint.bed_z).abs() <= config.bed_band;
            let inner = INNER_ZONE.min(config.bed_margin);
            (near_bed && d >= inner && d <= config.bed_radius).then_some(([q.x, q.y, q.z], d))
        })
        .collect()
}

/// Points between this distance from the footprint and `bed_margin` are not fitted (material
/// bulks there), but they show whether the wall stands on a surface narrower than the margin:
/// 15 mm is beyond the end bulking and sag of a sprayed wall's base (up to about 12 mm).
const INNER_ZONE: f64 = 0.015;

/// Rings around the footprint in which the support's level is followed outwards.
const RING: f64 = 0.01;
/// Points a ring needs for its level to count: the median of 20 points lies within about 0.3
/// of their spread of the surface's level, well inside `LEVEL_STEP` for any scanner's noise.
const RING_MIN_POINTS: usize = 20;
/// Level change between neighbouring rings that is an edge, not the floor's own unevenness:
/// floors are flat to about 4 mm per metre (DIN 18202, floors), i.e. well under 1 mm between
/// rings 10 mm apart, and a tilt within `max_tilt_deg` adds under 0.2 mm; the thinnest slab a
/// wall is printed on (a steel or timber pallet) is about 10 mm.
const LEVEL_STEP: f64 = 0.004;

/// Where the surface the wall stands on ends: a step in the floor's level at this distance.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Edge {
    distance: f64,
    /// The floor's level beyond the edge against the surface's (None: no floor was seen
    /// beyond it within the bed band).
    step: Option<f64>,
    /// The edge lies inside the margin (`distance` is then the margin: where inside it is not
    /// measured), so what is fitted is the surface's top between the toe and the edge.
    within_margin: bool,
}

/// The candidates on the surface the wall stands on: walking out from the footprint ring by
/// ring, the level is followed until it steps (the edge of a bed plate or pallet, with the
/// floor below it); the floor beyond does not carry the wall. Returns the points kept and the
/// edge, if one was found.
///
/// The margin keeps the fit away from the wall's toe where the surface reaches beyond it.
/// Where the surface ends inside the margin there is no such choice: its top between
/// `INNER_ZONE` (beyond the toe's bulking) and the margin is what is fitted, so that a
/// misregistered pose is still corrected on a plate narrower than the margin.
///
/// Only rings that hold a horizontal surface ([`flat_level`]) are looked at. A plate's edge
/// facing the scanner, or a box beside the wall, puts its returns at one distance over the
/// whole bed band: seen face-on, a plate's edge holds many times the points of its top seen
/// at a grazing angle (combined tuning wall #38: 29 000 against 2 600), and its median is no
/// level of anything. Where beyond the margin no ring holds a level and too few points lie
/// to fit (`min_points`), the top inside the margin is fitted as a plate ending there.
fn support_surface(candidates: Vec<([f64; 3], f64)>, margin: f64, min_points: usize) -> (Vec<[f64; 3]>, Option<Edge>) {
    let (inner, candidates): (Vec<_>, Vec<_>) = candidates.into_iter().partition(|c| c.1 < margin);
    let inner = horizontal_rings(inner, INNER_ZONE.min(margin));
    let inner_level = flat_level(inner.iter().map(|c| c.0[2]).collect());
    // The inner points on the support's top (within a step of its level: the floor beyond an
    // edge inside the margin lies lower by more).
    let on_top = || -> Vec<[f64; 3]> {
        let Some(level) = inner_level else { return Vec::new() };
        inner.iter().filter(|c| (c.0[2] - level).abs() <= LEVEL_STEP).map(|c| c.0).collect()
    };
    let candidates = horizontal_rings(candidates, margin);
    let mut heights = ring_heights(&candidates, margin);
    let rings = heights.len();
    let mut previous: Option<f64> = None;
    let mut edge = None;
    let mut last_ring = rings;
    for (i, h) in heights.iter_mut().enumerate() {
        if h.len() < RING_MIN_POINTS {
            continue;
        }
        let mid = h.len() / 2;
        h.select_nth_unstable_by(mid, f64::total_cmp);
        let level = h[mid];
        // The first ring fitted lies lower than a flat surface inside the margin: the wall
        // stands on a plate narrower than the margin, and everything fitted would be floor.
        if previous.is_none() && inner_level.is_some_and(|l| l - level > LEVEL_STEP) {
            let step = level - inner_level.unwrap_or(level);
            return (on_top(), Some(Edge { distance: margin, step: Some(step), within_margin: true }));
        }
        if let Some(p) = previous.filter(|p| (level - p).abs() > LEVEL_STEP) {
            edge = Some(Edge { distance: margin + i as f64 * RING, step: Some(level - p), within_margin: false });
            last_ring = i;
            break;
        }
        previous = Some(level);
    }
    // No floor beyond the margin to fit (a plate thicker than the bed band reaches below it,
    // or the floor is out of sight): the top inside the margin is all the support shows.
    if previous.is_none() && inner_level.is_some() && candidates.len() < min_points {
        return (on_top(), Some(Edge { distance: margin, step: None, within_margin: true }));
    }
    let kept = candidates.into_iter().filter(|c| ring_of(c.1, margin) < last_ring).map(|c| c.0).collect();
    (kept, edge)
}

/// The candidates of the rings (`RING` wide from `from` outwards) that may hold a horizontal
/// surface: a slice half a step thick holds a sixth of their points, as in [`flat_level`], or
/// they hold too few points to tell (fewer than `RING_MIN_POINTS`, which no level is taken
/// from). The others are vertical faces or clutter.
fn horizontal_rings(candidates: Vec<([f64; 3], f64)>, from: f64) -> Vec<([f64; 3], f64)> {
    let flat: Vec<bool> = ring_heights(&candidates, from)
        .into_iter()
        .map(|mut h| {
            let needed = h.len().div_ceil(6);
            h.len() < RING_MIN_POINTS || highest_slice(&mut h, needed).is_some()
        })
        .collect();
    candidates.into_iter().filter(|c| flat[ring_of(c.1, from)]).collect()
}

/// The ring, `RING` wide from `from` outwards, of a candidate at distance `d` (the first one
/// also holds any nearer).
fn ring_of(d: f64, from: f64) -> usize {
    ((d - from).max(0.0) / RING) as usize
}

/// The candidates' heights, ring by ring ([`ring_of`]), out to the farthest one.
fn ring_heights(candidates: &[([f64; 3], f64)], from: f64) -> Vec<Vec<f64>> {
    let rings = candidates.iter().map(|c| ring_of(c.1, from) + 1).max().unwrap_or(0);
    let mut heights: Vec<Vec<f64>> = vec![Vec::new(); rings];
    for (p, d) in candidates {
        heights[ring_of(*d, from)].push(p[2]);
    }
    heights
}

/// The level of the highest horizontal surface among `z`: the highest slice half a step thick
/// holding at least a sixth of the points (a plate's top beside its vertical edge and the floor
/// beyond; the wall's toe, spread over the whole band, fills no slice that much); None
/// otherwise or with too few points.
fn flat_level(mut z: Vec<f64>) -> Option<f64> {
    if z.len() < RING_MIN_POINTS {
        return None;
    }
    let needed = (z.len() / 6).max(RING_MIN_POINTS);
    highest_slice(&mut z, needed)
}

/// The middle height of the highest slice half a step thick holding `needed` of `z` (sorted
/// here), if any.
fn highest_slice(z: &mut [f64], needed: usize) -> Option<f64> {
    z.sort_by(f64::total_cmp);
    let slice = 0.5 * LEVEL_STEP;
    let mut highest = None;
    let mut j = 0usize;
    for i in 0..z.len() {
        while z[i] - z[j] > slice {
            j += 1;
        }
        if i + 1 - j >= needed {
            highest = Some(z[(i + j) / 2]);
        }
    }
    highest
}

/// Refines `pose` so that the scan's bed is the design's bed plane; returns the pose to use.
/// A scan of more than 250 000 points is fitted from every k-th point, and again from every
/// point when that fit rests on fewer than 10 000 (the reasons are beside the constants).
pub fn refine_with_bed(
    points: &[[f32; 3]],
    pose: &Pose,
    footprint: &Footprint,
    config: &RegistrationConfig,
) -> (Pose, BedFit) {
    if !config.bed_refine {
        let note = Some("registration.bed_refine is off".into());
        return (*pose, BedFit { note, ..BedFit::default() });
    }
    let stride = points.len().div_ceil(BED_SAMPLE).max(1);
    if stride > 1 {
        let sampled = fit_bed(points, stride, pose, footprint, config);
        if sampled.1.points >= SAMPLE_MIN_BED_POINTS {
            return sampled;
        }
    }
    fit_bed(points, 1, pose, footprint, config)
}

/// [`refine_with_bed`] from every `stride`-th point.
fn fit_bed(
    points: &[[f32; 3]],
    stride: usize,
    pose: &Pose,
    footprint: &Footprint,
    config: &RegistrationConfig,
) -> (Pose, BedFit) {
    let mut fit = BedFit::default();
    let candidates = bed_candidates_every(points, stride, pose, footprint, config);
    let (mut inliers, edge) = support_surface(candidates, config.bed_margin, config.bed_min_points);
    // A surface ending inside the margin leaves a strip a few centimetres wide beyond the toe
    // (often one side of the wall only, the others hidden behind it): its height is known to
    // the noise over many points, and its tilt along the strip, but the tilt across it only to
    // degrees, which would move the face's top by centimetres. There the height and the tilt
    // along the strip are corrected, not the tilt across it.
    let strip_only = edge.is_some_and(|e| e.within_margin);
    let mut plane = None;
    // Robust refits: drop points beyond 3 robust sigmas (clutter, noise) each round.
    for _ in 0..4 {
        if inliers.len() < config.bed_min_points {
            break;
        }
        let fitted = if strip_only { fit_along_strip(&inliers) } else { fit_plane(&inliers) };
        let Some(p) = fitted else { break };
        let residual = |q: &[f64; 3]| q[2] - (p[0] + p[1] * q[0] + p[2] * q[1]);
        let mut abs: Vec<f64> = inliers.iter().map(|q| residual(q).abs()).collect();
        let mid = abs.len() / 2;
        abs.select_nth_unstable_by(mid, f64::total_cmp);
        let limit = (3.0 * 1.4826 * abs[mid]).max(1e-4);
        inliers.retain(|q| residual(q).abs() <= limit);
        plane = Some(p);
    }
    fit.points = inliers.len();
    let Some([a, b, c]) = plane.filter(|_| inliers.len() >= config.bed_min_points) else {
        let beyond = |e: &Edge| match e.step {
            Some(step) => format!("the floor steps {:+.1} mm there", step * 1e3),
            None => format!("no floor level beyond it within registration.bed_band ({:.0} mm)", config.bed_band * 1e3),
        };
        fit.note = Some(match edge {
            Some(e) if fit.points == 0 => format!(
                "the wall stands on a raised surface that ends within registration.bed_margin ({:.0} mm) of it ({}), and none of its top could be fitted: the pose is left as given",
                e.distance * 1e3,
                beyond(&e)
            ),
            Some(e) => format!(
                "the wall stands on a raised surface ending {:.0} mm from it ({}): only {} points on it (need registration.bed_min_points = {})",
                e.distance * 1e3,
                beyond(&e),
                fit.points,
                config.bed_min_points
            ),
            None => format!(
                "only {} bed points within {:.0} mm of the bed around the wall (need {})",
                fit.points,
                config.bed_band * 1e3,
                config.bed_min_points
            ),
        });
        return (*pose, fit);
    };
    let [cx, cy] = footprint.centre();
    let normal = Vector3::new(-b, -c, 1.0).normalize();
    fit.tilt_deg = normal.z.clamp(-1.0, 1.0).acos().to_degrees();
    fit.offset = a + b * cx + c * cy - footprint.bed_z;
    if fit.tilt_deg > config.max_tilt_deg || fit.offset.abs() > config.max_offset {
        fit.note = Some(format!(
            "bed fit ({:.2} deg, {:.1} mm) exceeds registration.max_tilt_deg {:.2} / max_offset {:.1} mm: not applied",
            fit.tilt_deg,
            fit.offset * 1e3,
            config.max_tilt_deg,
            config.max_offset * 1e3
        ));
        return (*pose, fit);
    }
    let rotation = UnitQuaternion::rotation_between(&normal, &Vector3::z()).unwrap_or_else(UnitQuaternion::identity);
    let pivot = Vector3::new(cx, cy, a + b * cx + c * cy);
    let correction: Pose = Translation3::new(cx, cy, footprint.bed_z)
        * nalgebra::Isometry3::from_parts(Translation3::identity(), rotation)
        * Translation3::from(-pivot);
    fit.applied = true;
    (correction * pose, fit)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn footprint() -> Footprint {
        Footprint { min: [0.0, 0.0], max: [0.43, 0.2], bed_z: 0.0 }
    }

    /// A floor ring around the wall plus clutter, seen through `truth`; returns scanner-frame points.
    fn floor_scan(truth: &Pose, seed: u64) -> Vec<[f32; 3]> {
        scan_with_floor(truth, seed, 20_000, 20_000)
    }

    /// `n` points, of which the first `floor` are [`floor_scan`]'s floor and clutter and the
    /// rest lie 0.5 m above the bed (the wall, far from the bed band).
    fn scan_with_floor(truth: &Pose, seed: u64, n: usize, floor: usize) -> Vec<[f32; 3]> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let inv = truth.inverse();
        (0..n)
            .map(|i| {
                let (x, y) = (rng.random_range(-0.8..1.2), rng.random_range(-0.9..1.0));
                let z = if i >= floor {
                    0.5
                } else if i % 10 == 0 {
                    rng.random_range(0.0..0.02)
                } else {
                    rng.random_range(-0.0005..0.0005)
                };
                let p = inv * Point3::new(x, y, z);
                [p.x as f32, p.y as f32, p.z as f32]
            })
            .collect()
    }

    /// Of `n` draws over the x and y ranges `area` (design frame), the points off the
    /// footprint: on a plate at the bed's height within `reach` of it, on a floor 15 mm lower
    /// beyond; 0.5 mm of noise.
    fn plate_scan(seed: u64, n: usize, area: [[f64; 2]; 2], reach: f64) -> Vec<[f32; 3]> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let fp = footprint();
        (0..n)
            .filter_map(|_| {
                let (x, y) = (rng.random_range(area[0][0]..area[0][1]), rng.random_range(area[1][0]..area[1][1]));
                let d = fp.distance(x, y);
                (d > 0.0).then(|| {
                    let z = if d <= reach { 0.0 } else { -0.015 } + rng.random_range(-0.0005..0.0005);
                    [x as f32, y as f32, z as f32]
                })
            })
            .collect()
    }

    /// A pose 4 mm high and tilted by tenths of a degree from `truth`.
    fn misregistered(truth: &Pose) -> Pose {
        let error = Pose::from_parts(
            Translation3::new(0.0, 0.0, 0.004),
            UnitQuaternion::from_euler_angles(0.3f64.to_radians(), -0.2f64.to_radians(), 0.0),
        );
        error * truth
    }

    /// The bed fit from `reported` is applied and brings a point of the face 1 m up (x 0.2 m)
    /// within 0.5 mm of its true height, from more than 3 mm off.
    fn assert_corrected(points: &[[f32; 3]], reported: &Pose, truth: &Pose, what: &str) {
        let (refined, fit) = refine_with_bed(points, reported, &footprint(), &RegistrationConfig::default());
        assert!(fit.applied, "{what}: {fit:?}");
        let face_point = truth.inverse() * Point3::new(0.2, 0.0, 1.0);
        let (before, after) = ((reported * face_point).z - 1.0, (refined * face_point).z - 1.0);
        assert!(before.abs() > 0.003, "{what}: {before}");
        assert!(after.abs() < 0.0005, "{what}: before {before}, after {after}");
    }

    #[test]
    fn a_large_scan_is_registered_from_a_sample_as_well_as_from_every_point() {
        let truth = Pose::from_parts(Translation3::new(0.2, -3.0, 1.0), UnitQuaternion::identity());
        let points = scan_with_floor(&truth, 5, 4 * BED_SAMPLE, 4 * BED_SAMPLE);
        let reported = misregistered(&truth);
        let config = RegistrationConfig::default();
        let (refined, fit) = refine_with_bed(&points, &reported, &footprint(), &config);
        // Every fourth point looked at: about a quarter of the floor's points fitted.
        let candidates = bed_candidates_every(&points, 1, &reported, &footprint(), &config).len();
        assert!(fit.applied && fit.points < candidates / 3, "{fit:?} of {candidates} candidates");
        let face_point = truth.inverse() * Point3::new(0.2, 0.0, 1.0);
        let after = (refined * face_point).z - 1.0;
        assert!(after.abs() < 0.0002, "{after}");
    }

    #[test]
    fn a_large_scan_on_a_narrow_plate_is_registered_from_every_point() {
        // The wall stands on a plate reaching 80 mm beyond its footprint, the floor 15 mm
        // lower; about 1 200 points lie on the plate beyond the margin. Every fourth of them
        // is too few to fit (combined #1005 kept its 4 mm misregistration so), all of them
        // are not.
        let fp = footprint();
        let truth = Pose::identity();
        let mut points = plate_scan(7, 90_000, [[-0.8, 1.2], [-0.9, 1.0]], 0.08);
        points.resize(4 * BED_SAMPLE, [0.2, 0.1, 0.5]);
        let reported = misregistered(&truth);
        let (refined, fit) = refine_with_bed(&points, &reported, &fp, &RegistrationConfig::default());
        assert!(fit.applied && fit.points > 800, "{fit:?}");
        let face_point = truth.inverse() * Point3::new(0.2, 0.0, 1.0);
        let after = (refined * face_point).z - 1.0;
        assert!(after.abs() < 0.0005, "{after}");
    }

    #[test]
    fn a_large_scan_showing_little_floor_is_registered_from_every_point() {
        let truth = Pose::from_parts(Translation3::new(0.2, -3.0, 1.0), UnitQuaternion::identity());
        // A sample of every second point would hold about 9 700 bed points, too few.
        let points = scan_with_floor(&truth, 6, 2 * BED_SAMPLE, 20_000);
        let reported = misregistered(&truth);
        let config = RegistrationConfig::default();
        let (_, fit) = refine_with_bed(&points, &reported, &footprint(), &config);
        let candidates = bed_candidates_every(&points, 1, &reported, &footprint(), &config).len();
        assert!(fit.applied && fit.points > candidates / 2, "{fit:?} of {candidates} candidates");
    }

    #[test]
    fn recovers_height_and_tilt_of_a_misregistered_pose() {
        let truth =
            Pose::from_parts(Translation3::new(0.2, -3.0, 1.0), UnitQuaternion::from_euler_angles(0.0, 0.0, 0.1));
        let points = floor_scan(&truth, 3);
        let error = Pose::from_parts(
            Translation3::new(0.0, 0.0, 0.004),
            UnitQuaternion::from_euler_angles(0.3f64.to_radians(), -0.2f64.to_radians(), 0.0),
        );
        let reported = error * truth;
        let (refined, fit) = refine_with_bed(&points, &reported, &footprint(), &RegistrationConfig::default());
        assert!(fit.applied, "{fit:?}");
        // A point on the wall face, 1 m up: its height must now match the truth within 0.5 mm.
        let face_point = truth.inverse() * Point3::new(0.2, 0.0, 1.0);
        let before = (reported * face_point).z - 1.0;
        let after = (refined * face_point).z - 1.0;
        assert!(before.abs() > 0.004, "{before}");
        assert!(after.abs() < 0.0005, "before {before}, after {after}");
    }

    #[test]
    fn too_few_bed_points_leave_the_pose_alone() {
        let pose = Pose::identity();
        let (refined, fit) =
            refine_with_bed(&[[0.0, 0.0, 5.0]; 10], &pose, &footprint(), &RegistrationConfig::default());
        assert_eq!(refined, pose);
        assert!(!fit.applied && fit.note.is_some());
    }

    #[test]
    fn implausible_fit_is_not_applied() {
        let truth = Pose::identity();
        let points = floor_scan(&truth, 4);
        let tilted = Pose::from_parts(Translation3::identity(), UnitQuaternion::from_euler_angles(0.03, 0.0, 0.0));
        let config = RegistrationConfig { bed_band: 0.2, ..RegistrationConfig::default() };
        let (refined, fit) = refine_with_bed(&points, &(tilted * truth), &footprint(), &config);
        assert!(!fit.applied, "{fit:?}");
        assert_eq!(refined, tilted * truth);
    }

    #[test]
    fn a_wall_on_a_bed_plate_is_registered_to_the_plate_not_the_floor() {
        // The wall stands on a 15 mm plate reaching 120 mm beyond its footprint; the floor is
        // 15 mm lower all around. The reported pose is right: nothing must move.
        let fp = footprint();
        let points = plate_scan(5, 40_000, [[-1.0, 1.5], [-1.2, 1.4]], 0.12);
        let (refined, fit) = refine_with_bed(&points, &Pose::identity(), &fp, &RegistrationConfig::default());
        assert!(fit.applied, "{fit:?}");
        assert!(fit.offset.abs() < 0.001, "fitted the floor: {fit:?}");
        assert!((refined.translation.vector.z).abs() < 0.001, "{refined:?}");
        // Plates with too few points on them are said to be ones: a 10 mm ring of plate beyond
        // the margin, and plates ending inside the margin (45 and 26 mm) in this sparse scan.
        for (reach, why) in [(0.06, "ring"), (0.045, "inside the margin"), (0.026, "just beyond the toe")] {
            let narrow: Vec<[f32; 3]> = points
                .iter()
                .map(|p| {
                    let d = fp.distance(p[0] as f64, p[1] as f64);
                    let z = if d > reach { p[2].min(-0.014) } else { p[2].max(-0.001) };
                    [p[0], p[1], z]
                })
                .collect();
            let (refined, fit) = refine_with_bed(&narrow, &Pose::identity(), &fp, &RegistrationConfig::default());
            assert!(
                !fit.applied && fit.note.as_deref().is_some_and(|n| n.contains("raised surface")),
                "{why}: {fit:?}"
            );
            assert_eq!(refined, Pose::identity(), "{why}");
        }
    }

    #[test]
    fn a_plate_ending_inside_the_margin_is_fitted_on_its_top() {
        // A 20 mm plate reaching 35 mm beyond the footprint (inside the 50 mm margin), the floor
        // 20 mm below it, scanned densely near the wall; the reported pose is 4 mm high and
        // tilted 0.2 degrees about x (which moves the face point below by 3.5 mm along y, not
        // in height). The plate's top beyond the toe corrects the height; the floor must not.
        let mut rng = ChaCha8Rng::seed_from_u64(8);
        let fp = footprint();
        let truth =
            Pose::from_parts(Translation3::new(0.2, -3.0, 1.0), UnitQuaternion::from_euler_angles(0.0, 0.0, 0.1));
        let inv = truth.inverse();
        let points: Vec<[f32; 3]> = (0..60_000)
            .filter_map(|_| {
                let (x, y) = (rng.random_range(-0.3..0.73), rng.random_range(-0.3..0.5));
                let d = fp.distance(x, y);
                (d > 0.0).then(|| {
                    let z = if d <= 0.035 { 0.0 } else { -0.02 } + rng.random_range(-0.0005..0.0005);
                    let p = inv * Point3::new(x, y, z);
                    [p.x as f32, p.y as f32, p.z as f32]
                })
            })
            .collect();
        let error = Pose::from_parts(
            Translation3::new(0.0, 0.0, 0.004),
            UnitQuaternion::from_euler_angles(0.2f64.to_radians(), 0.0, 0.0),
        );
        assert_corrected(&points, &(error * truth), &truth, "");
    }

    #[test]
    fn a_plate_s_edge_seen_face_on_is_no_floor() {
        // A plate reaching 33 mm beyond the footprint, its top seen at a grazing angle (3 000
        // returns), its edge facing the scanner (30 000 returns over its whole height, at one
        // distance), as on combined tuning wall #38; the floor 45 mm below the top (beyond the
        // bed band) or 20 mm (inside it). The reported pose is 4 mm high and tilted: the top
        // must correct it, the edge must not stop it (it did: no level inside the margin, and
        // the edge's median taken for the floor's).
        let fp = footprint();
        let truth = Pose::from_parts(Translation3::new(0.2, -3.0, 1.0), UnitQuaternion::identity());
        let inv = truth.inverse();
        for thickness in [0.045, 0.02] {
            let mut rng = ChaCha8Rng::seed_from_u64(10);
            let mut design_points: Vec<[f64; 3]> = Vec::new();
            while design_points.len() < 3_000 {
                let (x, y) = (rng.random_range(-0.04..0.47), rng.random_range(-0.04..0.0));
                if (1e-4..0.033).contains(&fp.distance(x, y)) {
                    design_points.push([x, y, rng.random_range(-0.0005..0.0005)]);
                }
            }
            for _ in 0..30_000 {
                let x = rng.random_range(0.0..0.43);
                design_points.push([x, -0.033 - rng.random_range(0.0..0.001), -rng.random_range(0.0..thickness)]);
            }
            for _ in 0..20_000 {
                let (x, y) = (rng.random_range(-0.5..0.9), rng.random_range(-0.6..-0.034));
                design_points.push([x, y, -thickness + rng.random_range(-0.0005..0.0005)]);
            }
            let points: Vec<[f32; 3]> = design_points
                .iter()
                .map(|q| {
                    let p = inv * Point3::new(q[0], q[1], q[2]);
                    [p.x as f32, p.y as f32, p.z as f32]
                })
                .collect();
            assert_corrected(&points, &misregistered(&truth), &truth, &format!("plate {thickness} m thick"));
        }
    }

    #[test]
    fn a_strip_is_sloped_along_its_length_only_and_levelled_by_its_median() {
        // A strip 2 m long and 30 mm wide rising 1 mm per metre along x, with a fifth of its
        // returns mixed with the floor below (up to 2 mm low) and a 1 mm/30 mm rise across it
        // at its outer edge (spatter, an edge's returns).
        let mut rng = ChaCha8Rng::seed_from_u64(9);
        let points: Vec<[f64; 3]> = (0..20_000)
            .map(|_| {
                let (x, y) = (rng.random_range(0.0..2.0), rng.random_range(0.0..0.03));
                let mut z = 0.001 * x + y / 30.0 + rng.random_range(-0.0003..0.0003);
                if rng.random_bool(0.2) {
                    z -= rng.random_range(0.0..0.002);
                }
                [x, y, z]
            })
            .collect();
        let [a, b, c] = fit_along_strip(&points).expect("a fit");
        assert!((b - 0.001).abs() < 1e-4, "slope along the strip {b}");
        assert!(c.abs() < 1e-6, "no slope across it (there: 0.033): {c}");
        // The median level of the strip at x = 0: 0.5 mm (the cross rise's middle) less a
        // little of the mixed returns; their mean would take 0.2 mm more off.
        assert!((a - 0.0005).abs() < 0.00012, "level {a}");
    }
}
