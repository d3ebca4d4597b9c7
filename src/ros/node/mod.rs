//! The DDS side of the node: set-up (participant, node, parameters), then a short loop that
//! only moves messages: scans into the worker's queue, paths and transforms into shared state.
//! The worker thread processes scans and publishes through the node's writers (`publishers.rs`).
//! The loop also publishes `/diagnostics` every second from start-up and as soon as a scan is
//! done (what it says: [`super::status`]).

mod publishers;
mod subscriptions;

use super::args::RosArgs;
use super::discovery::Discovery;
use super::error::RosError;
use super::logger::Logger;
use super::names;
use super::params;
use super::plan_input;
use super::qos_match::{EndpointQos, QosWatch, Remote};
use super::queue::BoundedQueue;
use super::status;
use super::topics;
use super::worker::{self, lock, Job, Processor, Shared, WorkerSettings};
use crate::core::config::Config;
use crate::core::scan;
use crate::files;
use crate::msgs::builtin_interfaces::Time;
use crate::msgs::convert;
use crate::msgs::diagnostic_msgs::{DiagnosticArray, DiagnosticStatus, KeyValue};
use crate::msgs::nav_msgs::Path as PathMsg;
use crate::msgs::sensor_msgs::PointCloud2;
use crate::msgs::std_msgs::Header;
use crate::msgs::tf2_msgs::TFMessage;
use futures::StreamExt;
use ros2_client::dds::rustdds::{policy, DomainParticipant, DomainParticipantBuilder};
use ros2_client::parameters::ParameterValue;
use ros2_client::{Context, Name, NodeName, NodeOptions};
use std::future::Future;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicI64, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

pub const DEFAULT_NODE_NAME: &str = "filament_qc";

