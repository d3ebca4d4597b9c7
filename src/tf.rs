//! A small transform buffer for /tf_static and /tf: the latest transform of each child frame,
//! and lookups across chains of frames (the scanner may hang below a tripod or a robot base).

use crate::geometry::Pose;
use crate::msgs::tf2_msgs::TFMessage;
use std::collections::HashMap;

/// Longest parent chain followed; deeper trees (or cycles) are not looked through.
const MAX_DEPTH: usize = 64;

#[derive(Clone, Debug, Default)]
pub struct TfBuffer {
    /// child -> (parent, child-to-parent transform); /tf entries shadow /tf_static ones.
    dynamic: HashMap<String, (String, Pose)>,
    fixed: HashMap<String, (String, Pose)>,
}

fn strip(frame: &str) -> &str {
    frame.strip_prefix('/').unwrap_or(frame)
}

impl TfBuffer {
    /// Stores the transforms of one message (`is_static` for /tf_static).
    pub fn insert(&mut self, msg: &TFMessage, is_static: bool) {
        let map = if is_static { &mut self.fixed } else { &mut self.dynamic };
        for t in &msg.transforms {
            let child = strip(&t.child_frame_id).to_string();
            let parent = strip(&t.header.frame_id).to_string();
            if child.is_empty() || parent.is_empty() || child == parent {
                continue;
            }
            map.insert(child, (parent, t.transform.to_pose()));
        }
    }

    fn parent(&self, child: &str) -> Option<&(String, Pose)> {
        self.dynamic.get(child).or_else(|| self.fixed.get(child))
    }

    /// Frames from `frame` up to its root with the transform from `frame` to each.
    fn chain(&self, frame: &str) -> Vec<(String, Pose)> {
        let mut out = vec![(frame.to_string(), Pose::identity())];
        let mut current = frame.to_string();
        let mut acc = Pose::identity();
        for _ in 0..MAX_DEPTH {
            let Some((parent, t)) = self.parent(&current) else { break };
            acc = t * acc;
            if out.iter().any(|(f, _)| f == parent) {
                break;
            }
            out.push((parent.clone(), acc));
            current = parent.clone();
        }
        out
    }

    /// The transform mapping `source` points into `target` (tf's lookupTransform(target, source)).
    pub fn lookup(&self, target: &str, source: &str) -> Option<Pose> {
        let (target, source) = (strip(target), strip(source));
        let up_from_source = self.chain(source);
        let up_from_target = self.chain(target);
        for (frame, source_to_frame) in &up_from_source {
            if let Some((_, target_to_frame)) = up_from_target.iter().find(|(f, _)| f == frame) {
                return Some(target_to_frame.inverse() * source_to_frame);
            }
        }
        None
    }

    /// `parent->child` of every known transform, for error messages.
    pub fn describe(&self) -> String {
        let mut edges: Vec<String> = self
            .fixed
            .iter()
            .chain(self.dynamic.iter())
            .map(|(child, (parent, _))| format!("{parent}->{child}"))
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
    use crate::geometry::pose_from_tf;
    use crate::msgs::geometry_msgs::{Transform, TransformStamped};
    use crate::msgs::std_msgs::Header;
    use nalgebra::Point3;

    fn stamped(parent: &str, child: &str, pose: &Pose) -> TransformStamped {
        TransformStamped {
            header: Header::new(Default::default(), parent),
            child_frame_id: child.into(),
            transform: Transform::from_pose(pose),
        }
    }

    #[test]
    fn chains_compose_like_naive_matrix_products() {
        let s = std::f64::consts::FRAC_1_SQRT_2;
        let wall_from_base = pose_from_tf([2.0, -3.0, 0.0], [0.0, 0.0, s, s]);
        let base_from_scanner = pose_from_tf([0.1, 0.0, 1.5], [0.0, s, 0.0, s]);
        let wall_from_marker = pose_from_tf([5.0, 5.0, 0.0], [0.0, 0.0, 0.0, 1.0]);
        let mut tf = TfBuffer::default();
        tf.insert(&TFMessage { transforms: vec![stamped("/wall", "base", &wall_from_base)] }, true);
        tf.insert(&TFMessage { transforms: vec![stamped("base", "scanner", &base_from_scanner)] }, false);
        tf.insert(&TFMessage { transforms: vec![stamped("wall", "marker", &wall_from_marker)] }, true);
        let p = Point3::new(0.3, -0.2, 4.0);
        let expected = wall_from_base.to_homogeneous() * base_from_scanner.to_homogeneous() * p.to_homogeneous();
        let got = tf.lookup("wall", "scanner").expect("chain") * p;
        assert!((got.coords - expected.xyz()).norm() < 1e-12);
        // Across branches: scanner -> marker goes up to wall and back down.
        let m = tf.lookup("marker", "scanner").expect("branches") * p;
        let naive = wall_from_marker.inverse().to_homogeneous() * expected;
        assert!((m.coords - naive.xyz()).norm() < 1e-12);
        assert!(tf.lookup("wall", "nowhere").is_none());
        assert!(tf.lookup("wall", "wall").is_some());
        assert_eq!(tf.describe(), "base->scanner, wall->base, wall->marker");
    }

    #[test]
    fn cycles_do_not_hang() {
        let id = Pose::identity();
        let mut tf = TfBuffer::default();
        tf.insert(&TFMessage { transforms: vec![stamped("a", "b", &id), stamped("b", "a", &id)] }, false);
        assert!(tf.lookup("c", "a").is_none());
    }
}
