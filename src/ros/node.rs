//! The DDS side of the node: participant, parameters, subscriptions and publications, an
//! executor that only moves messages, and the worker thread that processes scans.

use super::args::RosArgs;
use super::error::RosError;
use super::names;
use super::padded::Padded;
use super::params::{self, ParamsSource};
use super::queue::BoundedQueue;
use super::topics::{DEVIATION_MAP, DIAGNOSTICS, FILAMENTS, MARKERS, QUALITY};
use super::worker::{self, lock, Event, Job, Processor, Shared, WorkerSettings};
use crate::config::Config;
use crate::msgs::diagnostic_msgs::DiagnosticArray;
use crate::msgs::filament_qc::{FilamentArray, QualityReport, PACKAGE};
use crate::msgs::nav_msgs::Path;
use crate::msgs::sensor_msgs::{Image, PointCloud2};
use crate::msgs::tf2_msgs::TFMessage;
use crate::msgs::visualization_msgs::MarkerArray;
use crate::plan::PrintPlan;
use futures::StreamExt;
use ros2_client::dds::rustdds::DomainParticipantBuilder;
use ros2_client::log::LogLevel;
use ros2_client::qos::{Durability, History, QosProfile, Reliability, WhenFull};
use ros2_client::{Context, MessageTypeName, Name, NodeLoggingHandle, NodeName, NodeOptions, Publisher, RosoutRaw};
use std::future::Future;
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
    pub fn new(
        ros: RosArgs,
        extra_params: Option<&std::path::Path>,
        domain_env: Option<&str>,
    ) -> Result<Self, RosError> {
        let node_name = ros.node_name.clone().unwrap_or_else(|| DEFAULT_NODE_NAME.to_string());
        names::check_node_name(&node_name)?;
        let namespace = names::check_namespace(ros.namespace.as_deref().unwrap_or("/"))?;
        let domain_id = match domain_env.map(str::trim).filter(|s| !s.is_empty()) {
            None => 0,
            Some(s) => {
                s.parse::<u16>().ok().filter(|d| *d <= 232).ok_or_else(|| RosError::BadDomainId(s.to_string()))?
            }
        };
        let mut texts = Vec::new();
        for path in extra_params.into_iter().chain(ros.params_files.iter().map(|p| p.as_path())) {
            let text = std::fs::read_to_string(path)
                .map_err(|source| RosError::ParamsFile { path: path.display().to_string(), source })?;
            texts.push((path.display().to_string(), text));
        }
        let sources: Vec<ParamsSource<'_>> = texts.iter().map(|(p, t)| ParamsSource { path: p, text: t }).collect();
        let fqn = fully_qualified(&namespace, &node_name);
        let config = params::load(&sources, &ros.params, &node_name, &fqn)?;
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

/// Logs to /rosout and the terminal, stamped with sim time when asked to.
#[derive(Clone)]
pub struct Logger {
    handle: Arc<NodeLoggingHandle>,
    name: String,
    sim_ns: Option<Arc<AtomicI64>>,
}

impl Logger {
    fn stamp(&self) -> ros2_client::builtin_interfaces::Time {
        match &self.sim_ns {
            Some(ns) => ros2_client::builtin_interfaces::Time::from_nanos(ns.load(Ordering::Relaxed)),
            None => ros2_client::builtin_interfaces::Time::now(),
        }
    }

    pub fn log(&self, level: LogLevel, msg: &str) {
        match level {
            LogLevel::Error | LogLevel::Fatal => tracing::error!("{msg}"),
            LogLevel::Warn => tracing::warn!("{msg}"),
            LogLevel::Debug => tracing::debug!("{msg}"),
            _ => tracing::info!("{msg}"),
        }
        self.handle.rosout_raw(self.stamp(), level, &self.name, msg, file!(), "filament_qc", line!());
    }
    pub fn info(&self, msg: &str) {
        self.log(LogLevel::Info, msg);
    }
    pub fn warn(&self, msg: &str) {
        self.log(LogLevel::Warn, msg);
    }
    pub fn error(&self, msg: &str) {
        self.log(LogLevel::Error, msg);
    }
}

pub(super) fn dds<E: std::fmt::Display>(what: &str) -> impl FnOnce(E) -> RosError + '_ {
    move |e| RosError::Dds(format!("{what}: {e}"))
}

