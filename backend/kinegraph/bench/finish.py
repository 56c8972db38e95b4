"""Finishing a long capture: peak RSS and time of joining its chunks, in memory vs streamed.

A synthetic take (default 3,000 frames x 20,000 points with colours, 30-frame chunks; quick:
600 frames) is stored as wire-format chunks in a temporary blob store. Each way of joining runs
in its own child process so its peak RSS (``ru_maxrss``) is its own: ``before`` is the former
``finish`` (parse every chunk, ``join_chunks``, ``save_npz`` into memory, write the blob),
``after`` is ``services.capture_assembly.assemble_motion`` (one chunk at a time, cloud streamed into
the npz). Both produce the same ``motion_digest``, which the benchmark checks. Figures:
``*_peak_rss_mb`` whole-process peak (imports included, ``import_rss_mb``), ``*_work_rss_mb``
the largest RSS above the post-import level sampled every 5 ms during the join, ``*_s`` seconds.
"""

from __future__ import annotations

import io
import json
import os
import subprocess
import sys
import tempfile
import time

import numpy as np

DESCRIPTION = "finish a long capture: peak RSS and seconds, all chunks in memory (before) vs streamed (after)"


def _make_chunks(root: str, frames: int, points: int, chunk_frames: int) -> list[dict]:
    from kinegraph.blobs import BlobStore

    blobs, rng, refs = BlobStore(root), np.random.default_rng(0), []
    for seq, a in enumerate(range(0, frames, chunk_frames)):
        n = min(chunk_frames, frames - a)
        pts = (rng.standard_normal((n * points, 3), dtype=np.float32) * 0.3 + np.float32(2.5))
        buf = io.BytesIO()
        np.savez(buf, timestamps_us=np.arange(a, a + n, dtype=np.int64) * 33_333,
                 joints=rng.normal(0, 0.5, (n, 20, 3)).astype(np.float32), joint_conf=np.full((n, 20), 2, np.uint8),
                 valid=np.ones(n, bool), points=pts, point_offsets=np.arange(n + 1, dtype=np.int64) * points,
                 colors=rng.integers(0, 256, pts.shape, dtype=np.uint8))
        refs.append({"seq": seq, "blob_key": blobs.put(f"captures/bench/{seq:07d}.npz", buf.getvalue()),
                     "frames": n, "points": n * points})
    return refs


def _rss_mb() -> float:
    """The current resident set of this process, MB (Linux ``/proc/self/statm``)."""
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 2**20


class _Sampler:
    """Largest current RSS seen every 5 ms while the work runs (``ru_maxrss`` also counts imports)."""

    def __init__(self) -> None:
        import threading

        self.peak, self._stop = _rss_mb(), threading.Event()
        self._thread = threading.Thread(target=self._loop, daemon=True)

    def _loop(self) -> None:
        while not self._stop.wait(0.005):
            self.peak = max(self.peak, _rss_mb())

    def __enter__(self) -> "_Sampler":
        self._thread.start()
        return self

    def __exit__(self, *exc) -> None:
        self._stop.set()
        self._thread.join()
        self.peak = max(self.peak, _rss_mb())


def _child(mode: str, root: str, refs_json: str) -> dict:
    """Join the chunks one way; runs in a fresh process (see ``run``)."""
    import resource

    from kinegraph.motion.io.chunk_format import join_chunks, parse_chunk  # imported before measuring, both ways

    from kinegraph.blobs import BlobStore
    from kinegraph.services.capture_assembly import CaptureHeader, ChunkRef, assemble_motion
    from kinegraph.motion.joints import KINECT_V1

    blobs = BlobStore(root)
    refs = [ChunkRef(**r) for r in json.loads(refs_json)]
    header = CaptureHeader(name="long take", fps=30.0, joint_set="kinect_v1", joint_names=KINECT_V1.names,
                           source="capture:bench", meta={"capture_id": "bench"})
    from kinegraph.services.store import motion_digest
    from kinegraph.motion.io import save_npz
    from kinegraph.motion.types import Motion

    base = _rss_mb()
    t0 = time.perf_counter()
    with _Sampler() as sampler:
        digest, size = _join(mode, blobs, refs, header, join_chunks, parse_chunk, motion_digest, save_npz, Motion)
    seconds = time.perf_counter() - t0
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return {"seconds": seconds, "peak_rss_mb": peak / 1024, "base_rss_mb": base, "work_rss_mb": sampler.peak,
            "sha256": digest, "size_mb": size / 1e6}


def _join(mode, blobs, refs, header, join_chunks, parse_chunk, motion_digest, save_npz, Motion) -> tuple[str, int]:
    from kinegraph.services.capture_assembly import assemble_motion

    if mode == "before":
        chunks = [parse_chunk(blobs.get(r.blob_key), 20, 3600, 2_000_000) for r in refs]
        arrays = join_chunks(chunks)
        motion = Motion(name=header.name, fps=header.fps, joint_set=header.joint_set, joint_names=header.joint_names,
                        sensor=header.sensor, intrinsics=header.intrinsics, source=header.source, meta=header.meta,
                        **arrays)
        motion.validate()
        buf = io.BytesIO()
        save_npz(motion, buf)
        data = buf.getvalue()
        blobs.put("motions/before.npz", data)
        return motion_digest(motion), len(data)
    done = assemble_motion(blobs, refs, header, "motions/after.npz", max_frames=3600, max_points=2_000_000)
    return done.sha256, done.size_bytes


def run(quick: bool = False) -> dict:
    frames, points, chunk_frames = (600 if quick else 3000), 20_000, 30
    with tempfile.TemporaryDirectory(prefix="kg-bench-finish-") as root:
        t0 = time.perf_counter()
        refs = _make_chunks(root, frames, points, chunk_frames)
        make_s = time.perf_counter() - t0
        out: dict = {"frames": frames, "points_per_frame": points, "chunks": len(refs), "make_s": round(make_s, 1)}
        res = {}
        for mode in ("before", "after"):
            p = subprocess.run([sys.executable, "-m", "kinegraph.bench.finish", mode, root, json.dumps(refs)],
                               capture_output=True, text=True, check=True, env={**os.environ})
            res[mode] = json.loads(p.stdout.strip().splitlines()[-1])
        if res["before"]["sha256"] != res["after"]["sha256"]:
            raise RuntimeError("the streamed motion differs from the in-memory one; the benchmark is void")
        for mode in ("before", "after"):
            out[f"{mode}_peak_rss_mb"] = round(res[mode]["peak_rss_mb"])
            out[f"{mode}_work_rss_mb"] = round(res[mode]["work_rss_mb"] - res[mode]["base_rss_mb"])
            out[f"{mode}_s"] = round(res[mode]["seconds"], 2)
        out["import_rss_mb"] = round(res["after"]["base_rss_mb"])
        out["motion_mb"] = round(res["after"]["size_mb"])
        out["rss_ratio"] = round(res["before"]["peak_rss_mb"] / res["after"]["peak_rss_mb"], 1)
        out["speedup"] = round(res["before"]["seconds"] / res["after"]["seconds"], 1)
    return out


if __name__ == "__main__":
    print(json.dumps(_child(sys.argv[1], sys.argv[2], sys.argv[3])))
