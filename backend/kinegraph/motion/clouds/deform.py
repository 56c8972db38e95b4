"""Embedded Deformation of a point cloud by skeleton handles (DESIGN.md section 4.7).

Sumner, Schmid and Pauly, "Embedded Deformation for Shape Manipulation" (SIGGRAPH 2007):

* a **deformation graph** of N nodes g_j sampled on the cloud (farthest-point sampling), each
  carrying an affine map (R_j 3x3, t_j): a position v near node j moves to
  R_j (v - g_j) + g_j + t_j;
* every point (and every handle) follows its k nearest nodes with weights
  w_j(v) = (1 - ||v - g_j|| / d_max)^2, normalised, d_max the distance to the (k+1)-th nearest
  node;
* energies, all in metres except E_rot:
  E_rot = sum_j  (c1.c2)^2 + (c1.c3)^2 + (c2.c3)^2 + (c1.c1-1)^2 + (c2.c2-1)^2 + (c3.c3-1)^2
  (c1..c3 the columns of R_j: how far each map is from a rotation);
  E_reg = sum_j sum_{k in N(j)} || R_j (g_k - g_j) + g_j + t_j - (g_k + t_k) ||^2
  (neighbouring maps agree);
  E_con = sum_l || v~(h_l) - q_l ||^2  (each handle h_l, deformed through the same node blending,
  reaches its target q_l);
* E = w_rot E_rot + w_reg E_reg + w_con E_con, minimised by Gauss-Newton on sparse normal
  equations (scipy.sparse; a sparse Cholesky factorisation, ``_SPDSolver``).  E_reg and E_con are linear in the unknowns, so their part
  of J^T J is assembled once; only the 9x9 blocks of E_rot change per iteration.

For a spliced frame the handles are the captured skeleton's joints and points sampled along its
bones; their targets are the same places on the spliced skeleton (``skeleton_handles``).
Coordinates are metres, so the paper's weights apply to metre-sized residuals.
"""

from __future__ import annotations

import os
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numba
import numpy as np
import scipy.sparse as sp
from scipy.spatial import cKDTree

from kinegraph.motion.cancel import check
from kinegraph.motion.joints import KINECT_V1_BONES
from kinegraph.motion.params import DeformParams

__all__ = [
    "DeformParams", "DeformReport", "SplicedClouds", "embedded_deform", "skeleton_handles", "edge_distortion",
    "deform_frame_cloud", "deform_splices",
]


@dataclass(frozen=True)
class DeformReport:
    """How a deformation went.

    Attributes
    ----------
    n_nodes : int
        Nodes of the deformation graph.
    iterations : int
        Gauss-Newton iterations run (linear solves, rejected steps included).
    e_rot, e_reg, e_con : float
        Final energies (unweighted).
    handle_shift_mean : float
        Mean distance (m) from handles to their targets: how far the cloud was asked to move.
    handle_residual_mean, handle_residual_max : float
        Mean and largest distance (m) from the deformed handles to their targets.
    edge_distortion_mean, edge_distortion_p95 : float
        Relative change |l' - l| / l of the points' k-NN edge lengths (mean, 95th percentile);
        NaN when not measured.
    stop : str
        Why Gauss-Newton stopped: ``"energy"`` (relative decrease below ``tolerance``),
        ``"step"`` (a step below ``step_tolerance``) or ``"iterations"`` (the cap).
    last_step : float
        Bound (m) on how far the last accepted step moved any point or handle:
        max over nodes of |dt_j| + ||dR_j||_F r_j, r_j the farthest point or handle node j moves
        (a point's move is a convex blend of its nodes' moves).  A large value at
        ``stop="iterations"`` says the result was still moving when the cap stopped it; a
        small one does not prove it converged (Gauss-Newton can creep).  0 when no step was
        accepted.
    """

    n_nodes: int
    iterations: int
    e_rot: float
    e_reg: float
    e_con: float
    handle_shift_mean: float
    handle_residual_mean: float
    handle_residual_max: float
    edge_distortion_mean: float
    edge_distortion_p95: float
    stop: str = "iterations"
    last_step: float = 0.0

    @property
    def converged(self) -> bool:
        """Stopped by a tolerance, not by the iteration cap."""
        return self.stop != "iterations"

    def to_json(self) -> dict:
        return {k: (float(v) if isinstance(v, float) else v) for k, v in self.__dict__.items()}


# ---------------------------------------------------------------------------------- graph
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


def _sample_nodes(points: np.ndarray, params: DeformParams) -> np.ndarray:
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
                    if d < bd[k]:
                        m = k
                        while m > 0 and bd[m - 1] > d:
                            bd[m] = bd[m - 1]
                            bi[m] = bi[m - 1]
                            m -= 1
                        bd[m] = d
                        bi[m] = j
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


def _blend(g: np.ndarray, v: np.ndarray, k: int, labels=None) -> tuple[np.ndarray, np.ndarray]:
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


