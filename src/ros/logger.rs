//! The node's log: each line to the terminal (tracing) and to /rosout, stamped with sim time
//! when `use_sim_time` is on.

use ros2_client::log::LogLevel;
use ros2_client::{NodeLoggingHandle, RosoutRaw};
use std::sync::atomic::{AtomicI64, Ordering};
use std::sync::Arc;

#[derive(Clone)]
pub struct Logger {
    handle: Arc<NodeLoggingHandle>,
    name: String,
    sim_ns: Option<Arc<AtomicI64>>,
}

impl Logger {
    /// `name` is the logger name on /rosout; `sim_ns` the latest /clock time, if sim time is used.
    pub fn new(handle: NodeLoggingHandle, name: String, sim_ns: Option<Arc<AtomicI64>>) -> Self {
        Self { handle: Arc::new(handle), name, sim_ns }
    }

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
