//! Where the replay's recording comes from: one MCAP file, or a rosbag2 bag directory
//! (`metadata.yaml` and the split `.mcap` files `ros2 bag record --max-bag-size` writes), whose
//! files are then read one at a time, in order, so memory holds one split file at most.

use crate::core::config::TopicsConfig;
use crate::recording::{self, bag, RecordingError, RecordingSummary};
use std::path::{Path, PathBuf};

/// The MCAP files of a recording, in order, and what was noticed finding them.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct RecordingFiles {
    pub files: Vec<PathBuf>,
    pub notes: Vec<String>,
}

/// `path` itself, or for a directory the files its `metadata.yaml` lists (else its `.mcap`
/// files in rosbag2's split order). A listed file that is missing is noted and left out; none
/// at all is an error.
pub fn recording_files(path: &Path) -> Result<RecordingFiles, RecordingError> {
    if !path.is_dir() {
        return Ok(RecordingFiles { files: vec![path.to_path_buf()], notes: Vec::new() });
    }
    let dir = path.display().to_string();
    let io = |path: &Path| {
        let path = path.display().to_string();
        move |source| RecordingError::Io { path, source }
    };
    let metadata = path.join(bag::METADATA_FILE);
    let mut notes = Vec::new();
    let names = match std::fs::read_to_string(&metadata) {
        Ok(text) => bag::parse_metadata(&text)?.files,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            let mut listed = Vec::new();
            for entry in std::fs::read_dir(path).map_err(io(path))? {
                listed.push(entry.map_err(io(path))?.file_name().to_string_lossy().to_string());
            }
            let names = bag::order_split_files(listed);
            notes.push(format!(
                "{dir} has no {}; reading its {} .mcap file(s) in split order",
                bag::METADATA_FILE,
                names.len()
            ));
            names
        }
        Err(e) => return Err(io(&metadata)(e)),
    };
    let mut files = Vec::new();
    for name in &names {
        let file = path.join(name);
        if file.is_file() {
            files.push(file);
        } else {
            notes.push(format!("{name}, listed in {dir}/{}, is missing: its messages are lost", bag::METADATA_FILE));
        }
    }
    if files.is_empty() {
        return Err(RecordingError::Bag(format!("{dir} holds none of its recordings ({})", names.join(", "))));
    }
    Ok(RecordingFiles { files, notes })
}

/// The summary of every file of the recording, merged (split files in order; see
/// [`bag::merge`]). Each file is mapped, summarized and unmapped in turn. The replay and
/// `replay --publish` both start here.
pub fn summarize(source: &RecordingFiles, topics: &TopicsConfig) -> Result<RecordingSummary, RecordingError> {
    let mut parts = Vec::with_capacity(source.files.len());
    for file in &source.files {
        let bytes = read(file)?;
        let name = file.file_name().map(|n| n.to_string_lossy().to_string()).unwrap_or_default();
        parts.push((name, recording::summarize(&bytes, topics)?));
    }
    Ok(bag::merge(parts))
}

/// The bytes of one file of a recording: mapped (read-only), or read whole where the file
/// cannot be mapped (a pipe, say).
pub struct RecordingBytes {
    map: Option<memmap2::Mmap>,
    owned: Vec<u8>,
    /// Bytes before this offset have been handed back to the kernel.
    released: std::cell::Cell<usize>,
}

impl std::ops::Deref for RecordingBytes {
    type Target = [u8];
    fn deref(&self) -> &[u8] {
        self.map.as_deref().unwrap_or(&self.owned)
    }
}

impl RecordingBytes {
    /// Hands the mapped pages before `offset` back to the kernel: a replay done with a scan
    /// does not keep it resident, so its memory stays that of one scan however long the
    /// recording. The mapping stays valid: a page touched again is read again from the file.
    pub fn release_before(&self, offset: usize) {
        let Some(map) = &self.map else { return };
        const PAGE: usize = 4096;
        let end = (offset.min(map.len()) / PAGE) * PAGE;
        let start = self.released.get();
        if end <= start {
            return;
        }
        // SAFETY: a read-only, private file mapping: DONTNEED drops the resident copies of
        // its pages, which later accesses fault in again from the file unchanged. No slice
        // into the mapping is invalidated (the mapping itself stays).
        let dropped = unsafe { map.unchecked_advise_range(memmap2::UncheckedAdvice::DontNeed, start, end - start) };
        if dropped.is_ok() {
            self.released.set(end);
        }
    }
}

/// The bytes of one file of a recording.
pub fn read(file: &Path) -> Result<RecordingBytes, RecordingError> {
    let io = |source| RecordingError::Io { path: file.display().to_string(), source };
    let f = std::fs::File::open(file).map_err(io)?;
    // SAFETY: mapped read-only. A recording that another process truncates while it is replayed
    // would fault (SIGBUS) on the lost pages; rosbag2 only ever appends to a file it records.
    match unsafe { memmap2::Mmap::map(&f) } {
        Ok(map) => Ok(RecordingBytes { map: Some(map), owned: Vec::new(), released: std::cell::Cell::new(0) }),
        Err(_) => {
            Ok(RecordingBytes { map: None, owned: std::fs::read(file).map_err(io)?, released: std::cell::Cell::new(0) })
        }
    }
}
