//! The DDS side of the node: set-up (participant, node, parameters), then a short loop that
//! only moves messages: scans into the worker's queue, paths and transforms into shared state.
//! The worker thread processes scans and publishes through the node's writers (`publishers.rs`).

mod publishers;
mod subscriptions;

use super::args::RosArgs;
use super::error::RosError;
use super::logger::Logger;
use super::names;
use super::params;
use super::queue::BoundedQueue;
use super::worker::{self, lock, Job, Processor, Shared, WorkerSettings};
use crate::core::config::Config;
use crate::files;
use crate::msgs::convert;
use crate::msgs::nav_msgs::Path as PathMsg;
use crate::msgs::sensor_msgs::PointCloud2;
use crate::msgs::tf2_msgs::TFMessage;
use futures::StreamExt;
use ros2_client::dds::rustdds::DomainParticipantBuilder;
use ros2_client::parameters::ParameterValue;
use ros2_client::{Context, Name, NodeName, NodeOptions};
use std::future::Future;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicI64, Ordering};
use std::sync::Arc;
use std::time::Instant;

pub const DEFAULT_NODE_NAME: &str = "filament_qc";

/// Everything decided before DDS starts.
#[derive(Clone, Debug)]
pub struct NodeSetup {
    pub ros: RosArgs,
    pub config: Config,
    pub node_name: String,
    pub namespace: String,
    pub domain_id: u16,
}

impl NodeSetup {
    /// Resolves name, namespace, domain and parameters. `extra_params` (the `--params` file of
    /// our own CLI) is read before the `--params-file`s; `domain_env` is `ROS_DOMAIN_ID`.
    pub fn new(ros: RosArgs, extra_params: Option<&Path>, domain_env: Option<&str>) -> Result<Self, RosError> {
        let node_name = ros.node_name.clone().unwrap_or_else(|| DEFAULT_NODE_NAME.to_string());
        names::check_node_name(&node_name)?;
        let namespace = names::check_namespace(ros.namespace.as_deref().unwrap_or("/"))?;
        let domain_id = super::domain_id(domain_env)?;
        let files: Vec<PathBuf> =
            extra_params.into_iter().map(Path::to_path_buf).chain(ros.params_files.iter().cloned()).collect();
        let overrides: Vec<String> = ros.params.iter().map(|(n, v)| format!("{n}:={v}")).collect();
        let fqn = fully_qualified(&namespace, &node_name);
        let config = files::load_config(&files, &overrides, &node_name, &fqn)?;
        Ok(Self { ros, config, node_name, namespace, domain_id })
    }

    pub fn fully_qualified_name(&self) -> String {
        fully_qualified(&self.namespace, &self.node_name)
    }

    /// Absolute, remapped name of a topic.
    pub fn resolve(&self, topic: &str) -> Result<String, RosError> {
        names::resolve(topic, &self.namespace, &self.node_name, self.ros.remaps_for(&self.node_name))
    }
}

fn fully_qualified(ns: &str, node: &str) -> String {
    if ns == "/" {
        format!("/{node}")
    } else {
        format!("{ns}/{node}")
    }
}

pub(super) fn name(resolved: &str) -> Result<Name, RosError> {
    Name::parse(resolved)
        .map_err(|e| RosError::BadName { name: format!("{resolved} ({e})"), reason: "rejected by ros2-client" })
}

/// What a finished run saw, for the caller and for tests.
#[derive(Clone, Debug, Default)]
pub struct RunSummary {
    pub counters: worker::Counters,
}

/// The participant and the node, with every parameter declared (and changes refused, since
/// the pipeline reads its parameters once).
/// The ROS context, the node, and every declared parameter with its value.
type Created = (Context, ros2_client::Node, Vec<(String, ParameterValue)>);

