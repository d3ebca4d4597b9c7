//! The `ros2msg` schema texts that rosbag2 stores with each MCAP channel.
//!
//! rosbag2 concatenates the type's `.msg` text with, for each dependency not yet written
//! (depth first, dependencies in sorted order), a blank line, a line of 80 `=`, `MSG: pkg/Type`
//! and that type's text. Comments are left out here; the field lines are those of ROS 2 Jazzy.

/// Schema encoding of ROS 2 `.msg` definitions in MCAP.
pub const SCHEMA_ENCODING: &str = "ros2msg";
/// Message encoding of ROS 2 payloads in MCAP.
pub const MESSAGE_ENCODING: &str = "cdr";

use super::RosMessage;

pub const POINT_CLOUD2: &str = <super::sensor_msgs::PointCloud2 as RosMessage>::TYPE;
pub const IMAGE: &str = <super::sensor_msgs::Image as RosMessage>::TYPE;
pub const PATH: &str = <super::nav_msgs::Path as RosMessage>::TYPE;
pub const TF_MESSAGE: &str = <super::tf2_msgs::TFMessage as RosMessage>::TYPE;
pub const MARKER_ARRAY: &str = <super::visualization_msgs::MarkerArray as RosMessage>::TYPE;
pub const DIAGNOSTIC_ARRAY: &str = <super::diagnostic_msgs::DiagnosticArray as RosMessage>::TYPE;
pub const FILAMENT_ARRAY: &str = <super::filament_qc::FilamentArray as RosMessage>::TYPE;
pub const QUALITY_REPORT: &str = <super::filament_qc::QualityReport as RosMessage>::TYPE;

/// The part of visualization_msgs/Marker that Humble and Jazzy share.
macro_rules! marker_head {
    () => {
        "int32 ARROW=0\nint32 CUBE=1\nint32 SPHERE=2\nint32 CYLINDER=3\nint32 LINE_STRIP=4\nint32 LINE_LIST=5\n\
         int32 CUBE_LIST=6\nint32 SPHERE_LIST=7\nint32 POINTS=8\nint32 TEXT_VIEW_FACING=9\nint32 MESH_RESOURCE=10\n\
         int32 TRIANGLE_LIST=11\n\nint32 ADD=0\nint32 MODIFY=0\nint32 DELETE=2\nint32 DELETEALL=3\n\n\
         std_msgs/Header header\nstring ns\nint32 id\nint32 type\nint32 action\ngeometry_msgs/Pose pose\n\
         geometry_msgs/Vector3 scale\nstd_msgs/ColorRGBA color\nbuiltin_interfaces/Duration lifetime\n\
         bool frame_locked\ngeometry_msgs/Point[] points\nstd_msgs/ColorRGBA[] colors\n"
    };
}

/// One `.msg` file: its short name (`pkg/Type`), text and direct dependencies, sorted.
struct MsgDef {
    name: &'static str,
    text: &'static str,
    deps: &'static [&'static str],
}

