//! Harnesses over whole inputs as they arrive: CDR payloads, MCAP files, rosbag2 metadata,
//! mesh files and params files. Each runs what the shells run on such an input, conversions
//! included, and drops the error.

use crate::core::config::{Config, TopicsConfig};
use crate::core::design::{DesignModel, MeshFormat};
use crate::core::tf::TfBuffer;
use crate::msgs::convert::{decode_cloud, insert_tf, print_plan};
use crate::msgs::{builtin_interfaces::Time, cdr, nav_msgs::Path, sensor_msgs::PointCloud2, tf2_msgs::TFMessage};
use crate::recording;

/// One payload decoded as each message type the node and the replay read (the node's DDS
/// readers use the same deserializer, cdr-encoding, with the same serde types), and each value
/// that decodes taken through the conversion its shell applies. `rosgraph_msgs/Clock` is one
/// `builtin_interfaces/Time`, so its CDR is decoded as that.
pub fn cdr_messages(input: &[u8]) {
    if let Ok(cloud) = cdr::decode_borrowed::<PointCloud2>(input) {
        let _ = decode_cloud(&cloud);
    }
    if let Ok(path) = cdr::decode::<Path>(input) {
        let _ = print_plan(&path, 0.005);
    }
    if let Ok(tf) = cdr::decode::<TFMessage>(input) {
        let mut buffer = TfBuffer::default();
        insert_tf(&mut buffer, &tf, false);
        let _ = buffer.lookup("wall", "scanner", None);
        let _ = buffer.describe();
    }
    let _ = cdr::decode::<Time>(input);
}

/// A recording read as the replay reads it: the summary, then every scan decoded.
pub fn mcap_recording(input: &[u8]) {
    let topics = TopicsConfig::default();
    let _ = recording::summarize(input, &topics);
    for scan in recording::scans(input, &topics).flatten() {
        let _ = decode_cloud(&scan.into_cloud());
    }
}

/// A rosbag2 `metadata.yaml`.
pub fn rosbag2_metadata(input: &[u8]) {
    if let Ok(text) = std::str::from_utf8(input) {
        let _ = recording::bag::parse_metadata(text);
    }
}

fn mesh(input: &[u8], format: MeshFormat) {
    let _ = DesignModel::from_bytes(input, format);
}

/// Binary or ASCII STL, through the whole design validation.
pub fn mesh_stl(input: &[u8]) {
    mesh(input, MeshFormat::Stl);
}

/// Wavefront OBJ, through the whole design validation.
pub fn mesh_obj(input: &[u8]) {
    mesh(input, MeshFormat::Obj);
}

/// PLY (ASCII and binary), through the whole design validation.
pub fn mesh_ply(input: &[u8]) {
    mesh(input, MeshFormat::Ply);
}

/// A params file, then `name:=value` overrides: the text up to the first NUL byte is the
/// YAML, each line after it one override.
pub fn params_yaml(input: &[u8]) {
    let (yaml, rest) = match input.iter().position(|&b| b == 0) {
        Some(i) => (&input[..i], &input[i + 1..]),
        None => (input, &[][..]),
    };
    let (Ok(yaml), Ok(rest)) = (std::str::from_utf8(yaml), std::str::from_utf8(rest)) else {
        return;
    };
    let overrides: Vec<String> = rest.lines().map(str::to_string).collect();
    let _ = Config::from_ros_params(&[("fuzz.yaml", yaml)], &overrides, "filament_qc", "/filament_qc");
}
