//! A transform buffer for /tf_static and /tf: a stamped history of each child frame, and
//! lookups across chains of frames (the scanner may hang below a tripod or a robot base), at a
//! scan's stamp or at the latest. Dynamic (/tf) transforms are interpolated between the two
//! samples around the stamp and expire after a cache window, as tf2's buffer does; static ones
//! hold until replaced (a tripod moved and its /tf_static republished: each scan uses the one
//! valid at its stamp). Transforms come in as plain (parent, child, stamp, pose); the message
//! shells convert `tf2_msgs/TFMessage` into them.

use crate::core::geometry::Pose;
use std::collections::{HashMap, VecDeque};

/// Longest parent chain followed; deeper trees (or cycles) are not looked through.
const MAX_DEPTH: usize = 64;
/// Transforms kept per child frame and source (static or dynamic): enough for a scanner moved
/// around a wall many times, bounded so that a 100 Hz /tf publisher cannot grow the buffer.
const HISTORY: usize = 256;

/// One transform: maps points in `child` into `parent`, valid from `stamp_ns` on.
#[derive(Clone, Debug, PartialEq)]
pub struct StampedTransform {
    pub parent: String,
    pub child: String,
    pub stamp_ns: i64,
    pub pose: Pose,
}

#[derive(Clone, Debug, Default)]
pub struct TfBuffer {
    /// child -> history sorted by stamp; /tf entries shadow /tf_static ones.
    dynamic: HashMap<String, VecDeque<(i64, String, Pose)>>,
    fixed: HashMap<String, VecDeque<(i64, String, Pose)>>,
    /// Dynamic samples older than this before a child's newest are dropped; `None` keeps all
    /// (a replay knows every transform of its recording up front).
    cache_ns: Option<i64>,
}

fn strip(frame: &str) -> &str {
    frame.strip_prefix('/').unwrap_or(frame)
}

/// The static entry valid at `at`: the latest stamped at or before it, else (nothing that old)
/// the latest of all; `None` means the latest.
fn static_at(history: &VecDeque<(i64, String, Pose)>, at: Option<i64>) -> Option<(&str, Pose)> {
    let entry = match at {
        Some(t) => history.iter().rev().find(|(s, _, _)| *s <= t).or_else(|| history.back()),
        None => history.back(),
    }?;
    Some((entry.1.as_str(), entry.2))
}

/// The dynamic transform at `at`: interpolated between the samples around it (translation
/// linearly, rotation by slerp) when both have the same parent; the nearest sample outside the
/// sampled span; the latest when `None`.
fn dynamic_at(history: &VecDeque<(i64, String, Pose)>, at: Option<i64>) -> Option<(&str, Pose)> {
    let last = history.back()?;
    let Some(t) = at else { return Some((last.1.as_str(), last.2)) };
    let after = history.partition_point(|(s, _, _)| *s < t);
    let (a, b) = match (after.checked_sub(1).and_then(|i| history.get(i)), history.get(after)) {
        (Some(a), Some(b)) => (a, b),
        (Some(only), None) | (None, Some(only)) => return Some((only.1.as_str(), only.2)),
        (None, None) => return None,
    };
    if b.0 == t || a.1 != b.1 {
        return Some((b.1.as_str(), b.2));
    }
    let f = (t - a.0) as f64 / (b.0 - a.0) as f64;
    let translation = a.2.translation.vector.lerp(&b.2.translation.vector, f);
    let rotation = a.2.rotation.slerp(&b.2.rotation, f);
    let pose = Pose::from_parts(nalgebra::Translation3::from(translation), rotation);
    Some((a.1.as_str(), pose))
}

impl TfBuffer {
    /// A buffer whose dynamic transforms expire `cache` after each child's newest (tf2's
    /// default is 10 s): what a live node keeps.
    pub fn with_cache(cache: std::time::Duration) -> Self {
        Self { cache_ns: Some(i64::try_from(cache.as_nanos()).unwrap_or(i64::MAX)), ..Self::default() }
    }

