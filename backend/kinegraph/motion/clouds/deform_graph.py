"""The deformation graph of Embedded Deformation (``deform``): its nodes and who follows whom.

* nodes: farthest-point samples of (a strided subset of) the cloud (``sample_nodes``);
* blending: each point or handle follows its k nearest nodes with weights
  w_j(v) = (1 - ||v - g_j|| / d_max)^2, normalised, d_max the distance to the (k+1)-th nearest
  node (``blend``), optionally only nodes on the same or an adjacent bone (``bone_labels``, the
  skeleton-aware variant);
* ``apply_maps`` moves positions through their blended node maps, ``node_reach`` bounds how far a
  node's map moves what follows it.

numba kernels, parallel above ``PARALLEL_WORK`` (or as the caller says: ``parallel=``); arrays
in, arrays out.  ``blend`` and the bone labeller compute each position's distances in a
branch-free loop the compiler vectorises; ``blend`` then picks the k + 1 nearest among the nodes
no farther than the (k + 1)-th farthest of the last similar position's picks (an exact bound: the
same picks, ties to the earlier node, as a full scan).
"""

from __future__ import annotations

import numba
import numpy as np

from kinegraph.motion.clouds.topk import topk_insert
from kinegraph.motion.params import DeformParams

@numba.njit(cache=True, nogil=True)
def _farthest_points(pts, n):
    """Indices of ``n`` farthest-point samples of pts (M, 3), starting next to the centroid.

    Each step lowers every point's squared distance to the samples in one branch-free loop (the
    compiler vectorises it), then takes the first point of the largest (0 when all are 0).
    """
    M = pts.shape[0]
    cx = pts[:, 0].mean()
    cy = pts[:, 1].mean()
    cz = pts[:, 2].mean()
    px = np.empty(M, dtype=np.float64)
    py = np.empty(M, dtype=np.float64)
    pz = np.empty(M, dtype=np.float64)
    d = np.empty(M, dtype=np.float64)
    start = 0
    best = 1e30
    for i in range(M):
        px[i], py[i], pz[i] = pts[i, 0], pts[i, 1], pts[i, 2]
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
        qx, qy, qz = px[cur], py[cur], pz[cur]
        far = 0.0
        for i in range(M):
            e = (px[i] - qx) ** 2 + (py[i] - qy) ** 2 + (pz[i] - qz) ** 2
            d[i] = min(d[i], e)
            far = max(far, d[i])
        nxt = 0
        if far > 0.0:
            for i in range(M):
                if d[i] == far:
                    nxt = i
                    break
        cur = nxt
    return out


