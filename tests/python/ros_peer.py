"""Independent DDS peer for the filament_qc node: Eclipse Cyclone DDS (PyPI `cyclonedds`).

Publishes a printing path (transient local), the scanner transform on /tf_static and two
PointCloud2 scans with ROS 2 DDS type names, then receives the node's FilamentArray,
QualityReport, MarkerArray and diagnostics and checks their content. Exit code 0 when every
check passes. Every wait has a deadline. Run only inside a network namespace with loopback.

The synthetic processor of the node puts the face at design y = 0 (outward -y) and reports, per
layer, the mean -y of the points in it: the checks below rely on that.
"""

import struct
import sys
import time
from dataclasses import dataclass, field

import numpy as np
from cyclonedds.core import Qos, Policy
from cyclonedds.domain import DomainParticipant
from cyclonedds.idl import IdlStruct
from cyclonedds.pub import DataWriter
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic
import cyclonedds.idl.types as t
from cyclonedds.util import duration

NODE = "/filament_qc"
LAYER_TOPS = [0.05, 0.10, 0.15, 0.20]
STAMP = (1234, 5678)
BIG_STAMP = (1235, 0)
BIG_POINTS = 200_000
DEADLINE_S = 30.0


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
    lower: t.sequence[Point] = field(default_factory=list)
    upper: t.sequence[Point] = field(default_factory=list)


@dataclass
class FilamentArray(IdlStruct, typename=ros(QC, "FilamentArray")):
    header: Header = field(default_factory=Header)
    face_origin: Point = field(default_factory=Point)
    face_u_axis: Vector3 = field(default_factory=Vector3)
    face_v_axis: Vector3 = field(default_factory=Vector3)
    face_width: t.float64 = 0.0
    face_height: t.float64 = 0.0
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
    thickness_tolerance: t.float64 = 0.0
    height_tolerance: t.float64 = 0.0
    deviation_tolerance: t.float64 = 0.0
    min_coverage: t.float64 = 0.0
    flags: t.uint16 = 0
    layers: t.sequence[LayerQuality] = field(default_factory=list)
    warnings: t.sequence[str] = field(default_factory=list)


def cloud_cdr(stamp, frame, xyz):
    """PointCloud2 as XCDR1 little endian, built with struct and numpy: cyclonedds-python
    encodes uint8 sequences element by element, far too slow for scans."""
    n = len(xyz)
    out = bytearray(b"\x00\x01\x00\x00")

    def align(k):
        pad = (-(len(out) - 4)) % k
        out.extend(b"\x00" * pad)

    def u32(v):
        align(4)
        out.extend(struct.pack("<I", v))

    def string(s):
        b = s.encode() + b"\x00"
        u32(len(b))
        out.extend(b)

    u32(stamp[0])
    u32(stamp[1])
    string(frame)
    u32(1)  # height
    u32(n)  # width
    u32(3)
    for i, name in enumerate("xyz"):
        string(name)
        u32(4 * i)
        out.extend(b"\x07")  # FLOAT32
        u32(1)
    out.extend(b"\x00")  # is_bigendian
    u32(12)
    u32(12 * n)
    data = np.ascontiguousarray(xyz, dtype="<f4").tobytes()
    u32(len(data))
    out.extend(data)
    out.extend(b"\x01")  # is_dense
    return bytes(out)


def raw_sample(cdr):
    sample = PointCloud2()
    sample.serialize = lambda *args, **kwargs: cdr
    return sample


def wait_for(what, reader, accept, deadline_s=DEADLINE_S):
    end = time.monotonic() + deadline_s
    while time.monotonic() < end:
        for s in reader.take(N=10):
            if accept(s):
                return s
        time.sleep(0.02)
    raise SystemExit(f"FAIL: no {what} within {deadline_s} s")


def wait_matched(what, writer, deadline_s=DEADLINE_S):
    end = time.monotonic() + deadline_s
    while time.monotonic() < end:
        if writer.get_matched_subscriptions():
            return
        time.sleep(0.05)
    raise SystemExit(f"FAIL: the node never subscribed to {what}")


def check(cond, msg):
    if not cond:
        raise SystemExit(f"FAIL: {msg}")