    /// Stores one transform (`is_static` for /tf_static). Frames with a leading `/` are the
    /// same frames without it; self-loops and unnamed frames are ignored.
    pub fn insert(&mut self, t: StampedTransform, is_static: bool) {
        let child = strip(&t.child).to_string();
        let parent = strip(&t.parent).to_string();
        if child.is_empty() || parent.is_empty() || child == parent {
            return;
        }
        let map = if is_static { &mut self.fixed } else { &mut self.dynamic };
        let history = map.entry(child).or_default();
        let at = history.partition_point(|(s, _, _)| *s <= t.stamp_ns);
        history.insert(at, (t.stamp_ns, parent, t.pose));
        if history.len() > HISTORY {
            history.pop_front();
        }
        if let (false, Some(cache), Some(&(newest, _, _))) = (is_static, self.cache_ns, history.back()) {
            while history.front().is_some_and(|(s, _, _)| *s < newest.saturating_sub(cache)) {
                history.pop_front();
            }
        }
    }

    fn parent(&self, child: &str, at: Option<i64>) -> Option<(&str, Pose)> {
        let dynamic = self.dynamic.get(child).and_then(|h| dynamic_at(h, at));
        dynamic.or_else(|| self.fixed.get(child).and_then(|h| static_at(h, at)))
    }

    /// Frames from `frame` up to its root with the transform from `frame` to each.
    fn chain(&self, frame: &str, at: Option<i64>) -> Vec<(String, Pose)> {
        let mut out = vec![(frame.to_string(), Pose::identity())];
        let mut current = frame.to_string();
        let mut acc = Pose::identity();
        for _ in 0..MAX_DEPTH {
            let Some((parent, t)) = self.parent(&current, at) else { break };
            acc = t * acc;
            if out.iter().any(|(f, _)| f == parent) {
                break;
            }
            out.push((parent.to_string(), acc));
            current = parent.to_string();
        }
        out
    }

    /// The transform mapping `source` points into `target` (tf's lookupTransform(target,
    /// source, time)), each link as it was at `at` (the latest when `None`).
    pub fn lookup(&self, target: &str, source: &str, at: Option<i64>) -> Option<Pose> {
        let (target, source) = (strip(target), strip(source));
        let up_from_source = self.chain(source, at);
        let up_from_target = self.chain(target, at);
        for (frame, source_to_frame) in &up_from_source {
            if let Some((_, target_to_frame)) = up_from_target.iter().find(|(f, _)| f == frame) {
                return Some(target_to_frame.inverse() * source_to_frame);
            }
        }
        None
    }