def sample_nodes(points: np.ndarray, params: DeformParams) -> np.ndarray:
    """(N, 3) float64 node positions: farthest-point samples of a strided subset of the cloud."""
    P = len(points)
    step = max(1, -(-P // params.sample_points)) if params.sample_points else 1
    sub = np.ascontiguousarray(points[::step], dtype=np.float64)
    n = min(params.n_nodes, len(sub))
    return sub[_farthest_points(sub, n)]


@numba.njit(cache=True, nogil=True, inline="always")
def _bound(dd, prev, r, have):
    """The largest dd of the k + 1 distinct nodes prev[r] (an upper bound of the (k + 1)-th
    smallest dd of any node set holding them), or 1e300 without them (``have[r]`` false)."""
    if not have[r]:
        return 1e300
    t = 0.0
    for m in range(prev.shape[1]):
        t = max(t, dd[prev[r, m]])
    return t


@numba.njit(cache=True, nogil=True, inline="always")
def _pick(dd, js, n, t, bd, bi, cand):
    """The k + 1 smallest dd[js[q]], q < n (js = None: all nodes), into bd/bi, ascending, of equal
    values the earlier node first, as topk_insert over all of them in order gives.

    ``t`` bounds the (k + 1)-th smallest from above: only the nodes at or under it are candidates
    (gathered without a branch) and inserted in order, the same result with far fewer
    mispredicted branches.
    """
    k1 = bd.shape[0]
    for m in range(k1):
        bd[m] = 1e300
    nc = 0
    if js is None:
        for j in range(n):
            cand[nc] = j
            nc += dd[j] <= t
    else:
        for q in range(n):
            j = js[q]
            cand[nc] = j
            nc += dd[j] <= t
    for q in range(nc):
        j = cand[q]
        if dd[j] < bd[k1 - 1]:
            topk_insert(bd, bi, dd[j], j)


def _blend_impl(v, g, k, vlab, glab, allowed):
    """k nearest nodes of each position and weights (1 - d/d_max)^2, normalised (brute force).

    d_max is the distance to the (k+1)-th nearest node (Sumner et al.).  With labels
    (``vlab`` (V,), ``glab`` (N,), ``allowed`` (L, L); empty arrays = no labels) only nodes whose
    label is allowed for the position's label count; a position with fewer than k + 1 such
    nodes, or whose nearest such node is more than twice as far as its nearest node (an
    occluded limb has no nodes of its own), uses all nodes.

    Each position's squared distances to all nodes come first, in one branch-free loop over
    the node coordinates (the compiler vectorises it); the k + 1 nearest are then picked in
    node order, so of equally distant nodes the earlier one wins.
    """
    use_lab = vlab.shape[0] > 0
    V = v.shape[0]
    N = g.shape[0]
    gx = np.empty(N, dtype=np.float64)
    gy = np.empty(N, dtype=np.float64)
    gz = np.empty(N, dtype=np.float64)
    for j in range(N):
        gx[j] = g[j, 0]
        gy[j] = g[j, 1]
        gz[j] = g[j, 2]
    # the nodes each label may follow, in node order
    L = allowed.shape[0] if use_lab else 0
    ok = np.empty((L, N), dtype=np.int64)
    n_ok = np.zeros(L, dtype=np.int64)
    for lab in range(L):
        for j in range(N):
            if allowed[lab, glab[j]]:
                ok[lab, n_ok[lab]] = j
                n_ok[lab] += 1
    idx = np.empty((V, k), dtype=np.int64)
    w = np.empty((V, k), dtype=np.float64)
    chunk = 256
    for c in numba.prange((V + chunk - 1) // chunk):
        dd = np.empty(N, dtype=np.float64)
        cand = np.empty(N, dtype=np.int64)
        bd = np.empty(k + 1, dtype=np.float64)
        bi = np.zeros(k + 1, dtype=np.int64)
        # the k + 1 distinct nodes the last position picked (any nodes; row L) and the last
        # restricted pick of each label (rows < L): bounds for the next position's pick
        prev = np.zeros((L + 1, k + 1), dtype=np.int64)
        have = np.zeros(L + 1, dtype=np.bool_)
        for i in range(c * chunk, min(V, (c + 1) * chunk)):
            vx, vy, vz = v[i, 0], v[i, 1], v[i, 2]
            for j in range(N):
                dd[j] = (vx - gx[j]) ** 2 + (vy - gy[j]) ** 2 + (vz - gz[j]) ** 2
            restrict = use_lab
            if restrict:
                lab = vlab[i]
                _pick(dd, ok[lab], n_ok[lab], _bound(dd, prev, lab, have), bd, bi, cand)
                # restricted nodes missing or much farther than the nearest node (an occluded limb
                # has no nodes of its own): fall back to all nodes.  bd[0] <= 4 d_any + 1e-12,
                # d_any the nearest node's dd, holds iff it holds for every node's dd (the test is
                # monotone in d_any): one branch-free pass, no minimum needed
                restrict = bd[k] < 1e300
                if restrict:
                    b0 = bd[0]
                    far = 0
                    for j in range(N):
                        far |= b0 > 4.0 * dd[j] + 1e-12
                    restrict = far == 0
                if restrict:
                    for m in range(k + 1):
                        prev[lab, m] = bi[m]
                    have[lab] = True
            if not restrict:
                _pick(dd, None, N, _bound(dd, prev, L, have), bd, bi, cand)
            if bd[k] < 1e300:
                for m in range(k + 1):
                    prev[L, m] = bi[m]
                have[L] = True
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


def _parallel(work: int, parallel: bool | None) -> bool:
    return work >= PARALLEL_WORK if parallel is None else bool(parallel)


def blend(g: np.ndarray, v: np.ndarray, k: int, labels=None, *, parallel: bool | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Nearest-node indices (V, k) and normalised weights (V, k) of positions v (V, 3).

    ``labels`` = (position labels (V,), node labels (N,), allowed (L, L)) or None.  ``parallel``:
    None = the parallel kernel above ``PARALLEL_WORK`` (V x N), False = always the serial one
    (a caller already running one frame a thread), True = always the parallel one; both give
    the same result bit for bit.
    """
    fn = _blend_par if _parallel(len(v) * len(g), parallel) else _blend_ser
    vl, gl, al = labels if labels is not None else (_NOLAB, _NOLAB, _NOALLOW)
    return fn(np.ascontiguousarray(v), g, min(k, len(g) - 1), vl, gl, al)


def _nearest_segment_impl(v, a, u, inv):
    """Index of the nearest segment (a, a + u) of each position v (V, 3).

    Segment by segment over all positions (a loop the compiler vectorises); a later segment
    wins only when strictly nearer, so of equally near segments the first one wins.
    """
    V = v.shape[0]
    out = np.zeros(V, dtype=np.int64)
    best = np.empty(V, dtype=np.float64)
    px = np.empty(V, dtype=np.float64)
    py = np.empty(V, dtype=np.float64)
    pz = np.empty(V, dtype=np.float64)
    for i in range(V):
        best[i] = 1e300
        px[i] = v[i, 0]
        py[i] = v[i, 1]
        pz[i] = v[i, 2]
    for s in range(a.shape[0]):
        ax, ay, az = a[s, 0], a[s, 1], a[s, 2]
        ux, uy, uz = u[s, 0], u[s, 1], u[s, 2]
        iv = inv[s]
        for i in range(V):
            wx = px[i] - ax
            wy = py[i] - ay
            wz = pz[i] - az
            t = min(max((wx * ux + wy * uy + wz * uz) * iv, 0.0), 1.0)
            dx = wx - t * ux
            dy = wy - t * uy
            dz = wz - t * uz
            d = dx * dx + dy * dy + dz * dz
            b = best[i]
            c = d < b
            best[i] = d if c else b
            out[i] = s if c else out[i]
    return out


_nearest_segment = numba.njit(cache=True, nogil=True)(_nearest_segment_impl)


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


def apply_maps(
    v: np.ndarray, g: np.ndarray, R: np.ndarray, t: np.ndarray, idx: np.ndarray, w: np.ndarray, *, parallel: bool | None = None
) -> np.ndarray:
    """Deform positions v (V, 3) through their blended node maps: sum_m w_m [R (v - g) + g + t].

    ``parallel`` as in ``blend`` (None: parallel above ``PARALLEL_WORK`` / 50 positions).
    """
    fn = _apply_par if _parallel(len(v) * 50, parallel) else _apply_ser
    return fn(np.ascontiguousarray(v), g, np.ascontiguousarray(R), np.ascontiguousarray(t), idx, w)
