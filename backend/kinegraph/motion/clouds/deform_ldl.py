"""Sparse L D L^T solves of Embedded Deformation's normal equations (``deform``), one frame at a time.

The normal equations are symmetric positive definite (Gauss-Newton with Levenberg damping) and
small (12 unknowns a node, about 100 nodes), with the same pattern in every iteration of a
frame. Every entry couples two nodes, so the matrix is stored and factored in dense 12 x 12
node blocks:

* once a frame, the nodes are ordered by minimum degree on the node graph; the elimination
  that finds the order also gives, for each node, the later nodes its column of the factor
  reaches (the block pattern of L, fill included);
* each iteration copies A_lin's blocks, adds the per-node E_rot blocks and the damping
  ((A_lin + blocks) + lam I, the order scipy.sparse summed them in), and factors
  L D L^T without pivoting, block column by block column (right-looking: a dense L D L^T of
  the diagonal block, triangular solves for the blocks below it, and the 12 x 12 products
  that update the blocks they reach).

The factor is the unpivoted L D L^T of the same matrix in the same order as the scalar
up-looking factorisation this replaced (that factor is unique), so the solution is the same to
rounding; the work is in dense 12 x 12 loops the compiler vectorises instead of a scalar
sparse loop with an index read per multiply (paper-4's frames: 0.4 instead of 1.6 ms a
factorisation). SuperLU, before both, spent most of its 10-25 ms a solve on set-up.

``SPDSolver`` is the entry; the rest are its numba kernels.
"""

from __future__ import annotations

import numba
import numpy as np
import scipy.sparse as sp

#: unknowns a node (9 entries of R, 3 of t); the kernels are compiled for this size
BLOCK = 12


@numba.njit(cache=True, nogil=True)
def _min_degree_fill(adj):
    """Minimum-degree elimination of a graph given as a dense (N, N) bool adjacency.

    Returns the order (node eliminated at each step) and ``reach`` (N, N) bool over steps:
    ``reach[s, u]`` when the factor's column of step s has a block in row step u > s (the
    alive neighbours of the node when it is eliminated, fill included).
    """
    N = adj.shape[0]
    a = adj.copy()
    for i in range(N):
        a[i, i] = False
    alive = np.ones(N, dtype=np.bool_)
    deg = np.zeros(N, dtype=np.int64)
    for i in range(N):
        deg[i] = a[i].sum()
    order = np.empty(N, dtype=np.int64)
    nbrs = np.zeros((N, N), dtype=np.bool_)  # by node: alive neighbours when eliminated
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
                nbrs[best, j] = True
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
    step_of = np.empty(N, dtype=np.int64)
    for s in range(N):
        step_of[order[s]] = s
    reach = np.zeros((N, N), dtype=np.bool_)
    for s in range(N):
        node = order[s]
        for j in range(N):
            if nbrs[node, j]:
                reach[s, step_of[j]] = True
    return order, reach


@numba.njit(cache=True, nogil=True)
def _block_layout(reach):
    """Block slots of the factor: ``slot[r, c]`` (r >= c, in steps) is the index of block (r, c)
    or -1; diagonal blocks first (slot[s, s] = s). Also each column's rows below the diagonal
    (CSR: ``cp``, ``ci``, ascending)."""
    N = reach.shape[0]
    slot = np.full((N, N), -1, dtype=np.int64)
    for s in range(N):
        slot[s, s] = s
    cp = np.zeros(N + 1, dtype=np.int64)
    for c in range(N):
        cp[c + 1] = cp[c]
        for r in range(c + 1, N):
            if reach[c, r]:
                cp[c + 1] += 1
    ci = np.empty(cp[N], dtype=np.int64)
    w = 0
    for c in range(N):
        for r in range(c + 1, N):
            if reach[c, r]:
                ci[w] = r
                slot[r, c] = N + w
                w += 1
    return slot, cp, ci


