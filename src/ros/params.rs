//! The node's parameters: the shared [`Config`] plus the settings only the live node has (QoS,
//! socket buffer, queue, quality tolerances), read from params files (`<node>:`, `/<ns>/<node>:`
//! and `/**:` sections) and `-p` overrides, and listed as ROS parameter values.

use super::error::RosError;
use crate::config::Config;
use ros2_client::parameters::ParameterValue;
use serde::{Deserialize, Serialize};
use serde_norway::{Mapping, Value};

/// Top-level parameter names that belong to [`NodeParams`], not to [`Config`].
const NODE_KEYS: &[&str] = &["use_sim_time", "qos", "dds", "worker", "plan", "quality", "diagnostics"];

#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct NodeParams {
    /// Stamps of logs and diagnostics follow /clock (results always carry the scan's stamp).
    pub use_sim_time: bool,
    pub qos: QosParams,
    pub dds: DdsParams,
    pub worker: WorkerParams,
    pub plan: PlanParams,
    pub quality: QualityParams,
    pub diagnostics: DiagnosticsParams,
}

#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct QosParams {
    pub scan: TopicQos,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TopicQos {
    /// `reliable` or `best_effort`; a best-effort scanner driver needs `best_effort` here.
    pub reliability: String,
    /// History depth of the reader.
    pub depth: u32,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DdsParams {
    /// Requested SO_RCVBUF of the DDS sockets. Scans are several MB: a small buffer loses
    /// fragments and the scan never arrives (Linux caps this at net.core.rmem_max).
    pub socket_receive_buffer: u64,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct WorkerParams {
    /// Scans waiting for the worker; when full the oldest is dropped (latest wins).
    pub queue_length: u32,
    /// Publish the deviation map image (several MB per scan).
    pub publish_deviation_map: bool,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PlanParams {
    /// Path poses closer than this in z belong to one layer.
    pub layer_z_tolerance: f64,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct QualityParams {
    /// |measured - planned| layer thickness above which a layer is flagged.
    pub thickness_tolerance: f64,
    /// |measured - planned| interlayer height above which a layer is flagged.
    pub height_tolerance: f64,
    /// |mean deviation| from the design above which a layer is flagged.
    pub deviation_tolerance: f64,
    /// Measured fraction below which a layer is flagged.
    pub min_coverage: f64,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DiagnosticsParams {
    /// Processing time (seconds, receive to publish) above which diagnostics warn.
    pub max_processing_time: f64,
}

impl Default for TopicQos {
    fn default() -> Self {
        Self { reliability: "reliable".into(), depth: 2 }
    }
}
impl Default for DdsParams {
    fn default() -> Self {
        Self { socket_receive_buffer: 32 * 1024 * 1024 }
    }
}
impl Default for WorkerParams {
    fn default() -> Self {
        Self { queue_length: 1, publish_deviation_map: true }
    }
}
impl Default for PlanParams {
    fn default() -> Self {
        // The replay groups path poses with the same tolerance.
        Self { layer_z_tolerance: 0.005 }
    }
}
impl Default for QualityParams {
    fn default() -> Self {
        Self { thickness_tolerance: 0.005, height_tolerance: 0.005, deviation_tolerance: 0.01, min_coverage: 0.5 }
    }
}
impl Default for DiagnosticsParams {
    fn default() -> Self {
        Self { max_processing_time: 1.0 }
    }
}

fn bad(name: &str, reason: impl ToString) -> RosError {
    RosError::BadParameter { name: name.to_string(), reason: reason.to_string() }
}

impl NodeParams {
    fn validate(&self) -> Result<(), RosError> {
        if !matches!(self.qos.scan.reliability.as_str(), "reliable" | "best_effort") {
            return Err(bad(
                "qos.scan.reliability",
                format!("{:?}: must be reliable or best_effort", self.qos.scan.reliability),
            ));
        }
        if self.qos.scan.depth == 0 {
            return Err(bad("qos.scan.depth", "must be >= 1"));
        }
        if self.worker.queue_length == 0 {
            return Err(bad("worker.queue_length", "must be >= 1"));
        }
        let positive = [
            ("plan.layer_z_tolerance", self.plan.layer_z_tolerance),
            ("quality.thickness_tolerance", self.quality.thickness_tolerance),
            ("quality.height_tolerance", self.quality.height_tolerance),
            ("quality.deviation_tolerance", self.quality.deviation_tolerance),
            ("diagnostics.max_processing_time", self.diagnostics.max_processing_time),
        ];
        for (name, v) in positive {
            if !(v > 0.0 && v.is_finite()) {
                return Err(bad(name, format!("{v}: must be > 0")));
            }
        }
        if !(0.0..=1.0).contains(&self.quality.min_coverage) {
            return Err(bad("quality.min_coverage", format!("{}: must be in [0, 1]", self.quality.min_coverage)));
        }
        Ok(())
    }
}

/// One params file's text and where it came from (for error messages).
pub struct ParamsSource<'a> {
    pub path: &'a str,
    pub text: &'a str,
}

/// Everything the node runs with.
#[derive(Clone, Debug, PartialEq)]
pub struct Effective {
    pub config: Config,
    pub node: NodeParams,
}

/// Merges the files' sections for this node (wildcard first, then the bare and the fully
/// qualified node name), then the `-p` overrides, and validates both halves.
pub fn load(
    files: &[ParamsSource<'_>],
    overrides: &[(String, String)],
    node: &str,
    fqn: &str,
) -> Result<Effective, RosError> {
    let mut merged = Value::Mapping(Mapping::new());
    for file in files {
        let doc: Value =
            serde_norway::from_str(file.text).map_err(|e| bad(file.path, format!("not valid YAML: {e}")))?;
        let mut found = false;
        for key in ["/**", node, fqn] {
            if let Some(params) = doc.get(key).and_then(|s| s.get("ros__parameters")) {
                merge(&mut merged, params.clone());
                found = true;
            }
        }
        if !found {
            return Err(bad(file.path, format!("no `{node}:`, `{fqn}:` or `/**:` section with ros__parameters")));
        }
    }
    let Value::Mapping(mut all) = merged else { return Err(bad("<params>", "not a mapping")) };
    let mut node_tree = Mapping::new();
    for key in NODE_KEYS {
        if let Some(v) = all.remove(*key) {
            node_tree.insert(Value::String((*key).to_string()), v);
        }
    }
    let mut node_params: NodeParams =
        serde_norway::from_value(Value::Mapping(node_tree)).map_err(|e| bad("<params file>", e))?;
    let mut doc = Mapping::new();
    let mut section = Mapping::new();
    section.insert(Value::String("ros__parameters".into()), Value::Mapping(all));
    doc.insert(Value::String(node.to_string()), Value::Mapping(section));
    let text = serde_norway::to_string(&Value::Mapping(doc)).map_err(|e| bad("<params>", e))?;
    let mut config = Config::from_ros_params_yaml(&text, "params files", node)?;

    let (node_overrides, config_overrides): (Vec<_>, Vec<_>) =
        overrides.iter().partition(|(name, _)| NODE_KEYS.contains(&name.split('.').next().unwrap_or_default()));
    if !config_overrides.is_empty() {
        let items: Vec<String> = config_overrides.iter().map(|(n, v)| format!("{n}:={v}")).collect();
        config = config.with_overrides(&items)?;
    }
    if !node_overrides.is_empty() {
        let mut tree = serde_norway::to_value(&node_params).map_err(|e| bad("<node params>", e))?;
        for (name, value) in node_overrides {
            let v: Value = serde_norway::from_str(value).map_err(|e| bad(name, format!("{value:?}: {e}")))?;
            set_dotted(&mut tree, name, v)?;
        }
        node_params = serde_norway::from_value(tree).map_err(|e| bad("-p", e))?;
    }
    node_params.validate()?;
    Ok(Effective { config, node: node_params })
}

fn set_dotted(tree: &mut Value, name: &str, value: Value) -> Result<(), RosError> {
    let mut node = tree;
    let parts: Vec<&str> = name.split('.').collect();
    for (i, part) in parts.iter().enumerate() {
        let map = node.as_mapping_mut().ok_or_else(|| bad(name, "unknown parameter"))?;
        let key = Value::String((*part).to_string());
        let slot = map.get_mut(&key).ok_or_else(|| bad(name, "unknown parameter"))?;
        if i + 1 == parts.len() {
            *slot = value;
            return Ok(());
        }
        node = slot;
    }
    Ok(())
}

fn merge(into: &mut Value, from: Value) {
    match (into, from) {
        (Value::Mapping(a), Value::Mapping(b)) => {
            for (k, v) in b {
                match a.get_mut(&k) {
                    Some(existing) => merge(existing, v),
                    None => {
                        a.insert(k, v);
                    }
                }
            }
        }
        (slot, v) => *slot = v,
    }
}

impl Effective {
    /// Every effective parameter as a ROS parameter (dotted name), sorted by name.
    pub fn parameters(&self) -> Vec<(String, ParameterValue)> {
        let mut out = Vec::new();
        for tree in [serde_norway::to_value(&self.config), serde_norway::to_value(&self.node)].into_iter().flatten() {
            flatten("", &tree, &mut out);
        }
        out.sort_by(|a, b| a.0.cmp(&b.0));
        out
    }
}

fn flatten(prefix: &str, value: &Value, out: &mut Vec<(String, ParameterValue)>) {
    if let Value::Mapping(map) = value {
        for (k, v) in map {
            let key = k.as_str().unwrap_or_default();
            let name = if prefix.is_empty() { key.to_string() } else { format!("{prefix}.{key}") };
            flatten(&name, v, out);
        }
        return;
    }
    out.push((prefix.to_string(), to_parameter(value)));
}

fn to_parameter(value: &Value) -> ParameterValue {
    match value {
        Value::Bool(b) => ParameterValue::Boolean(*b),
        Value::Number(n) if n.is_i64() || n.is_u64() => ParameterValue::Integer(n.as_i64().unwrap_or(i64::MAX)),
        Value::Number(n) => ParameterValue::Double(n.as_f64().unwrap_or(f64::NAN)),
        Value::String(s) => ParameterValue::String(s.clone()),
        Value::Sequence(items) => {
            if items.iter().all(|v| v.is_bool()) && !items.is_empty() {
                ParameterValue::BooleanArray(items.iter().filter_map(Value::as_bool).collect())
            } else if items.iter().all(|v| v.is_i64()) && !items.is_empty() {
                ParameterValue::IntegerArray(items.iter().filter_map(Value::as_i64).collect())
            } else if items.iter().all(|v| v.is_number()) {
                ParameterValue::DoubleArray(items.iter().filter_map(Value::as_f64).collect())
            } else {
                ParameterValue::StringArray(
                    items.iter().map(|v| serde_norway::to_string(v).unwrap_or_default().trim().to_string()).collect(),
                )
            }
        }
        other => ParameterValue::String(serde_norway::to_string(other).unwrap_or_default().trim().to_string()),
    }
}

/// A parameter value as people read it in the start-up log.
pub fn display(value: &ParameterValue) -> String {
    match value {
        ParameterValue::NotSet => "<not set>".into(),
        ParameterValue::Boolean(b) => b.to_string(),
        ParameterValue::Integer(i) => i.to_string(),
        ParameterValue::Double(d) => d.to_string(),
        ParameterValue::String(s) => format!("{s:?}"),
        ParameterValue::ByteArray(v) => format!("{v:?}"),
        ParameterValue::BooleanArray(v) => format!("{v:?}"),
        ParameterValue::IntegerArray(v) => format!("{v:?}"),
        ParameterValue::DoubleArray(v) => format!("{v:?}"),
        ParameterValue::StringArray(v) => format!("{v:?}"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn src<'a>(path: &'a str, text: &'a str) -> ParamsSource<'a> {
        ParamsSource { path, text }
    }

    #[test]
    fn shipped_file_gives_defaults() {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/launch-config/filament_qc.yaml");
        let text = std::fs::read_to_string(path).expect("params file");
        let eff = load(&[src(path, &text)], &[], "filament_qc", "/filament_qc").expect("load");
        assert_eq!(eff.config, Config::default());
        assert_eq!(eff.node, NodeParams::default());
    }

    #[test]
    fn files_merge_in_order_and_overrides_win() {
        let a =
            "/**:\n  ros__parameters:\n    raster:\n      pixel_size: 0.002\n    quality:\n      min_coverage: 0.7\n";
        let b = "/cell/qc:\n  ros__parameters:\n    raster:\n      pixel_size: 0.003\n    qos:\n      scan:\n        reliability: best_effort\n";
        let overrides = vec![
            ("c2m.max_distance".to_string(), "0.04".to_string()),
            ("worker.queue_length".to_string(), "3".to_string()),
            ("use_sim_time".to_string(), "true".to_string()),
        ];
        let eff = load(&[src("a", a), src("b", b)], &overrides, "qc", "/cell/qc").expect("load");
        assert_eq!(eff.config.raster.pixel_size, 0.003);
        assert_eq!(eff.config.c2m.max_distance, 0.04);
        assert_eq!(eff.node.quality.min_coverage, 0.7);
        assert_eq!(eff.node.qos.scan.reliability, "best_effort");
        assert_eq!(eff.node.worker.queue_length, 3);
        assert!(eff.node.use_sim_time);
    }

    #[test]
    fn bad_values_name_the_parameter() {
        let o = |n: &str, v: &str| vec![(n.to_string(), v.to_string())];
        for (name, value) in [
            ("qos.scan.reliability", "sometimes"),
            ("worker.queue_length", "0"),
            ("quality.min_coverage", "2"),
            ("quality.nope", "1"),
            ("raster.pixel_size", "-1"),
        ] {
            let err = load(&[], &o(name, value), "qc", "/qc").expect_err(name);
            let text = err.to_string();
            assert!(text.contains(name) || text.contains("unknown parameter"), "{name}: {text}");
        }
        let typo = "qc:\n  ros__parameters:\n    quality:\n      min_coverag: 0.2\n";
        assert!(load(&[src("t", typo),], &[], "qc", "/qc").is_err());
        assert!(load(&[src("t", "other:\n  ros__parameters: {}\n")], &[], "qc", "/qc").is_err());
    }

    #[test]
    fn parameters_cover_every_leaf_with_ros_types() {
        let eff = load(&[], &[], "qc", "/qc").expect("defaults");
        let params = eff.parameters();
        let get = |n: &str| params.iter().find(|(k, _)| k == n).map(|(_, v)| v.clone());
        assert_eq!(get("raster.pixel_size"), Some(ParameterValue::Double(0.001)));
        assert_eq!(get("lines.msac_iterations"), Some(ParameterValue::Integer(300)));
        assert_eq!(get("method"), Some(ParameterValue::String("profile".into())));
        assert_eq!(get("frames.static_scanner_pose"), Some(ParameterValue::DoubleArray(vec![])));
        assert_eq!(get("use_sim_time"), Some(ParameterValue::Boolean(false)));
        assert_eq!(get("qos.scan.reliability"), Some(ParameterValue::String("reliable".into())));
        assert_eq!(params.len(), Config::default().flatten().len() + 12);
    }
}
