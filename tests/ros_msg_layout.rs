//! The serde mirrors we publish are checked against `.msg` text: a CDR reader driven only by the
//! `.msg` definitions decodes what the Rust struct serializes, and the decoded fields (names,
//! types, order, values) must equal the struct's own view of itself.

use filament_qc::msgs::builtin_interfaces::Time;
use filament_qc::msgs::cdr;
use filament_qc::msgs::diagnostic_msgs::{DiagnosticArray, DiagnosticStatus, KeyValue};
use filament_qc::msgs::filament_qc::{Filament, FilamentArray, LayerQuality, QualityReport};
use filament_qc::msgs::geometry_msgs::{Point, Pose, Quaternion, Vector3};
use filament_qc::msgs::std_msgs::Header;
use filament_qc::msgs::visualization_msgs::{ColorRGBA, Duration, Marker, MarkerArray};
use serde_json::{Map, Number, Value};
use std::collections::HashMap;
use std::path::Path;

/// Definitions of the other packages' types our messages use, as in ROS 2 (comments dropped).
const DEPENDENCIES: &[(&str, &str)] = &[
    ("builtin_interfaces/Time", "int32 sec\nuint32 nanosec\n"),
    ("builtin_interfaces/Duration", "int32 sec\nuint32 nanosec\n"),
    ("std_msgs/Header", "builtin_interfaces/Time stamp\nstring frame_id\n"),
    ("std_msgs/ColorRGBA", "float32 r\nfloat32 g\nfloat32 b\nfloat32 a\n"),
    ("geometry_msgs/Point", "float64 x\nfloat64 y\nfloat64 z\n"),
    ("geometry_msgs/Vector3", "float64 x\nfloat64 y\nfloat64 z\n"),
    ("geometry_msgs/Quaternion", "float64 x 0\nfloat64 y 0\nfloat64 z 0\nfloat64 w 1\n"),
    ("geometry_msgs/Pose", "Point position\nQuaternion orientation\n"),
    ("sensor_msgs/CompressedImage", "std_msgs/Header header\nstring format\nuint8[] data\n"),
    ("visualization_msgs/UVCoordinate", "float32 u\nfloat32 v\n"),
    ("visualization_msgs/MeshFile", "string filename\nuint8[] data\n"),
    ("visualization_msgs/MarkerArray", "Marker[] markers\n"),
    (
        "diagnostic_msgs/DiagnosticStatus",
        "byte OK=0\nbyte WARN=1\nbyte ERROR=2\nbyte STALE=3\nbyte level\nstring name\nstring message\n\
         string hardware_id\nKeyValue[] values\n",
    ),
    ("diagnostic_msgs/KeyValue", "string key\nstring value\n"),
    ("diagnostic_msgs/DiagnosticArray", "std_msgs/Header header\nDiagnosticStatus[] status\n"),
];

const MARKER_HEAD: &str = "int32 ARROW=0\nint32 DELETEALL=3\nstd_msgs/Header header\nstring ns\nint32 id\nint32 type\n\
    int32 action\ngeometry_msgs/Pose pose\ngeometry_msgs/Vector3 scale\nstd_msgs/ColorRGBA color\n\
    builtin_interfaces/Duration lifetime\nbool frame_locked\ngeometry_msgs/Point[] points\n\
    std_msgs/ColorRGBA[] colors\n";
const MARKER_JAZZY_TAIL: &str = "string texture_resource\nsensor_msgs/CompressedImage texture\n\
    UVCoordinate[] uv_coordinates\nstring text\nstring mesh_resource\nMeshFile mesh_file\n\
    bool mesh_use_embedded_materials\n";
const MARKER_HUMBLE_TAIL: &str = "string text\nstring mesh_resource\nbool mesh_use_embedded_materials\n";

struct Field {
    ty: String,
    /// None: scalar; Some(None): unbounded sequence; Some(Some(n)): fixed array.
    array: Option<Option<usize>>,
    name: String,
}

/// `pkg/Type` -> fields, in order.
type Defs = HashMap<String, Vec<Field>>;

fn parse_msg(package: &str, text: &str) -> Vec<Field> {
    let mut fields = Vec::new();
    for line in text.lines() {
        let line = line.split('#').next().unwrap_or("").trim();
        if line.is_empty() {
            continue;
        }
        let mut parts = line.split_whitespace();
        let (ty, name) = (parts.next().expect("type"), parts.next().expect("name"));
        if line.contains('=') {
            continue; // constant
        }
        let (base, array) = match ty.split_once('[') {
            Some((base, rest)) => {
                let n = rest.trim_end_matches(']');
                (base, Some(if n.is_empty() { None } else { Some(n.parse().expect("array size")) }))
            }
            None => (ty, None),
        };
        let ty = if is_primitive(base) || base.contains('/') {
            base.to_string()
        } else if base == "Header" {
            "std_msgs/Header".to_string()
        } else {
            format!("{package}/{base}")
        };
        fields.push(Field { ty, array, name: name.to_string() });
    }
    fields
}

