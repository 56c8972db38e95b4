"""The numba kernels of floor-aligned DistMotion (``align``).

One kernel a shape of query: every pair of given rows and columns (``aligned_kernel``, with the
transforms), a band of lags of one motion (``aligned_band_kernel``), a rectangle of frame pairs
pruned by lower bounds (``aligned_rect_kernel``) and a list of pairs (``aligned_pairs_kernel``).

Each kernel sums a window's cross and dot products, solves the closed-form floor transform
(``_floor_transform``) and adds up the aligned window's joint distances (``_window_distance``,
which stops early above a cap). The drivers, with their checks and array layouts, are in
``align``.
"""

from __future__ import annotations

import numba
import numpy as np


@numba.njit(cache=True, nogil=True)
def aligned_kernel(A, va, B, vb, N, mask, rows, cols, ia, ib, out, ang, tx, tz):  # pragma: no cover - numba
    J = A.shape[1]
    Fa, Fb = A.shape[0], B.shape[0]
    for r in range(rows.shape[0]):
        p = rows[r]
        for c in range(cols.shape[0]):
            q = cols[c]
            out[r, c] = np.inf
            if p + 1 - N < 0 or p + N >= Fa or q + 1 - N < 0 or q + N >= Fb:
                continue
            ok = True
            for k in range(1 - N, N + 1):
                if not va[p + k] or not vb[q + k]:
                    ok = False
                    break
            if not ok:
                continue
            # weighted means and cross terms over the window and the joint mask
            sw = 0.0
            mai = 0.0
            maj = 0.0
            mbi = 0.0
            mbj = 0.0
            for k in range(1 - N, N + 1):
                for jj in range(J):
                    if mask[jj]:
                        sw += 1.0
                        mai += A[p + k, jj, ia]
                        maj += A[p + k, jj, ib]
                        mbi += B[q + k, jj, ia]
                        mbj += B[q + k, jj, ib]
            mai /= sw
            maj /= sw
            mbi /= sw
            mbj /= sw
            cr = 0.0
            dt = 0.0
            for k in range(1 - N, N + 1):
                for jj in range(J):
                    if mask[jj]:
                        ai = A[p + k, jj, ia] - mai
                        aj = A[p + k, jj, ib] - maj
                        bi = B[q + k, jj, ia] - mbi
                        bj = B[q + k, jj, ib] - mbj
                        cr += bi * aj - bj * ai
                        dt += bi * ai + bj * aj
            th = np.arctan2(cr, dt)
            cs = np.cos(th)
            sn = np.sin(th)
            ti = mai - (cs * mbi - sn * mbj)
            tj = maj - (sn * mbi + cs * mbj)
            tot = 0.0
            for k in range(1 - N, N + 1):
                for jj in range(J):
                    if mask[jj]:
                        bi = B[q + k, jj, ia]
                        bj = B[q + k, jj, ib]
                        di = A[p + k, jj, ia] - (cs * bi - sn * bj + ti)
                        dj = A[p + k, jj, ib] - (sn * bi + cs * bj + tj)
                        du = 0.0
                        for ax in range(3):
                            if ax != ia and ax != ib:
                                du = A[p + k, jj, ax] - B[q + k, jj, ax]
                        tot += np.sqrt(di * di + dj * dj + du * du)
            out[r, c] = tot / (2 * N)
            ang[r, c] = th
            tx[r, c] = ti
            tz[r, c] = tj


@numba.njit(cache=True, nogil=True, inline="always")
def _floor_transform(sc, sd, n, mai, maj, mbi, mbj):  # pragma: no cover - numba
    """The rotation about the vertical (cos, sin) and the floor translation (ti, tj) that map B's
    window onto A's least-squares (Kovar et al.), from the window's sums: ``sc``, ``sd`` the
    uncentred cross terms sum(b_i a_j - b_j a_i), sum(b_i a_i + b_j a_j) over its ``n`` points,
    ``ma*``, ``mb*`` the means. Inlined, so it compiles under each caller's flags."""
    cr = sc - n * (mbi * maj - mbj * mai)  # centred sums: sum (b - mb)(a - ma) = sum b a - n mb ma
    dt = sd - n * (mbi * mai + mbj * maj)
    th = np.arctan2(cr, dt)
    cs = np.cos(th)
    sn = np.sin(th)
    return cs, sn, mai - (cs * mbi - sn * mbj), maj - (sn * mbi + cs * mbj)


