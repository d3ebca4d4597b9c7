//! The node's parameters as ROS parameter values: the one [`Config`] (shared with the replay,
//! read by [`crate::files::load_config`]), each leaf declared under its dotted name.

use crate::core::config::Config;
use ros2_client::parameters::ParameterValue;
use serde_norway::Value;

/// Every parameter of `config` as a ROS parameter (dotted name), sorted by name.
pub fn ros_parameters(config: &Config) -> Vec<(String, ParameterValue)> {
    config.leaves().into_iter().map(|(name, value)| (name, to_parameter(&value))).collect()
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

    fn src<'a>(path: &'a str, text: &'a str) -> (&'a str, &'a str) {
        (path, text)
    }

    /// Params texts and `-p` pairs, as the node reads them (files::load_config without files).
    fn load(
        files: &[(&str, &str)],
        overrides: &[(String, String)],
        node: &str,
        fqn: &str,
    ) -> Result<Config, crate::core::error::ConfigError> {
        let items: Vec<String> = overrides.iter().map(|(n, v)| format!("{n}:={v}")).collect();
        Config::from_ros_params(files, &items, node, fqn)
    }

    #[test]
    fn shipped_file_gives_defaults() {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/launch-config/filament_qc.yaml");
        let text = std::fs::read_to_string(path).expect("params file");
        let config = load(&[src(path, &text)], &[], "filament_qc", "/filament_qc").expect("load");
        assert_eq!(config, Config::default());
    }

    #[test]
    fn files_merge_in_order_and_overrides_win() {
        let a =
            "/**:\n  ros__parameters:\n    raster:\n      pixel_size: 0.002\n    quality:\n      min_coverage: 0.7\n";
        let b = "/cell/qc:\n  ros__parameters:\n    raster:\n      pixel_size: 0.003\n    qos:\n      scan:\n        reliability: best_effort\n";
        let overrides = vec![
            ("c2m.max_distance".to_string(), "0.04".to_string()),
            ("worker.queue_length".to_string(), "3".to_string()),
            ("worker.queue_policy".to_string(), "oldest".to_string()),
            ("use_sim_time".to_string(), "true".to_string()),
        ];
        let c = load(&[src("a", a), src("b", b)], &overrides, "qc", "/cell/qc").expect("load");
        assert_eq!(c.raster.pixel_size, 0.003);
        assert_eq!(c.c2m.max_distance, 0.04);
        assert_eq!(c.quality.min_coverage, 0.7);
        assert_eq!(c.qos.scan.reliability, "best_effort");
        assert_eq!(c.worker.queue_length, 3);
        assert_eq!(c.worker.queue_policy, crate::core::config::QueuePolicy::Oldest);
        assert!(c.use_sim_time);
    }

    #[test]
    fn bad_values_name_the_parameter() {
        let o = |n: &str, v: &str| vec![(n.to_string(), v.to_string())];
        for (name, value) in [
            ("qos.scan.reliability", "sometimes"),
            ("worker.queue_length", "0"),
            ("worker.queue_policy", "newest"),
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
        let config = load(&[], &[], "qc", "/qc").expect("defaults");
        let params = ros_parameters(&config);
        let get = |n: &str| params.iter().find(|(k, _)| k == n).map(|(_, v)| v.clone());
        assert_eq!(get("raster.pixel_size"), Some(ParameterValue::Double(0.001)));
        assert_eq!(get("lines.msac_iterations"), Some(ParameterValue::Integer(300)));
        assert_eq!(get("method"), Some(ParameterValue::String("profile".into())));
        assert_eq!(get("frames.static_scanner_pose"), Some(ParameterValue::DoubleArray(vec![])));
        assert_eq!(get("use_sim_time"), Some(ParameterValue::Boolean(false)));
        assert_eq!(get("qos.scan.reliability"), Some(ParameterValue::String("reliable".into())));
        assert_eq!(params.len(), Config::default().flatten().len());
    }
}