fn create_node(setup: &NodeSetup) -> Result<Created, RosError> {
    let config = &setup.config;
    let participant = DomainParticipantBuilder::new(setup.domain_id)
        .socket_receive_buffer_size(usize::try_from(config.dds.socket_receive_buffer).unwrap_or(usize::MAX))
        .build()
        .map_err(RosError::dds("cannot create the DDS participant"))?;
    let context =
        Context::from_domain_participant(participant).map_err(RosError::dds("cannot create the ROS context"))?;
    let mut options = NodeOptions::new().enable_rosout(true).start_parameter_services(true);
    let declared = params::ros_parameters(config);
    for (pname, value) in &declared {
        options = options.declare_parameter(pname, value.clone());
    }
    // The start-up values pass (the store validates them too); changes are refused.
    let initial: std::collections::HashMap<String, ParameterValue> = declared.iter().cloned().collect();
    options = options.parameter_validator(Box::new(move |pname, value| match initial.get(pname) {
        Some(v) if v == value => Ok(()),
        _ => Err(format!("{pname} is read once at start-up; restart filament_qc with the new value")),
    }));
    let node_name = NodeName::new(&setup.namespace, &setup.node_name).map_err(|e| RosError::BadName {
        name: format!("{} ({e})", setup.node_name),
        reason: "rejected by ros2-client",
    })?;
    let node = context.new_node(node_name, options).map_err(RosError::dds("cannot create the node"))?;
    Ok((context, node, declared))
}

/// What the executor does with each input message; shared state is read by the worker.
struct Inputs {
    shared: Arc<Shared>,
    queue: Arc<BoundedQueue<Job>>,
    log: Logger,
    config: Config,
    scan_topic: String,
    path_topic: String,
}

impl Inputs {
    fn scan(&self, cloud: PointCloud2) {
        lock(&self.shared.counters).scans_received += 1;
        if let Some(old) = self.queue.push(Job { cloud, received: Instant::now() }) {
            let stamp = old.cloud.header.stamp.to_ns();
            self.log.warn(&format!("worker busy: dropped scan {stamp} {}", self.queue.drop_reason()));
        }
    }

    fn path(&self, path: &PathMsg) {
        lock(&self.shared.counters).paths_received += 1;
        let design = &self.config.frames.design;
        let frame = path.header.frame_id.trim_start_matches('/');
        if !frame.is_empty() && frame != design {
            let got = &path.header.frame_id;
            self.log
                .warn(&format!("printing path is in frame {got:?}, not the design frame {design:?}; using it as is"));
        }
        match convert::print_plan(path, self.config.plan.layer_z_tolerance) {
            Ok(plan) => {
                self.log.info(&format!(
                    "printing path: {} poses, {} layers, nominal layer height {:.1} mm",
                    path.poses.len(),
                    plan.layer_count(),
                    plan.nominal_layer_height() * 1e3
                ));
                *lock(&self.shared.plan) = Some(plan);
            }
            Err(e) => self.log.warn(&format!("printing path on {} ignored: {e}", self.path_topic)),
        }
    }

    fn transforms(&self, msg: &TFMessage, is_static: bool) {
        lock(&self.shared.counters).transforms_received += msg.transforms.len() as u64;
        convert::insert_tf(&mut lock(&self.shared.tf), msg, is_static);
    }

    fn unreadable(&self, topic: &str, e: impl std::fmt::Display) {
        self.log.warn(&format!("cannot read a message on {topic}: {e}"));
    }
}

