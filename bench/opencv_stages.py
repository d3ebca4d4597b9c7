#!/usr/bin/env python3
"""OpenCV's bilateral filter and Canny on the deviation map `bench speed` wrote (a float32 .npy),
with the parameters the pipeline uses; prints one JSON line of median times in milliseconds.

Called by `filament-qc bench speed`; exits with status 3 and a note when OpenCV or numpy is
missing (the bench then skips this reference).
"""
import argparse
import json
import sys
import time

try:
    import numpy as np
    import cv2
except ImportError as e:  # the bench prints this as its skip note
    print(f"missing Python module {e.name}: pip install opencv-python-headless numpy", file=sys.stderr)
    sys.exit(3)


def median_ms(f, repeat):
    times = []
    out = None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = f()
        times.append((time.perf_counter() - t0) * 1e3)
    return float(np.median(times)), out


def main():
    p = argparse.ArgumentParser()
    p.add_argument("map")
    p.add_argument("--sigma-space-px", type=float, required=True)
    p.add_argument("--sigma-range", type=float, required=True)
    p.add_argument("--radius", type=int, required=True)
    p.add_argument("--pixel-size", type=float, required=True)
    p.add_argument("--canny-low", type=float, required=True)
    p.add_argument("--canny-high", type=float, required=True)
    p.add_argument("--opening", type=int, required=True)
    p.add_argument("--repeat", type=int, default=5)
    a = p.parse_args()

    dev = np.load(a.map).astype(np.float32)
    known = np.isfinite(dev)
    # OpenCV has no notion of unknown pixels: they become 0 deviation (the pipeline's filter
    # lets them give no weight instead; the cost per pixel is the same).
    src = np.where(known, dev, 0.0).astype(np.float32)
    d = 2 * a.radius + 1
    bilateral_ms, smoothed = median_ms(
        lambda: cv2.bilateralFilter(src, d, a.sigma_range, a.sigma_space_px), a.repeat
    )

    # Canny wants 8 bits: the smoothed map scaled to 0..255 over its range, and the slope
    # thresholds (Sobel / (8 * pixel size), as the pipeline defines them) in those units.
    lo, hi = float(smoothed[known].min()), float(smoothed[known].max())
    scale = 255.0 / max(hi - lo, 1e-12)
    img8 = np.clip((smoothed - lo) * scale, 0, 255).astype(np.uint8)
    t_low = a.canny_low * 8.0 * a.pixel_size * scale
    t_high = a.canny_high * 8.0 * a.pixel_size * scale
    canny_ms, edges = median_ms(lambda: cv2.Canny(img8, t_low, t_high, apertureSize=3, L2gradient=True), a.repeat)
    kernel = np.ones((1, a.opening), np.uint8)
    opening_ms, opened = median_ms(lambda: cv2.morphologyEx(edges, cv2.MORPH_OPEN, kernel), a.repeat)

    print(
        json.dumps(
            {
                "opencv": cv2.__version__,
                "threads": cv2.getNumThreads(),
                "width": int(dev.shape[1]),
                "height": int(dev.shape[0]),
                "bilateral_ms": bilateral_ms,
                "canny_ms": canny_ms,
                "opening_ms": opening_ms,
                "edge_pixels": int(np.count_nonzero(opened)),
            }
        )
    )


if __name__ == "__main__":
    main()
