"""Benchmark "hour": an hour of skeleton motion (108,000 frames at 30 fps) built with the default preset.

The hour is made of the real takes in ../shared/datasets (MSRC-12 and Kinder-Gator, 20-joint
Kinect v1) repeated with 5 mm of Gaussian joint noise per repeat and joined into 12 sessions of
9,000 frames (5 minutes each); without the datasets, synthetic exercises are used instead.
Targets (DESIGN.md section 6): total at most 120 s, peak memory at most 2 GB. Peak memory is the
process's peak resident set size (getrusage), which includes the interpreter and libraries; the
resident size before the build is printed beside it.
"""

from __future__ import annotations

import resource
import time
from pathlib import Path

import numpy as np

DESCRIPTION = "an hour of skeleton motion (108,000 frames) through build_graph, default preset: seconds per stage and peak memory"

FPS = 30
SESSIONS = 12
SESSION_FRAMES = 9_000


def _datasets() -> Path:
    from kinegraph.motion.io.workload_cache import datasets_dir

    return datasets_dir()


def _real_takes() -> list[np.ndarray]:
    from kinegraph.motion.io import load_motions

    root = _datasets() / "kinect_v1"
    files = sorted((root / "msrc12").glob("*.csv")) + sorted((root / "kindergator").glob("POSE-*.csv"))
    takes = []
    for f in files:
        for m in load_motions(f):
            if m.fps == FPS:
                takes.append(m.joints[m.valid])
    return takes


def _synthetic_takes() -> list[np.ndarray]:
    from kinegraph.motion.synth.synthetic import demo_motions

    return [m.joints for m in demo_motions(0)]


def make_sessions(sessions: int, frames: int, seed: int = 0) -> tuple[list, str]:
    """``sessions`` motions of ``frames`` frames made of repeated takes with noise."""
    from kinegraph.motion.types import Motion

    takes = _real_takes()
    source = "real takes (MSRC-12, Kinder-Gator)"
    if not takes:
        takes, source = _synthetic_takes(), "synthetic demo motions (datasets missing)"
    rng = np.random.default_rng(seed)
    out = []
    for s in range(sessions):
        parts, n = [], 0
        while n < frames:
            t = takes[int(rng.integers(len(takes)))]
            parts.append(t + rng.normal(0, 0.005, size=t.shape).astype(np.float32))
            n += len(t)
        joints = np.concatenate(parts)[:frames]
        out.append(Motion.from_joints(joints, FPS, name=f"session {s + 1}"))
    return out, source


def _rss_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def run(quick: bool) -> dict:
    from kinegraph.motion.params import preset
    from kinegraph.motion.pipeline import build_graph

    sessions, frames = (2, 3_000) if quick else (SESSIONS, SESSION_FRAMES)
    motions, source = make_sessions(sessions, frames)
    # warm the numba kernels on a small input so compilation is not counted as build time
    build_graph(make_sessions(1, 600)[0], preset("default"))
    rss0 = _rss_mb()
    t0 = time.perf_counter()
    r = build_graph(motions, preset("default"))
    total = time.perf_counter() - t0
    peak = _rss_mb()
    figs: dict = {
        "frames": sum(m.n_frames for m in motions),
        "motions": len(motions),
        "source": source.replace(" ", "_"),
        "total_s": total,
        "target_s": 120,
    }
    for k, v in r.timings.items():
        figs[f"{k}_s"] = v
    figs.update({
        "rss_before_mb": rss0,
        "peak_rss_mb": peak,
        "target_mb": 2048,
        "loops": sum(lp is not None for lp in r.loops),
        "transitions": len(r.transitions),
        "reachability": r.quality["reachability"],
        "meets_targets": bool(total <= 120 and peak <= 2048),
    })
    return figs
