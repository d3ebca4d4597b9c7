//! What the node makes of a printing path message: the print plan it gives (none for a path
//! that gives no plan: the previous plan stays, so the newest *valid* path wins) and what the
//! node logs about it. Pure, so every case is tested with its exact text.

use crate::core::config::Config;
use crate::core::plan::PrintPlan;
use crate::msgs::convert;
use crate::msgs::nav_msgs::Path;

/// One log line, at its level.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Line {
    Info(String),
    Warn(String),
}

/// The outcome of one path message.
#[derive(Clone, Debug, PartialEq)]
pub struct PathUpdate {
    /// The new plan; None keeps the one the node has.
    pub plan: Option<PrintPlan>,
    pub lines: Vec<Line>,
    /// Why the path gave no plan ("ignored (N poses): ..."), for the status to say while the
    /// node has no plan: "waiting for printing path (nothing on ...)" would not be true.
    pub ignored: Option<String>,
    /// The plan this path gave, as `/diagnostics` shows it for as long as it is in use
    /// (`printing_path`), with the frame warning: a log line scrolls away, the status stays.
    pub summary: Option<String>,
}

/// The plan of `path` (received on `topic`) and what to log.
pub fn path_update(path: &Path, config: &Config, topic: &str) -> PathUpdate {
    let mut lines = Vec::new();
    let design = &config.frames.design;
    let frame = path.header.frame_id.trim_start_matches('/');
    let other_frame = (!frame.is_empty() && frame != design)
        .then(|| format!("in frame {:?}, not the design frame {design:?}", path.header.frame_id));
    if let Some(where_) = &other_frame {
        lines.push(Line::Warn(format!("printing path is {where_}; using it as is")));
    }
    match convert::print_plan(path, config.plan.layer_z_tolerance) {
        Ok(plan) => {
            let plan_text = format!(
                "{} poses, {} layers, nominal layer height {:.1} mm",
                path.poses.len(),
                plan.layer_count(),
                plan.nominal_layer_height() * 1e3
            );
            lines.push(Line::Info(format!("printing path: {plan_text}")));
            let summary = match &other_frame {
                Some(where_) => format!("{plan_text}; {where_} (used as is)"),
                None => plan_text,
            };
            PathUpdate { plan: Some(plan), lines, ignored: None, summary: Some(summary) }
        }
        Err(e) => {
            let why = format!("ignored ({} poses): {e}", path.poses.len());
            lines.push(Line::Warn(format!("printing path on {topic} {why}; the previous path stays")));
            PathUpdate { plan: None, lines, ignored: Some(why), summary: None }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::msgs::builtin_interfaces::Time;
    use crate::msgs::geometry_msgs::{Point, Pose, PoseStamped, Quaternion};
    use crate::msgs::std_msgs::Header;

    fn path(frame: &str, z: &[f64]) -> Path {
        let header = Header::new(Time { sec: 1, nanosec: 0 }, frame);
        let poses = z
            .iter()
            .map(|&z| PoseStamped {
                header: header.clone(),
                pose: Pose {
                    position: Point { x: 0.0, y: 0.0, z },
                    orientation: Quaternion { x: 0.0, y: 0.0, z: 0.0, w: 1.0 },
                },
            })
            .collect();
        Path { header, poses }
    }

    fn update(p: &Path) -> PathUpdate {
        path_update(p, &Config::default(), "/printing_path")
    }

    #[test]
    fn an_empty_path_is_ignored_and_says_so() {
        let u = update(&path("wall", &[]));
        assert_eq!(u.plan, None);
        let Line::Warn(w) = &u.lines[0] else { panic!("{u:?}") };
        assert_eq!(
            w,
            "printing path on /printing_path ignored (0 poses): print plan has no layers: no pose of the printing \
             path is above the bed (finite z > 0); the previous path stays"
        );
        assert_eq!(
            u.ignored.as_deref(),
            Some("ignored (0 poses): print plan has no layers: no pose of the printing path is above the bed (finite z > 0)")
        );
        assert_eq!(u.summary, None, "an ignored path leaves the summary of the plan in use");
        // Only bed-level moves (z <= 0) give no layer either.
        assert_eq!(update(&path("wall", &[0.0, -0.01])).plan, None);
    }

    #[test]
    fn one_layer_is_a_plan() {
        let u = update(&path("wall", &[0.05, 0.05, 0.052]));
        assert_eq!(u.plan.as_ref().map(PrintPlan::layer_count), Some(1));
        assert_eq!(u.lines, vec![Line::Info("printing path: 3 poses, 1 layers, nominal layer height 50.7 mm".into())]);
    }

    #[test]
    fn unsorted_and_repeated_heights_make_sorted_layers() {
        let u = update(&path("wall", &[0.10, 0.05, 0.15, 0.05, 0.10, 0.15]));
        assert_eq!(u.plan.expect("plan").layer_tops, vec![0.05, 0.10, 0.15]);
        assert_eq!(u.lines, vec![Line::Info("printing path: 6 poses, 3 layers, nominal layer height 50.0 mm".into())]);
    }

    #[test]
    fn a_path_in_another_frame_is_used_with_a_warning() {
        let u = update(&path("/tool0", &[0.05, 0.10]));
        assert!(u.plan.is_some());
        assert_eq!(
            u.lines[0],
            Line::Warn("printing path is in frame \"/tool0\", not the design frame \"wall\"; using it as is".into())
        );
        assert_eq!(
            u.summary.as_deref(),
            Some("2 poses, 2 layers, nominal layer height 50.0 mm; in frame \"/tool0\", not the design frame \"wall\" (used as is)")
        );
        // The design frame with a leading slash is the design frame.
        let same = update(&path("/wall", &[0.05]));
        assert_eq!(same.lines.len(), 1);
        assert_eq!(same.summary.as_deref(), Some("1 poses, 1 layers, nominal layer height 50.0 mm"));
    }

    #[test]
    fn the_newest_valid_path_wins() {
        let mut plan: Option<PrintPlan> = None;
        for p in [path("wall", &[0.05, 0.10]), path("wall", &[0.05, 0.10, 0.15]), path("wall", &[])] {
            if let Some(new) = update(&p).plan {
                plan = Some(new);
            }
        }
        assert_eq!(plan.map(|p| p.layer_count()), Some(3), "the empty path replaced the valid one");
    }
}
