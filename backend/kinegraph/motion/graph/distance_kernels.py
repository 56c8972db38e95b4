"""The compiled (numba) kernels of the fast DistMotion (``distance``, ``distance_minima``).

``Prepared`` holds two motions checked, masked and centred in float32 in the layouts the
kernels read; ``Prepared.block`` fills a block of the all-pairs matrix and ``band_rows`` rows
of one motion against itself along a band of lags. The kernels use the diagonal structure of
Eq. 2: each needed DistPose pair is computed once (``_pose_row``) and the window sums run
along diagonals in float64, the rows split into chunks over all threads.
"""

from __future__ import annotations

import numba
import numpy as np

from kinegraph.motion.graph.distance_inputs import (
    check_joints,
    check_mask,
    check_N,
    prepare_joints,
    prepare_pair,
    window_valid,
    zeroed,
)


#: Column tile width of the fast all-pairs kernel (frames); keeps a tile's data in cache.
_COL_TILE = 1024


# ---------------------------------------------------------------------------- numba kernels
@numba.njit(cache=True, nogil=True, fastmath=False)
def _pose_row(XA, t, BT, u0, width, out):
    """out[j] = DistPose(A[t], B[u0 + j]) for j < width; 0 where t or u0 + j is outside."""
    for j in range(width):
        out[j] = 0.0
    Fa = XA.shape[0]
    Fb = BT.shape[2]
    if t < 0 or t >= Fa:
        return
    jlo = max(0, -u0)
    jhi = min(width, Fb - u0)
    n = jhi - jlo
    if n <= 0:
        return
    o = out[jlo:jhi]
    J = XA.shape[1]
    for k in range(J):
        ax = XA[t, k, 0]
        ay = XA[t, k, 1]
        az = XA[t, k, 2]
        bx = BT[k, 0, u0 + jlo : u0 + jhi]
        by = BT[k, 1, u0 + jlo : u0 + jhi]
        bz = BT[k, 2, u0 + jlo : u0 + jhi]
        for j in range(n):
            dx = bx[j] - ax
            dy = by[j] - ay
            dz = bz[j] - az
            o[j] += np.sqrt(dx * dx + dy * dy + dz * dz)


@numba.njit(cache=True, parallel=True, fastmath=False)
def _block_kernel(XA, BT, wa, wb, N, r0, c0, items, out):
    """DistMotion for the work items (p0, p1, q0, q1) into out[p - r0, q - c0] (float32).

    Per item, rows are swept top to bottom; S[q] holds the window sum of (p, q) and follows
    W(p, q) = W(p-1, q-1) + DistPose(p+N, q+N) - DistPose(p-N, q-N).  DistPose rows p-N .. p+N
    over columns q0+1-N .. q1+N-1 are kept in a ring of 2N+1 rows, each computed once.
    """
    M = 2 * N + 1
    inv = 1.0 / (2 * N)
    for it in numba.prange(items.shape[0]):
        p0 = items[it, 0]
        p1 = items[it, 1]
        q0 = items[it, 2]
        q1 = items[it, 3]
        C = q1 - q0
        W = C + 2 * N - 1
        u_lo = q0 - N + 1
        ring = np.empty((M, W), dtype=np.float32)
        S = np.empty(C)
        S2 = np.empty(C)
        base = p0 - N  # ring slot of DistPose row t is (t - base) % M
        for t in range(p0 + 1 - N, p0 + N + 1):
            _pose_row(XA, t, BT, u_lo, W, ring[(t - base) % M])
        for p in range(p0, p1):
            if p > p0:
                t = p + N
                _pose_row(XA, t, BT, u_lo, W, ring[(t - base) % M])
                add = ring[(p + N - base) % M]
                sub = ring[(p - N - base) % M]
                # S2[q] = S[q-1] + add[q + N - u_lo] - sub[q - N - u_lo], local index c = q - q0
                for c in range(1, C):
                    S2[c] = S[c - 1] + add[c + 2 * N - 1] - sub[c - 1]
            # the column entering at the left edge (and every column on the first row): full sum
            cstop = C if p == p0 else 1
            for c in range(cstop):
                s = 0.0
                for i in range(1 - N, N + 1):
                    s += ring[(p + i - base) % M][c + i + N - 1]
                S2[c] = s
            S, S2 = S2, S
            row = out[p - r0]
            okp = wa[p]
            for c in range(C):
                q = q0 + c
                if okp and wb[q]:
                    row[q - c0] = S[c] * inv
                else:
                    row[q - c0] = np.inf


