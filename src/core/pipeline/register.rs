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

/// Floor points near the bed plane around the wall, in the design frame as `pose` places them.
fn bed_candidates(
    points: &[[f32; 3]],
    pose: &Pose,
    footprint: &Footprint,
    config: &RegistrationConfig,
) -> Vec<[f64; 3]> {
    let m = pose.to_homogeneous();
    points
        .iter()
        .filter_map(|p| {
            let q = m.transform_point(&Point3::new(p[0] as f64, p[1] as f64, p[2] as f64));
            let d = footprint.distance(q.x, q.y);
            let near_bed = (q.z - footprint.bed_z).abs() <= config.bed_band;
            (near_bed && d >= config.bed_margin && d <= config.bed_radius).then_some([q.x, q.y, q.z])
        })
        .collect()
}

/// Refines `pose` so that the scan's bed is the design's bed plane; returns the pose to use.
pub fn refine_with_bed(
    points: &[[f32; 3]],
    pose: &Pose,
    footprint: &Footprint,
    config: &RegistrationConfig,
) -> (Pose, BedFit) {
    let mut fit = BedFit::default();
    if !config.bed_refine {
        fit.note = Some("registration.bed_refine is off".into());
        return (*pose, fit);
    }
    let mut inliers = bed_candidates(points, pose, footprint, config);
    let mut plane = None;
    // Robust refits: drop points beyond 3 robust sigmas (clutter, noise) each round.
    for _ in 0..4 {
        if inliers.len() < config.bed_min_points {
            break;
        }
        let Some(p) = fit_plane(&inliers) else { break };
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
        fit.note = Some(format!(
            "only {} bed points within {:.0} mm of the bed around the wall (need {})",
            fit.points,
            config.bed_band * 1e3,
            config.bed_min_points
        ));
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
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let inv = truth.inverse();
        (0..20_000)
            .map(|i| {
                let (x, y) = (rng.random_range(-0.8..1.2), rng.random_range(-0.9..1.0));
                let z = if i % 10 == 0 { rng.random_range(0.0..0.02) } else { rng.random_range(-0.0005..0.0005) };
                let p = inv * Point3::new(x, y, z);
                [p.x as f32, p.y as f32, p.z as f32]
            })
            .collect()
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
}
