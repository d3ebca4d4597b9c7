#!/usr/bin/env python3
"""Decodes a ROS 2 MCAP recording with the independent mcap + mcap-ros2-support libraries and
prints a JSON summary, so the Rust interop test can compare it with what it wrote.

Usage: check_recording.py IN.mcap
"""
import json
import math
import struct
import sys

from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

# sensor_msgs/PointField datatype -> struct format character and size.
POINT_FIELD_FORMATS = {1: "b", 2: "B", 3: "h", 4: "H", 5: "i", 6: "I", 7: "f", 8: "d"}


def first_point(cloud):
    """x, y, z of the first point, decoded from the data bytes by the message's own fields."""
    if cloud.width * cloud.height == 0:
        return None
    order = ">" if cloud.is_bigendian else "<"
    by_name = {f.name: f for f in cloud.fields}
    data = bytes(cloud.data)
    xyz = []
    for name in ("x", "y", "z"):
        field = by_name[name]
        fmt = order + POINT_FIELD_FORMATS[field.datatype]
        (value,) = struct.unpack_from(fmt, data, field.offset)
        xyz.append(value if math.isfinite(value) else None)  # JSON has no NaN
    return xyz


def plain(value):
    """A decoded message as JSON: its fields (in .msg order) by name, NaN as null."""
    if hasattr(value, "__slots__"):
        return {name: plain(getattr(value, name)) for name in value.__slots__}
    if isinstance(value, (bytes, bytearray)):
        return list(value)
    if isinstance(value, (list, tuple)):
        return [plain(v) for v in value]
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def stamp_ns(header):
    return header.stamp.sec * 1_000_000_000 + header.stamp.nanosec


def main(path):
    out = {"topics": {}, "clouds": [], "tf": [], "paths": [], "images": [], "ours": []}
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        out["profile"] = reader.get_header().profile
        for schema, channel, message, msg in reader.iter_decoded_messages():
            topic = out["topics"].setdefault(
                channel.topic,
                {
                    "count": 0,
                    "schema": schema.name,
                    "schema_encoding": schema.encoding,
                    "message_encoding": channel.message_encoding,
                    "qos": channel.metadata.get("offered_qos_profiles"),
                },
            )
            topic["count"] += 1
            base = {"topic": channel.topic, "log_time": message.log_time, "publish_time": message.publish_time}
            if schema.name == "sensor_msgs/msg/PointCloud2":
                out["clouds"].append(
                    dict(
                        base,
                        frame_id=msg.header.frame_id,
                        stamp_ns=stamp_ns(msg.header),
                        width=msg.width,
                        height=msg.height,
                        point_step=msg.point_step,
                        row_step=msg.row_step,
                        is_bigendian=bool(msg.is_bigendian),
                        is_dense=bool(msg.is_dense),
                        data_len=len(msg.data),
                        fields=[[f.name, f.offset, f.datatype, f.count] for f in msg.fields],
                        first_point=first_point(msg),
                    )
                )
            elif schema.name == "tf2_msgs/msg/TFMessage":
                for t in msg.transforms:
                    tr, q = t.transform.translation, t.transform.rotation
                    out["tf"].append(
                        dict(
                            base,
                            parent=t.header.frame_id,
                            child=t.child_frame_id,
                            stamp_ns=stamp_ns(t.header),
                            translation=[tr.x, tr.y, tr.z],
                            rotation=[q.x, q.y, q.z, q.w],
                        )
                    )
            elif schema.name == "nav_msgs/msg/Path":
                out["paths"].append(
                    dict(
                        base,
                        frame_id=msg.header.frame_id,
                        pose_count=len(msg.poses),
                        z=[p.pose.position.z for p in msg.poses],
                    )
                )
            elif schema.name.startswith("filament_qc_msgs/"):
                # Our own types, decoded by the .msg text the file carries: every field.
                out["ours"].append(dict(base, schema=schema.name, message=plain(msg)))
            elif schema.name == "sensor_msgs/msg/Image":
                out["images"].append(
                    dict(
                        base,
                        width=msg.width,
                        height=msg.height,
                        encoding=msg.encoding,
                        step=msg.step,
                        data=list(bytes(msg.data)),
                    )
                )
    json.dump(out, sys.stdout, indent=1, sort_keys=True, allow_nan=False)
    sys.stdout.write("\n")


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    main(sys.argv[1])
