//! `--params FILE` and `-p NAME:=VALUE`, shared by the subcommands that run the pipeline.

use anyhow::Result;
use filament_qc::core::config::Config;
use filament_qc::files;
use filament_qc::ros::node::DEFAULT_NODE_NAME;
use std::path::PathBuf;

#[derive(clap::Args)]
pub struct ParamsArgs {
    /// ROS 2 params file (the live node's); default launch-config/filament_qc.yaml if present.
    #[arg(long)]
    params: Option<PathBuf>,
    /// Parameter override, as `--ros-args -p`: NAME:=VALUE (repeatable).
    #[arg(short = 'p', long = "param", value_name = "NAME:=VALUE")]
    overrides: Vec<String>,
}

impl ParamsArgs {
    /// The configuration the node named `filament_qc` in `/` would run with.
    pub fn load(&self) -> Result<Config> {
        let paths: Vec<PathBuf> = files::params_path(self.params.as_deref()).into_iter().collect();
        let fqn = format!("/{DEFAULT_NODE_NAME}");
        Ok(files::load_config(&paths, &self.overrides, DEFAULT_NODE_NAME, &fqn)?)
    }
}
