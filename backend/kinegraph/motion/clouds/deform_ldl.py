"""Sparse L D L^T solves of Embedded Deformation's normal equations (``deform``), one frame at a time.

The normal equations are symmetric positive definite (Gauss-Newton with Levenberg damping) and
small (12 unknowns a node, about 100 nodes), with the same pattern in every iteration of a
frame: the nodes are ordered once by minimum degree on the node graph, the pattern of the
factor is found once, and each iteration only refactors the numbers (L D L^T, no pivoting, as
SuperLU ran with a symmetric ordering). SuperLU spent
most of its 10-25 ms a solve on set-up that is the same every time; this takes about 1 ms.

``SPDSolver`` is the entry; the rest are its numba kernels (Davis's up-looking LDL).
"""

from __future__ import annotations

import numba
import numpy as np
import scipy.sparse as sp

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


@numba.njit(cache=True, nogil=True, inline="always")
def _slot(r, j, mark, where, Ai, w):
    """Where row ``r`` sits in column ``j`` of the pattern being built (appended at ``w`` when it is
    new to the column), and the next free position."""
    if mark[r] != j:
        mark[r] = j
        where[r] = w
        Ai[w] = r
        w += 1
    return where[r], w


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
            pos_lin[p], w = _slot(iperm[indices[p]], j, mark, where, Ai, w)
        for q in range(bstart[c], bstart[c + 1]):
            t = bent[q]
            pos_blocks[t], w = _slot(iperm[brows[t // E, t % E]], j, mark, where, Ai, w)
        pos_diag[c], w = _slot(j, j, mark, where, Ai, w)
    Ap[n] = w
    return Ap, Ai[:w].copy(), pos_lin, pos_blocks, pos_diag


class SPDSolver:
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