pub(super) fn name(resolved: &str) -> Result<Name, RosError> {
    Name::parse(resolved)
        .map_err(|e| RosError::BadName { name: format!("{resolved} ({e})"), reason: "rejected by ros2-client" })
}

pub(super) fn reliable(depth: usize) -> QosProfile {
    QosProfile::subscription_default()
        .reliability(Reliability::Reliable { when_full: WhenFull::DEFAULT })
        .history(History::KeepLast { depth })
}

/// What a finished run saw, for the caller and for tests.
#[derive(Clone, Debug, Default)]
pub struct RunSummary {
    pub counters: worker::Counters,
}

struct Publishers {
    filaments: Publisher<Padded<FilamentArray>>,
    quality: Publisher<Padded<QualityReport>>,
    markers: Publisher<Padded<MarkerArray>>,
    deviation_map: Publisher<Padded<Image>>,
    diagnostics: Publisher<Padded<DiagnosticArray>>,
}

impl Publishers {
    fn publish(&self, event: Event, log: &Logger) {
        let report = |what: &str, r: Result<(), String>| {
            if let Err(e) = r {
                log.warn(&format!("cannot publish {what}: {e}"));
            }
        };
        match event {
            Event::Done { published, diagnostics, warnings } => {
                let p = *published;
                let n = p.filaments.filaments.len();
                let stamp = p.filaments.header.stamp.to_ns();
                report("filaments", self.filaments.publish(Padded::new(p.filaments)).map_err(|e| e.to_string()));
                report("quality", self.quality.publish(Padded::new(p.quality)).map_err(|e| e.to_string()));
                report("markers", self.markers.publish(Padded::new(p.markers)).map_err(|e| e.to_string()));
                if let Some(img) = p.deviation_map {
                    report("deviation map", self.deviation_map.publish(Padded::new(img)).map_err(|e| e.to_string()));
                }
                for w in &warnings {
                    log.warn(&format!("scan {stamp}: {w}"));
                }
                let msg = diagnostics.status.first().map(|s| s.message.clone()).unwrap_or_default();
                log.info(&format!("scan {stamp}: {n} filaments published ({msg})"));
                report("diagnostics", self.diagnostics.publish(Padded::new(diagnostics)).map_err(|e| e.to_string()));
            }
            Event::Failed { stamp_ns, reason, diagnostics } => {
                log.error(&format!("scan {stamp_ns} not processed: {reason}"));
                report("diagnostics", self.diagnostics.publish(Padded::new(diagnostics)).map_err(|e| e.to_string()));
            }
        }
    }
}