fn is_primitive(ty: &str) -> bool {
    primitive_size(ty).is_some() || ty == "string"
}

fn primitive_size(ty: &str) -> Option<usize> {
    Some(match ty {
        "bool" | "byte" | "char" | "int8" | "uint8" => 1,
        "int16" | "uint16" => 2,
        "int32" | "uint32" | "float32" => 4,
        "int64" | "uint64" | "float64" => 8,
        _ => return None,
    })
}

fn defs() -> Defs {
    let mut defs: Defs = HashMap::new();
    for (name, text) in DEPENDENCIES {
        let package = name.split('/').next().expect("package");
        defs.insert(name.to_string(), parse_msg(package, text));
    }
    let tail = if cfg!(feature = "humble") { MARKER_HUMBLE_TAIL } else { MARKER_JAZZY_TAIL };
    defs.insert("visualization_msgs/Marker".into(), parse_msg("visualization_msgs", &format!("{MARKER_HEAD}{tail}")));
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("msg/msg");
    for entry in std::fs::read_dir(&dir).expect("msg/msg") {
        let path = entry.expect("entry").path();
        if path.extension().is_some_and(|e| e == "msg") {
            let stem = path.file_stem().expect("stem").to_string_lossy().to_string();
            let text = std::fs::read_to_string(&path).expect("read .msg");
            defs.insert(format!("filament_qc_msgs/{stem}"), parse_msg("filament_qc_msgs", &text));
        }
    }
    defs
}

/// Reads CDR (little endian, after the encapsulation header) as the `.msg` says.
struct Reader<'a> {
    body: &'a [u8],
    pos: usize,
}

impl Reader<'_> {
    fn take(&mut self, n: usize, align: usize) -> &[u8] {
        self.pos = self.pos.div_ceil(align) * align;
        let out = self.body.get(self.pos..self.pos + n).unwrap_or_else(|| panic!("CDR ends at {}", self.pos));
        self.pos += n;
        out
    }

    fn u32(&mut self) -> u32 {
        u32::from_le_bytes(self.take(4, 4).try_into().expect("4"))
    }

    fn primitive(&mut self, ty: &str) -> Value {
        if ty == "string" {
            let len = self.u32() as usize;
            let bytes = self.take(len, 1);
            assert_eq!(bytes.last(), Some(&0), "string without NUL");
            return Value::String(String::from_utf8(bytes[..len - 1].to_vec()).expect("utf8"));
        }
        let size = primitive_size(ty).expect("primitive");
        let b = self.take(size, size).to_vec();
        let arr = |n: usize| -> [u8; 8] {
            let mut a = [0u8; 8];
            a[..n].copy_from_slice(&b);
            a
        };
        match ty {
            "bool" => Value::Bool(b[0] != 0),
            "byte" | "char" | "uint8" => Value::from(b[0]),
            "int8" => Value::from(b[0] as i8),
            "uint16" => Value::from(u16::from_le_bytes([b[0], b[1]])),
            "int16" => Value::from(i16::from_le_bytes([b[0], b[1]])),
            "uint32" => Value::from(u32::from_le_bytes(arr(4)[..4].try_into().expect("4"))),
            "int32" => Value::from(i32::from_le_bytes(arr(4)[..4].try_into().expect("4"))),
            "uint64" => Value::from(u64::from_le_bytes(arr(8))),
            "int64" => Value::from(i64::from_le_bytes(arr(8))),
            "float32" => num(f32::from_le_bytes(arr(4)[..4].try_into().expect("4")) as f64),
            "float64" => num(f64::from_le_bytes(arr(8))),
            _ => unreachable!(),
        }
    }

    fn value(&mut self, defs: &Defs, ty: &str) -> Value {
        if is_primitive(ty) {
            return self.primitive(ty);
        }
        let fields = defs.get(ty).unwrap_or_else(|| panic!("no definition of {ty}"));
        let mut map = Map::new();
        for f in fields {
            let v = match f.array {
                None => self.value(defs, &f.ty),
                Some(fixed) => {
                    let n = fixed.unwrap_or_else(|| self.u32() as usize);
                    Value::Array((0..n).map(|_| self.value(defs, &f.ty)).collect())
                }
            };
            map.insert(f.name.clone(), v);
        }
        Value::Object(map)
    }
}

fn num(x: f64) -> Value {
    Value::Number(Number::from_f64(x).expect("finite sample values"))
}

