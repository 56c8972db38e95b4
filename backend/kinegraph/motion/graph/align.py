"""Floor alignment: a rotation about the vertical axis and a translation on the floor.

Motions captured a step apart never match in camera space. Following Kovar, Gleicher and Pighin
(Motion Graphs, SIGGRAPH 2002), a target window is compared with a source window after the
rigid 2D transform (angle about the up axis, translation in the floor plane) that best maps the
target's joints onto the source's in the least-squares sense; its closed form is the weighted
2D Procrustes solution computed here. The floor-aligned DistMotion functions here prepare the
arrays and call their numba kernels in ``align_kernels``.

Convention (used by graph.json, see docs/graph-json.md): an ``Alignment`` maps a point ``x`` of the
target motion's coordinates to the source motion's coordinates as ``R @ x + t``, where ``R`` is the
right-handed rotation by ``angle`` radians about the up axis (y for Kinect camera space) and
``t = (tx, 0, tz)`` has no vertical part.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np

from kinegraph.motion.graph.align_kernels import aligned_band_kernel, aligned_kernel, aligned_pairs_kernel, aligned_rect_kernel

__all__ = ["Alignment", "fit_alignment", "aligned_dist_motion", "aligned_dist_motion_band", "alignment_from_pair"]


@dataclass(frozen=True)
class Alignment:
    """Target-to-source floor transform ``x -> R_up(angle) @ x + translation``.

    Attributes
    ----------
    angle : float
        Rotation about the up axis, radians, right-handed.
    translation : tuple of 3 float
        Metres; the up component is zero.
    up_axis : int
        Index of the vertical axis (1 = y).
    """

    angle: float
    translation: tuple[float, float, float]
    up_axis: int = 1

    @property
    def matrix(self) -> np.ndarray:
        """(4, 4) homogeneous matrix of the transform."""
        u = self.up_axis
        a, b = [(1, 2), (2, 0), (0, 1)][u]  # the floor plane axes (a, b) with a x b = up
        c, s = math.cos(self.angle), math.sin(self.angle)
        m = np.eye(4)
        m[a, a], m[a, b], m[b, a], m[b, b] = c, -s, s, c
        m[:3, 3] = self.translation
        return m

    def matrix_rows(self) -> tuple[tuple[float, ...], ...]:
        """``matrix`` as a tuple of 4 rows of Python floats (the same values, built without numpy:
        a playback model holds one per transition and is rebuilt for every trial graph)."""
        a, b = [(1, 2), (2, 0), (0, 1)][self.up_axis]
        c, s = math.cos(self.angle), math.sin(self.angle)
        m = [[1.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0], [0.0, 0.0, 0.0, 1.0]]
        m[a][a], m[a][b], m[b][a], m[b][b] = c, -s, s, c
        for i in range(3):
            m[i][3] = float(self.translation[i])
        return tuple(tuple(row) for row in m)

    def apply(self, points: np.ndarray) -> np.ndarray:
        """Transform points of shape (..., 3); returns a new float32 array."""
        m = self.matrix
        pts = np.asarray(points, dtype=np.float64)
        return (pts @ m[:3, :3].T + m[:3, 3]).astype(np.float32)

    def inverse(self) -> "Alignment":
        """The transform back from source to target coordinates."""
        m = np.linalg.inv(self.matrix)
        return Alignment(-self.angle, (float(m[0, 3]), float(m[1, 3]), float(m[2, 3])), self.up_axis)

    def to_json(self) -> dict:
        return {  # angle and translation exact (a reader rebuilds the same matrix); matrix rounded to read
            "angle": float(self.angle),
            "translation": [float(v) for v in self.translation],
            "up_axis": self.up_axis,
            "matrix": [[round(float(v), 6) for v in row] for row in self.matrix],
        }

    @classmethod
    def from_json(cls, d: dict) -> "Alignment":
        return cls(float(d["angle"]), tuple(float(v) for v in d["translation"]), int(d.get("up_axis", 1)))


def _plane(up_axis: int) -> tuple[int, int]:
    return [(1, 2), (2, 0), (0, 1)][up_axis]


def fit_alignment(source: np.ndarray, target: np.ndarray, weights: np.ndarray | None = None, *, up_axis: int = 1) -> Alignment:
    """Closed-form floor transform that maps ``target`` points onto ``source`` points.

    Parameters
    ----------
    source, target : ndarray of shape (..., 3)
        Corresponding points (e.g. the joints of two DistMotion windows, shape (2N, J, 3)).
    weights : ndarray of shape (...,), optional
        Non-negative weight per point (0 leaves a point out); uniform when omitted.
    up_axis : int
        Vertical axis (Kinect camera space: 1).

    Returns
    -------
    Alignment
        Minimises sum w ||source - (R target + t)||^2 over angle about ``up_axis`` and floor
        translation ``t`` (Kovar et al. 2002).
    """
    a = np.asarray(source, dtype=np.float64).reshape(-1, 3)
    b = np.asarray(target, dtype=np.float64).reshape(-1, 3)
    if a.shape != b.shape:
        raise ValueError(f"source and target must have the same shape, got {a.shape} and {b.shape}")
    w = np.ones(len(a)) if weights is None else np.asarray(weights, dtype=np.float64).reshape(-1)
    if w.shape != (len(a),) or (w < 0).any() or w.sum() <= 0:
        raise ValueError("weights must be non-negative, one per point, and not all zero")
    i, j = _plane(up_axis)
    w = w / w.sum()
    ma, mb = w @ a, w @ b
    ac, bc = a - ma, b - mb
    cross = float(w @ (bc[:, i] * ac[:, j] - bc[:, j] * ac[:, i]))
    dot = float(w @ (bc[:, i] * ac[:, i] + bc[:, j] * ac[:, j]))
    angle = math.atan2(cross, dot)
    c, s = math.cos(angle), math.sin(angle)
    t = np.zeros(3)
    t[i] = ma[i] - (c * mb[i] - s * mb[j])
    t[j] = ma[j] - (s * mb[i] + c * mb[j])
    return Alignment(angle, (float(t[0]), float(t[1]), float(t[2])), up_axis)


#: Rows per work item of the aligned band (the products of a lag are shared by 2N rows).
_ALIGNED_ROWS = 256


def aligned_dist_motion_band(
    A: np.ndarray,
    valid: np.ndarray | None,
    N: int,
    joint_mask: np.ndarray | None = None,
    *,
    min_lag: int,
    max_lag: int,
    up_axis: int = 1,
) -> np.ndarray:
    """Floor-aligned DistMotion of one motion against itself along the lags min_lag .. max_lag.

    The band counterpart of ``aligned_dist_motion(A, valid, A, valid, N, mask, [p], [p + lag])``
    (equal up to rounding, about 1e-12 relative): for each frame p and lag, the window at p + lag is
    mapped onto the window at p by the closed-form floor transform, then compared. Time and
    memory are linear in F (the self-loop search of motions that travel, ``loops.find_loop``).

    Parameters
    ----------
    A : ndarray of shape (F, J, 3)
    valid : ndarray of shape (F,), bool, or None (all valid)
    N : int
        Window half-width, >= 1.
    joint_mask : ndarray of shape (J,), bool, optional
        Joints that take part (default: all).
    min_lag, max_lag : int
        Lags q - p, inclusive, min_lag <= max_lag.
    up_axis : int
        Vertical axis (Kinect camera space: 1).

    Returns
    -------
    ndarray of shape (F, max_lag - min_lag + 1), float64
        ``D[p, l]`` = aligned DistMotion(p, p + min_lag + l), metres summed over joints; ``inf``
        where undefined (a window leaves the motion or holds an untracked frame). The transform
        of one entry is ``aligned_dist_motion`` of that pair.
    """
    X = np.ascontiguousarray(A, dtype=np.float64)
    if X.ndim != 3 or X.shape[2] != 3:
        raise ValueError(f"A must have shape (F, J, 3), got {X.shape}")
    F, J = X.shape[:2]
    v = np.ones(F, dtype=bool) if valid is None else np.asarray(valid, dtype=bool)
    if v.shape != (F,):
        raise ValueError(f"valid must have shape ({F},), got {v.shape}")
    mask = np.ones(J, dtype=bool) if joint_mask is None else np.ascontiguousarray(joint_mask, dtype=np.bool_)
    if mask.shape != (J,):
        raise ValueError(f"joint_mask must have shape ({J},), got {mask.shape}")
    if int(N) < 1:
        raise ValueError(f"window half-width N must be >= 1, got {N}")
    lo, hi = int(min_lag), int(max_lag)
    if lo > hi:
        raise ValueError(f"min_lag={lo} must be <= max_lag={hi}")
    out = np.empty((F, hi - lo + 1), dtype=np.float64)
    if out.size == 0:
        return out
    if not mask.any():
        out[:] = np.inf
        return out
    ia, ib = _plane(up_axis)
    iu = 3 - ia - ib
    N = int(N)
    Y = X[:, mask]
    Ci, Cj, Cu = (np.ascontiguousarray(Y[:, :, ax]) for ax in (ia, ib, iu))
    # window sums of the per-frame coordinate sums, each added up directly (no running sum drift)
    Wi, Wj = np.zeros(F), np.zeros(F)
    si, sj = Ci.sum(axis=1), Cj.sum(axis=1)
    for k in range(1 - N, N + 1):
        lo_f, hi_f = max(0, -k), min(F, F - k)
        Wi[lo_f:hi_f] += si[lo_f + k : hi_f + k]
        Wj[lo_f:hi_f] += sj[lo_f + k : hi_f + k]
    bad = np.concatenate(([0], np.cumsum(~v))).astype(np.int64)
    edges = np.arange(0, F + _ALIGNED_ROWS, _ALIGNED_ROWS).clip(max=F)
    chunks = np.ascontiguousarray(np.stack([edges[:-1], edges[1:]], axis=1)[edges[1:] > edges[:-1]], dtype=np.int64)
    with numba.parallel_chunksize(1):
        aligned_band_kernel(Ci, Cj, Cu, Wi, Wj, bad, N, lo, hi, chunks, out)
    return out


def aligned_dist_motion(
    A: np.ndarray,
    valid_a: np.ndarray,
    B: np.ndarray,
    valid_b: np.ndarray,
    N: int,
    joint_mask: np.ndarray,
    rows: np.ndarray,
    cols: np.ndarray,
    *,
    up_axis: int = 1,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """DistMotion (Eq. 2) of frame pairs after floor-aligning B's window onto A's window.

    Parameters
    ----------
    A, B : ndarray of shape (Fa, J, 3) and (Fb, J, 3)
        Joint positions of the source and target motions.
    valid_a, valid_b : ndarray of shape (Fa,) and (Fb,), bool
        Frames with a skeleton; windows containing another frame are undefined (+inf).
    N : int
        Window half-width.
    joint_mask : ndarray of shape (J,), bool
        Joints that take part.
    rows, cols : ndarray of int
        Source frames p and target frames q to evaluate.

    Returns
    -------
    D : ndarray of shape (len(rows), len(cols)), float64
        Aligned DistMotion, metres summed over joints; +inf where undefined.
    T : ndarray of shape (len(rows), len(cols), 3), float64
        Per pair (angle, translation along the first floor axis, along the second): the
        transform of ``fit_alignment`` for that pair's windows.
    planes : tuple of 2 int
        The floor axes the translations refer to (``(2, 0)`` for y up: z then x).
    """
    ia, ib = _plane(up_axis)
    rows = np.ascontiguousarray(rows, dtype=np.int64)
    cols = np.ascontiguousarray(cols, dtype=np.int64)
    out = np.full((len(rows), len(cols)), np.inf)
    ang = np.zeros_like(out)
    t1 = np.zeros_like(out)
    t2 = np.zeros_like(out)
    aligned_kernel(
        np.ascontiguousarray(A, dtype=np.float64), np.ascontiguousarray(valid_a, dtype=np.bool_),
        np.ascontiguousarray(B, dtype=np.float64), np.ascontiguousarray(valid_b, dtype=np.bool_),
        int(N), np.ascontiguousarray(joint_mask, dtype=np.bool_), rows, cols, ia, ib, out, ang, t1, t2,
    )
    return out, np.stack([ang, t1, t2], axis=-1), (ia, ib)


def alignment_from_pair(T: np.ndarray, planes: tuple[int, int], up_axis: int = 1) -> Alignment:
    """The ``Alignment`` of one entry of ``aligned_dist_motion``'s T."""
    t = [0.0, 0.0, 0.0]
    t[planes[0]] = float(T[1])
    t[planes[1]] = float(T[2])
    return Alignment(float(T[0]), (t[0], t[1], t[2]), up_axis)


