"""Cloud/skeleton fit error and exemplar repair (DESIGN.md section 4.6, the paper's 4.4).

Kinect estimates the skeleton from the depth cloud, so the two disagree, sometimes badly.

* **Fit error** of a frame: the mean, over its cloud points, of the distance from each point to
  the nearest joint of the frame's skeleton (the paper), or optionally to the nearest bone
  segment (``distance="bone"``: limbs are segments, not beads, so a correct skeleton scores
  lower and a wrong one stands out more).
* **Repair**: frames whose fit error exceeds the threshold (0.1 m) are suspect; each suspect
  skeleton is replaced by the exemplar, among all skeletons of all motions, that fits the
  frame's cloud best; frames still above the threshold are excluded from loop and transition
  candidates.

Speed. Every distance runs in numba kernels, parallel over frames (or frame/exemplar pairs).
The fit error of a frame is estimated on at most ``fit_points`` points taken at an even stride
through the cloud (depth clouds are stored in raster order, so a stride is an even spatial
sample); at the default 4,096 of 20,000 points the mean moves by about a millimetre, far below
the 0.1 m threshold. Exemplar search is coarse-to-fine: ``coarse_points`` random points rank
every exemplar, then the best ``fine_candidates`` are scored like the fit error itself.
Set ``fit_points=0`` for the exact mean over every point.

The coarse ranking finds the best ``fine_candidates`` exactly without scoring every exemplar:
exemplars are grouped by pose (``_ExemplarIndex``: members within ``CLUSTER_RADIUS`` of a
leader, leaders within ``TOP_RADIUS`` of a top leader, by the largest joint displacement), and
as a point's distance to a skeleton moves by at most that displacement when the skeleton does,
a cluster whose leader already scores worse than the best found by more than its radius holds
no better exemplar (``_coarse_topk_kernel``).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numba
import numpy as np

from kinegraph.motion.joints import KINECT_V1_BONES
from kinegraph.motion.params import DISTANCES, RepairParams
from kinegraph.motion.clouds.streamed import release
from kinegraph.motion.types import Motion

__all__ = [
    "RepairParams",
    "MotionRepair",
    "RepairReport",
    "fit_errors",
    "fit_error_pairs",
    "fit_error_to_skeletons",
    "repair_motions",
    "bones_for",
]



@dataclass(frozen=True, eq=False)
class MotionRepair:
    """What repair did to one motion.

    Attributes
    ----------
    fit_before, fit_after : ndarray of shape (F,), float64
        Fit error (m) of each frame with its captured / repaired skeleton; NaN where the frame
        has no skeleton or no cloud points.
    replaced : ndarray of shape (F,), bool
        The skeleton was replaced by an exemplar.
    excluded : ndarray of shape (F,), bool
        Still above the threshold after repair: not a loop/transition candidate.
    exemplar : ndarray of shape (F, 2), int64
        (motion index, frame) of the exemplar used, -1 where not replaced.
    threshold : float or ndarray of shape (F,)
        Fit error (m) above which this motion's frames were suspect / excluded (per frame with a
        running-median relative threshold).
    interpolated : ndarray of shape (F,), bool, optional
        Replaced by the interpolation of good neighbours (``temporal_gap``) instead of an exemplar.
    """

    name: str
    fit_before: np.ndarray
    fit_after: np.ndarray
    replaced: np.ndarray
    excluded: np.ndarray
    exemplar: np.ndarray
    threshold: float | np.ndarray
    interpolated: np.ndarray | None = None

    @property
    def suspect(self) -> np.ndarray:
        """(F,) bool: frames above the threshold before repair."""
        return np.nan_to_num(self.fit_before, nan=0.0) > self.threshold

    def shares(self) -> dict[str, float]:
        """Shares of measured frames: suspect, replaced, excluded, and mean fit before/after."""
        measured = np.isfinite(self.fit_before)
        n = max(int(measured.sum()), 1)
        return {
            "frames": int(measured.sum()),
            "threshold": float(np.nanmedian(self.threshold)) if np.ndim(self.threshold) else float(self.threshold),
            "suspect_share": float(self.suspect[measured].sum() / n),
            "replaced_share": float(self.replaced[measured].sum() / n),
            "excluded_share": float(self.excluded[measured].sum() / n),
            "fit_before_mean": float(np.nanmean(self.fit_before)) if measured.any() else float("nan"),
            "fit_after_mean": float(np.nanmean(self.fit_after)) if measured.any() else float("nan"),
        }


@dataclass(frozen=True, eq=False)
class RepairReport:
    """Per-motion repair results (list aligned with the input motions; None = no cloud)."""

    params: RepairParams
    motions: list[MotionRepair | None] = field(default_factory=list)

    def suspect(self, i: int) -> np.ndarray:
        """(F,) bool: frames of motion ``i`` above the threshold before repair."""
        r = self.motions[i]
        if r is None:
            raise ValueError(f"motion {i} has no cloud, so it has no fit errors")
        return r.suspect

    def excluded_mask(self, i: int, n_frames: int) -> np.ndarray:
        """(F,) bool exclusion mask of motion ``i`` (all False for motions without a cloud)."""
        r = self.motions[i]
        return np.zeros(n_frames, dtype=bool) if r is None else r.excluded.copy()

    def summary(self) -> dict[str, float]:
        """Shares over all frames of all motions with clouds."""
        done = [r for r in self.motions if r is not None]
        if not done:
            return {"frames": 0}
        fb = np.concatenate([r.fit_before for r in done])
        fa = np.concatenate([r.fit_after for r in done])
        sus = np.concatenate([r.suspect for r in done])
        rep = np.concatenate([r.replaced for r in done])
        exc = np.concatenate([r.excluded for r in done])
        measured = np.isfinite(fb)
        n = max(int(measured.sum()), 1)
        return {
            "frames": int(measured.sum()),
            "suspect_share": float(sus[measured].sum() / n),
            "replaced_share": float(rep[measured].sum() / n),
            "excluded_share": float(exc[measured].sum() / n),
            "fit_before_mean": float(np.nanmean(fb)) if measured.any() else float("nan"),
            "fit_after_mean": float(np.nanmean(fa)) if measured.any() else float("nan"),
        }

    def to_json(self) -> dict:
        """JSON-ready summary (per motion shares; no per-frame arrays)."""
        out = {"summary": self.summary(), "motions": []}
        for r in self.motions:
            out["motions"].append(None if r is None else {"name": r.name, **r.shares()})
        return out


# ---------------------------------------------------------------------------------- kernels
@numba.njit(cache=True, nogil=True)
def _prims(sk, jmask, bones, use_bones, sx, sy, sz, out):
    """Fill out (K, 7) with the skeleton's usable primitives, shifted by (sx, sy, sz).

    Row: start a (3), direction u = b - a (3), 1 / |u|^2 (0 for a joint: a point primitive).
    Returns K.
    """
    n = 0
    if use_bones:
        for k in range(bones.shape[0]):
            a = bones[k, 0]
            c = bones[k, 1]
            if jmask[a] and jmask[c]:
                ux = sk[c, 0] - sk[a, 0]
                uy = sk[c, 1] - sk[a, 1]
                uz = sk[c, 2] - sk[a, 2]
                uu = ux * ux + uy * uy + uz * uz
                out[n, 0] = sk[a, 0] + sx
                out[n, 1] = sk[a, 1] + sy
                out[n, 2] = sk[a, 2] + sz
                out[n, 3] = ux
                out[n, 4] = uy
                out[n, 5] = uz
                out[n, 6] = 1.0 / uu if uu > 0 else 0.0
                n += 1
    else:
        for j in range(sk.shape[0]):
            if jmask[j]:
                out[n, 0] = sk[j, 0] + sx
                out[n, 1] = sk[j, 1] + sy
                out[n, 2] = sk[j, 2] + sz
                out[n, 3] = 0.0
                out[n, 4] = 0.0
                out[n, 5] = 0.0
                out[n, 6] = 0.0
                n += 1
    return n


_BLOCK = 256


@numba.njit(cache=True, nogil=True, fastmath=True)
def _mean_dist(pts, idx0, idx1, step, prim, K, use_bones):
    """Mean distance of pts[idx0:idx1:step] to the nearest of K primitives (``_prims``).

    Points are gathered in blocks of ``_BLOCK`` into separate x, y, z buffers so the inner loop
    over points vectorises (SIMD) for each primitive.
    """
    if K == 0:
        return np.nan
    bx = np.empty(_BLOCK, dtype=np.float32)
    by = np.empty(_BLOCK, dtype=np.float32)
    bz = np.empty(_BLOCK, dtype=np.float32)
    best = np.empty(_BLOCK, dtype=np.float32)
    acc = 0.0
    n = 0
    i = idx0
    while i < idx1:
        m = 0
        while m < _BLOCK and i < idx1:
            bx[m] = pts[i, 0]
            by[m] = pts[i, 1]
            bz[m] = pts[i, 2]
            best[m] = 1e30
            m += 1
            i += step
        for k in range(K):
            ax, ay, az = prim[k, 0], prim[k, 1], prim[k, 2]
            if use_bones:
                ux, uy, uz, inv = prim[k, 3], prim[k, 4], prim[k, 5], prim[k, 6]
                for j in range(m):
                    wx = bx[j] - ax
                    wy = by[j] - ay
                    wz = bz[j] - az
                    t = (wx * ux + wy * uy + wz * uz) * inv
                    t = min(max(t, np.float32(0.0)), np.float32(1.0))
                    dx = wx - t * ux
                    dy = wy - t * uy
                    dz = wz - t * uz
                    best[j] = min(best[j], dx * dx + dy * dy + dz * dz)
            else:
                for j in range(m):
                    dx = bx[j] - ax
                    dy = by[j] - ay
                    dz = bz[j] - az
                    best[j] = min(best[j], dx * dx + dy * dy + dz * dz)
        for j in range(m):
            acc += np.sqrt(best[j])
        n += m
    if n == 0:
        return np.nan
    return acc / n


@numba.njit(parallel=True, cache=True, nogil=True)
def _fit_pairs_kernel(points, offsets, frames, skels, masks, shifts, max_points, bones, use_bones):
    """Fit error of cloud ``frames[m]`` against skeleton ``skels[m]`` (shifted by ``shifts[m]``)."""
    M = frames.shape[0]
    KM = max(bones.shape[0], skels.shape[1])
    out = np.empty(M, dtype=np.float64)
    for m in numba.prange(M):
        f = frames[m]
        i0 = offsets[f]
        i1 = offsets[f + 1]
        cnt = i1 - i0
        if cnt <= 0:
            out[m] = np.nan
            continue
        step = 1
        if max_points > 0 and cnt > max_points:
            step = (cnt + max_points - 1) // max_points
        prim = np.empty((KM, 7), dtype=np.float32)
        K = _prims(skels[m], masks[m], bones, use_bones, shifts[m, 0], shifts[m, 1], shifts[m, 2], prim)
        out[m] = _mean_dist(points, i0, i1, step, prim, K, use_bones)
    return out


def _fit_grid_impl(subsets, sub_shift, skels, masks, skel_shift, bones, use_bones):
    """(Q, S) mean distance of point subset q (n, 3) to every skeleton s."""
    Q = subsets.shape[0]
    S = skels.shape[0]
    n = subsets.shape[1]
    KM = max(bones.shape[0], skels.shape[1])
    out = np.empty((Q, S), dtype=np.float64)
    chunk = 64
    for c in numba.prange((S + chunk - 1) // chunk):
        prim = np.empty((KM, 7), dtype=np.float32)
        for s in range(c * chunk, min(S, (c + 1) * chunk)):
            for q in range(Q):
                sx = sub_shift[q, 0] - skel_shift[s, 0]
                sy = sub_shift[q, 1] - skel_shift[s, 1]
                sz = sub_shift[q, 2] - skel_shift[s, 2]
                K = _prims(skels[s], masks[s], bones, use_bones, sx, sy, sz, prim)
                out[q, s] = _mean_dist(subsets[q], 0, n, 1, prim, K, use_bones)
    return out


_fit_grid_par = numba.njit(parallel=True, cache=True, nogil=True)(_fit_grid_impl)
_fit_grid_ser = numba.njit(parallel=False, cache=True, nogil=True)(_fit_grid_impl)


def _fit_grid_kernel(subsets, sub_shift, skels, masks, skel_shift, bones, use_bones):
    """(Q, S) grid of fit errors; serial for small grids (a parallel region costs more there)."""
    fn = _fit_grid_par if subsets.shape[0] * skels.shape[0] * subsets.shape[1] >= 200_000 else _fit_grid_ser
    return fn(subsets, sub_shift, skels, masks, skel_shift, bones, use_bones)


#: exemplars within this many metres (largest joint displacement, root-aligned when the search
#: is) of a cluster's leader share it. Measured on paper-4 (one motion's suspects, 3,550
#: exemplars): exemplars scored at least 0.03 m: 1,736 leaders + 263, 0.05 m: 488 + 708,
#: 0.1 m: 169 + 1,400; on session-20's 8,000 exemplars 0.05 m leaves 2,706 leaders
CLUSTER_RADIUS = 0.05
#: leaders within this many metres of a top leader share it (the search's second level).
#: Session-20, one motion's 162 suspects, CPU of the coarse stage: full grid 2.6-2.7 s; two
#: levels 0.75 s (0.1 m, 1,274 tops), 0.51-0.70 s (0.15 m, 795), 0.61 s (0.2 m), 0.45 s (0.3 m, 210)
TOP_RADIUS = 0.3
#: slack (m) on the pruning bound for float32 rounding of the distances and displacements
#: (about 1e-7 m at body scale): an exemplar is skipped only when it is certainly worse
_BOUND_SLACK = 1e-4


@numba.njit(cache=True, nogil=True)
def _leader_clusters(skels, masks, shift, radius):
    """Leader clustering of exemplar skeletons (S, J, 3) by the largest joint displacement.

    Skeleton s joins the first leader with the same joint mask whose used joints (shifted by
    ``shift``) all lie within ``radius`` of its own; otherwise it leads a cluster of its own.
    Returns the leader of each skeleton (S,) and each skeleton's displacement to it (S,).
    """
    S, J = skels.shape[0], skels.shape[1]
    leader = np.empty(S, dtype=np.int64)
    disp = np.zeros(S, dtype=np.float32)
    leaders = np.empty(S, dtype=np.int64)
    L = 0
    r2 = radius * radius
    for s in range(S):
        found = -1
        for li in range(L):
            c = leaders[li]
            same = True
            for j in range(J):
                if masks[s, j] != masks[c, j]:
                    same = False
                    break
            if not same:
                continue
            worst = 0.0
            for j in range(J):
                if masks[s, j]:
                    dx = (skels[s, j, 0] - shift[s, 0]) - (skels[c, j, 0] - shift[c, 0])
                    dy = (skels[s, j, 1] - shift[s, 1]) - (skels[c, j, 1] - shift[c, 1])
                    dz = (skels[s, j, 2] - shift[s, 2]) - (skels[c, j, 2] - shift[c, 2])
                    d = dx * dx + dy * dy + dz * dz
                    if d > worst:
                        worst = d
                        if worst > r2:
                            break
            if worst <= r2:
                found = c
                disp[s] = np.float32(np.sqrt(worst))
                break
        if found < 0:
            leaders[L] = s
            L += 1
            found = s
        leader[s] = found
    return leader, disp


@numba.njit(cache=True, nogil=True)
def _topk_insert(vals, idx, v, s):
    """Insert (v, s) into the ascending top-k arrays ``vals``/``idx`` if it belongs there."""
    k = vals.shape[0]
    if not v < vals[k - 1]:
        return
    m = k - 1
    while m > 0 and vals[m - 1] > v:
        vals[m] = vals[m - 1]
        idx[m] = idx[m - 1]
        m -= 1
    vals[m] = v
    idx[m] = s


@numba.njit(cache=True, nogil=True)
def _score(subsets, q, n, sub_shift, skels, masks, skel_shift, s, bones, use_bones, prim):
    K = _prims(skels[s], masks[s], bones, use_bones, sub_shift[q, 0] - skel_shift[s, 0],
               sub_shift[q, 1] - skel_shift[s, 1], sub_shift[q, 2] - skel_shift[s, 2], prim)
    v = _mean_dist(subsets[q], 0, n, 1, prim, K, use_bones)
    return v if np.isfinite(v) else np.inf


@numba.njit(parallel=True, cache=True, nogil=True)
def _coarse_topk_kernel(subsets, sub_shift, skels, masks, skel_shift, bones, use_bones, tops, top_start, top_leaders,
                        top_disp, top_reach, members_start, members, disp, radius, k):
    """The ``k`` exemplars of least coarse fit error per point subset, and those errors.

    Exactly the ``k`` smallest entries of the full (Q, S) grid ``_fit_grid_kernel`` would give
    (ties aside). Exemplars form two levels of clusters: a member s of leader c lies within
    ``disp[s]`` of it (largest joint displacement), a leader within ``top_disp`` of its top
    leader. The distance of a point to skeleton s is within disp[s] of its distance to c, so
    ``err(c) - disp[s]`` bounds err(s) from below; s is scored only when that bound does not
    exceed the k-th best error found so far (likewise a leader and its members by their top
    leader's error less ``top_disp`` and their reach ``radius``). Top leaders are scored first,
    their clusters visited best bound first. Unscored or undefined entries are -1 / inf.
    """
    Q = subsets.shape[0]
    n = subsets.shape[1]
    T = tops.shape[0]
    KM = max(bones.shape[0], skels.shape[1])
    out_i = np.full((Q, k), -1, dtype=np.int64)
    out_v = np.full((Q, k), np.inf, dtype=np.float64)
    for q in numba.prange(Q):
        prim = np.empty((KM, 7), dtype=np.float32)
        tv_ = np.empty(T, dtype=np.float64)
        lb = np.empty(T, dtype=np.float64)
        tv = np.full(k, np.inf, dtype=np.float64)
        ti = np.full(k, -1, dtype=np.int64)
        for t in range(T):
            v = _score(subsets, q, n, sub_shift, skels, masks, skel_shift, tops[t], bones, use_bones, prim)
            tv_[t] = v
            lb[t] = v - top_reach[t]
            _topk_insert(tv, ti, v, tops[t])
        order = np.argsort(lb)
        for oi in range(T):
            t = order[oi]
            if lb[t] > tv[k - 1] + _BOUND_SLACK:
                break
            for u in range(top_start[t], top_start[t + 1]):
                s0 = top_leaders[u]
                if s0 == tops[t]:
                    lv = tv_[t]
                else:
                    if tv_[t] - top_disp[u] - radius[u] > tv[k - 1] + _BOUND_SLACK:
                        continue
                    lv = _score(subsets, q, n, sub_shift, skels, masks, skel_shift, s0, bones, use_bones, prim)
                    _topk_insert(tv, ti, lv, s0)
                for mi in range(members_start[u], members_start[u + 1]):
                    s = members[mi]
                    if lv - disp[s] > tv[k - 1] + _BOUND_SLACK:
                        continue
                    v = _score(subsets, q, n, sub_shift, skels, masks, skel_shift, s, bones, use_bones, prim)
                    _topk_insert(tv, ti, v, s)
        for m in range(k):
            out_i[q, m] = ti[m]
            out_v[q, m] = tv[m]
    return out_i, out_v


def _group(leader: np.ndarray, disp: np.ndarray, among: np.ndarray):
    """Clusters of ``_leader_clusters`` over the items ``among`` (leader and disp are indexed
    like ``among``): the leaders (as items), and per leader slot its members (items) in CSR form."""
    own = leader == np.arange(len(leader))
    heads = np.flatnonzero(own)
    slot = np.full(len(leader), -1, np.int64)
    slot[heads] = np.arange(len(heads))
    rest = np.flatnonzero(~own)
    order = rest[np.argsort(slot[leader[rest]], kind="stable")]
    counts = np.bincount(slot[leader[rest]], minlength=len(heads))
    start = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
    reach = np.zeros(len(heads), np.float32)
    if len(rest):
        np.maximum.at(reach, slot[leader[rest]], disp[rest])
    return among[heads].astype(np.int64), among[order].astype(np.int64), start, reach, slot


class _ExemplarIndex:
    """Exemplar skeletons grouped by pose in two levels for the coarse search (``_coarse_topk_kernel``):
    members within ``radius`` of a leader, leaders within ``TOP_RADIUS`` of a top leader."""

    def __init__(self, skels: np.ndarray, masks: np.ndarray, shift: np.ndarray, radius: float = CLUSTER_RADIUS,
                 top_radius: float | None = None):
        self.skels, self.masks, self.shift = skels, masks, shift
        top_radius = TOP_RADIUS if top_radius is None else top_radius
        leader, disp = _leader_clusters(skels, masks, shift, np.float32(radius))
        self.disp = disp
        S = len(skels)
        leaders, members, mstart, reach, _ = _group(leader, disp, np.arange(S))
        self.leaders = leaders
        # the leaders' own clusters, ordered by their top leader
        tl, tdisp = _leader_clusters(skels[leaders], masks[leaders], shift[leaders], np.float32(max(top_radius, radius)))
        tops, _, _, _, tslot = _group(tl, tdisp, leaders)
        top_of = tslot[tl]  # the top slot of each leader slot
        by_top = np.argsort(top_of, kind="stable")  # leader slots grouped by top, each top's own first
        self.tops = tops
        self.top_start = np.concatenate([[0], np.cumsum(np.bincount(top_of, minlength=len(tops)))]).astype(np.int64)
        self.top_leaders = leaders[by_top]
        self.top_disp = tdisp[by_top].astype(np.float32)
        self.radius = reach[by_top]
        self.top_reach = np.zeros(len(tops), np.float32)
        np.maximum.at(self.top_reach, top_of[by_top], self.top_disp + self.radius)
        counts = np.diff(mstart)[by_top]
        self.members_start = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
        self.members = np.concatenate([members[mstart[i] : mstart[i + 1]] for i in by_top]) if len(members) else members

    def topk(self, subsets, sub_shift, bones, use_bones, k):
        return _coarse_topk_kernel(subsets, sub_shift, self.skels, self.masks, self.shift, bones, use_bones,
                                   self.tops, self.top_start, self.top_leaders, self.top_disp, self.top_reach,
                                   self.members_start, self.members, self.disp, self.radius, int(k))


# ---------------------------------------------------------------------------------- helpers
def bones_for(motion: Motion) -> np.ndarray:
    """(B, 2) int64 bone index pairs of a motion's joint set (Kinect v1 only).

    Raises ``ValueError`` for other joint sets: convert with ``Motion.to_kinect_v1()`` first.
    """
    if motion.joint_set != "kinect_v1":
        raise ValueError(
            f"bone distances need Kinect v1 skeletons, motion {motion.name!r} has {motion.joint_set!r}; "
            "convert it with motion.to_kinect_v1()"
        )
    return np.asarray(KINECT_V1_BONES, dtype=np.int64)


def _joint_mask(motion: Motion) -> np.ndarray:
    """(F, J) bool: joints usable for distances (tracked or inferred, in a valid frame)."""
    return (motion.joint_conf > 0) & motion.valid[:, None]


def _check_cloud(motion: Motion) -> None:
    if not motion.has_cloud:
        raise ValueError(f"motion {motion.name!r} has no point cloud; fit errors need one")


def fit_error_pairs(
    motion: Motion,
    frames: np.ndarray,
    skeletons: np.ndarray,
    masks: np.ndarray | None = None,
    *,
    distance: str = "joint",
    max_points: int = 4096,
    shifts: np.ndarray | None = None,
) -> np.ndarray:
    """Fit error of frame clouds of ``motion`` against arbitrary skeletons.

    Parameters
    ----------
    motion : Motion
        Motion with a cloud; only its points are read.
    frames : ndarray of shape (M,), int
        Frame whose cloud is measured, per pair.
    skeletons : ndarray of shape (M, J, 3)
        Skeleton measured against, per pair.
    masks : ndarray of shape (M, J), bool, optional
        Joints to use per pair (default: all).
    distance : {"joint", "bone"}
        Nearest joint (paper) or nearest bone segment (Kinect v1 bones).
    max_points : int
        At most this many points per cloud, at an even stride; 0 = all.
    shifts : ndarray of shape (M, 3), optional
        Translation added to each skeleton before measuring.

    Returns
    -------
    ndarray of shape (M,), float64
        Mean point-to-skeleton distance (m); NaN for empty clouds or skeletons with no usable joint.
    """
    _check_cloud(motion)
    if distance not in DISTANCES:
        raise ValueError(f"distance must be one of {DISTANCES}, got {distance!r}")
    frames = np.ascontiguousarray(frames, dtype=np.int64)
    skels = np.ascontiguousarray(skeletons, dtype=np.float32)
    if skels.ndim != 3 or skels.shape[0] != frames.shape[0] or skels.shape[2] != 3:
        raise ValueError(f"skeletons must have shape ({frames.shape[0]}, J, 3), got {skels.shape}")
    if frames.size and (frames.min() < 0 or frames.max() >= motion.n_frames):
        raise ValueError(f"frames must be in 0..{motion.n_frames - 1}")
    M, J = skels.shape[:2]
    masks = np.ones((M, J), dtype=np.bool_) if masks is None else np.ascontiguousarray(masks, dtype=np.bool_)
    shifts = np.zeros((M, 3), dtype=np.float32) if shifts is None else np.ascontiguousarray(shifts, dtype=np.float32)
    use_bones = distance == "bone"
    bones = bones_for(motion) if use_bones else np.zeros((0, 2), dtype=np.int64)
    if M == 0:
        return np.zeros(0, dtype=np.float64)
    return _fit_pairs_kernel(motion.points, motion.point_offsets, frames, skels, masks, shifts,
                             int(max_points), bones, use_bones)


def fit_errors(motion: Motion, *, distance: str = "joint", max_points: int = 4096) -> np.ndarray:
    """Fit error of every frame of a motion against its own skeleton.

    Parameters
    ----------
    motion : Motion
        Motion with a cloud.
    distance : {"joint", "bone"}
        Nearest joint (paper) or nearest bone segment.
    max_points : int
        At most this many points per frame (even stride); 0 = all points (exact).

    Returns
    -------
    ndarray of shape (F,), float64
        Mean distance (m) from the frame's points to its skeleton; NaN where the frame has no
        skeleton (invalid) or no points.
    """
    _check_cloud(motion)
    F = motion.n_frames
    frames = np.arange(F, dtype=np.int64)
    out = fit_error_pairs(motion, frames, motion.joints, _joint_mask(motion), distance=distance, max_points=max_points)
    out[~motion.valid] = np.nan
    return out


def fit_error_to_skeletons(
    cloud: np.ndarray, skeletons: np.ndarray, masks: np.ndarray | None = None, *, distance: str = "joint",
    bones: np.ndarray | None = None,
) -> np.ndarray:
    """Fit error of one cloud against many skeletons (exact: every given point is used).

    Parameters
    ----------
    cloud : ndarray of shape (P, 3)
    skeletons : ndarray of shape (S, J, 3)
    masks : ndarray of shape (S, J), bool, optional
    distance : {"joint", "bone"}
    bones : ndarray of shape (B, 2), int, optional
        Bones for ``distance="bone"`` (default: Kinect v1 bones).

    Returns
    -------
    ndarray of shape (S,), float64
    """
    cloud = np.ascontiguousarray(cloud, dtype=np.float32)
    skels = np.ascontiguousarray(skeletons, dtype=np.float32)
    if cloud.ndim != 2 or cloud.shape[1] != 3:
        raise ValueError(f"cloud must have shape (P, 3), got {cloud.shape}")
    if skels.ndim != 3 or skels.shape[2] != 3:
        raise ValueError(f"skeletons must have shape (S, J, 3), got {skels.shape}")
    S, J = skels.shape[:2]
    masks = np.ones((S, J), dtype=np.bool_) if masks is None else np.ascontiguousarray(masks, dtype=np.bool_)
    use_bones = distance == "bone"
    if use_bones and bones is None:
        bones = np.asarray(KINECT_V1_BONES, dtype=np.int64)
    bones = np.zeros((0, 2), dtype=np.int64) if bones is None else np.ascontiguousarray(bones, dtype=np.int64)
    return _fit_grid_kernel(cloud[None], np.zeros((1, 3), np.float32), skels, masks,
                            np.zeros((S, 3), np.float32), bones, use_bones)[0]


# ---------------------------------------------------------------------------------- repair
def _threshold(fit: np.ndarray, params: RepairParams) -> float | np.ndarray:
    """The suspect/exclusion threshold of a motion: metres, or (F,) metres per frame."""
    if params.threshold_mode == "absolute":
        return float(params.threshold)
    ok = np.isfinite(fit)
    if not ok.any():
        return np.inf
    med = float(np.median(fit[ok]))
    if params.relative_window <= 1:
        return params.relative_factor * med
    from scipy.ndimage import median_filter

    filled = np.where(ok, fit, med)
    return params.relative_factor * median_filter(filled, size=int(params.relative_window), mode="nearest")


def _coarse_subsets(motion: Motion, frames: np.ndarray, n: int, rng: np.random.Generator) -> np.ndarray:
    """(Q, n, 3) float32 random points of each frame's cloud (with replacement if it is small)."""
    out = np.empty((len(frames), n, 3), dtype=np.float32)
    off = motion.point_offsets
    for q, f in enumerate(frames):
        a, b = int(off[f]), int(off[f + 1])
        cnt = b - a
        idx = rng.choice(cnt, size=n, replace=cnt < n) if cnt > 0 else np.zeros(n, np.int64)
        out[q] = motion.points[a + idx]
    return out


def _temporal_candidates(m: Motion, suspect: np.ndarray, fit: np.ndarray, thr, params: RepairParams):
    """Linear interpolation of the nearest good frames around each suspect frame.

    Returns fit errors (Q,), skeletons (Q, J, 3), joint masks (Q, J) and whether a candidate
    exists (Q,): both neighbours good (valid, fit at or below the threshold) and at most
    ``temporal_gap`` frames of non-good frames between them.
    """
    F = m.n_frames
    good = m.valid & np.isfinite(fit) & (np.nan_to_num(fit, nan=np.inf) <= thr)
    idx = np.arange(F)
    prev = np.where(good, idx, -1)
    prev = np.maximum.accumulate(prev)
    nxt = np.where(good, idx, F)
    nxt = np.minimum.accumulate(nxt[::-1])[::-1]
    a = prev[suspect]
    b = nxt[suspect]
    ok = (a >= 0) & (b < F) & (b - a - 1 <= params.temporal_gap)
    a = np.where(ok, a, suspect)
    b = np.where(ok, b, suspect)
    w = np.where(ok, (suspect - a) / np.maximum(b - a, 1), 0.0)[:, None, None].astype(np.float32)
    sk = (1 - w) * m.joints[a] + w * m.joints[b]
    mask = _joint_mask(m)[a] & _joint_mask(m)[b]
    err = fit_error_pairs(m, suspect, sk, mask, distance=params.distance, max_points=params.fit_points)
    return np.where(ok, np.nan_to_num(err, nan=np.inf), np.inf), sk.astype(np.float32), mask, ok


def _bounded(n: int, limit: int) -> np.ndarray:
    """Indices of at most ``limit`` of ``n`` items, evenly spread (all when ``limit`` is 0 or more than ``n``)."""
    if limit <= 0 or n <= limit:
        return np.arange(n)
    return np.unique(np.floor(np.arange(limit) * (n / limit)).astype(np.int64))


def repair_motions(motions: list[Motion], params: RepairParams = RepairParams()) -> tuple[list[Motion], RepairReport]:
    """Repair skeletons that do not fit their clouds, by exemplar search over all motions.

    1. Suspect frames: fit error above ``params.threshold`` (or, with
       ``threshold_mode="relative"``, above ``relative_factor`` times the motion's median).
    2. Each suspect skeleton is replaced by the skeleton, among all valid frames of all motions,
       with the least fit error against the frame's cloud (coarse-to-fine search), when that is
       lower than the frame's own.
    3. Frames still above the threshold are marked excluded (use them in no loop/transition).

    Motions without a cloud pass unchanged (their report entry is None); their skeletons still
    serve as exemplars.  Inputs are not modified.

    Parameters
    ----------
    motions : list of Motion
        All with the same joint count (convert with ``to_kinect_v1()`` first).
    params : RepairParams

    Returns
    -------
    repaired : list of Motion
        New motions (joints and joint_conf replaced where repaired; other arrays shared).
    report : RepairReport
    """
    if not isinstance(params, RepairParams):
        raise TypeError(f"params must be a RepairParams, got {type(params).__name__}")
    motions = list(motions)
    if not motions:
        return [], RepairReport(params, [])
    J = motions[0].n_joints
    for m in motions:
        if not isinstance(m, Motion):
            raise TypeError(f"repair_motions takes Motion objects, got {type(m).__name__}")
        if m.n_joints != J:
            raise ValueError(
                f"motions have different joint counts ({J} and {m.n_joints} in {m.name!r}); "
                "convert them all with motion.to_kinect_v1() first"
            )
    if params.root_joint >= J:
        raise ValueError(f"RepairParams.root_joint={params.root_joint} but skeletons have {J} joints")

    # exemplar pool: every valid skeleton of every motion, or, above params.pool_max skeletons,
    # an even stride through them (neighbouring frames at 30 fps are near twins)
    pool_src = [(mi, f) for mi, m in enumerate(motions) for f in np.flatnonzero(m.valid)]
    pool_idx = np.array(pool_src, dtype=np.int64).reshape(-1, 2)
    keep = _bounded(len(pool_idx), params.pool_max)
    pool_idx = pool_idx[keep]
    pool_sk = (np.concatenate([m.joints[m.valid] for m in motions])[keep].astype(np.float32) if len(pool_idx)
               else np.zeros((0, J, 3), np.float32))
    pool_mask = np.concatenate([_joint_mask(m)[m.valid] for m in motions])[keep] if len(pool_idx) else np.zeros((0, J), bool)
    root = params.exemplar_align == "root"
    pool_root = pool_sk[:, params.root_joint, :] if root else np.zeros((len(pool_sk), 3), np.float32)
    use_bones = params.distance == "bone"
    bones = np.asarray(KINECT_V1_BONES, dtype=np.int64) if use_bones else np.zeros((0, 2), np.int64)
    if use_bones:
        for m in motions:
            bones_for(m)
    rng = np.random.default_rng(params.seed)
    index = None  # the exemplar clusters, made when the first motion has suspects

    out_motions: list[Motion] = []
    reports: list[MotionRepair | None] = []
    for mi, m in enumerate(motions):
        if not m.has_cloud:
            out_motions.append(m)
            reports.append(None)
            continue
        F = m.n_frames
        before = fit_errors(m, distance=params.distance, max_points=params.fit_points)
        after = before.copy()
        replaced = np.zeros(F, dtype=bool)
        exemplar = np.full((F, 2), -1, dtype=np.int64)
        interpolated = np.zeros(F, dtype=bool)
        joints, conf = m.joints, m.joint_conf
        thr = _threshold(before, params)
        if params.enabled:
            suspect = np.flatnonzero(np.nan_to_num(before, nan=0.0) > thr)
            if len(suspect) and len(pool_sk):
                subs = _coarse_subsets(m, suspect, params.coarse_points, rng)
                sub_root = m.joints[suspect, params.root_joint, :] if root else np.zeros((len(suspect), 3), np.float32)
                # the k best exemplars by the coarse error, as a full grid's argpartition would pick
                # them, without scoring the exemplars a near pose already shows to be worse
                k = min(params.fine_candidates, len(pool_sk))
                if index is None:
                    index = _ExemplarIndex(pool_sk, pool_mask, np.ascontiguousarray(pool_root, np.float32))
                best, _ = index.topk(subs, np.ascontiguousarray(sub_root, np.float32), bones, use_bones, k)
                found = best >= 0
                best = np.where(found, best, 0)
                frames = np.repeat(suspect, k)
                cand = best.reshape(-1)
                shifts = (m.joints[frames, params.root_joint, :] - pool_root[cand]) if root else None
                fine = fit_error_pairs(m, frames, pool_sk[cand], pool_mask[cand], distance=params.distance,
                                       max_points=params.fit_points, shifts=shifts).reshape(len(suspect), k)
                fine = np.where(found, np.nan_to_num(fine, nan=np.inf), np.inf)
                pick = np.argmin(fine, axis=1)
                best_err = fine[np.arange(len(suspect)), pick]
                best_pool = best[np.arange(len(suspect)), pick]
                interp = np.zeros(len(suspect), dtype=bool)
                if params.temporal_gap > 0:
                    t_err, t_sk, t_mask, t_ok = _temporal_candidates(m, suspect, before, thr, params)
                    interp = t_ok & (t_err <= (1.0 + params.temporal_tolerance) * best_err)
                    best_err = np.where(interp, t_err, best_err)
                better = best_err < (1.0 - params.min_improvement) * before[suspect]
                if better.any():
                    joints = m.joints.copy()
                    conf = m.joint_conf.copy()
                    fr = suspect[better]
                    pi = best_pool[better]
                    new = pool_sk[pi]
                    if root:
                        new = new + (m.joints[fr, params.root_joint, :] - pool_root[pi])[:, None, :]
                    joints[fr] = new
                    conf[fr] = np.stack([motions[pool_idx[p, 0]].joint_conf[pool_idx[p, 1]] for p in pi])
                    exemplar[fr] = pool_idx[pi]
                    ti = interp[better]
                    if ti.any():  # interpolated frames: the good neighbours' blend, no exemplar
                        sel = np.flatnonzero(better)[ti]
                        joints[fr[ti]] = t_sk[sel]
                        conf[fr[ti]] = np.where(t_mask[sel], 1, 0).astype(np.uint8)  # "inferred"
                        exemplar[fr[ti]] = -1
                        interpolated[fr[ti]] = True
                    after[fr] = best_err[better]
                    replaced[fr] = True
            excluded = np.nan_to_num(after, nan=0.0) > thr
        else:
            excluded = np.zeros(F, dtype=bool)
        if replaced.any():
            meta = {**m.meta, "repaired_frames": int(replaced.sum())}
            out_motions.append(m.replace(joints=joints, joint_conf=conf, meta=meta))
        else:
            out_motions.append(m)
        reports.append(MotionRepair(m.name, before, after, replaced, excluded, exemplar, thr, interpolated))
        release(m)  # a mapped cloud's pages go back: the next motion's are read from its file
    return out_motions, RepairReport(params, reports)
