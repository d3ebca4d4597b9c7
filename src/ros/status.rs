//! The node's `/diagnostics` status, as ROS 2 `diagnostic_updater` publishes it: one
//! `DiagnosticArray` every second from start-up (and at once when a scan is done), so an
//! aggregator never marks the node stale while TLS scans are minutes apart. What the status says
//! is decided here from plain state ([`decide`]); `node` only reads the state and publishes.
//!
//! Levels, as `diagnostic_updater` users read them:
//! - before the first result, a missing printing path or scanner transform is WARN: a scan
//!   arriving now could not be processed (it would be held, then fail), which an operator should
//!   see in yellow; waiting for the first scan with both there is OK, since that is the node's
//!   normal idle state between start-up and the first scan of a print (TLS scans come when the
//!   print says so, not at a rate), and a WARN there would be a permanent false alarm;
//! - after a scan, the level and message of its result (OK, WARN, or ERROR when it failed);
//! - `diagnostics.max_scan_age` (0 = off): WARN (at least) "no scan for N s" when the last scan
//!   arrived, or the node started, longer ago than that.

use crate::core::config::DiagnosticsConfig;
use crate::msgs::diagnostic_msgs::DiagnosticStatus;

/// What the node knows when it publishes its status.
#[derive(Clone, Debug, PartialEq)]
pub struct State<'a> {
    /// A printing path has been received (and parsed).
    pub path: bool,
    /// Why the last printing path received gave no plan, if it did not.
    pub path_ignored: Option<&'a str>,
    /// The scanner pose is known: a transform design frame -> scanner frame (the last scan's;
    /// any transform before the first scan, when the scanner frame is not known yet), or
    /// `frames.static_scanner_pose`.
    pub transform: bool,
    /// The last scan's `header.frame_id`, once one arrived.
    pub scanner_frame: Option<&'a str>,
    pub scans_received: u64,
    /// Level and message of the last scan's result (processed or failed).
    pub last: Option<(u8, &'a str)>,
    /// Seconds since the last scan arrived, or since start-up when none has.
    pub since_scan_s: f64,
}

/// Names the status mentions: resolved topics and the design frame.
#[derive(Clone, Debug, PartialEq)]
pub struct Names<'a> {
    pub path_topic: &'a str,
    pub scan_topic: &'a str,
    /// Where transforms are read, e.g. "/tf_static or /tf".
    pub tf_topics: &'a str,
    pub design_frame: &'a str,
}

/// The status name: `<fully qualified node name>: scan processing`.
pub fn status_name(fully_qualified_node_name: &str) -> String {
    format!("{fully_qualified_node_name}: scan processing")
}