/// Everything decided before DDS starts.
#[derive(Clone, Debug)]
pub struct NodeSetup {
    pub ros: RosArgs,
    pub config: Config,
    pub node_name: String,
    pub namespace: String,
    pub domain_id: u16,
    /// ROS_AUTOMATIC_DISCOVERY_RANGE, ROS_STATIC_PEERS, ROS_LOCALHOST_ONLY.
    pub discovery: Discovery,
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
        Ok(Self { ros, config, node_name, namespace, domain_id, discovery: Discovery::from_process_env() })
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
    let participant = setup
        .discovery
        .apply(DomainParticipantBuilder::new(setup.domain_id))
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
        *lock(&self.shared.last_scan) = Some((Instant::now(), cloud.header.frame_id.clone()));
        if let Some(old) = self.queue.push(Job { cloud, received: Instant::now() }) {
            let stamp = old.cloud.header.stamp.to_ns();
            self.log.warn(&format!("worker busy: dropped scan {stamp} {}", self.queue.drop_reason()));
        }
    }

    fn path(&self, path: &PathMsg) {
        lock(&self.shared.counters).paths_received += 1;
        let update = plan_input::path_update(path, &self.config, &self.path_topic);
        for line in &update.lines {
            match line {
                plan_input::Line::Info(l) => self.log.info(l),
                plan_input::Line::Warn(l) => self.log.warn(l),
            }
        }
        *lock(&self.shared.path_ignored) = update.ignored;
        if let Some(plan) = update.plan {
            *lock(&self.shared.plan) = Some(plan);
            *lock(&self.shared.path_summary) = update.summary;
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

/// What the 1 s diagnostics status is built from, besides the shared state.
struct StatusSource {
    shared: Arc<Shared>,
    config: Config,
    started: Instant,
    sim_ns: Option<Arc<AtomicI64>>,
    name: String,
    path_topic: String,
    scan_topic: String,
    tf_topics: String,
}

impl StatusSource {
    /// The node clock: the latest /clock time with `use_sim_time`, else the system time.
    fn now(&self) -> Time {
        match &self.sim_ns {
            Some(ns) => Time::from_ns(ns.load(Ordering::Relaxed)),
            None => {
                let since = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).unwrap_or_default();
                Time::from_ns(i64::try_from(since.as_nanos()).unwrap_or(i64::MAX))
            }
        }
    }

    /// The status now: [`status::decide`] over the shared state, the live counters, then the
    /// last scan's figures (with `last_scan_stamp_ns`, the scan it reports on) when there is one.
    fn array(&self) -> DiagnosticArray {
        let counters = lock(&self.shared.counters).clone();
        let last_scan = lock(&self.shared.last_scan).clone();
        let last = lock(&self.shared.last_status).clone();
        let path = lock(&self.shared.plan).is_some();
        let path_ignored = lock(&self.shared.path_ignored).clone();
        let frames = &self.config.frames;
        let transform = match &last_scan {
            Some((_, frame)) => {
                scan::scanner_pose(&lock(&self.shared.tf), frames, frame, None, &self.tf_topics).is_ok()
            }
            // The scanner frame is not known before the first scan: any transform counts.
            None => counters.transforms_received > 0 || frames.static_pose().is_some(),
        };
        let since_scan = last_scan.as_ref().map_or(self.started, |(at, _)| *at).elapsed();
        let state = status::State {
            path,
            path_ignored: path_ignored.as_deref(),
            transform,
            scanner_frame: last_scan.as_ref().map(|(_, f)| f.as_str()),
            scans_received: counters.scans_received,
            last: last.as_ref().map(|s| (s.level, s.message.as_str())),
            since_scan_s: since_scan.as_secs_f64(),
        };
        let names = status::Names {
            path_topic: &self.path_topic,
            scan_topic: &self.scan_topic,
            tf_topics: &self.tf_topics,
            design_frame: &frames.design,
        };
        let (level, message) = status::decide(&state, &names, &self.config.diagnostics);
        let mut values = worker::counter_values(&counters);
        let live: Vec<String> = values.iter().map(|kv| kv.key.clone()).collect();
        values.push(KeyValue::new("seconds_since_scan", format!("{:.1}", since_scan.as_secs_f64())));
        if let Some(summary) = lock(&self.shared.path_summary).clone() {
            values.push(KeyValue::new("printing_path", summary));
        }
        if let Some(why) = &path_ignored {
            values.push(KeyValue::new("printing_path_last_ignored", why.clone()));
        }
        if let Some(last) = &last {
            values.extend(last.values.iter().filter(|kv| !live.contains(&kv.key)).cloned());
        }
        DiagnosticArray {
            header: Header::new(self.now(), ""),
            status: vec![DiagnosticStatus {
                level,
                name: self.name.clone(),
                message,
                hardware_id: last_scan.map(|(_, f)| f).unwrap_or_default(),
                values,
            }],
        }
    }
}

/// The writers and readers other participants announced, with the QoS that decides matching.
/// A policy absent from discovery data has its DDS default: reliable for writers, best effort
/// for readers, volatile for both.
fn discovered(participant: &DomainParticipant) -> (Vec<Remote>, Vec<Remote>) {
    let qos = |r: Option<policy::Reliability>, d: Option<policy::Durability>, reliable_default: bool| EndpointQos {
        reliable: r.map_or(reliable_default, |r| matches!(r, policy::Reliability::Reliable { .. })),
        transient_local: d.is_some_and(|d| d != policy::Durability::Volatile),
    };
    let writers = participant
        .discovered_writers()
        .into_iter()
        .map(|w| {
            let t = w.publication_topic_data;
            Remote { qos: qos(t.reliability, t.durability, true), dds_topic: t.topic_name }
        })
        .collect();
    let readers = participant
        .discovered_readers()
        .into_iter()
        .map(|r| {
            let q = r.subscription_topic_data.qos();
            Remote {
                qos: qos(q.reliability(), q.durability(), false),
                dds_topic: r.subscription_topic_data.topic_name().clone(),
            }
        })
        .collect();
    (writers, readers)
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
    let (publishers, diagnostics) = publishers::Publishers::create(&context, &mut node, setup)?;
    log.info(&format!(
        "node {} on ROS domain {}, {} ({} layouts), {} parameters (listed at debug level)",
        setup.fully_qualified_name(),
        setup.domain_id,
        setup.discovery.describe(),
        ros2_client::COMPILED_ROS_DISTRO,
        declared.len()
    ));
    for note in &setup.discovery.notes {
        log.warn(note);
    }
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
    let tf_topics = format!("{} or {}", subs.tf_static_topic, subs.tf_topic);
    let participant = context.domain_participant();
    let mut qos_watch = QosWatch::new(
        topics::topics(config).into_iter().filter_map(|t| setup.resolve(&t.name).ok().map(|r| (t, r))).collect(),
    );
    let settings = WorkerSettings {
        config: config.clone(),
        tf_topics: tf_topics.clone(),
        path_topic: subs.path_topic.clone(),
        status_name: status::status_name(&setup.fully_qualified_name()),
    };
    let source = StatusSource {
        shared: Arc::clone(&inputs.shared),
        config: config.clone(),
        started: Instant::now(),
        sim_ns: sim_ns.clone(),
        name: settings.status_name.clone(),
        path_topic: subs.path_topic.clone(),
        scan_topic: subs.scan_topic.clone(),
        tf_topics,
    };
    // The worker tells the loop when a scan is done, so its status goes out at once.
    let scan_done = Arc::new(tokio::sync::Notify::new());
    let worker_thread = {
        let (queue, shared, log) = (Arc::clone(&inputs.queue), Arc::clone(&inputs.shared), log.clone());
        let done = Arc::clone(&scan_done);
        std::thread::Builder::new()
            .name("filament_qc-worker".into())
            .spawn(move || {
                worker::run(&queue, &shared, processor.as_ref(), &settings, &mut |e| {
                    let status = publishers.publish(e, &log);
                    *lock(&shared.last_status) = status;
                    done.notify_one();
                });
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
    // As diagnostic_updater: every second from start-up (the first tick is immediate).
    let mut status_timer = tokio::time::interval(Duration::from_secs(1));
    status_timer.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
    loop {
        tokio::select! {
            () = &mut shutdown => break,
            _ = status_timer.tick() => {
                diagnostics.publish(source.array(), &log);
                let (writers, readers) = discovered(&participant);
                for warning in qos_watch.check(&writers, &readers) {
                    log.warn(&warning);
                }
            },
            () = scan_done.notified() => {
                diagnostics.publish(source.array(), &log);
                status_timer.reset();
            },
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
    // Not `node.stop_spinner()` as well: dropping the node signals the spinner again on a
    // channel of capacity 1, which then logs "Cannot notify spin task to stop: Full".
    spin.abort();
    let counters = lock(&inputs.shared.counters).clone();
    Ok(RunSummary { counters })
}