const DEFS: &[MsgDef] = &[
    MsgDef { name: "builtin_interfaces/Time", text: "int32 sec\nuint32 nanosec\n", deps: &[] },
    MsgDef {
        name: "std_msgs/Header",
        text: "builtin_interfaces/Time stamp\nstring frame_id\n",
        deps: &["builtin_interfaces/Time"],
    },
    MsgDef {
        name: "sensor_msgs/PointField",
        text: "uint8 INT8    = 1\nuint8 UINT8   = 2\nuint8 INT16   = 3\nuint8 UINT16  = 4\n\
               uint8 INT32   = 5\nuint8 UINT32  = 6\nuint8 FLOAT32 = 7\nuint8 FLOAT64 = 8\n\n\
               string name\nuint32 offset\nuint8  datatype\nuint32 count\n",
        deps: &[],
    },
    MsgDef {
        name: "sensor_msgs/PointCloud2",
        text: "std_msgs/Header header\n\nuint32 height\nuint32 width\n\nPointField[] fields\n\n\
               bool    is_bigendian\nuint32  point_step\nuint32  row_step\nuint8[] data\n\nbool is_dense\n",
        deps: &["sensor_msgs/PointField", "std_msgs/Header"],
    },
    MsgDef {
        name: "sensor_msgs/Image",
        text: "std_msgs/Header header\n\nuint32 height\nuint32 width\n\nstring encoding\n\n\
               uint8 is_bigendian\nuint32 step\n\nuint8[] data\n",
        deps: &["std_msgs/Header"],
    },
    MsgDef { name: "geometry_msgs/Point", text: "float64 x\nfloat64 y\nfloat64 z\n", deps: &[] },
    MsgDef {
        name: "geometry_msgs/Quaternion",
        text: "float64 x 0\nfloat64 y 0\nfloat64 z 0\nfloat64 w 1\n",
        deps: &[],
    },
    MsgDef {
        name: "geometry_msgs/Pose",
        text: "Point position\nQuaternion orientation\n",
        deps: &["geometry_msgs/Point", "geometry_msgs/Quaternion"],
    },
    MsgDef {
        name: "geometry_msgs/PoseStamped",
        text: "std_msgs/Header header\nPose pose\n",
        deps: &["geometry_msgs/Pose", "std_msgs/Header"],
    },
    MsgDef { name: "geometry_msgs/Vector3", text: "float64 x\nfloat64 y\nfloat64 z\n", deps: &[] },
    MsgDef {
        name: "geometry_msgs/Transform",
        text: "Vector3 translation\nQuaternion rotation\n",
        deps: &["geometry_msgs/Quaternion", "geometry_msgs/Vector3"],
    },
    MsgDef {
        name: "geometry_msgs/TransformStamped",
        text: "std_msgs/Header header\nstring child_frame_id\nTransform transform\n",
        deps: &["geometry_msgs/Transform", "std_msgs/Header"],
    },
    MsgDef {
        name: "nav_msgs/Path",
        text: "std_msgs/Header header\ngeometry_msgs/PoseStamped[] poses\n",
        deps: &["geometry_msgs/PoseStamped", "std_msgs/Header"],
    },
    MsgDef {
        name: "tf2_msgs/TFMessage",
        text: "geometry_msgs/TransformStamped[] transforms\n",
        deps: &["geometry_msgs/TransformStamped"],
    },
    MsgDef { name: "builtin_interfaces/Duration", text: "int32 sec\nuint32 nanosec\n", deps: &[] },
    MsgDef { name: "std_msgs/ColorRGBA", text: "float32 r\nfloat32 g\nfloat32 b\nfloat32 a\n", deps: &[] },
    MsgDef {
        name: "sensor_msgs/CompressedImage",
        text: "std_msgs/Header header\nstring format\nuint8[] data\n",
        deps: &["std_msgs/Header"],
    },
    MsgDef { name: "visualization_msgs/UVCoordinate", text: "float32 u\nfloat32 v\n", deps: &[] },
    MsgDef { name: "visualization_msgs/MeshFile", text: "string filename\nuint8[] data\n", deps: &[] },
    #[cfg(not(feature = "humble"))]
    MsgDef {
        name: "visualization_msgs/Marker",
        text: concat!(
            marker_head!(),
            "string texture_resource\nsensor_msgs/CompressedImage texture\nUVCoordinate[] uv_coordinates\n\
             string text\nstring mesh_resource\nMeshFile mesh_file\nbool mesh_use_embedded_materials\n"
        ),
        deps: &[
            "builtin_interfaces/Duration",
            "geometry_msgs/Point",
            "geometry_msgs/Pose",
            "geometry_msgs/Vector3",
            "sensor_msgs/CompressedImage",
            "std_msgs/ColorRGBA",
            "std_msgs/Header",
            "visualization_msgs/MeshFile",
            "visualization_msgs/UVCoordinate",
        ],
    },
    #[cfg(feature = "humble")]
    MsgDef {
        name: "visualization_msgs/Marker",
        text: concat!(marker_head!(), "string text\nstring mesh_resource\nbool mesh_use_embedded_materials\n"),
        deps: &[
            "builtin_interfaces/Duration",
            "geometry_msgs/Point",
            "geometry_msgs/Pose",
            "geometry_msgs/Vector3",
            "std_msgs/ColorRGBA",
            "std_msgs/Header",
        ],
    },
    MsgDef { name: "visualization_msgs/MarkerArray", text: "Marker[] markers\n", deps: &["visualization_msgs/Marker"] },
    MsgDef { name: "diagnostic_msgs/KeyValue", text: "string key\nstring value\n", deps: &[] },
    MsgDef {
        name: "diagnostic_msgs/DiagnosticStatus",
        text: "byte OK=0\nbyte WARN=1\nbyte ERROR=2\nbyte STALE=3\n\nbyte level\nstring name\nstring message\n\
               string hardware_id\nKeyValue[] values\n",
        deps: &["diagnostic_msgs/KeyValue"],
    },
    MsgDef {
        name: "diagnostic_msgs/DiagnosticArray",
        text: "std_msgs/Header header\nDiagnosticStatus[] status\n",
        deps: &["diagnostic_msgs/DiagnosticStatus", "std_msgs/Header"],
    },
    // Our own package: the .msg files themselves (comments included, as rosbag2 stores them).
    MsgDef {
        name: "filament_qc_msgs/Filament",
        text: include_str!("../../msg/msg/Filament.msg"),
        deps: &["geometry_msgs/Point"],
    },
    MsgDef {
        name: "filament_qc_msgs/FilamentArray",
        text: include_str!("../../msg/msg/FilamentArray.msg"),
        deps: &["filament_qc_msgs/Filament", "geometry_msgs/Point", "geometry_msgs/Vector3", "std_msgs/Header"],
    },
    MsgDef { name: "filament_qc_msgs/LayerQuality", text: include_str!("../../msg/msg/LayerQuality.msg"), deps: &[] },
    MsgDef {
        name: "filament_qc_msgs/QualityReport",
        text: include_str!("../../msg/msg/QualityReport.msg"),
        deps: &["filament_qc_msgs/LayerQuality", "std_msgs/Header"],
    },
];