@numba.njit(cache=True, nogil=True)
def _scatter_lin(indptr, indices, data, step_of, slot, nblocks):
    """A_lin (CSR, original unknown order) into the lower blocks (in steps) of the factor's
    layout; a diagonal block is stored whole (both triangles)."""
    B = BLOCK
    out = np.zeros((nblocks, B, B), dtype=np.float64)
    n = indptr.shape[0] - 1
    for r in range(n):
        sr = step_of[r // B]
        for p in range(indptr[r], indptr[r + 1]):
            c = indices[p]
            sc = step_of[c // B]
            if sr > sc:
                out[slot[sr, sc], r % B, c % B] = data[p]
            elif sr == sc:
                out[sr, r % B, c % B] = data[p]
    return out


@numba.njit(cache=True, nogil=True)
def _factor(V, N, cp, ci, slot):
    """In place: V's lower blocks become unit L (diagonal blocks: unit lower L below their
    diagonal) and D. Returns (D (N * 12,), ok); ok is False when a pivot is exactly 0."""
    B = BLOCK
    D = np.empty(N * B, dtype=np.float64)
    maxr = 0
    for c in range(N):
        maxr = max(maxr, cp[c + 1] - cp[c])
    Y = np.empty((maxr, B, B), dtype=np.float64)  # Y_i = L_ic D_c of the column's blocks
    Lt = np.empty((B, B), dtype=np.float64)
    for c in range(N):
        F = V[c]
        # dense L D L^T of the diagonal block (lower triangle read), no pivoting
        for j in range(B):
            d = F[j, j]
            for k in range(j):
                d -= F[j, k] * F[j, k] * D[c * B + k]
            if d == 0.0:
                return D, False
            D[c * B + j] = d
            for i in range(j + 1, B):
                s = F[i, j]
                for k in range(j):
                    s -= F[i, k] * F[j, k] * D[c * B + k]
                F[i, j] = s / d
        # blocks below: L_ic = W Lcc^-T Dc^-1, W the updated block (rows of node i, columns of c)
        r0, r1 = cp[c], cp[c + 1]
        for t in range(r0, r1):
            W = V[slot[ci[t], c]]
            Yt = Y[t - r0]
            for row in range(B):
                for j in range(B):
                    s = W[row, j]
                    for k in range(j):
                        s -= Yt[row, k] * F[j, k]
                    Yt[row, j] = s
                for j in range(B):
                    W[row, j] = Yt[row, j] / D[c * B + j]
        # update the blocks the column reaches: A_ab -= L_ac D_c L_bc^T = Y_a L_bc^T (L_bc
        # transposed first, so the innermost loop runs along contiguous rows and vectorises)
        for tb in range(r0, r1):
            b = ci[tb]
            Lb = V[slot[b, c]]
            for k in range(B):
                for col in range(B):
                    Lt[k, col] = Lb[col, k]
            for ta in range(tb, r1):
                a = ci[ta]
                Ya = Y[ta - r0]
                T = V[slot[a, b]]
                for row in range(B):
                    for k in range(B):
                        y = Ya[row, k]
                        for col in range(B):
                            T[row, col] -= y * Lt[k, col]
    return D, True


@numba.njit(cache=True, nogil=True)
def _solve(V, D, N, cp, ci, slot, b):
    """x with L D L^T x = b (all in steps' order)."""
    B = BLOCK
    x = b.copy()
    for c in range(N):  # L z = b
        F = V[c]
        o = c * B
        for j in range(B):
            for i in range(j + 1, B):
                x[o + i] -= F[i, j] * x[o + j]
        for t in range(cp[c], cp[c + 1]):
            r = ci[t]
            L = V[slot[r, c]]
            for i in range(B):
                s = 0.0
                for j in range(B):
                    s += L[i, j] * x[o + j]
                x[r * B + i] -= s
    for i in range(N * B):
        x[i] /= D[i]
    for c in range(N - 1, -1, -1):  # L^T x = z
        o = c * B
        for t in range(cp[c], cp[c + 1]):
            r = ci[t]
            L = V[slot[r, c]]
            for j in range(B):
                s = 0.0
                for i in range(B):
                    s += L[i, j] * x[r * B + i]
                x[o + j] -= s
        F = V[c]
        for j in range(B - 1, -1, -1):
            s = 0.0
            for i in range(j + 1, B):
                s += F[i, j] * x[o + i]
            x[o + j] -= s
    return x


@numba.njit(cache=True, nogil=True)
def _node_graph(indptr, indices, n, block):
    """(N, N) bool: nodes coupled by an entry of the pattern (indptr, indices)."""
    N = n // block
    adj = np.zeros((N, N), dtype=np.bool_)
    for r in range(n):
        for p in range(indptr[r], indptr[r + 1]):
            adj[r // block, indices[p] // block] = True
    return adj


@numba.njit(cache=True, nogil=True)
def factor_solve(base, step_of, slot, cp, ci, perm, blocks, lam, b):
    """x with ((A_lin + blocks) + lam I) x = b, and ok (False: exactly singular, x undefined).

    ``base`` holds A_lin's blocks in the factor's layout (``SPDSolver``); ``blocks`` (N, R, R)
    are added to the top-left R x R of each node's own diagonal block (E_rot's 9 x 9 on the
    entries of R), then ``lam`` to the diagonal: the order scipy.sparse summed them in.
    """
    N = step_of.shape[0]
    R = blocks.shape[1]
    V = base.copy()
    for m in range(N):
        st = step_of[m]
        for i in range(R):
            for j in range(R):
                V[st, i, j] += blocks[m, i, j]
    for st in range(N):
        for d in range(BLOCK):
            V[st, d, d] += lam
    n = N * BLOCK
    x = np.empty(n)
    D, ok = _factor(V, N, cp, ci, slot)
    if not ok:
        return x, False
    bp = np.empty(n)
    for i in range(n):
        bp[i] = b[perm[i]]
    z = _solve(V, D, N, cp, ci, slot, bp)
    for i in range(n):
        x[perm[i]] = z[i]
    return x, True


class SPDSolver:
    """Solves (A_lin + blocks + lam I) x = b, the normal equations of one frame's iterations.

    Built once a frame: a minimum-degree order of the nodes (each node's 12 unknowns kept
    together, in their own order), the block pattern of the factor and A_lin's values in it.
    An iteration (``factor_solve``, which the compiled iterations of ``deform_gn`` call) adds
    the per-node E_rot blocks (N, 9, 9: the top-left of each node's diagonal block, the
    entries of R) and the damping to a copy of those values, factors L D L^T and solves.

    Attributes
    ----------
    A_lin : scipy.sparse.csr_matrix
        The constant part, as given.
    nodes : ndarray of shape (N,), int64
        The nodes in elimination order (``step_of`` the inverse: the step of each node).
    """

    def __init__(self, A_lin: sp.csr_matrix, block: int = BLOCK):
        if block != BLOCK:
            raise ValueError(f"SPDSolver's kernels are compiled for blocks of {BLOCK} unknowns, got {block}")
        n = A_lin.shape[0]
        if n % block:
            raise ValueError(f"A_lin has {n} rows, not a multiple of the block size {block}")
        N = n // block
        lin = sp.csr_matrix(A_lin)
        lin.sum_duplicates()
        indptr, indices = lin.indptr.astype(np.int64), lin.indices.astype(np.int64)
        self.nodes, reach = _min_degree_fill(_node_graph(indptr, indices, n, block))
        self.step_of = step_of = np.empty(N, np.int64)
        step_of[self.nodes] = np.arange(N)
        self.slot, self.cp, self.ci = _block_layout(reach)
        self.base = _scatter_lin(indptr, indices, lin.data.astype(np.float64), step_of, self.slot, N + len(self.ci))
        self.perm = (block * self.nodes[:, None] + np.arange(block)[None, :]).ravel()
        self.A_lin, self.n, self.N = lin, n, N

    def solve(self, blocks: np.ndarray, lam: float, b: np.ndarray) -> np.ndarray:
        """``factor_solve`` of this frame; ``RuntimeError`` for an exactly singular matrix."""
        x, ok = factor_solve(self.base, self.step_of, self.slot, self.cp, self.ci, self.perm,
                             np.ascontiguousarray(blocks, dtype=np.float64), float(lam), np.ascontiguousarray(b, dtype=np.float64))
        if not ok:
            raise RuntimeError("the normal equations are singular")
        return x
