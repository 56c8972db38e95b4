"""``paper-4``: the full build of the reference workload (DESIGN.md section 6).

Four motions x 900 frames x 20,000 points, 20 joints (``workloads.paper4()``), built with the
default preset: repair (fit error + exemplar search), graph (loops and transitions), splices,
Embedded Deformation of every spliced frame's cloud, and quality (seam jerk, latency, fit error,
shape gap).  The reference is the paper's own figure for four motions, about 8 minutes; the
target is at most 10 s on this 2-core machine.

Workload generation or loading (``load_s``) and numba compilation on a tiny warm-up build
(``warmup_s``) are printed but not counted in ``total_s``.  ``cpu_s`` is the CPU time the build
used (both cores counted): on a machine shared with other jobs the wall time ``total_s`` includes
waiting for a core. The clouds stay in the workload's cache files and are read per motion and per
frame range (``motion/clouds/streamed.py``), as the build job reads them; ``peak_rss_mb`` is the
process's peak resident set (warm-up included), ``cloud_mb`` the clouds' size for comparison.
"""

from __future__ import annotations

import resource
import time

DESCRIPTION = "full build (repair, graph, splices, deformation, quality) of paper-4: 4 x 900 frames x 20,000 points"

#: seconds the design allows for the full build of paper-4 on 2 cores
TARGET_S = 10
#: the paper's figure for building four motions automatically, seconds (about 8 minutes)
PAPER_S = 480


def _warm_up() -> float:
    """Build a tiny workload once so numba compiles (or loads its cache) before the timed build."""
    from kinegraph.motion.params import preset
    from kinegraph.motion.pipeline import build_graph
    from kinegraph.motion.synth.workloads import paper4

    t0 = time.perf_counter()
    tiny = paper4(frames=200, points_per_frame=1500, cache=False)
    build_graph(tiny, preset("default"))
    return time.perf_counter() - t0


def run(quick: bool = False) -> dict:
    from kinegraph.motion.params import preset
    from kinegraph.motion.pipeline import build_graph
    from kinegraph.motion.synth.workloads import paper4

    warm = _warm_up()
    t0 = time.perf_counter()
    motions = paper4(frames=300, points_per_frame=5000, mapped=True) if quick else paper4(mapped=True)
    load_s = time.perf_counter() - t0

    params = preset("default")
    t0, c0 = time.perf_counter(), time.process_time()
    result = build_graph(motions, params)
    total = time.perf_counter() - t0
    cpu = time.process_time() - c0  # CPU seconds of this process (all threads): shows how much of the wall time was waiting for a shared core
    tm = result.timings
    graph_s = tm.get("prepare", 0.0) + tm.get("loops", 0.0) + tm.get("transitions", 0.0)
    quality_s = tm.get("quality", 0.0) + tm.get("cloud_quality", 0.0) + tm.get("health", 0.0)
    cq = result.quality.get("clouds", {})
    rep = result.repair.summary() if result.repair is not None else {}
    frames = sum(m.n_frames for m in motions)
    points = sum(len(m.points) for m in motions if m.has_cloud)
    return {
        "total_s": round(total, 2),
        "repair_s": round(tm.get("repair", 0.0), 2),
        "graph_s": round(graph_s, 2),
        "splice_s": round(tm.get("splices", 0.0), 3),
        "deform_s": round(tm.get("deform", 0.0), 2),
        "quality_s": round(quality_s, 2),
        "target_s": TARGET_S,
        "cpu_s": round(cpu, 2),
        "cpu_target_s": 3,
        "peak_rss_mb": round(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024),
        "cloud_mb": round(sum(m.points.nbytes + (m.colors.nbytes if m.colors is not None else 0) for m in motions if m.has_cloud) / 2**20),
        "paper_s": PAPER_S,
        "speedup_vs_paper": round(PAPER_S / total, 1) if total > 0 else None,
        "load_s": round(load_s, 1),
        "warmup_s": round(warm, 1),
        "frames": frames,
        "points": points,
        "splices": len(result.splices()),
        "spliced_frames": sum(len(s.replaced) for s in result.splices()),
        "suspect_share": round(rep.get("suspect_share", float("nan")), 3),
        "replaced_share": round(rep.get("replaced_share", float("nan")), 3),
        "excluded_share": round(rep.get("excluded_share", float("nan")), 3),
        "shape_gap_before_median": round(cq.get("shape_gap_before", {}).get("median", float("nan")), 2),
        "shape_gap_after_median": round(cq.get("shape_gap_after", {}).get("median", float("nan")), 2),
        "handle_residual_mm": round(1000 * cq.get("deform", {}).get("handle_residual_m", {}).get("mean", float("nan")), 2),
        "edge_distortion": round(cq.get("deform", {}).get("edge_distortion", {}).get("mean", float("nan")), 4),
    }
