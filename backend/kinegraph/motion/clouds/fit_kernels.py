"""The numba kernels of the cloud/skeleton fit error (``fit_error``, ``exemplar_index``).

A skeleton becomes primitives (``prims``: its joints, or its bones as segments), and a cloud's
points are measured against the nearest of them (``mean_dist``), in blocks of points so the
inner loop vectorises. ``fit_pairs_kernel`` runs that over (frame, skeleton) pairs, parallel over
pairs; ``fit_grid_kernel`` over every (point subset, skeleton) of a grid, serial for small grids.
"""

from __future__ import annotations

import numba
import numpy as np


@numba.njit(cache=True, nogil=True)
def prims(sk, jmask, bones, use_bones, sx, sy, sz, out):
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
def mean_dist(pts, idx0, idx1, step, prim, K, use_bones):
    """Mean distance of pts[idx0:idx1:step] to the nearest of K primitives (``prims``).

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
def fit_pairs_kernel(points, offsets, frames, skels, masks, shifts, max_points, bones, use_bones):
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
        K = prims(skels[m], masks[m], bones, use_bones, shifts[m, 0], shifts[m, 1], shifts[m, 2], prim)
        out[m] = mean_dist(points, i0, i1, step, prim, K, use_bones)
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
                K = prims(skels[s], masks[s], bones, use_bones, sx, sy, sz, prim)
                out[q, s] = mean_dist(subsets[q], 0, n, 1, prim, K, use_bones)
    return out


_fit_grid_par = numba.njit(parallel=True, cache=True, nogil=True)(_fit_grid_impl)
_fit_grid_ser = numba.njit(parallel=False, cache=True, nogil=True)(_fit_grid_impl)


def fit_grid_kernel(subsets, sub_shift, skels, masks, skel_shift, bones, use_bones):
    """(Q, S) grid of fit errors; serial for small grids (a parallel region costs more there)."""
    fn = _fit_grid_par if subsets.shape[0] * skels.shape[0] * subsets.shape[1] >= 200_000 else _fit_grid_ser
    return fn(subsets, sub_shift, skels, masks, skel_shift, bones, use_bones)