@numba.njit(cache=True, nogil=True, inline="always")
def _window_distance(Ai, Aj, Au, p, Bi, Bj, Bu, q, N, cs, sn, ti, tj, cap):  # pragma: no cover - numba
    """Sum over the window p+1-N..p+N (and q's) of the joint distances after moving B by the
    transform; stops after the first frame whose running sum exceeds ``cap`` (``np.inf``: never)."""
    tot = 0.0
    for w in range(1 - N, N + 1):
        for jj in range(Ai.shape[1]):
            bi = Bi[q + w, jj]
            bj = Bj[q + w, jj]
            ddi = Ai[p + w, jj] - (cs * bi - sn * bj + ti)
            ddj = Aj[p + w, jj] - (sn * bi + cs * bj + tj)
            du = Au[p + w, jj] - Bu[q + w, jj]
            tot += np.sqrt(ddi * ddi + ddj * ddj + du * du)
        if tot > cap:
            break
    return tot


@numba.njit(cache=True, nogil=True, parallel=True)
def aligned_band_kernel(Ci, Cj, Cu, Wi, Wj, bad, N, lo, hi, chunks, out):  # pragma: no cover - numba
    # Ci, Cj: floor coordinates of the used joints (F, J'); Cu: the vertical one; Wi, Wj: their
    # sums over the window of each frame; bad[f]: untracked frames before f.
    F, J = Ci.shape
    L = hi - lo + 1
    n = 2.0 * N * J
    for c in numba.prange(chunks.shape[0]):
        p0 = chunks[c, 0]
        p1 = chunks[c, 1]
        f0 = p0 + 1 - N  # frames f0 .. p1 - 1 + N hold the windows of rows p0 .. p1 - 1
        m = p1 - p0 + 2 * N - 1
        pc = np.zeros(m)
        pd = np.zeros(m)
        for p in range(p0, p1):
            for l in range(L):
                out[p, l] = np.inf
        for l in range(L):
            lag = lo + l
            # raw cross and dot products of frame f with frame f + lag, summed over joints
            for t in range(m):
                f = f0 + t
                g = f + lag
                if f < 0 or g < 0 or f >= F or g >= F:
                    continue
                sc = 0.0
                sd = 0.0
                for jj in range(J):
                    ai = Ci[f, jj]
                    aj = Cj[f, jj]
                    bi = Ci[g, jj]
                    bj = Cj[g, jj]
                    sc += bi * aj - bj * ai
                    sd += bi * ai + bj * aj
                pc[t] = sc
                pd[t] = sd
            for p in range(p0, p1):
                q = p + lag
                if p + 1 - N < 0 or p + N >= F or q + 1 - N < 0 or q + N >= F:
                    continue
                if bad[p + N + 1] - bad[p + 1 - N] != 0 or bad[q + N + 1] - bad[q + 1 - N] != 0:
                    continue
                mai = Wi[p] / n
                maj = Wj[p] / n
                mbi = Wi[q] / n
                mbj = Wj[q] / n
                sc = 0.0
                sd = 0.0
                for t in range(p - p0, p - p0 + 2 * N):
                    sc += pc[t]
                    sd += pd[t]
                cs, sn, ti, tj = _floor_transform(sc, sd, n, mai, maj, mbi, mbj)
                out[p, l] = _window_distance(Ci, Cj, Cu, p, Ci, Cj, Cu, q, N, cs, sn, ti, tj, np.inf) / (2 * N)


# ---------------------------------------------------------------------------- search kernels
# The transition search compares every frame pair of two motions' ranges. Along one diagonal
# (q - p fixed) the per-frame cross and dot products of the closed-form transform are shared by 2N
# consecutive pairs. And two lower bounds of the aligned distance that no floor transform can
# change are shared the same way, so pairs whose bound exceeds the largest cost any query keeps
# are never evaluated exactly:
# - the vertical part: sum_j |du_j| <= sum_j ||e_j|| (the transform has no vertical part);
# - the body's shape: for joints j, k of one frame, ||e_j|| + ||e_k|| >= | ||a_j - a_k|| -
#   ||b_j - b_k|| | (a rotation and a translation keep distances), so over a set P of joint pairs
#   in which no joint appears more than c times, sum_j ||e_j|| >= (1 / c) sum_P |d_a - d_b|
#   (P: a cycle through the joints, c = 2).


