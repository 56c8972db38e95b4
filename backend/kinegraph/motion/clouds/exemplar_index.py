"""Exemplar skeletons grouped by pose, for the coarse stage of exemplar search (``fitting``).

The coarse ranking finds the best ``fine_candidates`` exactly without scoring every exemplar:
exemplars are grouped by pose (``ExemplarIndex``: members within ``CLUSTER_RADIUS`` of a
leader, leaders within ``TOP_RADIUS`` of a top leader, by the largest joint displacement), and
as a point's distance to a skeleton moves by at most that displacement when the skeleton does,
a cluster whose leader already scores worse than the best found by more than its radius holds
no better exemplar (``_coarse_topk_kernel``).
"""

from __future__ import annotations

import numba
import numpy as np

from kinegraph.motion.clouds.fit_kernels import mean_dist, prims
from kinegraph.motion.clouds.topk import topk_insert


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
def _score(subsets, q, n, sub_shift, skels, masks, skel_shift, s, bones, use_bones, prim):
    K = prims(skels[s], masks[s], bones, use_bones, sub_shift[q, 0] - skel_shift[s, 0],
               sub_shift[q, 1] - skel_shift[s, 1], sub_shift[q, 2] - skel_shift[s, 2], prim)
    v = mean_dist(subsets[q], 0, n, 1, prim, K, use_bones)
    return v if np.isfinite(v) else np.inf


@numba.njit(parallel=True, cache=True, nogil=True)
def _coarse_topk_kernel(subsets, sub_shift, skels, masks, skel_shift, bones, use_bones, tops, top_start, top_leaders,
                        top_disp, top_reach, members_start, members, disp, radius, k):
    """The ``k`` exemplars of least coarse fit error per point subset, and those errors.

    Exactly the ``k`` smallest entries of the full (Q, S) grid ``fit_grid_kernel`` would give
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
            topk_insert(tv, ti, v, tops[t])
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
                    topk_insert(tv, ti, lv, s0)
                for mi in range(members_start[u], members_start[u + 1]):
                    s = members[mi]
                    if lv - disp[s] > tv[k - 1] + _BOUND_SLACK:
                        continue
                    v = _score(subsets, q, n, sub_shift, skels, masks, skel_shift, s, bones, use_bones, prim)
                    topk_insert(tv, ti, v, s)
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


class ExemplarIndex:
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
