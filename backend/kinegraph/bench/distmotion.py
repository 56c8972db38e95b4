"""DistMotion of all frame pairs of paper-4 (3,600 frames) against the numpy reference.

Workload: four synthetic exercises (``motion.synthetic``) x 900 frames x 20 joints,
concatenated, N = 5 (the graph's default window).  The fast kernel (``dist_motion``, numba, all
threads) and the plain numpy reference (``dist_motion_reference``: per window offset, all-pairs
DistPose of the shifted frames in row blocks) run in the same process on the same input.  A second numpy figure, ``pose_once_s``,
is the strongest numpy form we know (all-pairs DistPose once, then 2N shifted sums), so the
speed-up is shown against it too.  Also measured: the self-loop search of an hour (108,000
frames x 300 lags) with ``dist_motion_band`` and ``local_minima_band``.

Figures
-------
frames, N            the all-pairs workload
compile_s            first call on a tiny input (numba JIT compile, or its on-disk cache load)
fast_s               dist_motion, all pairs, threads = numba default (2 here); median of 3 runs
fast_1t_s            the same on one thread (median of 3)
ref_s                dist_motion_reference, same input (one run)
speedup              ref_s / fast_s
fast_cpu_s, ref_cpu_s  process CPU time (all threads) per fast run and for the reference; on a
                     machine shared with other work wall times swing, CPU times much less
pose_once_s          numpy: DistPose once + shifted sums (not Eq. 2 literally, but equal)
speedup_vs_pose_once pose_once_s / fast_s
max_abs_err          max |fast - ref| over defined pairs (metres); max_rel_err relative to ref
fast_peak_mb         peak numpy memory of the fast all-pairs call (its output alone: 52 MB)
band_frames, band_lags, band_s, band_pairs_per_s   dist_motion_band of the hour workload
band_peak_mb         peak numpy memory of that call (its output alone: 130 MB)
hour_minima_s        local_minima_band over the same hour and lags (chunked; includes the band)
hour_minima_peak_mb  its peak numpy memory (bounded by the chunk, not by the hour)
peak_rss_mb          peak RSS of the whole benchmark process
"""

from __future__ import annotations

import resource
import time
import tracemalloc

import numba
import numpy as np

from kinegraph.motion.graph.distance import dist_motion, dist_motion_band
from kinegraph.motion.graph.distance_inputs import window_valid
from kinegraph.motion.graph.distance_minima import local_minima_band
from kinegraph.motion.graph.distance_reference import add_pose_distances, dist_motion_reference
from kinegraph.motion.synth.synthetic import SYNTHETIC_KINDS, synthetic_motion

DESCRIPTION = "DistMotion all pairs of 3,600 frames: numba kernel vs numpy reference; hour band throughput"

#: window half-width N of the benchmark (the graph's default, params.window)
BENCH_N = 5
#: joints per frame (Kinect v1)
BENCH_J = 20


def _rss_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def _median_time(fn, *args, repeat: int = 3, **kwargs) -> float:
    """Median wall time of ``repeat`` calls (the fast kernels are short; the machine is shared)."""
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        fn(*args, **kwargs)
        times.append(time.perf_counter() - t)
    return float(np.median(times))


def _timed_peak(fn, *args, **kwargs):
    """(result, seconds, peak MB of numpy allocations during the call).

    tracemalloc sees numpy's arrays (outputs, prepared copies); the kernels' numba scratch
    (ring buffers of 2N+1 DistPose rows per work item) is not seen and is below 2 MB here.
    """
    tracemalloc.start()
    try:
        t = time.perf_counter()
        out = fn(*args, **kwargs)
        dt = time.perf_counter() - t
        peak = tracemalloc.get_traced_memory()[1] / 2**20
    finally:
        tracemalloc.stop()
    return out, dt, peak


def _paper4_joints(frames: int) -> np.ndarray:
    """Four synthetic 900-frame exercises, the first ``frames`` of each, concatenated:
    (4 * frames, 20, 3) float32."""
    kinds = SYNTHETIC_KINDS[:4]
    return np.concatenate([synthetic_motion(k, frames=900, seed=i).joints[:frames] for i, k in enumerate(kinds)])


def _random_walk(frames: int, seed: int) -> np.ndarray:
    """A seeded random walk of 20 joints, (frames, 20, 3) float32 (an hour: timing only)."""
    rng = np.random.default_rng(seed)
    base = rng.normal(scale=0.3, size=(1, BENCH_J, 3)) + np.array([0.0, 0.0, 2.5])
    steps = rng.normal(scale=0.01, size=(frames, BENCH_J, 3)).astype(np.float32)
    return (base + np.cumsum(steps, axis=0)).astype(np.float32)


