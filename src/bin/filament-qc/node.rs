//! `filament-qc node`: the live ROS 2 node.

use filament_qc::files;
use filament_qc::ros::launch::{self, LaunchOptions};
use std::path::PathBuf;

#[derive(clap::Args, Debug)]
pub struct NodeArgs {
    /// Design model (STL, OBJ or PLY, metres, design frame). Default: design.path of the params.
    #[arg(long)]
    pub design: Option<PathBuf>,
    /// ROS 2 params file; default launch-config/filament_qc.yaml if present. `--ros-args
    /// --params-file` files are applied after it.
    #[arg(long)]
    pub params: Option<PathBuf>,
    /// `--ros-args -p NAME:=VALUE -r FROM:=TO --params-file FILE -r __ns:=/NS -r __node:=NAME ... [--]`
    #[arg(trailing_var_arg = true, allow_hyphen_values = true, value_name = "ROS_ARGS")]
    pub ros_args: Vec<String>,
}

pub fn run(args: &NodeArgs) -> anyhow::Result<()> {
    let params = files::params_path(args.params.as_deref());
    let options = LaunchOptions { design: args.design.clone(), params, ros_args: args.ros_args.clone() };
    launch::run(&options)
}
