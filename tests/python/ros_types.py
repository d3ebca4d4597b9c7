"""ROS 2 message types as Cyclone DDS (PyPI `cyclonedds`) IDL structs, with the DDS type names
rmw uses (`pkg::msg::dds_::Name_`), for the filament_qc interop peer."""

from dataclasses import dataclass, field

from cyclonedds.idl import IdlStruct
import cyclonedds.idl.types as t


def ros(pkg, name):
    return f"{pkg}::msg::dds_::{name}_"


@dataclass
class Time(IdlStruct, typename=ros("builtin_interfaces", "Time")):
    sec: t.int32 = 0
    nanosec: t.uint32 = 0


@dataclass
class Duration(IdlStruct, typename=ros("builtin_interfaces", "Duration")):
    sec: t.int32 = 0
    nanosec: t.uint32 = 0


@dataclass
class Header(IdlStruct, typename=ros("std_msgs", "Header")):
    stamp: Time = field(default_factory=Time)
    frame_id: str = ""


@dataclass
class ColorRGBA(IdlStruct, typename=ros("std_msgs", "ColorRGBA")):
    r: t.float32 = 0.0
    g: t.float32 = 0.0
    b: t.float32 = 0.0
    a: t.float32 = 0.0


@dataclass
class Point(IdlStruct, typename=ros("geometry_msgs", "Point")):
    x: t.float64 = 0.0
    y: t.float64 = 0.0
    z: t.float64 = 0.0


@dataclass
class Vector3(IdlStruct, typename=ros("geometry_msgs", "Vector3")):
    x: t.float64 = 0.0
    y: t.float64 = 0.0
    z: t.float64 = 0.0


@dataclass
class Quaternion(IdlStruct, typename=ros("geometry_msgs", "Quaternion")):
    x: t.float64 = 0.0
    y: t.float64 = 0.0
    z: t.float64 = 0.0
    w: t.float64 = 1.0


@dataclass
class Pose(IdlStruct, typename=ros("geometry_msgs", "Pose")):
    position: Point = field(default_factory=Point)
    orientation: Quaternion = field(default_factory=Quaternion)


@dataclass
class PoseStamped(IdlStruct, typename=ros("geometry_msgs", "PoseStamped")):
    header: Header = field(default_factory=Header)
    pose: Pose = field(default_factory=Pose)


@dataclass
class Transform(IdlStruct, typename=ros("geometry_msgs", "Transform")):
    translation: Vector3 = field(default_factory=Vector3)
    rotation: Quaternion = field(default_factory=Quaternion)


@dataclass
class TransformStamped(IdlStruct, typename=ros("geometry_msgs", "TransformStamped")):
    header: Header = field(default_factory=Header)
    child_frame_id: str = ""
    transform: Transform = field(default_factory=Transform)


@dataclass
class TFMessage(IdlStruct, typename=ros("tf2_msgs", "TFMessage")):
    transforms: t.sequence[TransformStamped] = field(default_factory=list)


@dataclass
class Path(IdlStruct, typename=ros("nav_msgs", "Path")):
    header: Header = field(default_factory=Header)
    poses: t.sequence[PoseStamped] = field(default_factory=list)


@dataclass
class PointField(IdlStruct, typename=ros("sensor_msgs", "PointField")):
    name: str = ""
    offset: t.uint32 = 0
    datatype: t.uint8 = 0
    count: t.uint32 = 0


@dataclass
class PointCloud2(IdlStruct, typename=ros("sensor_msgs", "PointCloud2")):
    header: Header = field(default_factory=Header)
    height: t.uint32 = 0
    width: t.uint32 = 0
    fields: t.sequence[PointField] = field(default_factory=list)
    is_bigendian: bool = False
    point_step: t.uint32 = 0
    row_step: t.uint32 = 0
    data: t.sequence[t.uint8] = field(default_factory=list)
    is_dense: bool = False


@dataclass
class CompressedImage(IdlStruct, typename=ros("sensor_msgs", "CompressedImage")):
    header: Header = field(default_factory=Header)
    format: str = ""
    data: t.sequence[t.uint8] = field(default_factory=list)


@dataclass
class UVCoordinate(IdlStruct, typename=ros("visualization_msgs", "UVCoordinate")):
    u: t.float32 = 0.0
    v: t.float32 = 0.0


@dataclass
class MeshFile(IdlStruct, typename=ros("visualization_msgs", "MeshFile")):
    filename: str = ""
    data: t.sequence[t.uint8] = field(default_factory=list)