def _bone_labels(joints: np.ndarray, bones: np.ndarray):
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
def _node_reach(v, g, idx, out):
    """out[j] = max(out[j], largest distance from node j to a position v (V, 3) that follows it)."""
    for i in range(v.shape[0]):
        for m in range(idx.shape[1]):
            j = idx[i, m]
            d = np.sqrt((v[i, 0] - g[j, 0]) ** 2 + (v[i, 1] - g[j, 1]) ** 2 + (v[i, 2] - g[j, 2]) ** 2)
            if d > out[j]:
                out[j] = d


_apply_par = numba.njit(parallel=True, cache=True, nogil=True)(_apply_impl)
_apply_ser = numba.njit(parallel=False, cache=True, nogil=True)(_apply_impl)


def _apply(v: np.ndarray, g: np.ndarray, R: np.ndarray, t: np.ndarray, idx: np.ndarray, w: np.ndarray) -> np.ndarray:
    """Deform positions v (V, 3) through their blended node maps: sum_m w_m [R (v - g) + g + t]."""
    fn = _apply_par if len(v) * 50 >= PARALLEL_WORK else _apply_ser
    return fn(np.ascontiguousarray(v), g, np.ascontiguousarray(R), np.ascontiguousarray(t), idx, w)


# ---------------------------------------------------------------------------------- sparse L D L^T
# The normal equations are symmetric positive definite (Gauss-Newton with Levenberg damping) and
# small (12 unknowns a node, about 100 nodes), with the same pattern in every iteration of a
# frame: the nodes are ordered once by minimum degree on the node graph, the pattern of the
# factor is found once, and each iteration only refactors the numbers (L D L^T, no pivoting, as
# SuperLU ran with a symmetric ordering). SuperLU spent
# most of its 10-25 ms a solve on set-up that is the same every time; this takes about 1 ms.


@numba.njit(cache=True, nogil=True)
def _min_degree_nodes(adj):
    """Minimum-degree elimination order of a graph given as a dense (N, N) bool adjacency."""
    N = adj.shape[0]
    a = adj.copy()
    for i in range(N):
        a[i, i] = False
    alive = np.ones(N, dtype=np.bool_)
    deg = np.zeros(N, dtype=np.int64)
    for i in range(N):
        deg[i] = a[i].sum()
    order = np.empty(N, dtype=np.int64)
    nb = np.empty(N, dtype=np.int64)
    for step in range(N):
        best = -1
        for i in range(N):
            if alive[i] and (best < 0 or deg[i] < deg[best]):
                best = i
        order[step] = best
        alive[best] = False
        c = 0
        for j in range(N):
            if alive[j] and a[best, j]:
                nb[c] = j
                c += 1
        for u in range(c):
            i = nb[u]
            a[i, best] = False
            for v in range(c):
                j = nb[v]
                if i != j and not a[i, j]:
                    a[i, j] = True
            d = 0
            for j in range(N):
                if a[i, j]:
                    d += 1
            deg[i] = d
    return order


@numba.njit(cache=True, nogil=True)
def _ldl_symbolic(Ap, Ai, n):
    """Elimination tree and column pointers of the strictly lower L of the symmetric CSC
    pattern (Ap, Ai)."""
    parent = np.full(n, -1, dtype=np.int64)
    ancestor = np.full(n, -1, dtype=np.int64)
    for k in range(n):
        for p in range(Ap[k], Ap[k + 1]):
            i = Ai[p]
            while i != -1 and i < k:
                nxt = ancestor[i]
                ancestor[i] = k
                if nxt == -1:
                    parent[i] = k
                i = nxt
    counts = np.zeros(n, dtype=np.int64)
    mark = np.full(n, -1, dtype=np.int64)
    for k in range(n):
        mark[k] = k
        for p in range(Ap[k], Ap[k + 1]):
            i = Ai[p]
            while i < k and mark[i] != k:
                counts[i] += 1  # L[k, i] is a nonzero
                mark[i] = k
                i = parent[i]
    Lp = np.zeros(n + 1, dtype=np.int64)
    for k in range(n):
        Lp[k + 1] = Lp[k] + counts[k]
    return parent, Lp