def _pose_once(X: np.ndarray, valid: np.ndarray, N: int, rows: int = 16) -> np.ndarray:
    """Numpy DistMotion by computing all-pairs DistPose once, then summing 2N shifted copies."""
    F, J, _ = X.shape
    T = X.astype(np.float64).transpose(1, 2, 0).copy()  # (J, 3, F)
    P = np.empty((F, F))
    d = np.empty((rows, F))
    sq = np.empty((rows, F))
    for s in range(0, F, rows):
        n = min(rows, F - s)
        blk = P[s : s + n]
        blk[:] = 0.0
        add_pose_distances(blk, T, T, s, d[:n], sq[:n])
    lo, hi = N - 1, F - N  # rows/cols p with a window inside the motion
    acc = np.zeros((hi - lo, hi - lo))
    for i in range(1 - N, N + 1):
        acc += P[lo + i : hi + i, lo + i : hi + i]
    out = np.full((F, F), np.inf)
    w = window_valid(valid, N)
    out[lo:hi, lo:hi] = acc / (2 * N)
    out[~w, :] = np.inf
    out[:, ~w] = np.inf
    return out


def run(quick: bool = False) -> dict:
    """Measure and return the figures listed in the module docstring."""
    frames = 225 if quick else 900
    hour_frames, hour_lags = (10_800, 300) if quick else (108_000, 300)
    N = BENCH_N
    X = _paper4_joints(frames)
    valid = np.ones(X.shape[0], dtype=bool)
    F = X.shape[0]

    t = time.perf_counter()
    tiny = X[:40]
    dist_motion(tiny, None, tiny, None, 2)
    dist_motion_band(tiny, None, 2, min_lag=1, max_lag=5)
    local_minima_band(tiny, None, 2, min_lag=1, max_lag=5, radius=2)
    compile_s = time.perf_counter() - t

    D, _, fast_peak = _timed_peak(dist_motion, X, valid, X, valid, N)
    c = time.process_time()
    fast_s = _median_time(dist_motion, X, valid, X, valid, N)
    fast_cpu_s = (time.process_time() - c) / 3

    XH = _random_walk(hour_frames, seed=1)
    band, band_s, band_peak = _timed_peak(dist_motion_band, XH, None, N, min_lag=1, max_lag=hour_lags)
    del band
    _, hour_minima_s, minima_peak = _timed_peak(
        local_minima_band, XH, None, N, min_lag=1, max_lag=hour_lags, radius=N
    )

    threads = numba.get_num_threads()
    numba.set_num_threads(1)
    try:
        fast_1t_s = _median_time(dist_motion, X, valid, X, valid, N)
    finally:
        numba.set_num_threads(threads)

    t, c = time.perf_counter(), time.process_time()
    R = dist_motion_reference(X, valid, X, valid, N)
    ref_s, ref_cpu_s = time.perf_counter() - t, time.process_time() - c

    t = time.perf_counter()
    R2 = _pose_once(X, valid, N)
    pose_once_s = time.perf_counter() - t

    fin = np.isfinite(R)
    if not (np.array_equal(fin, np.isfinite(D)) and np.array_equal(fin, np.isfinite(R2))):
        raise RuntimeError("fast kernel and reference disagree on which pairs are defined")
    err = np.abs(D[fin].astype(np.float64) - R[fin])
    max_abs_err = float(err.max())
    max_rel_err = float((err / np.maximum(R[fin], 1e-12)).max())
    del D, R, R2, err, fin

    return {
        "frames": F,
        "N": N,
        "joints": X.shape[1],
        "threads": threads,
        "compile_s": compile_s,
        "fast_s": fast_s,
        "fast_1t_s": fast_1t_s,
        "ref_s": ref_s,
        "speedup": ref_s / fast_s,
        "fast_cpu_s": fast_cpu_s,
        "ref_cpu_s": ref_cpu_s,
        "pose_once_s": pose_once_s,
        "speedup_vs_pose_once": pose_once_s / fast_s,
        "max_abs_err": max_abs_err,
        "max_rel_err": max_rel_err,
        "fast_peak_mb": fast_peak,
        "band_frames": hour_frames,
        "band_lags": hour_lags,
        "band_s": band_s,
        "band_pairs_per_s": hour_frames * hour_lags / band_s,
        "band_peak_mb": band_peak,
        "hour_minima_s": hour_minima_s,
        "hour_minima_peak_mb": minima_peak,
        "peak_rss_mb": _rss_mb(),
    }
