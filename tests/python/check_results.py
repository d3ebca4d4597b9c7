#!/usr/bin/env python3
"""Decodes a replay's results.mcap with the independent mcap + mcap-ros2-support libraries and
prints a JSON summary for tests/results_mcap.rs: per topic its schema (for our own types also
its text) and messages, every marker, the filament arrays (with sigmas, bridged spans, planned
layers and flags), the quality reports, images, face-point clouds (decoded by their own fields)
and diagnostics.

Usage: check_results.py results.mcap
"""
import json
import math
import struct
import sys

from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

FORMATS = {1: "b", 2: "B", 3: "h", 4: "H", 5: "i", 6: "I", 7: "f", 8: "d"}


def stamp_ns(header):
    return header.stamp.sec * 1_000_000_000 + header.stamp.nanosec


def num(x):
    return x if math.isfinite(x) else None  # JSON has no NaN


def cloud_fields(cloud):
    """Every point's named fields, decoded by the message's own layout (at most 200000)."""
    order = ">" if cloud.is_bigendian else "<"
    data = bytes(cloud.data)
    n = min(cloud.width * cloud.height, 200000)
    out = {}
    for f in cloud.fields:
        fmt = order + FORMATS[f.datatype]
        out[f.name] = [struct.unpack_from(fmt, data, i * cloud.point_step + f.offset)[0] for i in range(n)]
    return out


def main(path):
    out = {"topics": {}, "markers": [], "filaments": [], "quality": [], "images": [], "clouds": [], "diagnostics": [], "tf": []}
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        out["profile"] = reader.get_header().profile
        for schema, channel, message, msg in reader.iter_decoded_messages():
            topic = out["topics"].setdefault(
                channel.topic,
                {
                    "schema": schema.name,
                    "schema_encoding": schema.encoding,
                    "schema_bytes": len(schema.data),
                    "message_encoding": channel.message_encoding,
                    "qos": channel.metadata.get("offered_qos_profiles"),
                    # Our own types' schema text (rosbag2 stores the .msg files with comments).
                    "schema_text": schema.data.decode() if schema.name.startswith("filament_qc_msgs/") else None,
                    "log_times": [],
                    "stamps": [],
                },
            )
            topic["log_times"].append(message.log_time)
            header = getattr(msg, "header", None)
            if header is not None:
                topic["stamps"].append(stamp_ns(header))
            base = {"topic": channel.topic, "log_time": message.log_time}
            name = schema.name
            if name == "visualization_msgs/msg/MarkerArray":
                markers = []
                for m in msg.markers:
                    markers.append(
                        {
                            "ns": m.ns,
                            "id": m.id,
                            "type": m.type,
                            "action": m.action,
                            "frame_id": m.header.frame_id,
                            "stamp_ns": stamp_ns(m.header),
                            "points": [[p.x, p.y, p.z] for p in m.points],
                            "position": [m.pose.position.x, m.pose.position.y, m.pose.position.z],
                            "color": [m.color.r, m.color.g, m.color.b, m.color.a],
                            "scale": [m.scale.x, m.scale.y, m.scale.z],
                            "text": m.text,
                        }
                    )
                out["markers"].append(dict(base, markers=markers))
            elif name == "filament_qc_msgs/msg/FilamentArray":
                o, ua, va = msg.face_origin, msg.face_u_axis, msg.face_v_axis
                out["filaments"].append(
                    dict(
                        base,
                        stamp_ns=stamp_ns(msg.header),
                        frame_id=msg.header.frame_id,
                        face_origin=[o.x, o.y, o.z],
                        face_u_axis=[ua.x, ua.y, ua.z],
                        face_v_axis=[va.x, va.y, va.z],
                        path_z_offset=msg.path_z_offset,
                        filaments=[
                            {"index": fl.index, "mean_height": fl.mean_height, "mean_thickness": fl.mean_thickness,
                             "confidence": fl.confidence, "planned_layer": fl.planned_layer, "flags": fl.flags,
                             "lower": len(fl.lower), "upper": len(fl.upper),
                             "lower_sigma": [num(x) for x in fl.lower_sigma],
                             "upper_sigma": [num(x) for x in fl.upper_sigma],
                             "lower_bridged": list(fl.lower_bridged), "upper_bridged": list(fl.upper_bridged)}
                            for fl in msg.filaments
                        ],
                    )
                )
            elif name == "filament_qc_msgs/msg/QualityReport":
                out["quality"].append(
                    dict(base, stamp_ns=stamp_ns(msg.header), planned_layers=msg.planned_layers,
                         measured_layers=msg.measured_layers, flags=msg.flags, path_z_offset=msg.path_z_offset,
                         missing_layers=list(msg.missing_layers), min_coverage=msg.min_coverage,
                         layer_flags=[l.flags for l in msg.layers], warnings=list(msg.warnings))
                )
            elif name == "sensor_msgs/msg/Image":
                data = bytes(msg.data)
                entry = dict(base, stamp_ns=stamp_ns(msg.header), encoding=msg.encoding, width=msg.width,
                             height=msg.height, step=msg.step, data_len=len(data))
                if msg.encoding == "32FC1":
                    values = struct.unpack("<%df" % (len(data) // 4), data)
                    finite = [v for v in values if math.isfinite(v)]
                    entry["finite"] = len(finite)
                    entry["min"] = min(finite) if finite else None
                    entry["max"] = max(finite) if finite else None
                else:
                    entry["distinct_colours"] = len({data[i:i + 3] for i in range(0, len(data), 3)})
                out["images"].append(entry)
            elif name == "sensor_msgs/msg/PointCloud2":
                entry = dict(base, stamp_ns=stamp_ns(msg.header), frame_id=msg.header.frame_id,
                             points=msg.width * msg.height, fields=[f.name for f in msg.fields])
                if "filament" in entry["fields"]:
                    values = cloud_fields(msg)
                    counts = {}
                    for k in values["filament"]:
                        counts[str(k)] = counts.get(str(k), 0) + 1
                    entry["filament_counts"] = counts
                    dev = [d for d in values["deviation"] if math.isfinite(d)]
                    entry["deviation_range"] = [min(dev), max(dev)] if dev else None
                    # Per filament: mean z (height in the design frame) of its points.
                    sums = {}
                    for k, z in zip(values["filament"], values["z"]):
                        s = sums.setdefault(str(k), [0.0, 0])
                        s[0] += z
                        s[1] += 1
                    entry["mean_z"] = {k: v[0] / v[1] for k, v in sums.items()}
                out["clouds"].append(entry)
            elif name == "diagnostic_msgs/msg/DiagnosticArray":
                for s in msg.status:
                    out["diagnostics"].append(
                        dict(base, stamp_ns=stamp_ns(msg.header), level=s.level, name=s.name, message=s.message,
                             values={kv.key: kv.value for kv in s.values})
                    )
            elif name == "tf2_msgs/msg/TFMessage":
                for t in msg.transforms:
                    out["tf"].append(dict(base, parent=t.header.frame_id, child=t.child_frame_id))
    json.dump(out, sys.stdout, allow_nan=False)


if __name__ == "__main__":
    main(sys.argv[1])