@numba.njit(cache=True, nogil=True)
def _ldl_numeric(Ap, Ai, Ax, n, parent, Lp):
    """Up-looking L D L^T without pivoting (Davis, LDL): unit L (CSC, strictly lower) and D.
    Returns (Li, Lx, D, ok); ok is False when a pivot is exactly 0 (a singular matrix)."""
    nz = Lp[n]
    Li = np.empty(nz, dtype=np.int64)
    Lx = np.empty(nz, dtype=np.float64)
    D = np.empty(n, dtype=np.float64)
    c = Lp[:n].copy()
    y = np.zeros(n, dtype=np.float64)
    s = np.empty(n, dtype=np.int64)
    mark = np.full(n, -1, dtype=np.int64)
    for k in range(n):
        # pattern of row k of L: the etree paths from the entries of A[:k, k], in topological order
        top = n
        mark[k] = k
        for p in range(Ap[k], Ap[k + 1]):
            i = Ai[p]
            if i > k:
                continue
            y[i] += Ax[p]
            ln = 0
            while mark[i] != k:
                s[ln] = i
                ln += 1
                mark[i] = k
                i = parent[i]
            while ln > 0:
                top -= 1
                ln -= 1
                s[top] = s[ln]
        d = y[k]
        y[k] = 0.0
        for t in range(top, n):
            i = s[t]
            yi = y[i]
            y[i] = 0.0
            for p in range(Lp[i], c[i]):
                y[Li[p]] -= Lx[p] * yi
            lki = yi / D[i]
            d -= lki * yi
            Li[c[i]] = k
            Lx[c[i]] = lki
            c[i] += 1
        if d == 0.0:
            return Li, Lx, D, False
        D[k] = d
    return Li, Lx, D, True


@numba.njit(cache=True, nogil=True)
def _ldl_solve(Lp, Li, Lx, D, n, b):
    """x with L D L^T x = b."""
    x = b.copy()
    for j in range(n):
        for p in range(Lp[j], Lp[j + 1]):
            x[Li[p]] -= Lx[p] * x[j]
    for j in range(n):
        x[j] /= D[j]
    for j in range(n - 1, -1, -1):
        for p in range(Lp[j], Lp[j + 1]):
            x[j] -= Lx[p] * x[Li[p]]
    return x