/// Level and message of the status for `state` (see the module doc for the levels).
pub fn decide(state: &State<'_>, names: &Names<'_>, config: &DiagnosticsConfig) -> (u8, String) {
    let max_age = config.max_scan_age;
    let stale = (max_age > 0.0 && state.since_scan_s > max_age)
        .then(|| format!("no scan for {:.0} s (diagnostics.max_scan_age = {max_age} s)", state.since_scan_s));
    if let Some((level, message)) = state.last {
        return match stale {
            Some(age) => (level.max(DiagnosticStatus::WARN), format!("{age}; last scan: {message}")),
            None => (level, message.to_string()),
        };
    }
    let mut missing = Vec::new();
    if !state.path {
        missing.push(match state.path_ignored {
            Some(why) => format!("printing path (the last one on {} was {why})", names.path_topic),
            None => format!("printing path (nothing on {})", names.path_topic),
        });
    }
    if !state.transform {
        missing.push(match state.scanner_frame {
            Some(frame) => {
                format!("transform from the scanner frame {frame:?} to {:?} on {}", names.design_frame, names.tf_topics)
            }
            None => format!("transform from the scanner frame (nothing on {})", names.tf_topics),
        });
    }
    if state.scans_received == 0 {
        missing.push(format!("first scan (nothing on {})", names.scan_topic));
    }
    let (level, message) = if missing.is_empty() {
        (DiagnosticStatus::OK, "processing the first scan".to_string())
    } else {
        let level = if state.path && state.transform { DiagnosticStatus::OK } else { DiagnosticStatus::WARN };
        (level, format!("waiting for {}", missing.join(", ")))
    };
    match stale {
        Some(age) => (DiagnosticStatus::WARN, format!("{message}; {age}")),
        None => (level, message),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::msgs::diagnostic_msgs::DiagnosticStatus as D;

    const NAMES: Names<'static> = Names {
        path_topic: "/printing_path",
        scan_topic: "/scan",
        tf_topics: "/tf_static or /tf",
        design_frame: "wall",
    };

    fn start() -> State<'static> {
        State {
            path: false,
            path_ignored: None,
            transform: false,
            scanner_frame: None,
            scans_received: 0,
            last: None,
            since_scan_s: 0.5,
        }
    }

    fn off() -> DiagnosticsConfig {
        DiagnosticsConfig { max_scan_age: 0.0, ..DiagnosticsConfig::default() }
    }

    #[test]
    fn at_start_up_everything_missing_is_named() {
        let (level, msg) = decide(&start(), &NAMES, &off());
        assert_eq!(level, D::WARN);
        assert_eq!(
            msg,
            "waiting for printing path (nothing on /printing_path), transform from the scanner frame \
             (nothing on /tf_static or /tf), first scan (nothing on /scan)"
        );
    }

    #[test]
    fn only_what_is_still_missing_is_named() {
        let s = State { path: true, ..start() };
        let (level, msg) = decide(&s, &NAMES, &off());
        assert_eq!(level, D::WARN);
        assert_eq!(msg, "waiting for transform from the scanner frame (nothing on /tf_static or /tf), first scan (nothing on /scan)");

        let s = State { transform: true, ..start() };
        let (level, msg) = decide(&s, &NAMES, &off());
        assert_eq!(level, D::WARN);
        assert_eq!(msg, "waiting for printing path (nothing on /printing_path), first scan (nothing on /scan)");
    }

    #[test]
    fn a_path_that_gave_no_plan_is_not_called_nothing() {
        let why = "ignored (0 poses): print plan has no layers";
        let s = State { path_ignored: Some(why), transform: true, ..start() };
        let (level, msg) = decide(&s, &NAMES, &off());
        assert_eq!(level, D::WARN);
        assert_eq!(
            msg,
            "waiting for printing path (the last one on /printing_path was ignored (0 poses): print plan has no \
             layers), first scan (nothing on /scan)"
        );
    }

    #[test]
    fn waiting_for_the_first_scan_alone_is_ok() {
        let s = State { path: true, transform: true, ..start() };
        assert_eq!(decide(&s, &NAMES, &off()), (D::OK, "waiting for first scan (nothing on /scan)".to_string()));
    }

    #[test]
    fn a_held_scan_names_its_frame_and_what_it_waits_for() {
        let s = State { path: true, scanner_frame: Some("tls"), scans_received: 1, ..start() };
        let (level, msg) = decide(&s, &NAMES, &off());
        assert_eq!(level, D::WARN);
        assert_eq!(msg, "waiting for transform from the scanner frame \"tls\" to \"wall\" on /tf_static or /tf");
        let s = State { transform: true, scanner_frame: Some("tls"), scans_received: 1, ..start() };
        assert_eq!(decide(&s, &NAMES, &off()).1, "waiting for printing path (nothing on /printing_path)");
        let s = State { path: true, transform: true, scanner_frame: Some("tls"), scans_received: 1, ..start() };
        assert_eq!(decide(&s, &NAMES, &off()), (D::OK, "processing the first scan".to_string()));
    }

    #[test]
    fn after_a_scan_its_result_is_repeated() {
        let done = State {
            path: true,
            path_ignored: None,
            transform: true,
            scanner_frame: Some("tls"),
            scans_received: 1,
            last: Some((D::OK, "12 filaments")),
            since_scan_s: 3600.0,
        };
        assert_eq!(decide(&done, &NAMES, &off()), (D::OK, "12 filaments".to_string()));
        let failed = State { last: Some((D::ERROR, "scan not processed: no face")), ..done };
        assert_eq!(decide(&failed, &NAMES, &off()), (D::ERROR, "scan not processed: no face".to_string()));
    }

    #[test]
    fn scan_age_warns_when_exceeded_and_only_then() {
        let cfg = DiagnosticsConfig { max_scan_age: 600.0, ..DiagnosticsConfig::default() };
        let done = State {
            path: true,
            path_ignored: None,
            transform: true,
            scanner_frame: Some("tls"),
            scans_received: 1,
            last: Some((D::OK, "12 filaments")),
            since_scan_s: 600.0,
        };
        assert_eq!(decide(&done, &NAMES, &cfg), (D::OK, "12 filaments".to_string()));
        let old = State { since_scan_s: 725.4, ..done.clone() };
        assert_eq!(
            decide(&old, &NAMES, &cfg),
            (D::WARN, "no scan for 725 s (diagnostics.max_scan_age = 600 s); last scan: 12 filaments".to_string())
        );
        // An ERROR stays an ERROR.
        let failed = State { last: Some((D::ERROR, "scan not processed: no face")), ..old };
        assert_eq!(decide(&failed, &NAMES, &cfg).0, D::ERROR);
        // Before any scan the age counts from start-up.
        let idle = State { path: true, transform: true, since_scan_s: 601.0, ..start() };
        assert_eq!(
            decide(&idle, &NAMES, &cfg),
            (
                D::WARN,
                "waiting for first scan (nothing on /scan); no scan for 601 s (diagnostics.max_scan_age = 600 s)"
                    .to_string()
            )
        );
        // Off (0): never.
        let ancient = State { since_scan_s: 1e9, ..done };
        assert_eq!(decide(&ancient, &NAMES, &off()).0, D::OK);
    }

    #[test]
    fn status_name_is_the_fully_qualified_node_name() {
        assert_eq!(status_name("/filament_qc"), "/filament_qc: scan processing");
        assert_eq!(status_name("/cell2/qc"), "/cell2/qc: scan processing");
    }
}
