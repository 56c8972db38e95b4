"""Quality figures of the skeleton graph (DESIGN.md section 5), measured instead of asked.

- **seam jerk**: the peak joint acceleration across a junction, relative to the 95th percentile
  of the per-frame peak joint acceleration inside the captured motions (1.0 = as smooth as the
  capture itself), before splicing (captured frames butted together) and after (spliced frames).
- **switch latency**: from a tap at a uniformly random moment of the current motion's idle
  playing to the first frame of the wanted motion, and to the first frame of its loop, by the
  playback model's routes (``playback.py``: the same rules as the player); median and worst over
  taps, seconds, per ordered pair.
- **reachability**: share of ordered motion pairs connected by some path (see ``health``).

Accelerations are second differences of joint positions between shown frames (metres per
frame squared, times fps^2 to give m/s^2); the ratio does not depend on the unit.
"""

from __future__ import annotations

import math

import numpy as np

from kinegraph.motion.graph.playback import PlaybackModel
from kinegraph.motion.graph.splice import Splice

__all__ = ["peak_accel", "accel_reference", "seam_jerk", "seam_jerk_after", "switch_latency"]


def peak_accel(seq: np.ndarray, joint_mask: np.ndarray | None = None) -> np.ndarray:
    """Per-frame peak joint acceleration of a shown sequence.

    Parameters
    ----------
    seq : ndarray of shape (T, J, 3)
    joint_mask : ndarray of shape (J,), bool, optional

    Returns
    -------
    ndarray of shape (T - 2,)
        max_k ||x_{t+1} - 2 x_t + x_{t-1}|| for t = 1 .. T-2 (metres per frame squared).
    """
    X = np.asarray(seq, dtype=np.float64)
    if joint_mask is not None:
        X = X[:, np.asarray(joint_mask, dtype=bool)]
    if len(X) < 3:
        return np.zeros(0)
    if X.shape[1] == 0:
        return np.zeros(len(X) - 2)
    a = X[2:] - 2 * X[1:-1] + X[:-2]
    return np.linalg.norm(a, axis=2).max(axis=1)


def accel_reference(joints: list[np.ndarray], valid: list[np.ndarray], joint_masks: np.ndarray | None = None) -> float:
    """95th percentile of the per-frame peak joint acceleration inside the motions.

    Only frames whose two neighbours are valid count. Returns metres per frame squared (0 when no
    frame qualifies).
    """
    vals = []
    for i, (X, v) in enumerate(zip(joints, valid)):
        if len(X) < 3:
            continue
        m = None if joint_masks is None else joint_masks[i]
        a = peak_accel(X, m)
        ok = v[2:] & v[1:-1] & v[:-2]
        vals.append(a[ok])
    allv = np.concatenate(vals) if vals else np.zeros(0)
    return float(np.percentile(allv, 95)) if allv.size else 0.0


def junction_sequence(A: np.ndarray, B: np.ndarray, p: int, q1: int, n: int, splice: Splice | None) -> np.ndarray | None:
    """The shown frames around a junction, in the source's coordinates.

    A[p-n-1 .. p] then B[q1 .. q1+n+1], with the spliced frames in place when ``splice`` is given;
    B's frames are floor-aligned by the splice's alignment. None when a frame is missing.

    Returns
    -------
    ndarray of shape (2n + 4, J, 3) or None
    """
    if p - n - 1 < 0 or q1 + n + 1 >= len(B) or p >= len(A) or q1 < 0:
        return None
    a = np.asarray(A[p - n - 1 : p + 1], dtype=np.float64).copy()
    b = np.asarray(B[q1 : q1 + n + 2], dtype=np.float64).copy()
    if splice is not None and splice.n:
        a[-splice.n :] = splice.joints[: splice.n]
        b[: splice.n] = splice.joints[splice.n :]
    if splice is not None and splice.alignment is not None:
        b = splice.alignment.apply(b).astype(np.float64)
    return np.concatenate([a, b], axis=0)


def seam_jerk(A: np.ndarray, B: np.ndarray, splice: Splice, reference: float, joint_mask: np.ndarray | None = None) -> tuple[float, float]:
    """Seam jerk of one junction before and after splicing.

    Parameters
    ----------
    A, B : ndarray of shape (Fa, J, 3), (Fb, J, 3)
        Source and target joints (B is A for a loop).
    splice : Splice
        The junction (its frames and alignment).
    reference : float
        ``accel_reference`` of the motions.
    joint_mask : ndarray of shape (J,), bool, optional

    Returns
    -------
    (before, after) : floats; NaN when a frame is missing or the reference is 0
    """
    n = splice.n
    p, q1 = splice.from_frame, splice.to_frame
    raw = junction_sequence(A, B, p, q1, n, None)
    if raw is None or reference <= 0:
        return math.nan, math.nan
    if splice.alignment is not None:
        raw_b = splice.alignment.apply(raw[n + 2 :])
        raw = np.concatenate([raw[: n + 2], raw_b], axis=0)
    new = junction_sequence(A, B, p, q1, n, splice)
    before = float(peak_accel(raw, joint_mask).max()) / reference
    after = float(peak_accel(new, joint_mask).max()) / reference
    return before, after


def seam_jerk_after(A: np.ndarray, B: np.ndarray, splice: Splice, reference: float, joint_mask: np.ndarray | None = None) -> float:
    """``seam_jerk(...)[1]`` alone (the junction as shown after splicing; NaN where that is),
    without the raw junction: the seam checks of the searches ask only for this."""
    new = junction_sequence(A, B, splice.from_frame, splice.to_frame, splice.n, splice)
    if new is None or reference <= 0:  # junction_sequence is None for the raw junction exactly when for this one
        return math.nan
    return float(peak_accel(new, joint_mask).max()) / reference


def switch_latency(model: PlaybackModel, fps: float) -> dict[tuple[int, int], dict]:
    """Switch latency per ordered pair of motions (``PlaybackModel.latency``, seconds).

    From a request made at a uniformly random moment of the source's idle playing (one pass of
    its loop, or its frames lo..hi without a loop) until the first frame of the target
    (``median_s``, ``worst_s``) and until the first frame of its loop (``loop_median_s``,
    ``loop_worst_s``; None without a loop), over the moments from which the target can be reached
    (``reachable_share``); ``direct`` when a transition joins the pair, ``via`` the motions the
    median moment's route passes through.
    """
    return model.latency(fps)