def main():
    dp = DomainParticipant(0)
    reliable = Policy.Reliability.Reliable(duration(seconds=1))
    latched = Qos(reliable, Policy.Durability.TransientLocal, Policy.History.KeepLast(1))
    volatile = Qos(reliable, Policy.Durability.Volatile, Policy.History.KeepLast(2))

    path_w = DataWriter(dp, Topic(dp, "rt/printing_path", Path), qos=latched)
    tf_w = DataWriter(dp, Topic(dp, "rt/tf_static", TFMessage), qos=latched)
    scan_w = DataWriter(dp, Topic(dp, "rt/scan", PointCloud2), qos=volatile)
    fil_r = DataReader(dp, Topic(dp, f"rt{NODE}/filaments", FilamentArray), qos=latched)
    q_r = DataReader(dp, Topic(dp, f"rt{NODE}/quality", QualityReport), qos=latched)
    m_r = DataReader(dp, Topic(dp, f"rt{NODE}/markers", MarkerArray), qos=latched)
    d_r = DataReader(dp, Topic(dp, "rt/diagnostics", DiagnosticArray), qos=Qos(reliable, Policy.History.KeepLast(10)))

    poses = [PoseStamped(header=Header(frame_id="wall"), pose=Pose(position=Point(x=x, y=0.0, z=z)))
             for z in LAYER_TOPS for x in (0.0, 0.5, 1.0)]
    path_w.write(Path(header=Header(frame_id="wall"), poses=poses))
    # The scanner frame is the design frame shifted by -1 m in y: design y = scanner y + 1.
    tf = TransformStamped(header=Header(frame_id="wall"), child_frame_id="scanner",
                          transform=Transform(translation=Vector3(y=1.0)))
    tf_w.write(TFMessage(transforms=[tf]))
    wait_matched("/scan", scan_w)
    wait_matched("/printing_path", path_w)
    wait_matched("/tf_static", tf_w)
    time.sleep(1.0)  # let the latched path and transform arrive before the scan

    rng = np.random.default_rng(7)
    pts = []
    for k, top in enumerate(LAYER_TOPS):
        lo = 0.0 if k == 0 else LAYER_TOPS[k - 1]
        m = 50
        z = rng.uniform(lo + 0.005, top - 0.005, m)
        x = rng.uniform(0.0, 1.0, m)
        y_design = np.full(m, -0.001 * (k + 1))
        pts.append(np.stack([x, y_design - 1.0, z], axis=1))
    xyz = np.concatenate(pts)
    scan_w.write(raw_sample(cloud_cdr(STAMP, "scanner", xyz)))

    def stamped(s, stamp):
        return (s.header.stamp.sec, s.header.stamp.nanosec) == stamp

    fa = wait_for("FilamentArray", fil_r, lambda s: stamped(s, STAMP))
    check(fa.header.frame_id == "wall", f"frame {fa.header.frame_id!r}")
    check(len(fa.filaments) == len(LAYER_TOPS), f"{len(fa.filaments)} filaments")
    for k, f in enumerate(fa.filaments):
        check(f.index == k + 1, f"index {f.index}")
        check(abs(f.deviation_mean - 0.001 * (k + 1)) < 1e-6, f"filament {k + 1} deviation {f.deviation_mean}")
        check(abs(f.upper[-1].z - LAYER_TOPS[k]) < 1e-9, f"filament {k + 1} upper {f.upper[-1]}")

    q = wait_for("QualityReport", q_r, lambda s: stamped(s, STAMP))
    check(q.planned_layers == 4 and q.measured_layers == 4, f"layers {q.planned_layers}/{q.measured_layers}")
    check(all(l.flags == 0 for l in q.layers), f"flags {[l.flags for l in q.layers]}")
    check(abs(q.layers[2].planned_top - 0.15) < 1e-9, f"planned top {q.layers[2].planned_top}")

    ma = wait_for("MarkerArray", m_r, lambda s: bool(s.markers) and stamped(s.markers[0], STAMP))
    check(ma.markers[0].action == 3, "first marker is not DELETEALL")
    check(sum(m.ns == "interlayers" for m in ma.markers) == 3, "interlayer markers")
    check(sum(m.ns == "labels" for m in ma.markers) == 4, "label markers")

    def values(d):
        return {kv.key: kv.value for kv in d.status[0].values} if d.status else {}

    diag = wait_for("diagnostics", d_r, lambda s: stamped(s, STAMP))
    check(diag.status[0].level == 0, f"diagnostics level {diag.status[0].level}: {diag.status[0].message}")
    check(values(diag).get("points_kept") == str(len(xyz)), f"points_kept {values(diag)}")

    # A scan of several MB: many DDS fragments through the node's socket buffer.
    big = np.column_stack([rng.uniform(0, 1, BIG_POINTS), np.full(BIG_POINTS, -1.002),
                           rng.uniform(0.001, 0.199, BIG_POINTS)])
    scan_w.write(raw_sample(cloud_cdr(BIG_STAMP, "scanner", big)))
    diag = wait_for("diagnostics of the large scan", d_r, lambda s: stamped(s, BIG_STAMP))
    check(values(diag).get("points_kept") == str(BIG_POINTS), f"large scan points_kept {values(diag)}")
    fa = wait_for("FilamentArray of the large scan", fil_r, lambda s: stamped(s, BIG_STAMP))
    check(all(abs(f.deviation_mean - 0.002) < 1e-5 for f in fa.filaments), "large scan deviations")
    print("PEER OK: filaments, quality, markers, diagnostics checked for 2 scans")


if __name__ == "__main__":
    try:
        main()
    except SystemExit as e:
        if e.code not in (None, 0):
            print(e.code, file=sys.stderr)
            sys.exit(1)