/// Runs the node until `shutdown` completes. Processing happens on a worker thread; the
/// executor only receives, queues and updates shared state.
pub async fn run(
    setup: &NodeSetup,
    processor: Arc<dyn Processor + Send + Sync>,
    shutdown: impl Future<Output = ()>,
) -> Result<RunSummary, RosError> {
    let config = &setup.config;
    let (context, mut node, declared) = create_node(setup)?;
    let spinner = node.spinner().map_err(RosError::dds("cannot create the spinner"))?;
    let sim_ns = config.use_sim_time.then(|| Arc::new(AtomicI64::new(0)));
    let log = Logger::new(node.logging_handle(), setup.fully_qualified_name(), sim_ns.clone());
    let subs = subscriptions::Subscriptions::create(&context, &mut node, setup)?;
    let publishers = publishers::Publishers::create(&context, &mut node, setup)?;
    log.info(&format!(
        "node {} on ROS domain {} ({} layouts), {} parameters (listed at debug level)",
        setup.fully_qualified_name(),
        setup.domain_id,
        ros2_client::COMPILED_ROS_DISTRO,
        declared.len()
    ));
    for (pname, value) in &declared {
        tracing::debug!("  {pname} = {}", params::display(value));
    }
    log.info(&format!("subscribed: {}; publishing {}", subs.names.join(", "), publishers.names.join(", ")));
    for ignored in &setup.ros.ignored {
        log.warn(&format!("--ros-args {ignored} is accepted but has no effect here"));
    }

    let inputs = Inputs {
        shared: Arc::new(Shared::default()),
        queue: Arc::new(BoundedQueue::<Job>::new(config.worker.queue_length as usize, config.worker.queue_policy)),
        log: log.clone(),
        config: config.clone(),
        scan_topic: subs.scan_topic.clone(),
        path_topic: subs.path_topic.clone(),
    };
    let settings = WorkerSettings {
        config: config.clone(),
        tf_topics: format!("{} or {}", subs.tf_static_topic, subs.tf_topic),
        path_topic: subs.path_topic.clone(),
        hardware_id: setup.fully_qualified_name(),
    };
    let worker_thread = {
        let (queue, shared, log) = (Arc::clone(&inputs.queue), Arc::clone(&inputs.shared), log.clone());
        std::thread::Builder::new()
            .name("filament_qc-worker".into())
            .spawn(move || {
                worker::run(&queue, &shared, processor.as_ref(), &settings, &mut |e| publishers.publish(e, &log));
            })
            .map_err(|e| RosError::Dds(format!("cannot start the worker thread: {e}")))?
    };
    let spin = tokio::task::spawn(async move {
        if let Err(e) = spinner.spin().await {
            tracing::error!("ros2-client spinner stopped: {e}");
        }
    });
    // See super::clock for why /clock has a participant of its own.
    let (_sim_clock, mut clock) = match &sim_ns {
        Some(_) => {
            let (keep, stream) = super::clock::subscribe(setup.domain_id)?;
            (Some(keep), stream.boxed())
        }
        None => (None, futures::stream::pending().boxed()),
    };
    let (mut scans, mut paths) = (Box::pin(subs.scan.async_stream()), Box::pin(subs.path.async_stream()));
    let (mut tfs, mut tf) = (Box::pin(subs.tf_static.async_stream()), Box::pin(subs.tf.async_stream()));
    let mut shutdown = std::pin::pin!(shutdown);
    loop {
        tokio::select! {
            () = &mut shutdown => break,
            Some(item) = scans.next() => match item {
                Ok((cloud, _)) => inputs.scan(cloud),
                Err(e) => inputs.unreadable(&inputs.scan_topic, e),
            },
            Some(item) = paths.next() => match item {
                Ok((path, _)) => inputs.path(&path),
                Err(e) => inputs.unreadable(&inputs.path_topic, e),
            },
            Some(item) = tfs.next() => match item {
                Ok((msg, _)) => inputs.transforms(&msg, true),
                Err(e) => inputs.unreadable(&subs.tf_static_topic, e),
            },
            Some(item) = tf.next() => match item {
                Ok((msg, _)) => inputs.transforms(&msg, false),
                Err(e) => inputs.unreadable(&subs.tf_topic, e),
            },
            Some(t) = clock.next() => if let Some(ns) = &sim_ns {
                ns.store(t, Ordering::Relaxed);
            },
        }
    }
    log.info("shutting down");
    inputs.queue.close();
    if worker_thread.join().is_err() {
        log.error("the worker thread panicked");
    }
    node.stop_spinner();
    spin.abort();
    let counters = lock(&inputs.shared.counters).clone();
    Ok(RunSummary { counters })
}
