"""``session-20``: the full build of twenty exercises with clouds, paper-4 measured beside it (issue 16).

session-20 is twenty motions x 1,800 frames x 20,000 points made from the real takes in
../shared/datasets by the synthetic actor (``workloads.session20``); paper-4 is the reference
workload. Each is built in a process of its own (so each peak resident size is its own) as the
build job builds: clouds mapped from their files and read per motion and per frame range
(``motion/clouds/streamed.py``), ``build_graph`` (repair, graph, splices, deformation, quality) and
``encode_package`` (the viewer package). Per workload:

- ``total_s``: wall seconds of build and package; ``cpu_s``: CPU seconds of the process and of
  any worker process it waited for (both cores counted);
- ``peak_rss_mb``: the process's peak resident set (getrusage; interpreter, libraries and the
  mapped cloud pages it held at once included);
- ``<stage>_s``: wall seconds per stage (``GraphResult.timings``), ``<stage>_cpu_s``: CPU seconds
  per stage, both cores counted (from the build's progress calls; cloud quality counts with
  ``quality_cpu_s``): on a shared machine the wall figures include waiting for a core;
- ``load_s`` / ``warmup_s``: opening the workload and compiling the numba kernels, not counted.

Targets: session-20 at most 60 s and 3 GB on 2 cores. Generating session-20 (about 10 GB of
clouds, cached under ``$KINEGRAPH_CACHE``) takes about ten minutes the first time; ``--quick``
builds a small session of the same takes instead.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys

DESCRIPTION = ("full build + viewer package of session-20 (20 x 1,800 frames x 20,000 points) beside paper-4: "
               "total_s, cpu_s, peak_rss_mb")

TARGET_S = 60
TARGET_MB = 3072


def measure(workload: str, quick: bool) -> dict:
    """Build ``workload`` ("session-20" or "paper-4") in this process; its figures."""
    import resource
    import time

    from kinegraph.bench.paper4 import _warm_up
    from kinegraph.motion.params import preset
    from kinegraph.motion.pipeline import build_graph
    from kinegraph.motion.synth.workloads import paper4, session20
    from kinegraph.motion.io.viewer_package import encode_package

    warm = _warm_up()
    t0 = time.perf_counter()
    if workload == "session-20":
        motions = session20(frames=300, motions=6, points_per_frame=5000) if quick else session20()
    else:
        motions = paper4(frames=300, points_per_frame=5000, mapped=True) if quick else paper4(mapped=True)
    load_s = time.perf_counter() - t0

    def cpu() -> float:
        s, c = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
        return s.ru_utime + s.ru_stime + c.ru_utime + c.ru_stime

    # CPU seconds per stage, from the build's progress calls (each stage reports as it starts;
    # cloud quality reports nothing of its own and counts with "quality")
    stage_cpu: dict[str, float] = {}
    at = {"stage": None, "cpu": 0.0}

    def progress(stage: str, _fraction: float) -> None:
        if stage != at["stage"]:
            now = cpu()
            if at["stage"] is not None:
                stage_cpu[at["stage"]] = stage_cpu.get(at["stage"], 0.0) + now - at["cpu"]
            at["stage"], at["cpu"] = stage, now

    t0, c0 = time.perf_counter(), cpu()
    result = build_graph(motions, preset("default"), progress=progress)
    build_s = time.perf_counter() - t0
    t1, c1 = time.perf_counter(), cpu()
    files = encode_package(result, names=[m.name for m in result.motions])
    package_s = time.perf_counter() - t1
    stage_cpu["package"] = cpu() - c1
    total, used = time.perf_counter() - t0, cpu() - c0
    peak = max(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss, resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss) / 1024
    tm = result.timings
    return {
        "total_s": round(total, 2),
        "cpu_s": round(used, 2),
        "peak_rss_mb": round(peak),
        "build_s": round(build_s, 2),
        "package_s": round(package_s, 2),
        **{f"{k}_s": round(v, 2) for k, v in tm.items()},
        **{f"{k}_cpu_s": round(v, 2) for k, v in stage_cpu.items() if k != "done"},
        "motions": len(motions),
        "frames": sum(m.n_frames for m in motions),
        "points": sum(len(m.points) for m in motions if m.has_cloud),
        "cloud_mb": round(sum(m.points.nbytes + (m.colors.nbytes if m.colors is not None else 0)
                              for m in motions if m.has_cloud) / 2**20),
        "transitions": len(result.transitions),
        "spliced_frames": sum(len(s.replaced) for s in result.splices()),
        "reachability": result.quality.get("reachability"),
        "package_mb": round(sum(len(b) for b in files.values()) / 1e6, 1),
        "load_s": round(load_s, 1),
        "warmup_s": round(warm, 1),
    }


def _child(workload: str, quick: bool) -> dict:
    out = subprocess.run([sys.executable, "-m", "kinegraph.bench.session20", workload, "quick" if quick else "full"],
                         capture_output=True, text=True, env=os.environ.copy())
    if out.returncode != 0:
        raise RuntimeError(f"the {workload} build failed:\n{out.stderr[-4000:]}")
    return json.loads(out.stdout.strip().splitlines()[-1])


def run(quick: bool = False) -> dict:
    s20 = _child("session-20", quick)
    p4 = _child("paper-4", quick)
    figs: dict = {}
    for k in ("total_s", "cpu_s", "peak_rss_mb"):
        figs[k] = s20[k]
        figs[f"paper4_{k}"] = p4[k]
    figs.update({"target_s": TARGET_S, "target_mb": TARGET_MB,
                 "meets_targets": bool(s20["total_s"] <= TARGET_S and s20["peak_rss_mb"] <= TARGET_MB)})
    for k, v in s20.items():
        if k not in figs:
            figs[k] = v
    for k in ("cloud_mb", "package_mb", "repair_s", "deform_s", "package_s", "repair_cpu_s", "deform_cpu_s", "package_cpu_s"):
        figs[f"paper4_{k}"] = p4.get(k)
    return figs


if __name__ == "__main__":
    print(json.dumps(measure(sys.argv[1], sys.argv[2] == "quick")))
