//! The terminal log: our own lines at the chosen level (`RUST_LOG`, else `--ros-args
//! --log-level`, else info), DDS library warnings once per kind, colour only on a terminal.

use std::collections::HashSet;
use std::io::IsTerminal;
use std::sync::Mutex;
use tracing::subscriber::Interest;
use tracing::{Event, Metadata};
use tracing_log::NormalizeEvent;
use tracing_subscriber::filter::EnvFilter;
use tracing_subscriber::layer::{Context, Filter};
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

/// Shows a RustDDS or ros2-client event only the first time its kind (target, file, line)
/// occurs, unless `RUST_LOG` asked for DDS lines. Decided per event (`event_enabled`), not per
/// callsite: the `log` crate's records, which both libraries use, share one callsite per level
/// and are checked for being enabled more than once each, so a callsite- or `enabled`-based
/// "first time" would hide every one of them.
struct OncePerKind {
    asked: bool,
    seen: Mutex<HashSet<Kind>>,
}

/// An event's kind: target, source file and line.
type Kind = (String, Option<String>, Option<u32>);

impl<S> Filter<S> for OncePerKind {
    fn enabled(&self, _meta: &Metadata<'_>, _cx: &Context<'_, S>) -> bool {
        true
    }

    fn callsite_enabled(&self, _meta: &'static Metadata<'static>) -> Interest {
        Interest::sometimes()
    }

    fn event_enabled(&self, event: &Event<'_>, _cx: &Context<'_, S>) -> bool {
        let normalized = event.normalized_metadata();
        let meta = normalized.as_ref().unwrap_or_else(|| event.metadata());
        let library = meta.target().starts_with("rustdds") || meta.target().starts_with("ros2_client");
        if self.asked || !library {
            return true;
        }
        let kind = (meta.target().to_string(), meta.file().map(str::to_string), meta.line());
        self.seen.lock().map(|mut s| s.insert(kind)).unwrap_or(true)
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
    // A DDS warning that repeats (an unreachable locator, say) is shown once per kind.
    let once_per_kind = OncePerKind { asked, seen: Mutex::new(HashSet::new()) };
    let ansi = std::io::stderr().is_terminal();
    let layer = tracing_subscriber::fmt::layer().with_writer(std::io::stderr).with_ansi(ansi);
    tracing_subscriber::registry().with(filter).with(layer.with_filter(once_per_kind)).init();
    if let Some(bad) = ros_log_level.filter(|l| ros_level(l).is_none()) {
        tracing::warn!("--log-level {bad:?} is not debug, info, warn, error or fatal; logging at info");
    }
}

#[cfg(test)]
mod tests {
    use super::{ros_level, OncePerKind};
    use std::collections::HashSet;
    use std::sync::{Arc, Mutex};
    use tracing_subscriber::filter::EnvFilter;
    use tracing_subscriber::prelude::*;

    struct Buffer(Arc<Mutex<Vec<u8>>>);

    impl std::io::Write for Buffer {
        fn write(&mut self, b: &[u8]) -> std::io::Result<usize> {
            self.0.lock().map_err(|_| std::io::Error::other("poisoned"))?.extend_from_slice(b);
            Ok(b.len())
        }
        fn flush(&mut self) -> std::io::Result<()> {
            Ok(())
        }
    }

    /// What the console shows of `emit` with the default filter and `asked` as `RUST_LOG` sets it.
    fn console(asked: bool, emit: impl FnOnce()) -> String {
        let buf = Arc::new(Mutex::new(Vec::new()));
        let sink = Arc::clone(&buf);
        let layer = tracing_subscriber::fmt::layer().with_ansi(false).with_writer(move || Buffer(Arc::clone(&sink)));
        let once = OncePerKind { asked, seen: Mutex::new(HashSet::new()) };
        let subscriber = tracing_subscriber::registry()
            .with(EnvFilter::new("info,rustdds=warn,ros2_client=warn"))
            .with(layer.with_filter(once));
        // RustDDS and ros2-client log through the `log` crate.
        let _ = tracing_log::LogTracer::init();
        tracing::subscriber::with_default(subscriber, emit);
        let text = buf.lock().map(|b| String::from_utf8_lossy(&b).to_string()).unwrap_or_default();
        text
    }

    #[test]
    fn dds_warnings_show_once_per_kind_ours_every_time() {
        let emit = || {
            for _ in 0..3 {
                log::warn!(target: "rustdds::network::udp_sender", "log record repeated");
                tracing::warn!(target: "rustdds::dds", "tracing event repeated");
                tracing::warn!("our own warning");
            }
            log::warn!(target: "ros2_client::node", "another kind");
            log::info!(target: "rustdds::dds", "below the DDS level");
        };
        let shown = console(false, emit);
        let count = |s: &str| shown.matches(s).count();
        assert_eq!(count("log record repeated"), 1, "{shown}");
        assert_eq!(count("tracing event repeated"), 1, "{shown}");
        assert_eq!(count("our own warning"), 3, "{shown}");
        assert_eq!(count("another kind"), 1, "{shown}");
        assert_eq!(count("below the DDS level"), 0, "{shown}");
        // RUST_LOG set: every line it asks for.
        let asked = console(true, emit);
        assert_eq!(asked.matches("log record repeated").count(), 3, "{asked}");
    }

    #[test]
    fn ros_levels_map_to_filters() {
        assert_eq!(ros_level("DEBUG"), Some("debug"));
        assert_eq!(ros_level("filament_qc:=warn"), Some("warn"));
        assert_eq!(ros_level("fatal"), Some("error"));
        assert_eq!(ros_level("loud"), None);
    }
}