/// Runs the node until `shutdown` completes. Processing happens on a worker thread; the
/// executor only receives, queues and updates shared state.
pub async fn run(
    setup: &NodeSetup,
    processor: Arc<dyn Processor + Send + Sync>,
    shutdown: impl Future<Output = ()>,
) -> Result<RunSummary, RosError> {
    let eff = &setup.config;
    let participant = DomainParticipantBuilder::new(setup.domain_id)
        .socket_receive_buffer_size(usize::try_from(eff.dds.socket_receive_buffer).unwrap_or(usize::MAX))
        .build()
        .map_err(dds("cannot create the DDS participant"))?;
    let context = Context::from_domain_participant(participant).map_err(dds("cannot create the ROS context"))?;
    let mut options = NodeOptions::new().enable_rosout(true).start_parameter_services(true);
    let declared = params::ros_parameters(eff);
    for (pname, value) in &declared {
        options = options.declare_parameter(pname, value.clone());
    }
    // The start-up values pass (the store validates them too); changes are refused, since the
    // pipeline reads its parameters once.
    let initial: std::collections::HashMap<String, ros2_client::parameters::ParameterValue> =
        declared.iter().cloned().collect();
    options = options.parameter_validator(Box::new(move |pname, value| match initial.get(pname) {
        Some(v) if v == value => Ok(()),
        _ => Err(format!("{pname} is read once at start-up; restart filament_qc with the new value")),
    }));
    let node_name = NodeName::new(&setup.namespace, &setup.node_name).map_err(|e| RosError::BadName {
        name: format!("{} ({e})", setup.node_name),
        reason: "rejected by ros2-client",
    })?;
    let mut node = context.new_node(node_name, options).map_err(dds("cannot create the node"))?;
    let spinner = node.spinner().map_err(dds("cannot create the spinner"))?;

    let sim_ns = eff.use_sim_time.then(|| Arc::new(AtomicI64::new(0)));
    let log =
        Logger { handle: Arc::new(node.logging_handle()), name: setup.fully_qualified_name(), sim_ns: sim_ns.clone() };

    let topics = &eff.topics;
    let t_scan = setup.resolve(&topics.scan)?;
    let t_path = setup.resolve(&topics.path)?;
    let t_tf_static = setup.resolve(&topics.tf_static)?;
    let t_tf = setup.resolve(&topics.tf)?;
    let out = |t: &str| setup.resolve(t);
    let (t_fil, t_q, t_m, t_img, t_diag) =
        (out(FILAMENTS)?, out(QUALITY)?, out(MARKERS)?, out(DEVIATION_MAP)?, out(DIAGNOSTICS)?);

    let scan_qos = {
        let q = reliable(eff.qos.scan.depth as usize);
        if eff.qos.scan.reliability == "best_effort" {
            q.reliability(Reliability::BestEffort)
        } else {
            q
        }
    };
    let latched = reliable(1).durability(Durability::TransientLocal);
    let msg = |pkg: &str, ty: &str| MessageTypeName::new(pkg, ty);
    // Caches bounded to the history depth: see super::bounded.
    let topic =
        |_: &ros2_client::Node, n: &str, ty: MessageTypeName, q: &QosProfile| super::bounded::topic(&context, n, ty, q);

    let scan_topic = topic(&node, &t_scan, msg("sensor_msgs", "PointCloud2"), &scan_qos)?;
    let scan_sub =
        node.create_subscription::<PointCloud2>(&scan_topic, Some(scan_qos.clone())).map_err(dds(&t_scan))?;
    let path_topic = topic(&node, &t_path, msg("nav_msgs", "Path"), &latched)?;
    let path_sub = node.create_subscription::<Path>(&path_topic, Some(latched.clone())).map_err(dds(&t_path))?;
    let tf_static_qos = reliable(100).durability(Durability::TransientLocal);
    let tfs_topic = topic(&node, &t_tf_static, msg("tf2_msgs", "TFMessage"), &tf_static_qos)?;
    let tfs_sub = node.create_subscription::<TFMessage>(&tfs_topic, Some(tf_static_qos)).map_err(dds(&t_tf_static))?;
    let tf_topic = topic(&node, &t_tf, msg("tf2_msgs", "TFMessage"), &reliable(100))?;
    let tf_sub = node.create_subscription::<TFMessage>(&tf_topic, Some(reliable(100))).map_err(dds(&t_tf))?;

    let pub_topic = |_: &mut ros2_client::Node, n: &str, ty: MessageTypeName, q: QosProfile| {
        let t = super::bounded::topic(&context, n, ty, &q)?;
        Ok::<_, RosError>((t, q))
    };
    let (ft, fq) = pub_topic(&mut node, &t_fil, msg(PACKAGE, "FilamentArray"), latched.clone())?;
    let (qt, qq) = pub_topic(&mut node, &t_q, msg(PACKAGE, "QualityReport"), latched.clone())?;
    let (mt, mq) = pub_topic(&mut node, &t_m, msg("visualization_msgs", "MarkerArray"), latched.clone())?;
    let (it, iq) = pub_topic(&mut node, &t_img, msg("sensor_msgs", "Image"), reliable(1))?;
    let (dt, dq) = pub_topic(&mut node, &t_diag, msg("diagnostic_msgs", "DiagnosticArray"), reliable(10))?;
    let publishers = Publishers {
        filaments: node.create_publisher(&ft, Some(fq)).map_err(dds(&t_fil))?,
        quality: node.create_publisher(&qt, Some(qq)).map_err(dds(&t_q))?,
        markers: node.create_publisher(&mt, Some(mq)).map_err(dds(&t_m))?,
        deviation_map: node.create_publisher(&it, Some(iq)).map_err(dds(&t_img))?,
        diagnostics: node.create_publisher(&dt, Some(dq)).map_err(dds(&t_diag))?,
    };

    log.info(&format!(
        "node {} on ROS domain {} ({} layouts), parameters:",
        setup.fully_qualified_name(),
        setup.domain_id,
        ros2_client::COMPILED_ROS_DISTRO
    ));
    for (pname, value) in &declared {
        log.info(&format!("  {pname} = {}", params::display(value)));
    }
    log.info(&format!(
        "subscribed: {t_scan} ({:?}, depth {}), {t_path}, {t_tf_static}, {t_tf}; publishing {t_fil}, {t_q}, {t_m}, {t_img}, {t_diag}",
        eff.qos.scan.reliability, eff.qos.scan.depth
    ));
    for ignored in &setup.ros.ignored {
        log.warn(&format!("--ros-args {ignored} is accepted but has no effect here"));
    }

    let shared = Arc::new(Shared::default());
    let queue = Arc::new(BoundedQueue::<Job>::new(eff.worker.queue_length as usize, eff.worker.queue_policy));
    let settings = WorkerSettings {
        config: eff.clone(),
        tf_topic: t_tf_static.clone(),
        path_topic: t_path.clone(),
        hardware_id: setup.fully_qualified_name(),
    };
    let worker_thread = {
        let (queue, shared, log) = (Arc::clone(&queue), Arc::clone(&shared), log.clone());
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

    let design_frame = eff.frames.design.clone();
    let z_tol = eff.plan.layer_z_tolerance;
    let mut scans = Box::pin(scan_sub.async_stream());
    let mut paths = Box::pin(path_sub.async_stream());
    let mut tfs = Box::pin(tfs_sub.async_stream());
    let mut tf = Box::pin(tf_sub.async_stream());
    // See super::clock for why /clock has a participant of its own.
    let (_sim_clock, mut clock) = match &sim_ns {
        Some(_) => {
            let (keep, stream) = super::clock::subscribe(setup.domain_id)?;
            (Some(keep), stream.boxed())
        }
        None => (None, futures::stream::pending().boxed()),
    };
    let mut shutdown = std::pin::pin!(shutdown);
    loop {
        tokio::select! {
            () = &mut shutdown => break,
            Some(item) = scans.next() => match item {
                Ok((cloud, _)) => {
                    lock(&shared.counters).scans_received += 1;
                    if let Some(old) = queue.push(Job { cloud, received: Instant::now() }) {
                        log.warn(&format!("worker busy: dropped scan {} {}", old.cloud.header.stamp.to_ns(), queue.drop_reason()));
                    }
                }
                Err(e) => log.warn(&format!("cannot read a scan on {t_scan}: {e}")),
            },
            Some(item) = paths.next() => match item {
                Ok((path, _)) => {
                    lock(&shared.counters).paths_received += 1;
                    if !path.header.frame_id.is_empty() && path.header.frame_id.trim_start_matches('/') != design_frame {
                        log.warn(&format!("printing path is in frame {:?}, not the design frame {design_frame:?}; using it as is", path.header.frame_id));
                    }
                    let z: Vec<f64> = path.poses.iter().map(|p| p.pose.position.z).collect();
                    match PrintPlan::from_path_heights(&z, z_tol) {
                        Ok(plan) => {
                            log.info(&format!("printing path: {} poses, {} layers, nominal layer height {:.1} mm", z.len(), plan.layer_count(), plan.nominal_layer_height() * 1e3));
                            *lock(&shared.plan) = Some(plan);
                        }
                        Err(e) => log.warn(&format!("printing path on {t_path} ignored: {e}")),
                    }
                }
                Err(e) => log.warn(&format!("cannot read the printing path on {t_path}: {e}")),
            },
            Some(item) = tfs.next() => if let Ok((msg, _)) = item {
                lock(&shared.counters).transforms_received += msg.transforms.len() as u64;
                lock(&shared.tf).insert(&msg, true);
            },
            Some(item) = tf.next() => if let Ok((msg, _)) = item {
                lock(&shared.counters).transforms_received += msg.transforms.len() as u64;
                lock(&shared.tf).insert(&msg, false);
            },
            Some(t) = clock.next() => if let Some(ns) = &sim_ns {
                ns.store(t, Ordering::Relaxed);
            },
        }
    }
    log.info("shutting down");
    queue.close();
    if worker_thread.join().is_err() {
        log.error("the worker thread panicked");
    }
    node.stop_spinner();
    spin.abort();
    let counters = lock(&shared.counters).clone();
    Ok(RunSummary { counters })
}
