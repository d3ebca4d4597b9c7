//! Starting the node from a command line: ROS arguments, params, design model, signals.

use super::args::split_ros_args;
use super::node::{self, NodeSetup};
use super::worker::{PipelineProcessor, Processor};
use anyhow::{bail, Result};
use std::path::PathBuf;
use std::sync::Arc;

/// What `filament-qc node` was given besides the ROS arguments.
#[derive(Clone, Debug, Default)]
pub struct LaunchOptions {
    pub design: Option<PathBuf>,
    pub params: Option<PathBuf>,
    /// Everything after the node's own options, `--ros-args ...` included.
    pub ros_args: Vec<String>,
}

pub fn setup(options: &LaunchOptions) -> Result<(NodeSetup, Arc<dyn Processor + Send + Sync>)> {
    let (rest, ros) = split_ros_args(&options.ros_args)?;
    if !rest.is_empty() {
        bail!("unexpected arguments {rest:?} (ROS arguments go after --ros-args)");
    }
    let domain = std::env::var("ROS_DOMAIN_ID").ok();
    let setup = NodeSetup::new(ros, options.params.as_deref(), domain.as_deref())?;
    let config = &setup.config;
    let path = match (&options.design, config.design.path.as_str()) {
        (Some(p), _) => p.clone(),
        (None, "") => bail!("no design model: pass --design or set design.path"),
        (None, p) => PathBuf::from(p),
    };
    // The replay's loader: the same checks and the same texts (which parameter to change).
    let design = crate::files::load_design(&path)?;
    // With a fixed scanner pose the face it sees is known now: a model or pose that shows it no
    // face is one start-up error, as in the replay, not an error on every scan. Without one the
    // pose comes from tf with each scan, and each scan says so.
    if let Some(pose) = config.frames.static_pose() {
        design.scanned_face(config.frames.scanner_position(&pose))?;
    }
    let processor: Arc<dyn Processor + Send + Sync> = Arc::new(PipelineProcessor { design, config: config.clone() });
    Ok((setup, processor))
}

/// Runs the node until SIGINT or SIGTERM.
pub fn run(options: &LaunchOptions) -> Result<()> {
    crate::malloc::return_large_buffers_to_the_os();
    let (setup, processor) = setup(options)?;
    let runtime = tokio::runtime::Builder::new_current_thread().enable_all().build()?;
    let summary = runtime.block_on(node::run(&setup, processor, shutdown_signal()))?;
    let c = &summary.counters;
    tracing::info!(
        "stopped: {} scan(s) received, {} processed, {} failed, {} dropped while busy",
        c.scans_received,
        c.scans_processed,
        c.scans_failed,
        c.queue_drops
    );
    Ok(())
}

async fn shutdown_signal() {
    #[cfg(unix)]
    {
        use tokio::signal::unix::{signal, SignalKind};
        if let Ok(mut term) = signal(SignalKind::terminate()) {
            tokio::select! {
                _ = tokio::signal::ctrl_c() => {}
                _ = term.recv() => {}
            }
            return;
        }
    }
    let _ = tokio::signal::ctrl_c().await;
}
