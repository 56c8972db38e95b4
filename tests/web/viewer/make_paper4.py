"""Build the paper-4 workload and write its viewer package, for the viewer benchmark.

Usage: python make_paper4.py OUT_DIR [--quick]

Prints one JSON line: build and encoding seconds, package size, frames stored of frames captured,
quantisation error.
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np
from pathlib import Path

from kinegraph.motion.params import preset
from kinegraph.motion.pipeline import build_graph
from kinegraph.motion.synth.workloads import paper4
from kinegraph.motion.io.viewer_package import encode_package
from kinegraph.motion.io.viewer_package.codec import dequantise, quantise_frame


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("out")
    ap.add_argument("--quick", action="store_true", help="300 frames x 5,000 points per motion")
    args = ap.parse_args()
    motions = paper4(frames=300, points_per_frame=5000) if args.quick else paper4()
    t0 = time.perf_counter()
    result = build_graph(motions, preset("default"))
    build_s = time.perf_counter() - t0
    t0 = time.perf_counter()
    files = encode_package(result, names=[m.name for m in result.motions])
    encode_s = time.perf_counter() - t0
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    for name, data in files.items():
        (out / name).write_bytes(data)
    man = json.loads(files["manifest.json"])
    stored = sum(b["frames"] for b in man["blocks"] if b["holds"]["kind"] == "motion")
    points = [b["points"] / b["frames"] for b in man["blocks"] if b["frames"]]
    # quantisation error of the stored frames' points (3D distance), against Kinect v1's depth step
    sq, n, depth = 0.0, 0, []
    for b in man["blocks"]:
        h = b["holds"]
        if h["kind"] != "motion":
            continue
        mo = result.motions[result.index(h["motion"])]
        for f in range(h["first"], h["first"] + h["count"], 5):
            pts = mo.cloud(f)
            if not len(pts):  # a frame whose figure the camera did not see (no points to measure)
                continue
            q, lo, ext = quantise_frame(pts, man["quantisation"]["position_bits"])
            e = np.linalg.norm(dequantise(q, lo, ext, man["quantisation"]["position_bits"]) - pts, axis=1)
            sq += float((e**2).sum())
            n += len(e)
            depth.append(float(np.median(pts[:, 2])))
    z = float(np.median(depth)) if depth else 0.0
    print(json.dumps({
        "workload": "paper-4 (quick)" if args.quick else "paper-4",
        "build_s": round(build_s, 2),
        "encode_s": round(encode_s, 2),
        "package_bytes": sum(len(v) for v in files.values()),
        "frames_stored": stored,
        "frames_captured": sum(m.n_frames for m in result.motions),
        "splices": len(man["splices"]),
        "splices_with_cloud": sum(s["has_cloud"] for s in man["splices"]),
        "points_per_frame": round(sum(points) / max(1, len(points))),
        "max_error_mm": round(man["quantisation"]["max_error_m"] * 1000, 2),
        "rms_error_mm": round(1000 * (sq / max(n, 1)) ** 0.5, 2),
        "figure_depth_m": round(z, 2),
        "kinect_depth_step_mm": round(1000 * 2.85e-3 * z * z, 1),
        "motions": [m["id"] for m in man["motions"]],
    }))


if __name__ == "__main__":
    main()
