//! The fuzz harnesses on stable, so CI keeps what fuzzing found fixed: every committed seed
//! (`fuzz/seeds/<target>/`) and every input a fuzz run found to crash, hang or allocate too much
//! (`fuzz/regressions/<target>/`) goes through its harness, and so do cheap deterministic
//! mutations of the seeds (every cut, seeded byte flips). The harness bodies are
//! `filament_qc::fuzz`, the same ones `cargo +nightly fuzz run` drives (see ROBUSTNESS.md).
//!
//! `cargo test --test fuzz_regressions -- --ignored write_seeds` rewrites the seed corpus.

use filament_qc::core::config::TopicsConfig;
use filament_qc::core::design::{box_mesh, to_ascii_stl, to_binary_stl};
use filament_qc::fuzz::TARGETS;
use filament_qc::msgs::builtin_interfaces::Time;
use filament_qc::msgs::cdr;
use filament_qc::msgs::convert::encode_xyzi;
use filament_qc::msgs::geometry_msgs::{Point, Pose, PoseStamped, Quaternion, Transform, TransformStamped, Vector3};
use filament_qc::msgs::nav_msgs::Path as PathMsg;
use filament_qc::msgs::std_msgs::Header;
use filament_qc::msgs::tf2_msgs::TFMessage;
use filament_qc::recording::write::RecordingWriter;
use std::alloc::{GlobalAlloc, Layout, System};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;

fn fuzz_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("fuzz")
}

/// The files of `fuzz/<kind>/<target>/`, sorted; none when the folder does not exist.
fn inputs(kind: &str, target: &str) -> Vec<PathBuf> {
    let Ok(dir) = std::fs::read_dir(fuzz_dir().join(kind).join(target)) else {
        return Vec::new();
    };
    let mut files: Vec<PathBuf> = dir.map(|e| e.expect("entry").path()).filter(|p| p.is_file()).collect();
    files.sort();
    files
}

/// The system allocator, remembering the largest single request since the last reset: a
/// harness that reserves what a damaged length field claims (gigabytes that the OS hands out
/// lazily, so nothing crashes here) is caught by size, as libFuzzer's malloc limit does.
struct Watching;

