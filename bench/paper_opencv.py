#!/usr/bin/env python3
"""The paper's method (Mawas et al. 2023) in plain Python + OpenCV on one recording, as a speed
reference for `filament-qc bench speed`: read the MCAP, decode the PointCloud2 with numpy, move
it into the design frame with the recorded tf_static, signed distance to the plane of the face
the scanner sees, raster (mean per pixel, small holes filled), bilateral filter, Canny, 1 x n
opening, one MSAC line per planned interlayer window (windows centred on the path's layer tops,
as tall as the layer height). Prints one JSON line; `seconds` runs from opening the file to the
last line fit (imports excluded).

Deliberately simple: one scan (the first), a box-shaped design (its bounding box), the path's z
taken as the layer tops. Exits with status 3 and a note when a module is missing.
"""
import argparse
import json
import sys
import time

try:
    import numpy as np
    import cv2
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory
except ImportError as e:
    print(
        f"missing Python module {e.name}: pip install opencv-python-headless numpy mcap mcap-ros2-support",
        file=sys.stderr,
    )
    sys.exit(3)

DTYPES = {1: "i1", 2: "u1", 3: "i2", 4: "u2", 5: "i4", 6: "u4", 7: "f4", 8: "f8"}


def quat_matrix(x, y, z, w):
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def read_recording(path, scan_topic, path_topic, tf_topic):
    """The first scan, the last path and the static transforms (child -> (parent, R, t))."""
    cloud, layer_z, tf = None, None, {}
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for _, channel, _, msg in reader.iter_decoded_messages(topics=[scan_topic, path_topic, tf_topic]):
            if channel.topic == tf_topic:
                for t in msg.transforms:
                    q, p = t.transform.rotation, t.transform.translation
                    tf[t.child_frame_id] = (
                        t.header.frame_id,
                        quat_matrix(q.x, q.y, q.z, q.w),
                        np.array([p.x, p.y, p.z]),
                    )
            elif channel.topic == path_topic:
                layer_z = np.array([pose.pose.position.z for pose in msg.poses])
            elif cloud is None:
                cloud = msg
    return cloud, layer_z, tf


def decode_xyz(cloud):
    """x, y, z of every point as float64, straight from the message bytes."""
    fields = {f.name: f for f in cloud.fields}
    n = cloud.width * cloud.height
    dtype = np.dtype(
        {
            "names": ["x", "y", "z"],
            "formats": ["<" + DTYPES[fields[k].datatype] for k in "xyz"],
            "offsets": [fields[k].offset for k in "xyz"],
            "itemsize": cloud.point_step,
        }
    )
    raw = np.frombuffer(bytes(cloud.data), dtype=dtype, count=n)
    xyz = np.stack([raw["x"], raw["y"], raw["z"]], axis=1).astype(np.float64)
    keep = np.isfinite(xyz).all(axis=1) & (np.abs(xyz).sum(axis=1) > 0)
    return xyz[keep]


def design_box(stl_path):
    """Bounding box of a binary STL."""
    data = open(stl_path, "rb").read()
    count = int.from_bytes(data[80:84], "little")
    rec = np.frombuffer(data, dtype=np.dtype([("n", "<3f4"), ("v", "<9f4"), ("a", "<u2")]), count=count, offset=84)
    v = rec["v"].reshape(-1, 3).astype(np.float64)
    return v.min(axis=0), v.max(axis=0)


def scanned_face(lo, hi, scanner):
    """The vertical face of the box that the scanner sees most: origin, u, v, normal, width, height."""
    best = None
    for axis in (0, 1):
        other = 1 - axis
        for side, plane in ((-1, lo[axis]), (1, hi[axis])):
            normal = np.zeros(3)
            normal[axis] = side
            centre = (lo + hi) / 2
            centre[axis] = plane
            to_scanner = scanner - centre
            if normal @ to_scanner <= 0:
                continue
            width, height = hi[other] - lo[other], hi[2] - lo[2]
            score = width * height * (normal @ to_scanner) / np.linalg.norm(to_scanner)
            if best is None or score > best[0]:
                u = np.zeros(3)
                u[other] = 1.0
                origin = lo.copy()
                origin[axis] = plane
                best = (score, origin, u, np.array([0.0, 0.0, 1.0]), normal, width, height)
    return best[1:]


def msac_line(pts, threshold, iterations, rng):
    """MSAC: the line through two sampled points with the least truncated squared residual,
    refitted by least squares on its inliers. pts: (n, 2) of (u, v). Returns (slope, intercept)."""
    if len(pts) < 2:
        return None
    i = rng.integers(0, len(pts), size=(iterations, 2))
    a, b = pts[i[:, 0]], pts[i[:, 1]]
    d = b - a
    norm = np.hypot(d[:, 0], d[:, 1])
    ok = norm > 0
    a, d, norm = a[ok], d[ok], norm[ok]
    if len(a) == 0:
        return None
    # Distance of every point to every hypothesis: |cross(d, p - a)| / |d|.
    res = np.abs(d[:, 0:1] * (pts[None, :, 1] - a[:, 1:2]) - d[:, 1:2] * (pts[None, :, 0] - a[:, 0:1]))
    res /= norm[:, None]
    cost = np.minimum(res * res, threshold * threshold).sum(axis=1)
    best = int(np.argmin(cost))
    inliers = pts[res[best] < threshold]
    if len(inliers) < 2:
        return None
    slope, intercept = np.polyfit(inliers[:, 0], inliers[:, 1], 1)
    return float(slope), float(intercept), int(len(inliers))


