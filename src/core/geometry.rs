//! Rigid transforms and the face frame: the 2-D coordinates (u along the wall, v up) in which
//! the deviation map, the interlayer lines and the filaments live.

use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

/// Scanner-to-design transform (standard tf semantics: `p_design = T * p_scanner`).
pub type Pose = Isometry3<f64>;

/// Builds a pose from a tf/geometry_msgs translation and (x, y, z, w) quaternion.
pub fn pose_from_tf(translation: [f64; 3], rotation_xyzw: [f64; 4]) -> Pose {
    let [x, y, z, w] = rotation_xyzw;
    let q = UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(w, x, y, z));
    Isometry3::from_parts(Translation3::new(translation[0], translation[1], translation[2]), q)
}

/// The design face that the scanner looks at, and its 2-D coordinates: u along the wall, v up
/// from the print bed, w out of the material along the face's normal.
///
/// Every mapping between face coordinates and the design frame goes through this type, so that
/// a face parametrised along a curved path changes this type alone. Today a face is planar: a
/// face point (u, v) sits at `origin + u * u_axis + v * v_axis` in the design frame. `v_axis`
/// is the design's up direction projected onto the face, `u_axis = v_axis x normal`, so
/// (u, v, normal) is right-handed and u grows to the right as the scanner sees the face. The face
/// spans `u in [0, width]`, `v in [0, height]`; v = 0 is the print bed.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Face {
    origin: [f64; 3],
    u_axis: [f64; 3],
    v_axis: [f64; 3],
    /// Outward unit normal (from the material towards the scanner).
    normal: [f64; 3],
    pub width: f64,
    pub height: f64,
}

/// A face's frame at one place along it: the design-frame point at (u, 0) and the unit
/// directions of growing u and v there.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FaceFrame {
    pub origin: [f64; 3],
    pub u_axis: [f64; 3],
    pub v_axis: [f64; 3],
}

impl Face {
    /// A planar face: `u_axis`, `v_axis` and the outward `normal` orthonormal and
    /// right-handed, spanning `width` along u and `height` along v from `origin`.
    pub fn planar(
        origin: [f64; 3],
        u_axis: [f64; 3],
        v_axis: [f64; 3],
        normal: [f64; 3],
        width: f64,
        height: f64,
    ) -> Self {
        Self { origin, u_axis, v_axis, normal, width, height }
    }

    /// The face's frame at u = 0, as the outputs publish it (`FilamentArray.face_*`,
    /// filaments.json's face), which for a planar face holds everywhere. Only those outputs
    /// read it (tests/layering.rs): every other use of face coordinates goes through the
    /// mappings below, which a curved face will redefine.
    pub fn frame_at_start(&self) -> FaceFrame {
        FaceFrame { origin: self.origin, u_axis: self.u_axis, v_axis: self.v_axis }
    }

    /// The outward unit normal at `u` (the same everywhere on a planar face).
    pub fn normal_at(&self, _u: f64) -> [f64; 3] {
        self.normal
    }

    /// Design-frame point at face coordinates (u, v), `w` out of the face along its normal.
    #[inline]
    pub fn point(&self, u: f64, v: f64, w: f64) -> Point3<f64> {
        self.to_design(u, v) + Vector3::from(self.normal_at(u)) * w
    }

    /// The v of design-frame height `z`: measured from the face's bottom edge along its up
    /// axis, so a design whose bed is not at z = 0, or a leaning face, still lines up.
    pub fn v_of_height(&self, z: f64) -> f64 {
        let up = self.v_axis[2];
        let scale = if up.abs() > 1e-6 { 1.0 / up } else { 1.0 };
        (z - self.origin[2]) * scale
    }

    /// The face coordinates of scanner-frame points, for a scan whose scanner-to-design
    /// transform is `pose`: one map per scan, applied to every point.
    pub fn map_from(&self, pose: &Pose) -> FaceMap {
        let r = pose.rotation.to_rotation_matrix();
        let t = pose.translation.vector - Vector3::from(self.origin);
        let axes = [self.u_axis, self.v_axis, self.normal].map(Vector3::from);
        FaceMap { a: axes.map(|x| r.matrix().transpose() * x), b: axes.map(|x| x.dot(&t)) }
    }

    /// Face coordinates (u, v, w) of a design-frame point; w is the height above the face plane
    /// along the outward normal.
    pub fn to_face(&self, p: &Point3<f64>) -> [f64; 3] {
        let d = p - Point3::from(self.origin);
        [d.dot(&Vector3::from(self.u_axis)), d.dot(&Vector3::from(self.v_axis)), d.dot(&Vector3::from(self.normal))]
    }

    /// Design-frame point of face coordinates (u, v) on the face plane.
    pub fn to_design(&self, u: f64, v: f64) -> Point3<f64> {
        Point3::from(self.origin) + Vector3::from(self.u_axis) * u + Vector3::from(self.v_axis) * v
    }
}

/// Face coordinates (u, v, w) of scanner-frame points for one scan (see [`Face::map_from`]):
/// for a planar face one affine map, `u = a_u . p + b_u` and so on.
pub struct FaceMap {
    a: [Vector3<f64>; 3],
    b: [f64; 3],
}

impl FaceMap {
    #[inline]
    pub fn apply(&self, p: &Vector3<f64>) -> [f64; 3] {
        [0, 1, 2].map(|k| self.a[k].dot(p) + self.b[k])
    }
}

