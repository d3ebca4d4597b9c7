//! The terminal log: our own lines at the chosen level (`RUST_LOG`, else `--ros-args
//! --log-level`, else info), DDS library warnings once per kind, colour only on a terminal.

use std::collections::HashSet;
use std::io::IsTerminal;
use std::sync::Mutex;
use tracing_subscriber::filter::{filter_fn, EnvFilter};
use tracing_subscriber::prelude::*;

/// The filter of a ROS log level (`debug`, `info`, `warn`, `error`, `fatal`; also the
/// `name:=level` form, whose name is ignored since the process holds one node).
fn ros_level(level: &str) -> Option<&'static str> {
    let level = level.rsplit(":=").next().unwrap_or(level).trim().to_ascii_lowercase();
    match level.as_str() {
        "debug" => Some("debug"),
        "info" => Some("info"),
        "warn" | "warning" => Some("warn"),
        "error" | "fatal" => Some("error"),
        _ => None,
    }
}

/// Installs the subscriber. A `RUST_LOG` filter wins and then shows every DDS line it asks for.
pub fn init(ros_log_level: Option<&str>) {
    let explicit = std::env::var("RUST_LOG").ok().and_then(|v| EnvFilter::try_new(v).ok());
    let asked = explicit.is_some();
    let level = ros_log_level.and_then(ros_level).unwrap_or("info");
    // Our lines at `level`; RustDDS (and ros2-client's DDS internals) at warn at most. Each of
    // our lines also goes to /rosout, and ros2-client echoes what it publishes there to tracing
    // as "[rosout] (node) ...": that echo is off, or every warning would be printed twice.
    let filter = explicit
        .unwrap_or_else(|| EnvFilter::new(format!("{level},rustdds=warn,ros2_client=warn,ros2_client::rosout=off")));
    // A DDS warning that repeats (an unreachable locator, say) is shown once per call site.
    let seen: Mutex<HashSet<tracing::callsite::Identifier>> = Mutex::new(HashSet::new());
    let once_per_kind = filter_fn(move |meta| {
        let library = meta.target().starts_with("rustdds") || meta.target().starts_with("ros2_client");
        if asked || !library || !meta.is_event() {
            return true;
        }
        seen.lock().map(|mut s| s.insert(meta.callsite())).unwrap_or(true)
    });
    let ansi = std::io::stderr().is_terminal();
    let layer = tracing_subscriber::fmt::layer().with_writer(std::io::stderr).with_ansi(ansi);
    tracing_subscriber::registry().with(filter).with(layer.with_filter(once_per_kind)).init();
    if let Some(bad) = ros_log_level.filter(|l| ros_level(l).is_none()) {
        tracing::warn!("--log-level {bad:?} is not debug, info, warn, error or fatal; logging at info");
    }
}

#[cfg(test)]
mod tests {
    use super::ros_level;

    #[test]
    fn ros_levels_map_to_filters() {
        assert_eq!(ros_level("DEBUG"), Some("debug"));
        assert_eq!(ros_level("filament_qc:=warn"), Some("warn"));
        assert_eq!(ros_level("fatal"), Some("error"));
        assert_eq!(ros_level("loud"), None);
    }
}