@numba.njit(cache=True, parallel=True, fastmath=False)
def _band_kernel(XA, AT, wv, N, lag0, chunks, out):
    """out[p - chunks[0,0], l] = DistMotion(p, p + lag0 + l) within one motion (float32).

    Each column is one diagonal, so the running window sums need no shifting:
    S[l] += DistPose(p+N, p+N+lag) - DistPose(p-N, p-N+lag).
    """
    F = XA.shape[0]
    L = out.shape[1]
    M = 2 * N + 1
    inv = 1.0 / (2 * N)
    o0 = chunks[0, 0]
    for it in numba.prange(chunks.shape[0]):
        p0 = chunks[it, 0]
        p1 = chunks[it, 1]
        ring = np.empty((M, L), dtype=np.float32)
        S = np.zeros(L)
        base = p0 - N
        for t in range(p0 + 1 - N, p0 + N + 1):
            r = ring[(t - base) % M]
            _pose_row(XA, t, AT, t + lag0, L, r)
            for l in range(L):
                S[l] += r[l]
        for p in range(p0, p1):
            if p > p0:
                t = p + N
                add = ring[(t - base) % M]
                _pose_row(XA, t, AT, t + lag0, L, add)
                sub = ring[(p - N - base) % M]
                for l in range(L):
                    S[l] += add[l] - sub[l]
            row = out[p - o0]
            okp = wv[p]
            for l in range(L):
                q = p + lag0 + l
                if okp and q >= 0 and q < F and wv[q]:
                    row[l] = S[l] * inv
                else:
                    row[l] = np.inf


def _split(lo: int, hi: int, parts: int) -> list[tuple[int, int]]:
    n = hi - lo
    parts = max(1, min(parts, n))
    return [(lo + n * i // parts, lo + n * (i + 1) // parts) for i in range(parts)]


def _row_parts(R: int) -> int:
    """Row chunks per block: enough to feed every thread, few enough that the 2N-row start-up
    of each chunk stays small."""
    threads = numba.get_num_threads()
    return max(threads, min(4 * threads, R // 256))


class Prepared:
    """Checked, masked, centred float32 copies of two motions in the layouts the kernels read."""

    def __init__(self, A, valid_a, B, valid_b, N, joint_mask, same: bool = False, first=(0, 0)):
        if same:
            N = check_N(N)
            A = check_joints(A, "A")
            mask = check_mask(joint_mask, A.shape[1])
            XA, va = prepare_joints(A, valid_a, mask, "A")
            XB, vb = XA, va
        else:
            XA, va, XB, vb, N = prepare_pair(A, valid_a, B, valid_b, N, joint_mask, first)
        self.N = N
        # Distances do not change under a common translation; centring both motions on A's
        # mean keeps coordinates near 0 so that float32 DistPose terms lose nothing that
        # matters (about 1e-7 relative; window sums are float64).
        nva = int(va.sum())
        centre = XA.sum(axis=(0, 1), where=va[:, None, None], dtype=np.float64) / max(1, nva * XA.shape[1])
        self.XA = zeroed(XA, va, np.float32, centre)  # (Fa, J, 3)
        XB = self.XA if same else zeroed(XB, vb, np.float32, centre)
        self.BT = np.ascontiguousarray(XB.transpose(1, 2, 0))  # (J, 3, Fb)
        self.wa = window_valid(va, N)
        self.wb = window_valid(vb, N)
        self.Fa = XA.shape[0]
        self.Fb = XB.shape[0]

    def block(self, r0: int, r1: int, c0: int, c1: int) -> np.ndarray:
        out = np.empty((r1 - r0, c1 - c0), dtype=np.float32)
        if out.size == 0:
            return out
        items = [
            (p0, p1, q0, q1)
            for q0, q1 in _split(c0, c1, -(-(c1 - c0) // _COL_TILE))
            for p0, p1 in _split(r0, r1, _row_parts(r1 - r0))
        ]
        with numba.parallel_chunksize(1):  # hand out work items one at a time: threads stay busy
            _block_kernel(self.XA, self.BT, self.wa, self.wb, self.N, r0, c0, np.asarray(items, dtype=np.int64), out)
        return out


def band_rows(pre: Prepared, lo: int, hi: int, p0: int, p1: int) -> np.ndarray:
    out = np.empty((p1 - p0, hi - lo + 1), dtype=np.float32)
    if out.size == 0:
        return out
    chunks = np.asarray(_split(p0, p1, _row_parts(p1 - p0)), dtype=np.int64)
    with numba.parallel_chunksize(1):
        _band_kernel(pre.XA, pre.BT, pre.wa, pre.N, lo, chunks, out)
    return out
