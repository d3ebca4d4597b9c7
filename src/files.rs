//! The files every shell reads before it can run: the params file(s) and the design model. The
//! core takes their contents; this module is where paths become bytes, written once for the
//! replay, the node, the player and the benches.

use crate::core::config::Config;
use crate::core::design::{DesignModel, MeshFormat};
use crate::core::error::{ConfigError, DesignError};
use std::path::{Path, PathBuf};

/// The shipped params file, used when none is given and it exists (run from the repository).
pub const DEFAULT_PARAMS: &str = "launch-config/filament_qc.yaml";

/// The params file to use: the one given, else [`DEFAULT_PARAMS`] if it exists, else none
/// (the built-in defaults, which equal the shipped file).
pub fn params_path(given: Option<&Path>) -> Option<PathBuf> {
    match given {
        Some(p) => Some(p.to_path_buf()),
        None => Some(PathBuf::from(DEFAULT_PARAMS)).filter(|p| p.exists()),
    }
}

/// Reads and merges ROS 2 params files in order (each by its `/**`, `node` and `fqn` sections),
/// then applies `name:=value` overrides, as `--ros-args --params-file ... -p ...` does.
pub fn load_config(paths: &[PathBuf], overrides: &[String], node: &str, fqn: &str) -> Result<Config, ConfigError> {
    let mut texts = Vec::with_capacity(paths.len());
    for path in paths {
        let name = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|source| ConfigError::Io { path: name.clone(), source })?;
        texts.push((name, text));
    }
    let files: Vec<(&str, &str)> = texts.iter().map(|(p, t)| (p.as_str(), t.as_str())).collect();
    Config::from_ros_params(&files, overrides, node, fqn)
}

/// Which design model to load: the one given on the command line, else `design.path` of the
/// params, else (replay) `<recording>_design.stl` beside the recording if it exists.
pub fn design_path(given: Option<&Path>, config: &Config, recording: Option<&Path>) -> Option<PathBuf> {
    if let Some(p) = given {
        return Some(p.to_path_buf());
    }
    if !config.design.path.is_empty() {
        return Some(PathBuf::from(&config.design.path));
    }
    let recording = recording?;
    let stem = recording.file_stem()?.to_string_lossy().to_string();
    let candidate = recording.with_file_name(format!("{stem}_design.stl"));
    candidate.exists().then_some(candidate)
}

/// Loads a design model; the format comes from the extension (.stl, .obj, .ply).
pub fn load_design(path: &Path) -> Result<DesignModel, DesignError> {
    let name = path.display().to_string();
    let format = MeshFormat::from_path(&name)?;
    let bytes = std::fs::read(path).map_err(|source| DesignError::Io { path: name, source })?;
    DesignModel::from_bytes(&bytes, format)
}