@numba.njit(cache=True, nogil=True, parallel=True, fastmath={"reassoc", "contract", "nsz"})
def aligned_rect_kernel(Ai, Aj, Au, Bi, Bj, Bu, SA, SB, inv_c, WAi, WAj, WBi, WBj, badA, badB, N, r0, r1, c0, c1, limit,
                         out, lb, want_lb):  # pragma: no cover - numba
    Fa, J = Ai.shape
    Fb = Bi.shape[0]
    P = SA.shape[1]
    n = 2.0 * N * J
    d_lo = c0 - r1
    d_hi = c1 - r0
    for di_ in numba.prange(d_hi - d_lo + 1):
        delta = d_lo + di_
        p_lo = max(r0, c0 - delta)
        p_hi = min(r1, c1 - delta)
        if p_hi < p_lo:
            continue
        f0 = p_lo + 1 - N
        m = p_hi - p_lo + 2 * N
        pv = np.zeros(m)
        for t in range(m):  # the bound of each frame pair along the diagonal
            f = f0 + t
            g = f + delta
            if f < 0 or g < 0 or f >= Fa or g >= Fb:
                continue
            sv = 0.0
            for jj in range(J):
                sv += abs(Au[f, jj] - Bu[g, jj])
            ss = 0.0
            for k in range(P):
                ss += abs(SA[f, k] - SB[g, k])
            ss *= inv_c
            pv[t] = sv if sv > ss else ss
        for p in range(p_lo, p_hi + 1):
            q = p + delta
            r = p - r0
            c = q - c0
            out[r, c] = np.inf
            if want_lb:
                lb[r, c] = np.inf
            if p + 1 - N < 0 or p + N >= Fa or q + 1 - N < 0 or q + N >= Fb:
                continue
            if badA[p + N + 1] - badA[p + 1 - N] != 0 or badB[q + N + 1] - badB[q + 1 - N] != 0:
                continue
            sv = 0.0
            for t in range(p - p_lo, p - p_lo + 2 * N):
                sv += pv[t]
            bound = sv / (2 * N)
            if want_lb:
                lb[r, c] = bound
            if bound > limit:
                continue
            # the closed-form transform of this pair's windows (as aligned_kernel)
            sc = 0.0
            sd = 0.0
            for k in range(1 - N, N + 1):
                for jj in range(J):
                    ai = Ai[p + k, jj]
                    aj = Aj[p + k, jj]
                    bi = Bi[q + k, jj]
                    bj = Bj[q + k, jj]
                    sc += bi * aj - bj * ai
                    sd += bi * ai + bj * aj
            mai = WAi[p] / n
            maj = WAj[p] / n
            mbi = WBi[q] / n
            mbj = WBj[q] / n
            cs, sn, ti, tj = _floor_transform(sc, sd, n, mai, maj, mbi, mbj)
            cap = limit * (2 * N)
            tot = _window_distance(Ai, Aj, Au, p, Bi, Bj, Bu, q, N, cs, sn, ti, tj, cap)
            if tot > cap:  # already above the limit: leave it unevaluated (+inf)
                continue
            out[r, c] = tot / (2 * N)


@numba.njit(cache=True, nogil=True, parallel=True)
def aligned_pairs_kernel(Ai, Aj, Au, Bi, Bj, Bu, N, P, Q, out):  # pragma: no cover - numba
    J = Ai.shape[1]
    n = 2.0 * N * J
    for k in numba.prange(P.shape[0]):
        p = P[k]
        q = Q[k]
        mai = 0.0
        maj = 0.0
        mbi = 0.0
        mbj = 0.0
        sc = 0.0
        sd = 0.0
        for w in range(1 - N, N + 1):
            for jj in range(J):
                ai = Ai[p + w, jj]
                aj = Aj[p + w, jj]
                bi = Bi[q + w, jj]
                bj = Bj[q + w, jj]
                mai += ai
                maj += aj
                mbi += bi
                mbj += bj
                sc += bi * aj - bj * ai
                sd += bi * ai + bj * aj
        mai /= n
        maj /= n
        mbi /= n
        mbj /= n
        cs, sn, ti, tj = _floor_transform(sc, sd, n, mai, maj, mbi, mbj)
        out[k] = _window_distance(Ai, Aj, Au, p, Bi, Bj, Bu, q, N, cs, sn, ti, tj, np.inf) / (2 * N)
