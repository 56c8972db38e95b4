"""Resampling a motion onto a uniform time grid, so motions of different rates share one.

MSR Action3D runs at 15 fps and CMU BVH at 120 Hz; the motion graph compares frames, so every
motion of an animation is brought to the graph's rate first.
"""

from __future__ import annotations

import numpy as np

from kinegraph.motion.types import Motion


def resample(motion: Motion, fps: float) -> Motion:
    """The motion sampled every ``1 / fps`` seconds by linear interpolation in time.

    The grid starts at the first timestamp and ends at the last one (within 1 µs of rounding).  Each new
    frame lies between two source frames (by ``timestamps_us``, which keep their jitter):

    - joints are interpolated linearly between them;
    - it is valid only if both are valid (only the one it coincides with, when it falls
      exactly on a source frame); invalid frames have zero joints and confidence 0;
    - ``joint_conf`` is the minimum of the two;
    - its cloud (and colours), if any, is the nearest source frame's, copied.

    ``meta["original_fps"]`` records the rate before the first resampling.  The input is not
    changed.

    Parameters
    ----------
    motion : Motion
        F source frames.
    fps : float
        Target rate (Hz), in (0, 1000].

    Returns
    -------
    Motion
        F' = floor((t[-1] - t[0]) * fps / 1e6) + 1 frames at ``fps``.
    """
    if isinstance(fps, bool) or not isinstance(fps, (int, float, np.integer, np.floating)):
        raise TypeError(f"fps must be a number, got {type(fps).__name__}")
    if not (np.isfinite(fps) and 0 < fps <= 1000):
        raise ValueError(f"fps must be in (0, 1000], got {fps}")
    i, j_next, w, t_new = _grid(motion, fps)
    uses_a = w < 1.0
    uses_b = w > 0.0
    valid = (~uses_a | motion.valid[i]) & (~uses_b | motion.valid[j_next])
    ca = np.where(uses_a[:, None], motion.joint_conf[i], 255)
    cb = np.where(uses_b[:, None], motion.joint_conf[j_next], 255)
    conf = np.minimum(ca, cb).astype(np.uint8)
    joints = (1.0 - w)[:, None, None] * motion.joints[i].astype(np.float64) + w[:, None, None] * motion.joints[j_next].astype(np.float64)
    joints = np.where(valid[:, None, None], joints, 0.0).astype(np.float32)
    conf[~valid] = 0
    changes: dict = {}
    if motion.points is not None:
        changes.update(frames_cloud(motion, np.where(w <= 0.5, i, j_next)))
    meta = {**motion.meta, "original_fps": motion.meta.get("original_fps", motion.fps)}
    out = motion.replace(
        fps=float(fps),
        timestamps_us=np.round(t_new).astype(np.int64),
        joints=joints,
        joint_conf=conf,
        valid=valid,
        meta=meta,
        **changes,
    )
    out.validate()
    return out


def _grid(motion: Motion, fps: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The new frames' source frames ``i`` and ``i + 1``, weight ``w`` of the second, and times."""
    t = motion.timestamps_us.astype(np.float64)
    F = motion.n_frames
    step = 1e6 / float(fps)
    # timestamps are whole microseconds: a grid point within 1 µs past the end still counts
    n = int(np.floor((t[-1] - t[0] + 1.0) / step)) + 1
    t_new = t[0] + np.arange(n) * step
    if F == 1:
        i = np.zeros(n, dtype=np.int64)
        w = np.zeros(n)
        j_next = i
    else:
        i = np.clip(np.searchsorted(t, t_new, side="right") - 1, 0, F - 2)
        j_next = i + 1
        dt = t[j_next] - t[i]
        w = np.where(dt > 0, (t_new - t[i]) / np.where(dt > 0, dt, 1.0), 0.0)
        w = np.clip(w, 0.0, 1.0)
    return i, j_next, w, t_new


def nearest_frames(motion: Motion, fps: float) -> np.ndarray:
    """(F',) int64: the source frame whose cloud each frame of ``resample(motion, fps)`` shows."""
    i, j_next, w, _t = _grid(motion, fps)
    return np.where(w <= 0.5, i, j_next).astype(np.int64)


def frames_cloud(motion: Motion, frames: np.ndarray) -> dict[str, np.ndarray]:
    """The cloud of a motion made of source frames ``frames`` (copied): ``points``,
    ``point_offsets`` and, with colours, ``colors`` (the ``Motion.replace`` arguments)."""
    offsets = motion.point_offsets
    counts = np.diff(offsets)[frames]
    new_offsets = np.zeros(len(frames) + 1, dtype=np.int64)
    np.cumsum(counts, out=new_offsets[1:])
    take = np.repeat(offsets[frames] - new_offsets[:-1], counts) + np.arange(new_offsets[-1])
    out = {"points": motion.points[take], "point_offsets": new_offsets}
    if motion.colors is not None:
        out["colors"] = motion.colors[take]
    return out