@numba.njit(cache=True, nogil=True)
def _node_graph(indptr, indices, n, block):
    """(N, N) bool: nodes coupled by an entry of the CSC pattern (indptr, indices)."""
    N = n // block
    adj = np.zeros((N, N), dtype=np.bool_)
    for c in range(n):
        for p in range(indptr[c], indptr[c + 1]):
            adj[indices[p] // block, c // block] = True
    return adj


@numba.njit(cache=True, nogil=True)
def _union_pattern(indptr, indices, perm, iperm, n, brows, bcols):
    """CSC pattern (rows unsorted) of A_lin + blocks + diagonal, permuted by ``perm``, and where
    each A_lin entry, each block entry (``brows[node, e]``, ``bcols[node, e]``) and each
    diagonal entry (by original index) lands in it."""
    N, E = brows.shape
    # block entries by column: for column c, the entries e of its node whose column is c
    cap = indptr[n] + N * E + n
    Ai = np.empty(cap, dtype=np.int64)
    Ap = np.zeros(n + 1, dtype=np.int64)
    mark = np.full(n, -1, dtype=np.int64)
    where = np.empty(n, dtype=np.int64)
    pos_lin = np.empty(indptr[n], dtype=np.int64)
    pos_blocks = np.empty(N * E, dtype=np.int64)
    pos_diag = np.empty(n, dtype=np.int64)
    bstart = np.zeros(n + 1, dtype=np.int64)
    for node in range(N):
        for e in range(E):
            bstart[bcols[node, e] + 1] += 1
    for c in range(n):
        bstart[c + 1] += bstart[c]
    fill = bstart[:n].copy()
    bent = np.empty(N * E, dtype=np.int64)
    for node in range(N):
        for e in range(E):
            c = bcols[node, e]
            bent[fill[c]] = node * E + e
            fill[c] += 1
    w = 0
    for j in range(n):
        c = perm[j]
        Ap[j] = w
        for p in range(indptr[c], indptr[c + 1]):
            r = iperm[indices[p]]
            if mark[r] != j:
                mark[r] = j
                where[r] = w
                Ai[w] = r
                w += 1
            pos_lin[p] = where[r]
        for q in range(bstart[c], bstart[c + 1]):
            t = bent[q]
            r = iperm[brows[t // E, t % E]]
            if mark[r] != j:
                mark[r] = j
                where[r] = w
                Ai[w] = r
                w += 1
            pos_blocks[t] = where[r]
        r = j
        if mark[r] != j:
            mark[r] = j
            where[r] = w
            Ai[w] = r
            w += 1
        pos_diag[c] = where[r]
    Ap[n] = w
    return Ap, Ai[:w].copy(), pos_lin, pos_blocks, pos_diag


class _SPDSolver:
    """Solves (A_lin + blocks + lam I) x = b, the normal equations of one frame's iterations.

    Built once a frame: a minimum-degree order of the nodes (each node's 12 unknowns kept
    together), the pattern of A_lin, of the per-node E_rot blocks (rows ``bi``, columns ``bj``)
    and of the diagonal in that order, A_lin's values in it, and the elimination tree and
    pattern of the factor. An iteration adds its blocks and damping to a copy of those values
    in the order scipy.sparse summed them ((A_lin + B) + lam I), factors L D L^T and solves.
    """

    def __init__(self, A_lin: sp.csr_matrix, bi: np.ndarray, bj: np.ndarray, block: int = 12):
        n = A_lin.shape[0]
        N = n // block
        lin = A_lin.tocsc()
        lin.sum_duplicates()
        indptr, indices = lin.indptr.astype(np.int64), lin.indices.astype(np.int64)
        nodes = _min_degree_nodes(_node_graph(indptr, indices, n, block))
        perm = (block * nodes[:, None] + np.arange(block)[None, :]).ravel().astype(np.int64)
        iperm = np.empty(n, np.int64)
        iperm[perm] = np.arange(n)
        rows = np.ascontiguousarray(bi, dtype=np.int64).reshape(N, -1)
        cols = np.ascontiguousarray(bj, dtype=np.int64).reshape(N, -1)
        self.Ap, self.Ai, pos_lin, self.pos_blocks, self.pos_diag = _union_pattern(indptr, indices, perm, iperm, n, rows, cols)
        self.base = np.zeros(len(self.Ai))
        self.base[pos_lin] = lin.data
        self.perm, self.n = perm, n
        self.parent, self.Lp = _ldl_symbolic(self.Ap, self.Ai, n)

    def solve(self, blocks: np.ndarray, lam: float, b: np.ndarray) -> np.ndarray:
        """``RuntimeError`` for an exactly singular matrix (as SuperLU said)."""
        vals = self.base.copy()
        vals[self.pos_blocks] += blocks.ravel()
        vals[self.pos_diag] += lam
        Li, Lx, D, ok = _ldl_numeric(self.Ap, self.Ai, vals, self.n, self.parent, self.Lp)
        if not ok:
            raise RuntimeError("the normal equations are singular")
        x = np.empty(self.n)
        x[self.perm] = _ldl_solve(self.Lp, Li, Lx, D, self.n, np.ascontiguousarray(b[self.perm], dtype=np.float64))
        return x


# ---------------------------------------------------------------------------------- energies
def _linear_system(g, edges, hidx, hw, h, q, params):
    """Sparse Jacobian J (rows, 12N) and constant c of the linear residuals r = J x + c."""
    N = len(g)
    sreg = np.sqrt(params.w_reg)
    scon = np.sqrt(params.w_con)
    rows, cols, vals = [], [], []
    # E_reg: e = R_j d + g_j + t_j - g_k - t_k, d = g_k - g_j; 3 rows per edge
    j, k = edges[:, 0], edges[:, 1]
    E = len(edges)
    d = g[k] - g[j]
    r_idx = np.arange(E)[:, None] * 3 + np.arange(3)[None, :]  # (E, 3)
    for c in range(3):  # d e_r / d R_j[r, c] = d_c
        rows.append(r_idx.ravel())
        cols.append((12 * j[:, None] + 3 * c + np.arange(3)[None, :]).ravel())
        vals.append((sreg * np.repeat(d[:, c : c + 1], 3, axis=1)).ravel())
    rows += [r_idx.ravel(), r_idx.ravel()]
    cols += [(12 * j[:, None] + 9 + np.arange(3)).ravel(), (12 * k[:, None] + 9 + np.arange(3)).ravel()]
    vals += [np.full(3 * E, sreg), np.full(3 * E, -sreg)]
    c_reg = sreg * (g[j] - g[k]).ravel()
    # E_con: v = sum_m w_m [R_i (h - g_i) + g_i + t_i] - q; 3 rows per handle
    H = len(h)
    base = 3 * E
    hr = base + np.arange(H)[:, None] * 3 + np.arange(3)[None, :]  # (H, 3)
    c_con = -q.copy()
    for m in range(hidx.shape[1]):
        i = hidx[:, m]
        wm = hw[:, m]
        loc = h - g[i]
        for c in range(3):
            rows.append(hr.ravel())
            cols.append((12 * i[:, None] + 3 * c + np.arange(3)[None, :]).ravel())
            vals.append((scon * wm[:, None] * np.repeat(loc[:, c : c + 1], 3, axis=1)).ravel())
        rows.append(hr.ravel())
        cols.append((12 * i[:, None] + 9 + np.arange(3)).ravel())
        vals.append(np.repeat(scon * wm, 3))
        c_con += wm[:, None] * g[i]
    c_con = scon * c_con.ravel()
    J = sp.csr_matrix(
        (np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(3 * E + 3 * H, 12 * N)
    )
    return J, np.concatenate([c_reg, c_con]), 3 * E


def _rot_terms(x: np.ndarray):
    """E_rot residuals (N, 6) and their Jacobians (N, 6, 9) w.r.t. the columns of each R."""
    c1, c2, c3 = x[:, 0:3], x[:, 3:6], x[:, 6:9]
    N = len(x)
    r = np.stack(
        [
            (c1 * c2).sum(1), (c1 * c3).sum(1), (c2 * c3).sum(1),
            (c1 * c1).sum(1) - 1, (c2 * c2).sum(1) - 1, (c3 * c3).sum(1) - 1,
        ],
        axis=1,
    )
    Jr = np.zeros((N, 6, 9))
    Jr[:, 0, 0:3], Jr[:, 0, 3:6] = c2, c1
    Jr[:, 1, 0:3], Jr[:, 1, 6:9] = c3, c1
    Jr[:, 2, 3:6], Jr[:, 2, 6:9] = c3, c2
    Jr[:, 3, 0:3] = 2 * c1
    Jr[:, 4, 3:6] = 2 * c2
    Jr[:, 5, 6:9] = 2 * c3
    return r, Jr


def _rot_hessians() -> np.ndarray:
    """(6, 9, 9) constant Hessians of the six E_rot residuals of ``_rot_terms`` w.r.t. (c1, c2, c3)."""
    H = np.zeros((6, 9, 9))
    eye = np.eye(3)
    for a, (i, j) in enumerate(((0, 1), (0, 2), (1, 2))):  # c_i . c_j
        H[a, 3 * i : 3 * i + 3, 3 * j : 3 * j + 3] = eye
        H[a, 3 * j : 3 * j + 3, 3 * i : 3 * i + 3] = eye
    for a in range(3):  # c_a . c_a - 1
        H[3 + a, 3 * a : 3 * a + 3, 3 * a : 3 * a + 3] = 2.0 * eye
    return H


_ROT_HESS = _rot_hessians()


def _unpack(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """x (N, 12) -> R (N, 3, 3) with x[j, 3c + r] = R_j[r, c], and t (N, 3)."""
    R = x[:, :9].reshape(-1, 3, 3).transpose(0, 2, 1)
    return R, x[:, 9:12]


# ---------------------------------------------------------------------------------- public
def skeleton_handles(
    joints_src: np.ndarray,
    joints_dst: np.ndarray,
    *,
    bones: np.ndarray | None = None,
    per_bone: int = 3,
    mask: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Handles of a skeleton-driven deformation: joints and points along bones, and their targets.

    Parameters
    ----------
    joints_src, joints_dst : ndarray of shape (J, 3)
        Skeleton the cloud was captured with, and the skeleton it must follow.
    bones : ndarray of shape (B, 2), int, optional
        Bones as (parent, child) pairs (default: Kinect v1 bones).
    per_bone : int
        Handles per bone strictly between its joints, evenly spaced.
    mask : ndarray of shape (J,), bool, optional
        Joints to use (default: all); bones need both ends.

    Returns
    -------
    handles_src, handles_dst : ndarray of shape (H, 3), float64
        The same material places on the two skeletons.
    """
    a = np.asarray(joints_src, dtype=np.float64)
    b = np.asarray(joints_dst, dtype=np.float64)
    if a.ndim != 2 or a.shape[1] != 3 or a.shape != b.shape:
        raise ValueError(f"joints_src and joints_dst must both have shape (J, 3), got {a.shape} and {b.shape}")
    J = len(a)
    bones = np.asarray(KINECT_V1_BONES if bones is None else bones, dtype=np.int64).reshape(-1, 2)
    if bones.size and bones.max() >= J:
        raise ValueError(f"bones refer to joint {bones.max()} but the skeleton has {J} joints; pass bones=")
    mask = np.ones(J, dtype=bool) if mask is None else np.asarray(mask, dtype=bool)
    src, dst = [a[mask]], [b[mask]]
    if per_bone > 0 and len(bones):
        ok = mask[bones[:, 0]] & mask[bones[:, 1]]
        bo = bones[ok]
        s = (np.arange(1, per_bone + 1) / (per_bone + 1))[None, :, None]
        src.append((a[bo[:, 0], None] + s * (a[bo[:, 1], None] - a[bo[:, 0], None])).reshape(-1, 3))
        dst.append((b[bo[:, 0], None] + s * (b[bo[:, 1], None] - b[bo[:, 0], None])).reshape(-1, 3))
    return np.concatenate(src), np.concatenate(dst)


def edge_distortion(before: np.ndarray, after: np.ndarray, *, n_points: int = 2000, k: int = 6) -> np.ndarray:
    """Relative change of k-NN edge lengths of a point set moved from ``before`` to ``after``.

    Parameters
    ----------
    before, after : ndarray of shape (P, 3)
        The same points before and after a deformation.
    n_points : int
        At most this many points (even stride) are measured; 0 = all.
    k : int
        Nearest neighbours (in ``before``) per measured point.

    Returns
    -------
    ndarray of shape (E,), float64
        |l' - l| / l for every measured edge.
    """
    before = np.asarray(before, dtype=np.float64)
    after = np.asarray(after, dtype=np.float64)
    if before.shape != after.shape or before.ndim != 2 or before.shape[1] != 3:
        raise ValueError(f"before and after must have the same shape (P, 3), got {before.shape} and {after.shape}")
    step = max(1, -(-len(before) // n_points)) if n_points else 1
    b, a = before[::step], after[::step]
    if len(b) < 2:
        return np.zeros(0)
    k = min(k, len(b) - 1)
    dist, idx = cKDTree(b).query(b, k=k + 1)
    l0 = dist[:, 1:]
    l1 = np.linalg.norm(a[idx[:, 1:]] - a[:, None, :], axis=2)
    keep = l0 > 1e-9
    return (np.abs(l1 - l0)[keep] / l0[keep]).ravel()


def embedded_deform(
    points: np.ndarray,
    handles_src: np.ndarray,
    handles_dst: np.ndarray,
    params: DeformParams = DeformParams(),
    *,
    skeleton: tuple[np.ndarray, np.ndarray] | None = None,
) -> tuple[np.ndarray, DeformReport]:
    """Deform a cloud so that handles move to their targets while local shape is kept.

    Parameters
    ----------
    points : ndarray of shape (P, 3)
        The cloud (metres).  Not modified.
    handles_src : ndarray of shape (H, 3)
        Handle positions in the cloud's pose (e.g. ``skeleton_handles`` of its skeleton).
    handles_dst : ndarray of shape (H, 3)
        Where each handle must go.
    params : DeformParams
    skeleton : (ndarray of shape (J, 3), ndarray of shape (B, 2) int), optional
        The cloud's own skeleton and its bones, for ``params.skeleton_aware`` neighbourhoods.

    Returns
    -------
    deformed : ndarray of shape (P, 3), float32
        The deformed cloud, point for point.
    report : DeformReport
        Handle residual, edge-length distortion, energies, iterations.
    """
    if not isinstance(params, DeformParams):
        raise TypeError(f"params must be a DeformParams, got {type(params).__name__}")
    pts = np.asarray(points)
    h = np.asarray(handles_src, dtype=np.float64)
    q = np.asarray(handles_dst, dtype=np.float64)
    if pts.ndim != 2 or pts.shape[1] != 3:
        raise ValueError(f"points must have shape (P, 3), got {pts.shape}")
    if h.ndim != 2 or h.shape[1] != 3 or h.shape != q.shape:
        raise ValueError(f"handles_src and handles_dst must both have shape (H, 3), got {h.shape} and {q.shape}")
    if len(h) == 0:
        raise ValueError("embedded_deform needs at least one handle")
    if not (np.isfinite(pts).all() and np.isfinite(h).all() and np.isfinite(q).all()):
        raise ValueError("points and handles must be finite (no NaN or infinite coordinates)")
    if len(pts) < 3:
        raise ValueError(f"a cloud of {len(pts)} points is too small to deform; give at least 3")

    g = _sample_nodes(pts, params)
    N = len(g)
    kn = min(params.node_neighbors, N - 1)
    label = None
    if params.skeleton_aware and skeleton is not None and len(skeleton[1]):
        label, allowed = _bone_labels(skeleton[0], np.asarray(skeleton[1], dtype=np.int64).reshape(-1, 2))
        glab = label(g)
        d2 = ((g[:, None, :] - g[None, :, :]) ** 2).sum(-1)
        d2[~allowed[glab][:, glab]] = np.inf
        np.fill_diagonal(d2, np.inf)
        nb = np.argsort(d2, axis=1)[:, :kn]
        ok = np.isfinite(np.take_along_axis(d2, nb, axis=1))
        edges = np.stack([np.repeat(np.arange(N), kn)[ok.ravel()], nb.ravel()[ok.ravel()]], axis=1).astype(np.int64)
        hidx, hw = _blend(g, h, params.point_neighbors, (label(h), glab, allowed))
    else:
        _, nb = cKDTree(g).query(g, k=kn + 1)
        edges = np.stack([np.repeat(np.arange(N), kn), nb[:, 1:].ravel()], axis=1).astype(np.int64)
        hidx, hw = _blend(g, h, params.point_neighbors)

    Jl, cl, n_reg = _linear_system(g, edges, hidx, hw, h, q, params)
    A_lin = (Jl.T @ Jl).tocsr()
    b_lin = Jl.T @ cl
    # block-diagonal pattern of the E_rot normal equations (9x9 per node, on R entries)
    bi = (12 * np.arange(N))[:, None, None] + np.arange(9)[None, :, None] + np.zeros((1, 1, 9), np.int64)
    bj = bi.transpose(0, 2, 1)
    rcols = (12 * np.arange(N))[:, None] + np.arange(9)

    # points follow the same nodes whatever the maps: blend them once, and bound how far a step
    # moves any point by how far each node reaches
    pidx, pw = _blend(g, pts, params.point_neighbors, (label(pts), glab, allowed) if label is not None else None)
    reach = np.zeros(N)
    _node_reach(np.ascontiguousarray(pts, dtype=np.float64), g, pidx, reach)
    _node_reach(h, g, hidx, reach)
    diag_lin = A_lin.diagonal()

    x = np.zeros((N, 12))
    x[:, [0, 4, 8]] = 1.0  # R = I, t = 0

    def energy(x):
        rr, _ = _rot_terms(x)
        rl = Jl @ x.ravel() + cl
        return params.w_rot * (rr**2).sum() + (rl**2).sum(), rr, rl

    e_prev, _, _ = energy(x)
    lam = params.damping
    its = 0
    stop = "iterations"
    last_step = 0.0
    step_tol = params.step_tolerance
    newton = False
    solver = _SPDSolver(A_lin, bi, bj)
    while its < params.iterations:
        its += 1
        rr, Jr = _rot_terms(x)
        JtJ = np.einsum("nai,naj->nij", Jr, Jr) * params.w_rot
        Jtr = np.einsum("nai,na->ni", Jr, rr) * params.w_rot
        H = JtJ + np.einsum("na,aij->nij", rr, _ROT_HESS) * params.w_rot if newton else JtJ
        grad = A_lin @ x.ravel() + b_lin
        grad[rcols] += Jtr
        # SPD system: sparse Cholesky, the ordering and the factor's pattern found once a frame
        # (``_SPDSolver``; SuperLU with a symmetric ordering took 10-25 ms a solve for the same
        # result to rounding); refactored every iteration (reusing one factorisation as a CG
        # preconditioner cost more)
        try:
            delta = solver.solve(H, lam, -grad).reshape(N, 12)
        except RuntimeError:  # only a Newton matrix can be singular (Gauss-Newton's is positive definite)
            if not newton:
                raise
            lam = max(lam, 1e-6) * 10.0
            continue
        # no point or handle moves further than this (a point's move blends its nodes' moves)
        step = float((np.linalg.norm(delta[:, 9:], axis=1) + np.linalg.norm(delta[:, :9], axis=1) * reach).max())
        x_new = x + delta
        e, _, _ = energy(x_new)
        if not e <= e_prev:  # overshoot (large rotations): damp more and retry (Levenberg-Marquardt)
            if step_tol > 0 and step <= step_tol:  # a step that moves nothing and still does not help: at the minimum
                stop = "step"
                break
            lam = max(lam, 1e-6) * 10.0
            continue
        small = step_tol > 0 and step <= step_tol
        if small:  # a step shrunk by heavy damping (after rejected steps) says nothing about convergence
            d = diag_lin.reshape(N, 12).copy()
            d[:, :9] += np.einsum("nii->ni", JtJ)
            small = lam <= 1e-2 * d.min()
        newton = newton or (params.newton_below > 0 and step <= params.newton_below)
        x, lam, last_step = x_new, max(params.damping, lam / 10.0), step
        done = e_prev - e <= params.tolerance * max(e_prev, 1e-30)
        e_prev = e
        if small:
            stop = "step"
            break
        if done:
            stop = "energy"
            break

    R, t = _unpack(x)
    out = _apply(pts, g, R, t, pidx, pw)
    hd = _apply(h, g, R, t, hidx, hw)
    res = np.linalg.norm(hd - q, axis=1)
    rr, _ = _rot_terms(x)
    rl = Jl @ x.ravel() + cl
    if params.distortion_points:
        dist = edge_distortion(pts, out, n_points=params.distortion_points, k=params.distortion_neighbors)
        dmean = float(dist.mean()) if dist.size else float("nan")
        dp95 = float(np.percentile(dist, 95)) if dist.size else float("nan")
    else:
        dmean = dp95 = float("nan")
    report = DeformReport(
        n_nodes=N,
        iterations=its,
        e_rot=float((rr**2).sum()),
        e_reg=float((rl[:n_reg] ** 2).sum() / params.w_reg) if params.w_reg else 0.0,
        e_con=float((rl[n_reg:] ** 2).sum() / params.w_con),
        handle_shift_mean=float(np.linalg.norm(q - h, axis=1).mean()),
        handle_residual_mean=float(res.mean()),
        handle_residual_max=float(res.max()),
        edge_distortion_mean=dmean,
        edge_distortion_p95=dp95,
        stop=stop,
        last_step=last_step,
    )
    return out.astype(np.float32), report


# ---------------------------------------------------------------------------------- splices
@dataclass(frozen=True, eq=False)
class SplicedClouds:
    """The deformed clouds of one splice's 2n frames, in shown order.

    Attributes
    ----------
    points : ndarray of shape (P, 3), float32
        Clouds of the 2n spliced frames concatenated, in the coordinates of the motion whose
        frame each replaces (like ``Splice.joints``).
    offsets : ndarray of shape (2n + 1,), int64
        Spliced frame k's points are ``points[offsets[k]:offsets[k + 1]]``.
    colors : ndarray of shape (P, 3), uint8, or None
        The captured colours, carried along point for point.
    reports : tuple of DeformReport or None, length 2n
        One per frame; None where the frame's cloud was too small to deform (copied as is).
    """

    points: np.ndarray
    offsets: np.ndarray
    colors: np.ndarray | None
    reports: tuple

    def cloud(self, k: int) -> np.ndarray:
        """Points of spliced frame ``k`` (a view: do not write to it)."""
        return self.points[self.offsets[k] : self.offsets[k + 1]]

    @property
    def clouds(self) -> list[np.ndarray]:
        return [self.cloud(k) for k in range(len(self.offsets) - 1)]


def deform_frame_cloud(cloud: np.ndarray, joints_src: np.ndarray, joints_dst: np.ndarray, params: DeformParams = DeformParams(),
                       *, mask: np.ndarray | None = None, bones: np.ndarray | None = None) -> tuple[np.ndarray, DeformReport | None]:
    """Deform one frame's cloud from its skeleton ``joints_src`` (J, 3) to ``joints_dst`` (J, 3).

    Handles are the joints (where ``mask``) and ``params.bone_samples`` points along each bone.
    A cloud of fewer than 3 points, or a skeleton without usable joints, is returned as a copy
    with report None.
    """
    cloud = np.asarray(cloud)
    mask = np.ones(len(joints_src), dtype=bool) if mask is None else np.asarray(mask, dtype=bool)
    if len(cloud) < 3 or not mask.any():
        return np.array(cloud, dtype=np.float32, copy=True), None
    hs, hd = skeleton_handles(joints_src, joints_dst, bones=bones, per_bone=params.bone_samples, mask=mask)
    bo = np.asarray(KINECT_V1_BONES if bones is None else bones, dtype=np.int64).reshape(-1, 2)
    bo = bo[mask[bo[:, 0]] & mask[bo[:, 1]]] if len(bo) else bo
    return embedded_deform(cloud, hs, hd, params, skeleton=(np.asarray(joints_src), bo))


def deform_splices(motions, splices, params: DeformParams = DeformParams(), *, progress=None, cancel=None) -> list[SplicedClouds | None]:
    """Deform, for every spliced frame, the cloud of the captured frame it replaces.

    Each cloud goes from that captured frame's skeleton (pass repaired motions) to the spliced
    skeleton (``Splice.joints``), so the shown body follows the smoothed skeleton.

    Parameters
    ----------
    motions : sequence of Motion
        Indexed by the splices' ``replaced[:, 0]``.
    splices : sequence of Splice
        Their ``replaced`` (2n, 2) and ``joints`` (2n, J, 3) are read.
    params : DeformParams
    progress : callable(done, total), optional
    cancel : callable() -> bool, optional
        Checked between frames; when it returns True, ``Cancelled`` is raised.

    Returns
    -------
    list of SplicedClouds or None
        Aligned with ``splices``; None for a splice any of whose frames belongs to a motion
        without a cloud, or with n = 0, and for every splice when ``params.enabled`` is False.
    """
    if not params.enabled:
        return [None for _ in splices]
    total = sum(len(s.replaced) for s in splices)
    # every spliced frame is deformed on its own: two at a time on two cores (the numba kernels,
    # the k-d trees and the sparse solves run without the GIL for the most part)
    jobs = []
    for si, s in enumerate(splices):
        rep = np.asarray(s.replaced)
        if len(rep) == 0 or not all(motions[int(mi)].has_cloud for mi, _ in rep):
            continue
        for k, (mi, f) in enumerate(rep):
            jobs.append((si, k, int(mi), int(f)))

    def one(job):
        si, k, mi, f = job
        check(cancel, "deformation")
        m = motions[mi]
        bones = np.asarray(KINECT_V1_BONES, np.int64) if m.joint_set == "kinect_v1" else np.zeros((0, 2), np.int64)
        mask = (m.joint_conf[f] > 0) & bool(m.valid[f])
        return deform_frame_cloud(m.cloud(f), m.joints[f], np.asarray(splices[si].joints[k]), params, mask=mask, bones=bones)

    results: dict[tuple[int, int], tuple] = {}
    done = total - len(jobs)
    workers = max(1, min(2, os.cpu_count() or 1, len(jobs)))
    with ThreadPoolExecutor(max_workers=workers) as pool:
        for job, res in zip(jobs, pool.map(one, jobs)):  # in order: progress and results stay deterministic
            results[(job[0], job[1])] = res
            done += 1
            if progress is not None:
                progress(done, total)
    out: list[SplicedClouds | None] = []
    for si, s in enumerate(splices):
        rep = np.asarray(s.replaced)
        if (si, 0) not in results:
            out.append(None)
            continue
        clouds, colors, reports = [], [], []
        for k, (mi, f) in enumerate(rep):
            pts, r = results[(si, k)]
            clouds.append(pts)
            c = motions[int(mi)].cloud_colors(int(f))
            colors.append(None if c is None else np.array(c, copy=True))
            reports.append(r)
        offsets = np.concatenate([[0], np.cumsum([len(c) for c in clouds])]).astype(np.int64)
        pts = np.concatenate(clouds).astype(np.float32) if clouds else np.zeros((0, 3), np.float32)
        col = np.concatenate(colors) if colors and all(c is not None for c in colors) else None
        out.append(SplicedClouds(pts, offsets, col, tuple(reports)))
    return out