static LARGEST: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Watching {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        LARGEST.fetch_max(layout.size(), Ordering::Relaxed);
        // SAFETY: forwarded unchanged to the system allocator.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: forwarded unchanged to the system allocator.
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        LARGEST.fetch_max(new_size, Ordering::Relaxed);
        // SAFETY: forwarded unchanged to the system allocator.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static ALLOCATOR: Watching = Watching;

/// No single allocation may exceed this for inputs of a few kilobytes (the decoders allocate
/// at most a small multiple of their input).
const MAX_ALLOCATION: usize = 64 << 20;

/// The tests take turns, so that the largest allocation seen belongs to the input being run.
static ONE_AT_A_TIME: Mutex<()> = Mutex::new(());

/// Runs a harness, turning a panic or an oversized allocation into a message naming the input.
fn run(target: &str, harness: fn(&[u8]), what: &str, input: &[u8]) -> Result<(), String> {
    LARGEST.store(0, Ordering::Relaxed);
    catch_unwind(AssertUnwindSafe(|| harness(input))).map_err(|e| {
        let msg = e.downcast_ref::<String>().cloned().or_else(|| e.downcast_ref::<&str>().map(|s| s.to_string()));
        format!("{target}: {what} panicked: {}", msg.unwrap_or_default())
    })?;
    match LARGEST.load(Ordering::Relaxed) {
        n if n > MAX_ALLOCATION => Err(format!("{target}: {what} allocated {n} bytes at once")),
        _ => Ok(()),
    }
}

#[test]
fn every_target_has_seeds_and_every_seed_and_regression_passes() {
    let _turn = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let mut failures = Vec::new();
    for &(target, harness) in TARGETS {
        let seeds = inputs("seeds", target);
        assert!(!seeds.is_empty(), "no seeds for {target} in fuzz/seeds/{target}/ (run write_seeds)");
        assert!(
            fuzz_dir().join("fuzz_targets").join(format!("{target}.rs")).exists(),
            "harness {target} has no cargo fuzz target"
        );
        for file in seeds.iter().chain(&inputs("regressions", target)) {
            let bytes = std::fs::read(file).expect("read input");
            if let Err(e) = run(target, harness, &file.display().to_string(), &bytes) {
                failures.push(e);
            }
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

/// xorshift64*, so the mutations are the same on every run.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_F491_4F6C_DD1D)
    }
}

/// Writes a failing mutation to `target/fuzz_failures/`, to be reproduced with `cargo fuzz run
/// TARGET FILE` and, once fixed, copied to `fuzz/regressions/TARGET/`.
fn keep(target: &str, seed: &Path, round: usize, input: &[u8]) -> String {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("target/fuzz_failures").join(target);
    let name = format!("{}-mutation-{round}", seed.file_name().unwrap_or_default().to_string_lossy());
    let written = std::fs::create_dir_all(&dir).and_then(|()| std::fs::write(dir.join(&name), input));
    match written {
        Ok(()) => dir.join(name).display().to_string(),
        Err(e) => format!("nowhere: {e}"),
    }
}

#[test]
fn seed_mutations_never_panic() {
    let _turn = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let mut failures = Vec::new();
    for &(target, harness) in TARGETS {
        for file in inputs("seeds", target) {
            let seed = std::fs::read(&file).expect("read seed");
            let name = file.display().to_string();
            // Cuts: at most 200 evenly spaced lengths.
            let step = (seed.len() / 200).max(1);
            for cut in (0..seed.len()).step_by(step) {
                if let Err(e) = run(target, harness, &format!("{name} cut at {cut}"), &seed[..cut]) {
                    failures.push(e);
                }
            }
            // Byte flips: one to four bytes set to random or boundary values.
            let mut rng = Rng(0x9E37_79B9_7F4A_7C15 ^ seed.len() as u64);
            for round in 0..200 {
                let mut m = seed.clone();
                if m.is_empty() {
                    break;
                }
                for _ in 0..1 + rng.next() % 4 {
                    let at = (rng.next() % m.len() as u64) as usize;
                    m[at] = [0x00, 0xFF, 0x7F, 0x80, rng.next() as u8][(rng.next() % 5) as usize];
                }
                if let Err(e) = run(target, harness, &format!("{name} mutation {round}"), &m) {
                    failures.push(format!("{e} (input kept as {})", keep(target, &file, round, &m)));
                }
            }
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

fn header(frame: &str) -> Header {
    Header::new(Time { sec: 3, nanosec: 4 }, frame)
}

fn small_path() -> PathMsg {
    let poses = (0..4)
        .map(|i| PoseStamped {
            header: header("wall"),
            pose: Pose {
                position: Point { x: 0.1 * i as f64, y: 0.0, z: 0.02 * (i / 2 + 1) as f64 },
                ..Default::default()
            },
        })
        .collect();
    PathMsg { header: header("wall"), poses }
}

fn small_tf() -> TFMessage {
    let t = TransformStamped {
        header: header("wall"),
        child_frame_id: "scanner".into(),
        transform: Transform {
            translation: Vector3 { x: 0.2, y: -2.0, z: 0.3 },
            rotation: Quaternion { x: 0.0, y: 0.0, z: 0.0, w: 1.0 },
        },
    };
    TFMessage { transforms: vec![t] }
}

/// x, y, z, intensity points for small clouds.
fn points(n: usize) -> Vec<[f32; 4]> {
    (0..n).map(|k| [0.01 * k as f32, 2.0, 0.005 * k as f32, 1.0]).collect()
}

/// A `point_cloud_layout` input: height, width, point_step, row_step, endianness, fields, data.
fn layout_input(dims: [u32; 4], big: bool, fields: &[(u8, u32, u8)], data: &[u8]) -> Vec<u8> {
    let mut out: Vec<u8> = dims.iter().flat_map(|d| d.to_le_bytes()).collect();
    out.push(u8::from(big));
    out.push(fields.len() as u8);
    for &(name, offset, datatype) in fields {
        out.push(name);
        out.extend(offset.to_le_bytes());
        out.extend([datatype, 1]);
    }
    out.extend_from_slice(data);
    out
}

fn obj(v: &[[f64; 3]], t: &[[u32; 3]]) -> String {
    let mut s = String::from("o box\n");
    for p in v {
        s += &format!("v {} {} {}\n", p[0], p[1], p[2]);
    }
    for tri in t {
        s += &format!("f {} {} {}\n", tri[0] + 1, tri[1] + 1, tri[2] + 1);
    }
    s
}

fn ply(v: &[[f64; 3]], t: &[[u32; 3]], binary: bool) -> Vec<u8> {
    let format = if binary { "binary_little_endian" } else { "ascii" };
    let mut out = format!(
        "ply\nformat {format} 1.0\nelement vertex {}\nproperty float x\nproperty float y\nproperty float z\nelement face {}\nproperty list uchar int vertex_indices\nend_header\n",
        v.len(),
        t.len()
    )
    .into_bytes();
    for p in v {
        if binary {
            p.iter().for_each(|c| out.extend((*c as f32).to_le_bytes()));
        } else {
            out.extend(format!("{} {} {}\n", p[0], p[1], p[2]).bytes());
        }
    }
    for tri in t {
        if binary {
            out.push(3);
            tri.iter().for_each(|i| out.extend((*i as i32).to_le_bytes()));
        } else {
            out.extend(format!("3 {} {} {}\n", tri[0], tri[1], tri[2]).bytes());
        }
    }
    out
}

fn small_recording(chunk_size: u64) -> Vec<u8> {
    let topics = TopicsConfig::default();
    let latched = [topics.tf_static.as_str(), topics.path.as_str()];
    let mut w =
        RecordingWriter::with_chunk_size(std::io::Cursor::new(Vec::new()), &latched, chunk_size).expect("writer");
    w.write_tf(&topics.tf_static, 1, &small_tf()).expect("tf");
    w.write_path(&topics.path, 2, &small_path()).expect("path");
    for i in 0..2u64 {
        w.write_cloud(&topics.scan, 10 + i, &encode_xyzi(&points(4), header("scanner"))).expect("cloud");
    }
    w.finish().expect("finish").into_inner()
}

fn write(target: &str, name: &str, bytes: &[u8]) {
    let dir = fuzz_dir().join("seeds").join(target);
    std::fs::create_dir_all(&dir).expect("mkdir");
    std::fs::write(dir.join(name), bytes).expect("write seed");
}

/// Rewrites `fuzz/seeds/`: small valid inputs of each kind, plus a few known-bad ones, for
/// the fuzzer to start from.
#[test]
#[ignore = "rewrites the committed seed corpus"]
fn write_seeds() {
    let f32le = |v: &[f32]| v.iter().flat_map(|x| x.to_le_bytes()).collect::<Vec<u8>>();
    let f64be = |v: &[f64]| v.iter().flat_map(|x| x.to_be_bytes()).collect::<Vec<u8>>();
    let xyz_f32 = [(0, 0, 7), (1, 4, 7), (2, 8, 7)];
    let data = f32le(&[1.0, 2.0, 3.0, 0.0, 0.0, 0.0, f32::NAN, 1.0, 1.0]);
    write("point_cloud_layout", "f32_le", &layout_input([1, 3, 12, 36], false, &xyz_f32, &data));
    let xyz_f64 = [(0, 0, 8), (1, 8, 8), (2, 16, 8), (3, 24, 2)];
    let data: Vec<u8> = f64be(&[1.0, 2.0, 3.0]).into_iter().chain([9, 0, 0, 0, 0, 0, 0, 0]).collect();
    write("point_cloud_layout", "f64_be_padded", &layout_input([1, 1, 32, 32], true, &xyz_f64, &data));
    write("point_cloud_layout", "absurd_size", &layout_input([1 << 20, 1 << 20, 12, 12 << 20], false, &xyz_f32, &[]));

    let cloud = encode_xyzi(&points(3), header("scanner"));
    write("cdr_messages", "point_cloud2", &cdr::encode(&cloud).expect("cdr"));
    write("cdr_messages", "path", &cdr::encode(&small_path()).expect("cdr"));
    write("cdr_messages", "tf_message", &cdr::encode(&small_tf()).expect("cdr"));
    write("cdr_messages", "clock", &cdr::encode(&Time { sec: 5, nanosec: 6 }).expect("cdr"));

    write("mcap_recording", "small", &small_recording(1 << 20));
    write("mcap_recording", "small_chunks", &small_recording(64));

    write(
        "rosbag2_metadata",
        "metadata.yaml",
        b"rosbag2_bagfile_information:\n  version: 9\n  storage_identifier: mcap\n  message_count: 4\n  compression_format: ''\n  compression_mode: ''\n  relative_file_paths:\n  - run_0.mcap\n  - run_1.mcap\n  ros_distro: jazzy\n",
    );

    let (v, t) = box_mesh([0.0, 0.0, 0.0], [0.4, 0.2, 0.6]);
    write("mesh_stl", "box_binary.stl", &to_binary_stl(&v, &t));
    write("mesh_stl", "box_ascii.stl", to_ascii_stl(&v, &t).as_bytes());
    write("mesh_obj", "box.obj", obj(&v, &t).as_bytes());
    write("mesh_ply", "box_ascii.ply", &ply(&v, &t, false));
    write("mesh_ply", "box_binary.ply", &ply(&v, &t, true));

    let shipped =
        std::fs::read(Path::new(env!("CARGO_MANIFEST_DIR")).join("launch-config/filament_qc.yaml")).expect("params");
    write("params_yaml", "shipped.yaml", &shipped);
    write(
        "params_yaml",
        "small_with_overrides",
        b"/**:\n  ros__parameters:\n    raster:\n      pixel_size: 0.002\n\0c2m.max_distance:=0.03\nworker.queue_policy:=drop_oldest\n",
    );
}