fn check<T: serde::Serialize>(defs: &Defs, ty: &str, sample: &T) {
    let bytes = cdr::encode(sample).expect("encode");
    let mut reader = Reader { body: &bytes[4..], pos: 0 };
    // Field order is checked too: sample values are distinct, so a field read under the wrong
    // name breaks the equality below.
    let decoded = reader.value(defs, ty);
    assert_eq!(reader.pos, bytes.len() - 4, "{ty}: .msg layout reads {} of {} bytes", reader.pos, bytes.len() - 4);
    let expected = serde_json::to_value(sample).expect("json");
    assert_eq!(decoded, expected, "{ty}: fields decoded by the .msg differ from the struct's");
}

fn header(k: i32) -> Header {
    Header::new(Time { sec: 1000 + k, nanosec: 7 + k as u32 }, format!("frame{k}"))
}

fn point(k: f64) -> Point {
    Point { x: k + 0.125, y: k + 0.25, z: k + 0.5 }
}

fn filament(k: u32) -> Filament {
    let f = f64::from(k);
    Filament {
        index: k,
        mean_height: f + 0.01,
        mean_thickness: f + 0.02,
        min_thickness: f + 0.03,
        max_thickness: f + 0.04,
        deviation_mean: f + 0.05,
        deviation_min: f - 0.06,
        deviation_max: f + 0.07,
        coverage: 0.875,
        confidence: 0.625 + f * 0.01,
        planned_layer: k + 1,
        flags: 32 + k as u16,
        lower: vec![point(f), point(f + 1.0)],
        upper: vec![point(f + 2.0)],
        lower_sigma: vec![f + 0.001, f + 0.002],
        upper_sigma: vec![f + 0.003],
        lower_bridged: vec![],
        upper_bridged: vec![f + 0.125, f + 0.25, f + 0.5, f + 0.75],
    }
}

fn layer(k: u32) -> LayerQuality {
    let f = f64::from(k);
    LayerQuality {
        layer: k,
        planned_top: f + 0.1,
        measured_top: f + 0.2,
        top_error: f + 0.3,
        planned_thickness: f + 0.4,
        measured_thickness: f + 0.5,
        thickness_error: f + 0.6,
        min_thickness: f + 0.7,
        max_thickness: f + 0.8,
        deviation_mean: f + 0.9,
        deviation_min: f + 1.1,
        deviation_max: f + 1.2,
        coverage: f + 1.3,
        flags: 3 + k as u16,
    }
}

fn marker(k: i32) -> Marker {
    let c = |x: f32| ColorRGBA { r: x, g: x + 0.25, b: x + 0.5, a: 1.0 };
    #[allow(unused_mut, clippy::needless_update)]
    let mut m = Marker {
        header: header(k),
        ns: format!("ns{k}"),
        id: k,
        type_: Marker::LINE_STRIP,
        action: Marker::ADD,
        pose: Pose { position: point(3.0), orientation: Quaternion { x: 0.0, y: 0.0, z: 0.5, w: 0.75 } },
        scale: Vector3 { x: 0.5, y: 1.5, z: 2.5 },
        color: c(0.125),
        lifetime: Duration { sec: 4, nanosec: 9 },
        frame_locked: true,
        points: vec![point(1.0), point(2.0)],
        colors: vec![c(0.0)],
        text: "layer 3".into(),
        mesh_resource: "package://x".into(),
        mesh_use_embedded_materials: true,
        ..Default::default()
    };
    #[cfg(not(feature = "humble"))]
    {
        use filament_qc::msgs::visualization_msgs::{MeshFile, UVCoordinate};
        m.texture_resource = "tex".into();
        m.texture.header = header(9);
        m.texture.format = "png".into();
        m.texture.data = vec![1, 2, 3];
        m.uv_coordinates = vec![UVCoordinate { u: 0.5, v: 0.75 }];
        m.mesh_file = MeshFile { filename: "a.stl".into(), data: vec![9, 8] };
    }
    m
}

#[test]
fn our_messages_match_their_msg_files() {
    let defs = defs();
    let fa = FilamentArray {
        header: header(1),
        face_origin: point(4.0),
        face_u_axis: Vector3 { x: 1.0, y: 2.0, z: 3.0 },
        face_v_axis: Vector3 { x: 4.0, y: 5.0, z: 6.0 },
        face_width: 0.43,
        face_height: 1.685,
        path_z_offset: -0.0125,
        filaments: vec![filament(1), filament(2)],
    };
    check(&defs, "filament_qc_msgs/Filament", &filament(3));
    check(&defs, "filament_qc_msgs/FilamentArray", &fa);
    check(&defs, "filament_qc_msgs/LayerQuality", &layer(2));
    let qr = QualityReport {
        header: header(2),
        planned_layers: 29,
        measured_layers: 28,
        material_top: 1.6,
        path_z_offset: 0.0375,
        thickness_tolerance: 0.005,
        height_tolerance: 0.006,
        deviation_tolerance: 0.01,
        min_coverage: 0.5,
        flags: 6,
        layers: vec![layer(1), layer(2)],
        missing_layers: vec![3, 7],
        warnings: vec!["sparse".into(), "x".into()],
    };
    check(&defs, "filament_qc_msgs/QualityReport", &qr);
}