def _window_sums(C: np.ndarray, N: int) -> np.ndarray:
    """Per frame f: the sum of C's rows f + 1 - N .. f + N (frames outside count as 0)."""
    F = len(C)
    s = C.sum(axis=1)
    W = np.zeros(F)
    for k in range(1 - N, N + 1):
        lo_f, hi_f = max(0, -k), min(F, F - k)
        if hi_f > lo_f:  # a shift of N or more frames past a short motion's end adds nothing
            W[lo_f:hi_f] += s[lo_f + k : hi_f + k]
    return W


#: A cycle through the 20 Kinect v1 joints that alternates between far-apart body parts (head,
#: feet, hands, knees, elbows, hips, shoulders): each joint is in two of its 20 pairs, so the shape
#: bound is half the sum over them, as tight on average as the bound over all 190 pairs (each
#: joint in 19) at a tenth of the work.
_SHAPE_CYCLE = (3, 15, 11, 13, 9, 19, 7, 17, 5, 0, 10, 14, 6, 18, 2, 12, 8, 16, 4, 1)


def _shape_pairs(mask: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
    """Joint pairs for the shape bound among the joints used (indices into the used joints), and
    1 / c with c the most pairs any joint is in."""
    used = np.flatnonzero(mask)
    J = len(used)
    if J < 2:
        return np.zeros(0, np.int64), np.zeros(0, np.int64), 0.0
    pos = {int(j): i for i, j in enumerate(used)}
    order = [pos[j] for j in _SHAPE_CYCLE if j in pos] if len(mask) == 20 else []
    order += [i for i in range(J) if i not in order]  # other joint sets: their own order
    if J == 2:
        return np.array([order[0]]), np.array([order[1]]), 1.0
    jj = np.array(order)
    return jj, np.roll(jj, -1), 0.5


def aligned_dist_motion_bounded(
    A: np.ndarray,
    valid_a: np.ndarray,
    B: np.ndarray,
    valid_b: np.ndarray,
    N: int,
    joint_mask: np.ndarray,
    rows: tuple[int, int],
    cols: tuple[int, int],
    *,
    limit: float = np.inf,
    bound: bool = False,
    up_axis: int = 1,
) -> tuple[np.ndarray, np.ndarray | None]:
    """``aligned_dist_motion`` over the frame ranges rows x cols, skipping pairs above ``limit``.

    Parameters
    ----------
    A, valid_a, B, valid_b, N, joint_mask, up_axis
        As for ``aligned_dist_motion``.
    rows, cols : (int, int)
        Inclusive ranges of source frames p and target frames q.
    limit : float
        Pairs whose lower bound (vertical part, body shape; see ``align_kernels``) exceeds this, metres
        summed over joints, and pairs found above it while summing, are not evaluated: D is +inf
        there (their value is above ``limit``).
    bound : bool
        Also return the lower bound of every pair.

    Returns
    -------
    D : ndarray of shape (R, C), float64
        Aligned DistMotion where at most ``limit`` (equal to ``aligned_dist_motion`` up to
        rounding), +inf elsewhere (undefined windows included). The transform of an entry is
        ``aligned_dist_motion`` of that pair.
    LB : ndarray of shape (R, C), float64, or None
        With ``bound``: the lower bound of every pair (+inf where undefined); D >= LB.
    """
    ia, ib = _plane(up_axis)
    iu = 3 - ia - ib
    (r0, r1), (c0, c1) = (int(rows[0]), int(rows[1])), (int(cols[0]), int(cols[1]))
    R, C = max(0, r1 - r0 + 1), max(0, c1 - c0 + 1)
    D = np.empty((R, C))
    LB = np.empty((R, C)) if bound else np.empty((1, 1))
    mask = np.asarray(joint_mask, dtype=bool)
    if not (R and C and mask.any()):
        D[:] = np.inf
        LB[:] = np.inf
        return D, (LB if bound else None)
    # only the frames the windows of these ranges read: indices shift by a0 and b0
    a0, a1 = max(0, r0 + 1 - N), min(len(A), r1 + N + 1)
    b0, b1 = max(0, c0 + 1 - N), min(len(B), c1 + N + 1)
    if a1 <= a0 or b1 <= b0:
        D[:] = np.inf
        LB[:] = np.inf
        return D, (LB if bound else None)
    X = np.asarray(A[a0:a1], dtype=np.float64)[:, mask]
    Y = np.asarray(B[b0:b1], dtype=np.float64)[:, mask]
    valid_a, valid_b = valid_a[a0:a1], valid_b[b0:b1]
    r0, r1, c0, c1 = r0 - a0, r1 - a0, c0 - b0, c1 - b0
    Ai, Aj, Au = (np.ascontiguousarray(X[:, :, ax]) for ax in (ia, ib, iu))
    Bi, Bj, Bu = (np.ascontiguousarray(Y[:, :, ax]) for ax in (ia, ib, iu))
    jj, kk, inv_c = _shape_pairs(mask)
    SA = np.ascontiguousarray(np.linalg.norm(X[:, jj] - X[:, kk], axis=2))
    SB = np.ascontiguousarray(np.linalg.norm(Y[:, jj] - Y[:, kk], axis=2))
    badA = np.concatenate(([0], np.cumsum(~np.asarray(valid_a, dtype=bool)))).astype(np.int64)
    badB = np.concatenate(([0], np.cumsum(~np.asarray(valid_b, dtype=bool)))).astype(np.int64)
    aligned_rect_kernel(Ai, Aj, Au, Bi, Bj, Bu, SA, SB, inv_c, _window_sums(Ai, N), _window_sums(Aj, N), _window_sums(Bi, N),
                         _window_sums(Bj, N), badA, badB, int(N), r0, r1, c0, c1, float(limit), D, LB, bool(bound))
    return D, (LB if bound else None)


def pair_alignment(A: np.ndarray, valid_a: np.ndarray, B: np.ndarray, valid_b: np.ndarray, N: int, joint_mask: np.ndarray,
                   p: int, q: int, *, up_axis: int = 1) -> tuple[float, Alignment | None]:
    """Aligned DistMotion of one frame pair and its floor transform (+inf, None where undefined)."""
    # only the two windows: slices of the motions, so nothing is copied but 2N frames
    a0, b0 = max(0, p + 1 - N), max(0, q + 1 - N)
    D, T, planes = aligned_dist_motion(A[a0 : p + N + 1], valid_a[a0 : p + N + 1], B[b0 : q + N + 1], valid_b[b0 : q + N + 1], N,
                                       joint_mask, np.array([p - a0]), np.array([q - b0]), up_axis=up_axis)
    if not np.isfinite(D[0, 0]):
        return np.inf, None
    return float(D[0, 0]), alignment_from_pair(T[0, 0], planes, up_axis)


def aligned_dist_motion_pairs(A: np.ndarray, B: np.ndarray, N: int, joint_mask: np.ndarray, P: np.ndarray, Q: np.ndarray,
                              *, up_axis: int = 1) -> np.ndarray:
    """Aligned DistMotion of the frame pairs (P[k], Q[k]) (float64, metres summed over joints).

    The caller makes sure every window lies inside the motions and holds tracked frames only
    (e.g. the pairs with a finite bound from ``aligned_dist_motion_bounded``).
    """
    ia, ib = _plane(up_axis)
    iu = 3 - ia - ib
    mask = np.asarray(joint_mask, dtype=bool)
    X = np.asarray(A, dtype=np.float64)[:, mask]
    Y = np.asarray(B, dtype=np.float64)[:, mask]
    out = np.empty(len(P))
    aligned_pairs_kernel(*(np.ascontiguousarray(X[:, :, ax]) for ax in (ia, ib, iu)),
                          *(np.ascontiguousarray(Y[:, :, ax]) for ax in (ia, ib, iu)), int(N),
                          np.ascontiguousarray(P, dtype=np.int64), np.ascontiguousarray(Q, dtype=np.int64), out)
    return out