fn def(name: &str) -> Option<&'static MsgDef> {
    DEFS.iter().find(|d| d.name == name)
}

/// The full schema text of a type we know, by its schema name (`sensor_msgs/msg/PointCloud2`)
/// or short name (`sensor_msgs/PointCloud2`); `None` for any other type.
pub fn schema_text(schema_name: &str) -> Option<String> {
    let short = schema_name.replacen("/msg/", "/", 1);
    let root = def(&short)?;
    let mut seen = vec![root.name];
    let mut out = String::new();
    append(root, &mut seen, &mut out);
    Some(out)
}

fn append(d: &'static MsgDef, seen: &mut Vec<&'static str>, out: &mut String) {
    out.push_str(d.text);
    for dep in d.deps {
        let Some(dep_def) = def(dep) else { continue };
        if seen.contains(&dep_def.name) {
            continue;
        }
        seen.push(dep_def.name);
        out.push('\n');
        out.push_str(&"=".repeat(80));
        out.push_str("\nMSG: ");
        out.push_str(dep_def.name);
        out.push('\n');
        append(dep_def, seen, out);
    }
}

/// The field names of one type in `.msg` order (constants, comments and blank lines skipped), for
/// checking the serde mirrors against the definitions.
pub fn field_names(short_name: &str) -> Option<Vec<&'static str>> {
    let d = def(short_name)?;
    let names = d
        .text
        .lines()
        .filter_map(|line| {
            let line = line.split('#').next().unwrap_or_default();
            let mut parts = line.split_whitespace();
            let (_ty, name) = (parts.next()?, parts.next()?);
            (!line.contains('=')).then_some(name)
        })
        .collect();
    Some(names)
}

/// The schema name (`sensor_msgs/msg/PointCloud2`) of a type defined here, from either its
/// schema name or its short name (`sensor_msgs/PointCloud2`).
pub fn canonical_name(name: &str) -> Option<String> {
    let d = def(&name.replacen("/msg/", "/", 1))?;
    let (package, type_name) = d.name.split_once('/')?;
    Some(format!("{package}/msg/{type_name}"))
}

/// Short names of every type defined here.
pub fn known_types() -> impl Iterator<Item = &'static str> {
    DEFS.iter().map(|d| d.name)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_dependency_is_defined_and_deps_are_sorted() {
        for d in DEFS {
            for dep in d.deps {
                assert!(def(dep).is_some(), "{} needs {dep}", d.name);
            }
            let mut sorted = d.deps.to_vec();
            sorted.sort_unstable();
            assert_eq!(sorted, d.deps, "{}", d.name);
        }
    }

    #[test]
    fn point_cloud2_schema_layout_is_rosbag2s() {
        let text = schema_text(POINT_CLOUD2).expect("known");
        let sections: Vec<&str> = text.split(&format!("\n{}\n", "=".repeat(80))).collect();
        assert_eq!(sections.len(), 4, "{text}");
        assert!(sections[0].starts_with("std_msgs/Header header\n"));
        assert!(sections[1].starts_with("MSG: sensor_msgs/PointField\n"));
        assert!(sections[2].starts_with("MSG: std_msgs/Header\n"));
        assert!(sections[3].starts_with("MSG: builtin_interfaces/Time\n"));
        assert_eq!(schema_text("sensor_msgs/PointCloud2"), Some(text));
    }

    #[test]
    fn path_dependencies_appear_once_depth_first() {
        let text = schema_text(PATH).expect("known");
        let order: Vec<&str> = text.lines().filter_map(|l| l.strip_prefix("MSG: ")).collect();
        assert_eq!(
            order,
            [
                "geometry_msgs/PoseStamped",
                "geometry_msgs/Pose",
                "geometry_msgs/Point",
                "geometry_msgs/Quaternion",
                "std_msgs/Header",
                "builtin_interfaces/Time"
            ]
        );
        assert!(schema_text(TF_MESSAGE).is_some() && schema_text(IMAGE).is_some());
        assert!(schema_text("std_msgs/msg/String").is_none());
        assert_eq!(canonical_name("nav_msgs/Path").as_deref(), Some(PATH));
        assert_eq!(canonical_name(TF_MESSAGE).as_deref(), Some(TF_MESSAGE));
        assert_eq!(canonical_name("nav_msgs/msg/Odometry"), None);
    }

    #[test]
    fn field_names_skip_constants() {
        assert_eq!(field_names("sensor_msgs/PointField"), Some(vec!["name", "offset", "datatype", "count"]));
        assert_eq!(field_names("geometry_msgs/Quaternion"), Some(vec!["x", "y", "z", "w"]));
    }
}