#[test]
fn standard_messages_we_publish_match_ros2() {
    let defs = defs();
    check(&defs, "visualization_msgs/Marker", &marker(5));
    check(&defs, "visualization_msgs/MarkerArray", &MarkerArray { markers: vec![marker(1), marker(2)] });
    let diag = DiagnosticArray {
        header: header(3),
        status: vec![DiagnosticStatus {
            level: DiagnosticStatus::WARN,
            name: "filament_qc: processing".into(),
            message: "slow".into(),
            hardware_id: "scanner".into(),
            values: vec![KeyValue::new("a", 1), KeyValue::new("b", "two")],
        }],
    };
    check(&defs, "diagnostic_msgs/DiagnosticArray", &diag);
}

/// The Python DDS peer's IDL structs of our package (tests/python/ros_types.py) have the .msg
/// fields, in order and of the same types: CDR is positional, so any difference garbles them.
#[test]
fn python_peer_types_follow_the_msg_files() {
    let defs = defs();
    let py = std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/python/ros_types.py"))
        .expect("ros_types.py");
    let idl = |ty: &str| match ty {
        "string" => "str".to_string(),
        "bool" => "bool".to_string(),
        t if is_primitive(t) => format!("t.{t}"),
        t => t.rsplit('/').next().expect("type name").to_string(),
    };
    for name in ["Filament", "FilamentArray", "LayerQuality", "QualityReport"] {
        let start = py.find(&format!("class {name}(IdlStruct")).unwrap_or_else(|| panic!("no class {name}"));
        let got: Vec<(String, String)> = py[start..]
            .lines()
            .skip(1)
            .take_while(|l| !l.trim().is_empty())
            .map(|l| {
                let (field, rest) = l.split_once(':').expect("name: type");
                let ty = rest.split(" = ").next().expect("type").trim();
                (field.trim().to_string(), ty.to_string())
            })
            .collect();
        let want: Vec<(String, String)> = defs[&format!("filament_qc_msgs/{name}")]
            .iter()
            .map(|f| {
                let ty = idl(&f.ty);
                (f.name.clone(), if f.array.is_some() { format!("t.sequence[{ty}]") } else { ty })
            })
            .collect();
        assert_eq!(got, want, "ros_types.py {name} differs from {name}.msg");
    }
}

#[test]
fn interface_package_lists_every_msg_file() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("msg");
    let cmake = std::fs::read_to_string(root.join("CMakeLists.txt")).expect("CMakeLists.txt");
    let package = std::fs::read_to_string(root.join("package.xml")).expect("package.xml");
    assert!(package.contains("<name>filament_qc_msgs</name>"));
    let mut files: Vec<String> = std::fs::read_dir(root.join("msg"))
        .expect("msg/msg")
        .map(|e| e.expect("entry").file_name().to_string_lossy().to_string())
        .collect();
    files.sort();
    assert_eq!(files, ["Filament.msg", "FilamentArray.msg", "LayerQuality.msg", "QualityReport.msg"]);
    for f in &files {
        assert!(cmake.contains(&format!("\"msg/{f}\"")), "CMakeLists.txt does not list msg/{f}");
    }
}

#[test]
fn a_wrong_layout_is_caught() {
    // The checker itself must fail on a swapped or missing field.
    #[derive(serde::Serialize)]
    struct Swapped {
        sec: u32,
        nanosec: i32,
        extra: u8,
    }
    let defs = defs();
    let result =
        std::panic::catch_unwind(|| check(&defs, "builtin_interfaces/Time", &Swapped { sec: 1, nanosec: 2, extra: 3 }));
    assert!(result.is_err());
}

#[test]
fn launch_file_is_xml_and_passes_ros_args() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("launch-config/filament_qc_checkout.launch.xml");
    let text = std::fs::read_to_string(path).expect("launch file");
    let doc = roxmltree::Document::parse(&text).expect("well-formed XML");
    let exe = doc.descendants().find(|n| n.has_tag_name("executable")).expect("<executable>");
    let cmd = exe.attribute("cmd").expect("cmd");
    assert!(cmd.contains(" node ") && cmd.contains("--ros-args --params-file"), "{cmd}");
    let args: Vec<&str> =
        doc.descendants().filter(|n| n.has_tag_name("arg")).filter_map(|n| n.attribute("name")).collect();
    for used in ["design", "params", "namespace", "scan", "use_sim_time", "binary"] {
        assert!(args.contains(&used) && cmd.contains(&format!("$(var {used})")), "{used}");
    }
}
