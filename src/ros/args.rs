//! The ROS 2 command-line arguments (`--ros-args ... [--]`): parameters, remappings, params
//! files, namespace and node name, parsed as rcl does, without any DDS.

use super::error::RosError;
use std::path::PathBuf;

/// What `--ros-args` sections asked for, in command-line order.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RosArgs {
    /// `-p NAME:=VALUE`; VALUE is YAML.
    pub params: Vec<(String, String)>,
    /// `--params-file FILE`, applied in order before any `-p`.
    pub params_files: Vec<PathBuf>,
    /// `-r FROM:=TO` (optionally `NODE:FROM:=TO`, kept only when NODE is ours).
    pub remaps: Vec<Remap>,
    /// `-r __ns:=/ns`.
    pub namespace: Option<String>,
    /// `-r __node:=name` (or `__name`).
    pub node_name: Option<String>,
    /// `--log-level LEVEL`.
    pub log_level: Option<String>,
    /// Flags we accept but do not act on (enclaves, log sinks), to be logged.
    pub ignored: Vec<String>,
}

#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Remap {
    /// The node the rule is limited to (`node:from:=to`), if any.
    pub node: Option<String>,
    pub from: String,
    pub to: String,
}

fn assignment(flag: &str, value: &str) -> Result<(String, String), RosError> {
    match value.split_once(":=") {
        Some((name, v)) if !name.is_empty() => Ok((name.to_string(), v.to_string())),
        _ => Err(RosError::NotAssignment { flag: flag.to_string(), value: value.to_string() }),
    }
}

/// Splits a full command line into the arguments that are not ROS arguments and the parsed
/// ROS arguments. `--ros-args` opens a ROS section, `--` closes it; several sections may appear.
pub fn split_ros_args(argv: &[String]) -> Result<(Vec<String>, RosArgs), RosError> {
    let mut rest = Vec::new();
    let mut ros = RosArgs::default();
    let mut i = 0;
    let mut in_ros = false;
    while i < argv.len() {
        let arg = argv[i].as_str();
        if !in_ros {
            if arg == "--ros-args" {
                in_ros = true;
            } else {
                rest.push(argv[i].clone());
            }
            i += 1;
            continue;
        }
        let value = |i: &mut usize| -> Result<String, RosError> {
            *i += 1;
            argv.get(*i).cloned().ok_or_else(|| RosError::MissingValue { flag: arg.to_string() })
        };
        match arg {
            "--" => in_ros = false,
            "--ros-args" => {}
            "-p" | "--param" => ros.params.push(assignment(arg, &value(&mut i)?)?),
            "-r" | "--remap" => {
                let (from, to) = assignment(arg, &value(&mut i)?)?;
                let (node, from) = match from.split_once(':') {
                    Some((node, from)) => (Some(node.to_string()), from.to_string()),
                    None => (None, from),
                };
                match from.as_str() {
                    "__ns" => ros.namespace = Some(to),
                    "__node" | "__name" => ros.node_name = Some(to),
                    _ => ros.remaps.push(Remap { node, from, to }),
                }
            }
            "--params-file" => ros.params_files.push(PathBuf::from(value(&mut i)?)),
            "--log-level" => ros.log_level = Some(value(&mut i)?),
            "-e" | "--enclave" | "--log-config-file" | "--log-file-name" => {
                let v = value(&mut i)?;
                ros.ignored.push(format!("{arg} {v}"));
            }
            "--enable-rosout-logs"
            | "--disable-rosout-logs"
            | "--enable-stdout-logs"
            | "--disable-stdout-logs"
            | "--enable-external-lib-logs"
            | "--disable-external-lib-logs" => ros.ignored.push(arg.to_string()),
            other => return Err(RosError::UnknownArgument(other.to_string())),
        }
        i += 1;
    }
    Ok((rest, ros))
}

impl RosArgs {
    /// The remapping rules that apply to node `node`.
    pub fn remaps_for<'a>(&'a self, node: &'a str) -> impl Iterator<Item = &'a Remap> + 'a {
        self.remaps.iter().filter(move |r| r.node.as_deref().is_none_or(|n| n == node))
    }
}

/// The `--log-level` of a command line's `--ros-args` section(s), if any (the last one wins),
/// read before logging starts; the full parse is [`split_ros_args`]'s.
pub fn log_level(args: &[String]) -> Option<String> {
    let mut in_ros = false;
    let mut level = None;
    let mut it = args.iter();
    while let Some(arg) = it.next() {
        match arg.as_str() {
            "--ros-args" => in_ros = true,
            "--" => in_ros = false,
            "--log-level" if in_ros => level = it.next().cloned(),
            _ => {}
        }
    }
    level
}

#[cfg(test)]
mod tests {
    use super::*;

    fn argv(s: &str) -> Vec<String> {
        s.split_whitespace().map(String::from).collect()
    }

    #[test]
    fn sections_params_remaps_and_special_names() {
        let (rest, ros) = split_ros_args(&argv(
            "--design w.stl --ros-args -p raster.pixel_size:=0.002 --param use_sim_time:=true \
             -r /scan:=/tls/points -r filament_qc:~/markers:=/viz -r other:/a:=/b -r __ns:=/cell1 \
             -r __node:=qc2 --params-file a.yaml --log-level debug -- --extra --ros-args -p a.b:=[1,2]",
        ))
        .expect("parse");
        assert_eq!(rest, argv("--design w.stl --extra"));
        let expected: Vec<(String, String)> =
            [("raster.pixel_size", "0.002"), ("use_sim_time", "true"), ("a.b", "[1,2]")]
                .iter()
                .map(|(a, b)| (a.to_string(), b.to_string()))
                .collect();
        assert_eq!(ros.params, expected);
        assert_eq!(ros.namespace.as_deref(), Some("/cell1"));
        assert_eq!(ros.node_name.as_deref(), Some("qc2"));
        assert_eq!(ros.params_files, vec![PathBuf::from("a.yaml")]);
        assert_eq!(ros.log_level.as_deref(), Some("debug"));
        let ours: Vec<_> = ros.remaps_for("filament_qc").map(|r| (r.from.as_str(), r.to.as_str())).collect();
        assert_eq!(ours, vec![("/scan", "/tls/points"), ("~/markers", "/viz")]);
    }

    #[test]
    fn bad_arguments_are_errors_naming_them() {
        let err = split_ros_args(&argv("--ros-args -p")).expect_err("missing");
        assert!(err.to_string().contains("-p needs a value"), "{err}");
        let err = split_ros_args(&argv("--ros-args -p pixel=3")).expect_err("no :=");
        assert!(err.to_string().contains("pixel=3"), "{err}");
        let err = split_ros_args(&argv("--ros-args --bogus")).expect_err("unknown");
        assert!(err.to_string().contains("--bogus"), "{err}");
        let (rest, ros) = split_ros_args(&argv("node -x")).expect("no ros args");
        assert_eq!(rest, argv("node -x"));
        assert_eq!(ros, RosArgs::default());
    }
}