/// The cubic smoothstep of `t` clamped to [0, 1]: 0 at 0, 1 at 1, flat at both ends, so a
/// blend or a rise built with it has no kink where it starts or ends.
pub fn smoothstep(t: f64) -> f64 {
    let t = t.clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn face() -> Face {
        Face::planar([1.0, 2.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0], 0.43, 1.685)
    }

    #[test]
    fn face_round_trip() {
        let face = face();
        let p = face.to_design(0.2, 0.5) + Vector3::new(0.0, -0.01, 0.0);
        let [u, v, w] = face.to_face(&p);
        assert!((u - 0.2).abs() < 1e-12 && (v - 0.5).abs() < 1e-12 && (w - 0.01).abs() < 1e-12);
        assert!((face.point(u, v, w) - p).norm() < 1e-12);
    }

    #[test]
    fn scanner_points_map_to_the_face_coordinates_of_their_design_points() {
        let face = face();
        // pose_from_tf normalises the quaternion.
        let pose = pose_from_tf([0.3, -2.0, 0.8], [0.1, -0.05, 0.3, 0.95]);
        let map = face.map_from(&pose);
        for p in [Point3::new(0.0, 0.0, 0.0), Point3::new(0.5, 3.0, -0.2), Point3::new(-1.0, 2.5, 0.7)] {
            let want = face.to_face(&(pose * p));
            let got = map.apply(&p.coords);
            assert!((0..3).all(|k| (got[k] - want[k]).abs() < 1e-12), "{got:?} {want:?}");
        }
    }

    #[test]
    fn heights_become_v_along_the_up_axis_from_the_bottom_edge() {
        let mut face = face();
        face.origin[2] = 0.05;
        assert!((face.v_of_height(0.55) - 0.5).abs() < 1e-12);
        // Leaning back 10 degrees: the up axis is longer than its height.
        let (s, c) = 10f64.to_radians().sin_cos();
        let leaning = Face::planar([0.0; 3], [1.0, 0.0, 0.0], [0.0, s, c], [0.0, -c, s], 1.0, 1.0);
        assert!((leaning.v_of_height(c) - 1.0).abs() < 1e-12);
    }

    #[test]
    fn tf_quaternion_order_is_xyzw() {
        // 90 degrees about z: x axis goes to y.
        let s = std::f64::consts::FRAC_1_SQRT_2;
        let pose = pose_from_tf([0.0, 0.0, 1.0], [0.0, 0.0, s, s]);
        let p = pose * Point3::new(1.0, 0.0, 0.0);
        assert!((p - Point3::new(0.0, 1.0, 1.0)).norm() < 1e-12);
    }
}

/// The v of a polyline ([u, v] points, u increasing) at `u`, linear between points and held
/// constant beyond its ends. NaN for an empty polyline.
pub fn polyline_at(polyline: &[[f64; 2]], u: f64) -> f64 {
    let (Some(first), Some(last)) = (polyline.first(), polyline.last()) else {
        return f64::NAN;
    };
    if u <= first[0] {
        return first[1];
    }
    if u >= last[0] {
        return last[1];
    }
    let i = polyline.partition_point(|p| p[0] <= u).clamp(1, polyline.len() - 1);
    on_segment(polyline[i - 1], polyline[i], u)
}

fn on_segment([u0, v0]: [f64; 2], [u1, v1]: [f64; 2], u: f64) -> f64 {
    if u1 - u0 <= f64::EPSILON {
        return v1;
    }
    v0 + (v1 - v0) * (u - u0) / (u1 - u0)
}

/// [`polyline_at`] for a run of nearby `u` on one polyline: it remembers the segment found
/// last, so points in scan-line order skip the search. Gives polyline_at's value.
#[derive(Clone, Copy, Debug, Default)]
pub struct PolylineCursor {
    segment: usize,
}

impl PolylineCursor {
    pub fn at(&mut self, polyline: &[[f64; 2]], u: f64) -> f64 {
        let n = polyline.len();
        if n < 2 || !(u > polyline[0][0] && u < polyline[n - 1][0]) {
            return polyline_at(polyline, u);
        }
        let i = self.segment;
        if !((1..n).contains(&i) && polyline[i - 1][0] <= u && u < polyline[i][0]) {
            self.segment = polyline.partition_point(|p| p[0] <= u).clamp(1, n - 1);
        }
        on_segment(polyline[self.segment - 1], polyline[self.segment], u)
    }
}

#[cfg(test)]
mod polyline_tests {
    use super::{polyline_at, PolylineCursor};

    #[test]
    fn the_cursor_gives_polyline_at_in_any_order() {
        let p: Vec<[f64; 2]> = (0..40).map(|i| [(i as f64).powf(1.3) * 0.01, ((i * 37) % 11) as f64]).collect();
        let mut cursor = PolylineCursor::default();
        let us =
            (0..500).map(|k| -0.05 + 0.0013 * k as f64).chain((0..200).map(|k| ((k * 7919) % 997) as f64 * 0.0011));
        for u in us.chain([f64::NAN, p[5][0], p[39][0]]) {
            let (got, want) = (cursor.at(&p, u), polyline_at(&p, u));
            assert!(got.to_bits() == want.to_bits() || (got.is_nan() && want.is_nan()), "u {u}: {got} vs {want}");
        }
        assert!(PolylineCursor::default().at(&[], 0.3).is_nan());
    }

    #[test]
    fn interpolates_and_clamps() {
        let p = [[0.0, 1.0], [1.0, 3.0], [2.0, 3.0]];
        assert_eq!(polyline_at(&p, -1.0), 1.0);
        assert_eq!(polyline_at(&p, 0.5), 2.0);
        assert_eq!(polyline_at(&p, 1.5), 3.0);
        assert_eq!(polyline_at(&p, 9.0), 3.0);
        assert!(polyline_at(&[], 0.0).is_nan());
    }
}