@dataclass
class Marker(IdlStruct, typename=ros("visualization_msgs", "Marker")):
    header: Header = field(default_factory=Header)
    ns: str = ""
    id: t.int32 = 0
    type: t.int32 = 0
    action: t.int32 = 0
    pose: Pose = field(default_factory=Pose)
    scale: Vector3 = field(default_factory=Vector3)
    color: ColorRGBA = field(default_factory=ColorRGBA)
    lifetime: Duration = field(default_factory=Duration)
    frame_locked: bool = False
    points: t.sequence[Point] = field(default_factory=list)
    colors: t.sequence[ColorRGBA] = field(default_factory=list)
    texture_resource: str = ""
    texture: CompressedImage = field(default_factory=CompressedImage)
    uv_coordinates: t.sequence[UVCoordinate] = field(default_factory=list)
    text: str = ""
    mesh_resource: str = ""
    mesh_file: MeshFile = field(default_factory=MeshFile)
    mesh_use_embedded_materials: bool = False


@dataclass
class MarkerArray(IdlStruct, typename=ros("visualization_msgs", "MarkerArray")):
    markers: t.sequence[Marker] = field(default_factory=list)


@dataclass
class KeyValue(IdlStruct, typename=ros("diagnostic_msgs", "KeyValue")):
    key: str = ""
    value: str = ""


@dataclass
class DiagnosticStatus(IdlStruct, typename=ros("diagnostic_msgs", "DiagnosticStatus")):
    level: t.uint8 = 0
    name: str = ""
    message: str = ""
    hardware_id: str = ""
    values: t.sequence[KeyValue] = field(default_factory=list)


@dataclass
class DiagnosticArray(IdlStruct, typename=ros("diagnostic_msgs", "DiagnosticArray")):
    header: Header = field(default_factory=Header)
    status: t.sequence[DiagnosticStatus] = field(default_factory=list)


QC = "filament_qc_msgs"


@dataclass
class Filament(IdlStruct, typename=ros(QC, "Filament")):
    index: t.uint32 = 0
    mean_height: t.float64 = 0.0
    mean_thickness: t.float64 = 0.0
    min_thickness: t.float64 = 0.0
    max_thickness: t.float64 = 0.0
    deviation_mean: t.float64 = 0.0
    deviation_min: t.float64 = 0.0
    deviation_max: t.float64 = 0.0
    coverage: t.float64 = 0.0
    confidence: t.float64 = 0.0
    planned_layer: t.uint32 = 0
    flags: t.uint16 = 0
    lower: t.sequence[Point] = field(default_factory=list)
    upper: t.sequence[Point] = field(default_factory=list)
    lower_sigma: t.sequence[t.float64] = field(default_factory=list)
    upper_sigma: t.sequence[t.float64] = field(default_factory=list)
    lower_bridged: t.sequence[t.float64] = field(default_factory=list)
    upper_bridged: t.sequence[t.float64] = field(default_factory=list)


@dataclass
class FilamentArray(IdlStruct, typename=ros(QC, "FilamentArray")):
    header: Header = field(default_factory=Header)
    face_origin: Point = field(default_factory=Point)
    face_u_axis: Vector3 = field(default_factory=Vector3)
    face_v_axis: Vector3 = field(default_factory=Vector3)
    face_width: t.float64 = 0.0
    face_height: t.float64 = 0.0
    path_z_offset: t.float64 = 0.0
    filaments: t.sequence[Filament] = field(default_factory=list)


@dataclass
class LayerQuality(IdlStruct, typename=ros(QC, "LayerQuality")):
    layer: t.uint32 = 0
    planned_top: t.float64 = 0.0
    measured_top: t.float64 = 0.0
    top_error: t.float64 = 0.0
    planned_thickness: t.float64 = 0.0
    measured_thickness: t.float64 = 0.0
    thickness_error: t.float64 = 0.0
    min_thickness: t.float64 = 0.0
    max_thickness: t.float64 = 0.0
    deviation_mean: t.float64 = 0.0
    deviation_min: t.float64 = 0.0
    deviation_max: t.float64 = 0.0
    coverage: t.float64 = 0.0
    flags: t.uint16 = 0


@dataclass
class QualityReport(IdlStruct, typename=ros(QC, "QualityReport")):
    header: Header = field(default_factory=Header)
    planned_layers: t.uint32 = 0
    measured_layers: t.uint32 = 0
    material_top: t.float64 = 0.0
    path_z_offset: t.float64 = 0.0
    thickness_tolerance: t.float64 = 0.0
    height_tolerance: t.float64 = 0.0
    deviation_tolerance: t.float64 = 0.0
    min_coverage: t.float64 = 0.0
    flags: t.uint16 = 0
    layers: t.sequence[LayerQuality] = field(default_factory=list)
    missing_layers: t.sequence[t.uint32] = field(default_factory=list)
    warnings: t.sequence[str] = field(default_factory=list)


@dataclass
class Clock(IdlStruct, typename=ros("rosgraph_msgs", "Clock")):
    clock: Time = field(default_factory=Time)


@dataclass
class Log(IdlStruct, typename=ros("rcl_interfaces", "Log")):
    stamp: Time = field(default_factory=Time)
    level: t.uint8 = 0
    name: str = ""
    msg: str = ""
    file: str = ""
    function: str = ""
    line: t.uint32 = 0
