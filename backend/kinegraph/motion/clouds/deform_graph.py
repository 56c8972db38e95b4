"""The deformation graph of Embedded Deformation (``deform``): its nodes and who follows whom.

* nodes: farthest-point samples of (a strided subset of) the cloud (``sample_nodes``);
* blending: each point or handle follows its k nearest nodes with weights
  w_j(v) = (1 - ||v - g_j|| / d_max)^2, normalised, d_max the distance to the (k+1)-th nearest
  node (``blend``), optionally only nodes on the same or an adjacent bone (``bone_labels``, the
  skeleton-aware variant);
* ``apply_maps`` moves positions through their blended node maps, ``node_reach`` bounds how far a
  node's map moves what follows it.

numba kernels, parallel above ``PARALLEL_WORK``; arrays in, arrays out.
"""

from __future__ import annotations

import numba
import numpy as np

from kinegraph.motion.clouds.topk import topk_insert
from kinegraph.motion.params import DeformParams

@numba.njit(cache=True)
def _farthest_points(pts, n):
    """Indices of ``n`` farthest-point samples of pts (M, 3), starting next to the centroid."""
    M = pts.shape[0]
    cx = pts[:, 0].mean()
    cy = pts[:, 1].mean()
    cz = pts[:, 2].mean()
    d = np.empty(M, dtype=np.float64)
    start = 0
    best = 1e30
    for i in range(M):
        e = (pts[i, 0] - cx) ** 2 + (pts[i, 1] - cy) ** 2 + (pts[i, 2] - cz) ** 2
        if e < best:
            best = e
            start = i
    out = np.empty(n, dtype=np.int64)
    for i in range(M):
        d[i] = 1e30
    cur = start
    for s in range(n):
        out[s] = cur
        px, py, pz = pts[cur, 0], pts[cur, 1], pts[cur, 2]
        far = 0.0
        nxt = 0
        for i in range(M):
            e = (pts[i, 0] - px) ** 2 + (pts[i, 1] - py) ** 2 + (pts[i, 2] - pz) ** 2
            if e < d[i]:
                d[i] = e
            if d[i] > far:
                far = d[i]
                nxt = i
        cur = nxt
    return out


