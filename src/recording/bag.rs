//! rosbag2 bag directories: `metadata.yaml` beside one or more `.mcap` files, as
//! `ros2 bag record --max-bag-size` splits them. Sans-IO: this reads the metadata text and
//! orders file names; the shell lists the directory and reads the files.

use crate::recording::{RecordingError, RecordingSummary};
use serde_norway::Value;
use std::collections::BTreeMap;

/// The file rosbag2 writes beside the split recordings.
pub const METADATA_FILE: &str = "metadata.yaml";

/// What the replay needs from a bag's `metadata.yaml`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct BagMetadata {
    /// The recordings in the order they were written, relative to the bag directory.
    pub files: Vec<String>,
    /// Messages the recorder says it wrote in all files (for the report: lost = this - read).
    pub message_count: Option<u64>,
}

fn bad(reason: impl Into<String>) -> RecordingError {
    RecordingError::Bag(format!("{METADATA_FILE}: {}", reason.into()))
}

/// Parses a `metadata.yaml`. Only `mcap` storage is read; a bag compressed file by file
/// (`compression_mode: FILE`) must be decompressed first (`ros2 bag decompress`).
pub fn parse_metadata(text: &str) -> Result<BagMetadata, RecordingError> {
    let doc: Value = serde_norway::from_str(text).map_err(|e| bad(e.to_string()))?;
    let info = doc.get("rosbag2_bagfile_information").ok_or_else(|| bad("no rosbag2_bagfile_information section"))?;
    let storage = info.get("storage_identifier").and_then(Value::as_str).unwrap_or("mcap");
    if storage != "mcap" {
        return Err(bad(format!(
            "storage_identifier is {storage:?}; only mcap is read (convert with `ros2 bag convert`)"
        )));
    }
    let mode = info.get("compression_mode").and_then(Value::as_str).unwrap_or("");
    if mode.eq_ignore_ascii_case("file") {
        let format = info.get("compression_format").and_then(Value::as_str).unwrap_or("");
        return Err(bad(format!(
            "the files are compressed whole ({format}); decompress them first (`ros2 bag decompress`)"
        )));
    }
    let list = info
        .get("relative_file_paths")
        .and_then(Value::as_sequence)
        .ok_or_else(|| bad("no relative_file_paths list"))?;
    let mut files = Vec::with_capacity(list.len());
    for (i, entry) in list.iter().enumerate() {
        let name = entry.as_str().ok_or_else(|| bad(format!("relative_file_paths[{i}] is not a file name")))?;
        files.push(name.to_string());
    }
    if files.is_empty() {
        return Err(bad("relative_file_paths is empty"));
    }
    let message_count = info.get("message_count").and_then(Value::as_u64);
    Ok(BagMetadata { files, message_count })
}

/// Orders a directory's `.mcap` file names as rosbag2 numbers its splits (`name_0.mcap`,
/// `name_1.mcap`, ..., `name_10.mcap`): by the number after the last `_`, then by name. Used
/// when `metadata.yaml` is missing (a recorder killed before writing it).
pub fn order_split_files(mut names: Vec<String>) -> Vec<String> {
    fn split_index(name: &str) -> Option<u64> {
        let stem = name.strip_suffix(".mcap")?;
        stem.rsplit('_').next()?.parse().ok()
    }
    names.retain(|n| n.ends_with(".mcap"));
    names.sort_by(|a, b| (split_index(a), a).cmp(&(split_index(b), b)));
    names
}

/// One summary of a bag's split files, each given with its file name, in order: transforms
/// and problems of all files, the last path, summed counts; a cut is named with its file.
pub fn merge(parts: Vec<(String, RecordingSummary)>) -> RecordingSummary {
    let single = parts.len() == 1;
    let mut merged = RecordingSummary::default();
    let mut counts: BTreeMap<(String, String), u64> = BTreeMap::new();
    let mut truncated = Vec::new();
    for (name, part) in parts {
        merged.transforms.extend(part.transforms);
        merged.dynamic_transforms.extend(part.dynamic_transforms);
        merged.path = part.path.or(merged.path);
        merged.scan_count += part.scan_count;
        for (topic, schema, n) in part.topics {
            *counts.entry((topic, schema)).or_insert(0) += n;
        }
        merged.skipped.extend(part.skipped);
        let prefix = |t: String| if single { t } else { format!("{name}: {t}") };
        truncated.extend(part.truncated.map(prefix));
        for note in part.notes {
            if !merged.notes.contains(&note) {
                merged.notes.push(note);
            }
        }
    }
    merged.topics = counts.into_iter().map(|((t, s), n)| (t, s, n)).collect();
    merged.truncated = (!truncated.is_empty()).then(|| truncated.join("; "));
    merged
}

#[cfg(test)]
mod tests {
    use super::*;

    const METADATA: &str = "rosbag2_bagfile_information:\n  version: 9\n  storage_identifier: mcap\n  \
        message_count: 12\n  compression_format: \"\"\n  compression_mode: \"\"\n  relative_file_paths:\n    \
        - run_0.mcap\n    - run_1.mcap\n  ros_distro: jazzy\n";

    #[test]
    fn metadata_lists_the_files_in_order() {
        let m = parse_metadata(METADATA).expect("metadata");
        assert_eq!(m.files, ["run_0.mcap", "run_1.mcap"]);
        assert_eq!(m.message_count, Some(12));
    }

    #[test]
    fn other_storage_and_file_compression_are_refused_with_the_fix() {
        let sqlite = METADATA.replace("storage_identifier: mcap", "storage_identifier: sqlite3");
        assert_eq!(
            parse_metadata(&sqlite).expect_err("sqlite").to_string(),
            "cannot read the rosbag2 bag: metadata.yaml: storage_identifier is \"sqlite3\"; only mcap is read (convert with `ros2 bag convert`)"
        );
        let zstd = METADATA
            .replace("compression_mode: \"\"", "compression_mode: FILE")
            .replace("compression_format: \"\"", "compression_format: zstd");
        assert!(parse_metadata(&zstd).expect_err("file compression").to_string().contains("ros2 bag decompress"));
        assert!(parse_metadata("rosbag2_bagfile_information: {}").is_err());
        assert!(parse_metadata("[").is_err());
    }

    #[test]
    fn split_files_are_ordered_by_number_not_by_text() {
        let names = ["b_10.mcap", "b_2.mcap", "metadata.yaml", "b_0.mcap"].map(String::from).to_vec();
        assert_eq!(order_split_files(names), ["b_0.mcap", "b_2.mcap", "b_10.mcap"]);
    }
}