    /// `parent->child` of every known transform, sorted, for error messages ("none" if empty).
    pub fn describe(&self) -> String {
        let mut edges: Vec<String> = self
            .fixed
            .iter()
            .chain(self.dynamic.iter())
            .flat_map(|(child, h)| h.iter().map(move |(_, parent, _)| format!("{parent}->{child}")))
            .collect();
        edges.sort();
        edges.dedup();
        if edges.is_empty() {
            "none".into()
        } else {
            edges.join(", ")
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::core::geometry::pose_from_tf;
    use nalgebra::Point3;

    fn t(parent: &str, child: &str, stamp_ns: i64, pose: &Pose) -> StampedTransform {
        StampedTransform { parent: parent.into(), child: child.into(), stamp_ns, pose: *pose }
    }

    #[test]
    fn chains_compose_like_naive_matrix_products() {
        let s = std::f64::consts::FRAC_1_SQRT_2;
        let wall_from_base = pose_from_tf([2.0, -3.0, 0.0], [0.0, 0.0, s, s]);
        let base_from_scanner = pose_from_tf([0.1, 0.0, 1.5], [0.0, s, 0.0, s]);
        let wall_from_marker = pose_from_tf([5.0, 5.0, 0.0], [0.0, 0.0, 0.0, 1.0]);
        let mut tf = TfBuffer::default();
        tf.insert(t("/wall", "base", 0, &wall_from_base), true);
        tf.insert(t("base", "scanner", 0, &base_from_scanner), false);
        tf.insert(t("wall", "marker", 0, &wall_from_marker), true);
        let p = Point3::new(0.3, -0.2, 4.0);
        let expected = wall_from_base.to_homogeneous() * base_from_scanner.to_homogeneous() * p.to_homogeneous();
        let got = tf.lookup("wall", "scanner", None).expect("chain") * p;
        assert!((got.coords - expected.xyz()).norm() < 1e-12);
        // Across branches: scanner -> marker goes up to wall and back down.
        let m = tf.lookup("marker", "scanner", None).expect("branches") * p;
        let naive = wall_from_marker.inverse().to_homogeneous() * expected;
        assert!((m.coords - naive.xyz()).norm() < 1e-12);
        assert!(tf.lookup("wall", "nowhere", None).is_none());
        assert!(tf.lookup("wall", "wall", None).is_some());
        assert_eq!(tf.describe(), "base->scanner, wall->base, wall->marker");
    }

    #[test]
    fn lookups_at_a_stamp_use_the_transform_valid_then() {
        let at = |y: f64| pose_from_tf([0.0, y, 0.0], [0.0, 0.0, 0.0, 1.0]);
        let mut tf = TfBuffer::default();
        // Inserted out of order: the history is kept sorted by stamp.
        tf.insert(t("wall", "scanner", 20, &at(2.0)), true);
        tf.insert(t("wall", "scanner", 10, &at(1.0)), true);
        let y = |tf: &TfBuffer, stamp| tf.lookup("wall", "scanner", stamp).expect("known").translation.vector.y;
        assert_eq!(y(&tf, Some(15)), 1.0);
        assert_eq!(y(&tf, Some(20)), 2.0);
        assert_eq!(y(&tf, None), 2.0);
        // Older than every transform: the latest stands in, as before any was recorded.
        assert_eq!(y(&tf, Some(5)), 2.0);
        // A dynamic transform shadows the static one.
        tf.insert(t("wall", "scanner", 12, &at(7.0)), false);
        assert_eq!(y(&tf, Some(15)), 7.0);
    }

    #[test]
    fn dynamic_transforms_interpolate_and_expire() {
        let s = std::f64::consts::FRAC_1_SQRT_2;
        let a = pose_from_tf([0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0]);
        let b = pose_from_tf([2.0, 0.0, 0.0], [0.0, 0.0, s, s]);
        let mut tf = TfBuffer::with_cache(std::time::Duration::from_nanos(1_000));
        tf.insert(t("wall", "scanner", 100, &a), false);
        tf.insert(t("wall", "scanner", 200, &b), false);
        let mid = tf.lookup("wall", "scanner", Some(150)).expect("between samples");
        assert!((mid.translation.vector.x - 1.0).abs() < 1e-12);
        // Half of a 90 degree turn about z.
        assert!((mid.rotation.angle() - std::f64::consts::FRAC_PI_4).abs() < 1e-12);
        // Outside the sampled span: the nearest sample.
        assert_eq!(tf.lookup("wall", "scanner", Some(50)).expect("before").translation.vector.x, 0.0);
        assert_eq!(tf.lookup("wall", "scanner", Some(500)).expect("after").translation.vector.x, 2.0);
        // A sample 1.5 us newer pushes both older ones out of the 1 us cache.
        tf.insert(t("wall", "scanner", 1_700, &a), false);
        assert_eq!(tf.dynamic["scanner"].len(), 1);
    }

    #[test]
    fn history_is_bounded() {
        let mut tf = TfBuffer::default();
        for i in 0..(HISTORY as i64 * 3) {
            tf.insert(t("wall", "scanner", i, &Pose::identity()), false);
        }
        assert_eq!(tf.dynamic["scanner"].len(), HISTORY);
    }

    #[test]
    fn cycles_do_not_hang() {
        let id = Pose::identity();
        let mut tf = TfBuffer::default();
        tf.insert(t("a", "b", 0, &id), false);
        tf.insert(t("b", "a", 0, &id), false);
        assert!(tf.lookup("c", "a", None).is_none());
    }
}
