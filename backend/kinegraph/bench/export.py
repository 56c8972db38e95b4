"""``export``: the export time of paper-4 per format, beside the build time of the same graph.

paper-4 (four motions x 900 frames x 20,000 points, ``workloads.paper4()``; ``--quick``: 300
frames x 5,000 points) is built once with the default preset (numba warmed up first, as in the
``paper-4`` benchmark), saved and loaded back as ``kinegraph export`` sees it, with the captured
clouds put back. Then each format is exported as the command line would: ``bvh`` of a tour
through every motion, ``glb`` of the whole graph (every motion, loop and transition clip),
``ply`` (zip) of a tour, ``mp4`` (640x480) and ``gif`` (320x240) of the same tour, drawn from the
clouds. Each figure is wall seconds; ``build_s`` is the build measured in the same run.
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

DESCRIPTION = "export time of paper-4 per format (bvh, glb, ply, mp4, gif) beside its build time"


def run(quick: bool = False) -> dict:
    from kinegraph.bench.paper4 import _warm_up
    from kinegraph.export import export_result
    from kinegraph.export.clip import route_clip, tour_ids, with_captured_clouds
    from kinegraph.motion.params import preset
    from kinegraph.motion.pipeline import GraphResult, build_graph
    from kinegraph.motion.synth.workloads import paper4

    _warm_up()
    motions = paper4(frames=300, points_per_frame=5000) if quick else paper4()
    t0 = time.perf_counter()
    result = build_graph(motions, preset("default"))
    build_s = time.perf_counter() - t0
    out: dict = {"build_s": round(build_s, 2)}
    with tempfile.TemporaryDirectory(prefix="kinegraph-bench-export-") as tmp:
        d = Path(tmp)
        result.save(d / "graph")
        loaded, _ = with_captured_clouds(GraphResult.load(d / "graph"), motions)
        tour = route_clip(loaded, tour_ids(loaded))
        out["tour_frames"] = len(tour)
        for fmt, name in (("bvh", "tour.bvh"), ("glb", "graph.glb"), ("ply", "tour.zip"), ("mp4", "tour.mp4"), ("gif", "tour.gif")):
            t0 = time.perf_counter()
            rep = export_result(loaded, fmt, d / name)
            dt = time.perf_counter() - t0
            size = sum(Path(f).stat().st_size for f in rep["files"])
            out[f"{fmt}_s"] = round(dt, 2)
            out[f"{fmt}_vs_build"] = round(dt / build_s, 2) if build_s > 0 else None
            out[f"{fmt}_MB"] = round(size / 1e6, 1)
            if fmt == "glb":
                out["glb_clips"] = len(rep["clips"])
            if fmt == "bvh":
                out["bvh_error_median_cm"] = round(100 * rep["position_error_m"]["median"], 2)
                out["bvh_error_p95_cm"] = round(100 * rep["position_error_m"]["p95"], 2)
    out["frames"] = sum(m.n_frames for m in motions)
    return out