def main():
    p = argparse.ArgumentParser()
    p.add_argument("recording")
    p.add_argument("design_stl")
    p.add_argument("--scan-topic", default="/scan")
    p.add_argument("--path-topic", default="/printing_path")
    p.add_argument("--tf-topic", default="/tf_static")
    p.add_argument("--design-frame", default="wall")
    p.add_argument("--max-distance", type=float, required=True)
    p.add_argument("--pixel-size", type=float, required=True)
    p.add_argument("--max-fill-distance", type=float, required=True)
    p.add_argument("--sigma-space", type=float, required=True)
    p.add_argument("--sigma-range", type=float, required=True)
    p.add_argument("--canny-low", type=float, required=True)
    p.add_argument("--canny-high", type=float, required=True)
    p.add_argument("--opening", type=int, required=True)
    p.add_argument("--msac-threshold", type=float, required=True)
    p.add_argument("--msac-iterations", type=int, required=True)
    a = p.parse_args()
    rng = np.random.default_rng(1)

    t0 = time.perf_counter()
    cloud, layer_z, tf = read_recording(a.recording, a.scan_topic, a.path_topic, a.tf_topic)
    t_read = time.perf_counter()
    xyz = decode_xyz(cloud)
    parent, rot, trans = tf[cloud.header.frame_id]
    if parent != a.design_frame:
        raise SystemExit(f"tf_static gives {cloud.header.frame_id} in {parent}, not {a.design_frame}")
    xyz = xyz @ rot.T + trans
    lo, hi = design_box(a.design_stl)
    origin, u_axis, v_axis, normal, width, height = scanned_face(lo, hi, trans)

    # Signed distance to the face plane, cropped to the face.
    rel = xyz - origin
    u, v, w = rel @ u_axis, rel @ v_axis, rel @ normal
    keep = (u >= 0) & (u <= width) & (v >= 0) & (v <= height) & (np.abs(w) <= a.max_distance)
    u, v, w = u[keep], v[keep], w[keep]

    # Raster: mean deviation per pixel, row 0 at the top; holes filled from a box around them.
    px = a.pixel_size
    cols, rows = int(np.ceil(width / px)), int(np.ceil(height / px))
    x = np.minimum((u / px).astype(np.int64), cols - 1)
    y = rows - 1 - np.minimum((v / px).astype(np.int64), rows - 1)
    idx = y * cols + x
    total = np.bincount(idx, weights=w, minlength=rows * cols).reshape(rows, cols).astype(np.float32)
    count = np.bincount(idx, minlength=rows * cols).reshape(rows, cols).astype(np.float32)
    k = 2 * int(round(a.max_fill_distance / px)) + 1
    near_total = cv2.boxFilter(total, -1, (k, k), normalize=False)
    near_count = cv2.boxFilter(count, -1, (k, k), normalize=False)
    dev = np.where(count > 0, total / np.maximum(count, 1), near_total / np.maximum(near_count, 1))
    dev = dev.astype(np.float32)

    # Bilateral filter with the pipeline's window (disc of radius ceil(2 sigma)).
    sigma_px = a.sigma_space / px
    smoothed = cv2.bilateralFilter(dev, 2 * int(np.ceil(2 * sigma_px)) + 1, a.sigma_range, sigma_px)

    # Canny on 8 bits, thresholds on the slope as the pipeline defines them.
    lo8, hi8 = float(smoothed.min()), float(smoothed.max())
    scale = 255.0 / max(hi8 - lo8, 1e-12)
    img8 = np.clip((smoothed - lo8) * scale, 0, 255).astype(np.uint8)
    edges = cv2.Canny(img8, a.canny_low * 8 * px * scale, a.canny_high * 8 * px * scale, L2gradient=True)
    edges = cv2.morphologyEx(edges, cv2.MORPH_OPEN, np.ones((1, a.opening), np.uint8))

    # One line per planned interlayer window.
    ey, ex = np.nonzero(edges)
    pts = np.stack([(ex + 0.5) * px, (rows - ey - 0.5) * px], axis=1)
    tops = np.unique(np.round(layer_z - origin[2], 6))
    lines = []
    for k in range(len(tops) - 1):
        half = 0.5 * (tops[k + 1] - tops[k])
        window = pts[np.abs(pts[:, 1] - tops[k]) < half]
        fit = msac_line(window, a.msac_threshold, a.msac_iterations, rng)
        if fit is not None:
            lines.append(fit)
    t_end = time.perf_counter()

    print(
        json.dumps(
            {
                "seconds": t_end - t0,
                "read_seconds": t_read - t0,
                "points": int(len(xyz)),
                "face_points": int(len(w)),
                "map": [rows, cols],
                "windows": int(max(len(tops) - 1, 0)),
                "lines": len(lines),
                "opencv": cv2.__version__,
            }
        )
    )


if __name__ == "__main__":
    main()