def sample_nodes(points: np.ndarray, params: DeformParams) -> np.ndarray:
    """(N, 3) float64 node positions: farthest-point samples of a strided subset of the cloud."""
    P = len(points)
    step = max(1, -(-P // params.sample_points)) if params.sample_points else 1
    sub = np.ascontiguousarray(points[::step], dtype=np.float64)
    n = min(params.n_nodes, len(sub))
    return sub[_farthest_points(sub, n)]


def _blend_impl(v, g, k, vlab, glab, allowed):
    """k nearest nodes of each position and weights (1 - d/d_max)^2, normalised (brute force).

    d_max is the distance to the (k+1)-th nearest node (Sumner et al.).  With labels
    (``vlab`` (V,), ``glab`` (N,), ``allowed`` (L, L); empty arrays = no labels) only nodes whose
    label is allowed for the position's label count; a position with fewer than k + 1 such
    nodes, or whose nearest such node is more than twice as far as its nearest node (an
    occluded limb has no nodes of its own), uses all nodes.
    """
    use_lab = vlab.shape[0] > 0
    V = v.shape[0]
    N = g.shape[0]
    idx = np.empty((V, k), dtype=np.int64)
    w = np.empty((V, k), dtype=np.float64)
    chunk = 256
    for c in numba.prange((V + chunk - 1) // chunk):
        bd = np.empty(k + 1, dtype=np.float64)
        bi = np.zeros(k + 1, dtype=np.int64)
        for i in range(c * chunk, min(V, (c + 1) * chunk)):
            vx, vy, vz = v[i, 0], v[i, 1], v[i, 2]
            for attempt in range(2):
                restrict = use_lab and attempt == 0
                for m in range(k + 1):
                    bd[m] = 1e300
                d_any = 1e300
                for j in range(N):
                    d = (vx - g[j, 0]) ** 2 + (vy - g[j, 1]) ** 2 + (vz - g[j, 2]) ** 2
                    d_any = min(d_any, d)
                    if restrict and not allowed[vlab[i], glab[j]]:
                        continue
                    topk_insert(bd, bi, d, j)
                # restricted nodes missing or much farther than the nearest node (an occluded limb
                # has no nodes of its own): fall back to all nodes
                if not restrict or (bd[k] < 1e300 and bd[0] <= 4.0 * d_any + 1e-12):
                    break
            dmax = max(np.sqrt(bd[k]), 1e-12)
            s = 0.0
            for m in range(k):
                x = (1.0 - np.sqrt(bd[m]) / dmax) ** 2
                w[i, m] = x
                s += x
            for m in range(k):
                idx[i, m] = bi[m]
                w[i, m] = w[i, m] / s if s > 0 else 1.0 / k
    return idx, w


#: work (positions x nodes) above which the numba kernels run in parallel; below it the thread
#: start-up costs more than it saves, badly so on a loaded machine
PARALLEL_WORK = 2_000_000
_blend_par = numba.njit(parallel=True, cache=True, nogil=True)(_blend_impl)
_blend_ser = numba.njit(parallel=False, cache=True, nogil=True)(_blend_impl)


_NOLAB = np.zeros(0, dtype=np.int64)
_NOALLOW = np.zeros((0, 0), dtype=np.bool_)


def blend(g: np.ndarray, v: np.ndarray, k: int, labels=None) -> tuple[np.ndarray, np.ndarray]:
    """Nearest-node indices (V, k) and normalised weights (V, k) of positions v (V, 3).

    ``labels`` = (position labels (V,), node labels (N,), allowed (L, L)) or None.
    """
    fn = _blend_par if len(v) * len(g) >= PARALLEL_WORK else _blend_ser
    vl, gl, al = labels if labels is not None else (_NOLAB, _NOLAB, _NOALLOW)
    return fn(np.ascontiguousarray(v), g, min(k, len(g) - 1), vl, gl, al)


@numba.njit(cache=True, nogil=True)
def _nearest_segment(v, a, u, inv):
    """Index of the nearest segment (a, a + u) of each position v (V, 3)."""
    V = v.shape[0]
    out = np.zeros(V, dtype=np.int64)
    for i in range(V):
        best = 1e300
        for s in range(a.shape[0]):
            wx = v[i, 0] - a[s, 0]
            wy = v[i, 1] - a[s, 1]
            wz = v[i, 2] - a[s, 2]
            t = min(max((wx * u[s, 0] + wy * u[s, 1] + wz * u[s, 2]) * inv[s], 0.0), 1.0)
            dx = wx - t * u[s, 0]
            dy = wy - t * u[s, 1]
            dz = wz - t * u[s, 2]
            d = dx * dx + dy * dy + dz * dz
            if d < best:
                best = d
                out[i] = s
    return out


def bone_labels(joints: np.ndarray, bones: np.ndarray):
    """Nearest-bone labeller and the (B, B) "same or adjacent bone" table of a skeleton."""
    j = np.asarray(joints, dtype=np.float64)
    a = j[bones[:, 0]]
    u = j[bones[:, 1]] - a
    uu = (u * u).sum(axis=1)
    inv = np.where(uu > 0, 1.0 / np.where(uu > 0, uu, 1.0), 0.0)
    share = (bones[:, None, :, None] == bones[None, :, None, :]).any(axis=(2, 3))

    def label(v: np.ndarray) -> np.ndarray:
        return _nearest_segment(np.ascontiguousarray(v, dtype=np.float64), a, u, inv)

    return label, share


def _apply_impl(v, g, R, t, idx, w):
    V = v.shape[0]
    out = np.zeros((V, 3), dtype=np.float64)
    for i in numba.prange(V):
        for m in range(idx.shape[1]):
            j = idx[i, m]
            wm = w[i, m]
            lx = v[i, 0] - g[j, 0]
            ly = v[i, 1] - g[j, 1]
            lz = v[i, 2] - g[j, 2]
            for r in range(3):
                out[i, r] += wm * (R[j, r, 0] * lx + R[j, r, 1] * ly + R[j, r, 2] * lz + g[j, r] + t[j, r])
    return out


@numba.njit(cache=True, nogil=True)
def node_reach(v, g, idx, out):
    """out[j] = max(out[j], largest distance from node j to a position v (V, 3) that follows it)."""
    for i in range(v.shape[0]):
        for m in range(idx.shape[1]):
            j = idx[i, m]
            d = np.sqrt((v[i, 0] - g[j, 0]) ** 2 + (v[i, 1] - g[j, 1]) ** 2 + (v[i, 2] - g[j, 2]) ** 2)
            if d > out[j]:
                out[j] = d


_apply_par = numba.njit(parallel=True, cache=True, nogil=True)(_apply_impl)
_apply_ser = numba.njit(parallel=False, cache=True, nogil=True)(_apply_impl)


def apply_maps(v: np.ndarray, g: np.ndarray, R: np.ndarray, t: np.ndarray, idx: np.ndarray, w: np.ndarray) -> np.ndarray:
    """Deform positions v (V, 3) through their blended node maps: sum_m w_m [R (v - g) + g + t]."""
    fn = _apply_par if len(v) * 50 >= PARALLEL_WORK else _apply_ser
    return fn(np.ascontiguousarray(v), g, np.ascontiguousarray(R), np.ascontiguousarray(t), idx, w)
