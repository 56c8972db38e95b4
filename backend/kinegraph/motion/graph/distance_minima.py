"""Separated local minima of DistMotion (``distance``) over frame pairs, or along a band of lags.

The surface is computed in blocks (``local_minima_2d``) or row chunks of a band
(``local_minima_band``) with a halo of real values, never whole; a local minimum is a defined pair
no higher than its 8 neighbours (ties to the first in raster order), and minima close to a
cheaper one are suppressed (``_suppress``).
"""

from __future__ import annotations

import numba
import numpy as np

from kinegraph.motion.graph.distance import check_lags, prepared_window
from kinegraph.motion.graph.distance_kernels import Prepared, band_rows

__all__ = ["local_minima_2d", "local_minima_band"]


# Neighbours of (p, q) in the (p, q) plane, as (dp, dq, strict).  Ties are broken by raster
# order: a frame pair must be strictly below the neighbours that come before it and not above
# those after it, so a flat valley yields one minimum per connected run rather than all of it.
_NEIGHBOURS = tuple(
    (dp, dq, (dp, dq) < (0, 0)) for dp in (-1, 0, 1) for dq in (-1, 0, 1) if (dp, dq) != (0, 0)
)


def _minima_mask(H: np.ndarray, hr: int, hc: int, offsets) -> np.ndarray:
    """Local minima of the centre of H (halo hr rows, hc columns; inf = undefined)."""
    R = H.shape[0] - 2 * hr
    C = H.shape[1] - 2 * hc
    c = H[hr : hr + R, hc : hc + C]
    m = np.isfinite(c)
    for di, dj, strict in offsets:
        nb = H[hr + di : hr + di + R, hc + dj : hc + dj + C]
        m &= (c < nb) if strict else (c <= nb)
    return m


@numba.njit(cache=True)
def _suppress(p, q, radius):
    """Greedy non-maximum suppression in the order given (best first): keep a point unless a
    kept one lies within ``radius`` frames in both p and q.  Cells of side radius + 1 hold at
    most one kept point each, so only the 3 x 3 cells around a point need checking."""
    n = p.shape[0]
    keep = np.zeros(n, dtype=np.bool_)
    s = radius + 1
    cells = dict()
    cells[np.int64(-1 << 62)] = np.int64(0)  # fixes the key/value types for numba
    for i in range(n):
        ci = p[i] // s
        cj = q[i] // s
        ok = True
        for a in range(ci - 1, ci + 2):
            for b in range(cj - 1, cj + 2):
                key = a * np.int64(1 << 31) + b
                if key in cells:
                    k = cells[key]
                    if abs(p[k] - p[i]) <= radius and abs(q[k] - q[i]) <= radius:
                        ok = False
        if ok:
            keep[i] = True
            cells[ci * np.int64(1 << 31) + cj] = np.int64(i)
    return keep


def _finish(ps: list, qs: list, cs: list, radius: int):
    p = np.concatenate(ps) if ps else np.zeros(0, np.int64)
    q = np.concatenate(qs) if qs else np.zeros(0, np.int64)
    c = np.concatenate(cs) if cs else np.zeros(0, np.float32)
    order = np.lexsort((q, p, c))  # by cost, then p, then q: deterministic
    p, q, c = p[order], q[order], c[order]
    if radius > 0 and p.size:
        keep = _suppress(p, q, radius)
        p, q, c = p[keep], q[keep], c[keep]
    return p, q, c


def _check_minima_args(threshold, radius):
    if threshold is not None:
        threshold = float(threshold)
        if np.isnan(threshold):
            raise ValueError("threshold is NaN; pass a cost in metres or None for no threshold")
    if isinstance(radius, bool) or not isinstance(radius, (int, np.integer)) or radius < 0:
        raise ValueError(f"radius must be a non-negative integer number of frames, got {radius!r}")
    return threshold, int(radius)


def local_minima_2d(
    A,
    valid_a,
    B,
    valid_b,
    N,
    joint_mask=None,
    *,
    rows=None,
    cols=None,
    threshold: float | None = None,
    radius: int = 0,
    block: int = 2048,
):
    """Separated local minima of DistMotion(p, q) over all (or a block of) frame pairs.

    The surface is computed in blocks (each with a one-frame halo of real values, so a minimum
    at a block edge is judged against its true neighbours), never whole: memory is
    O(block^2 + number of local minima).  A local minimum is a defined pair no higher than its
    8 neighbours (undefined neighbours count as higher; ties go to the first in raster order).
    Minima in ``rows`` x ``cols`` are local minima of the whole surface.

    Parameters
    ----------
    A, valid_a, B, valid_b, N, joint_mask
        As for ``dist_motion``.
    rows, cols : (start, stop), optional
        Restrict p to rows and q to cols; default everything.
    threshold : float, optional
        Keep only minima with cost <= threshold (metres).
    radius : int
        Non-maximum suppression: a minimum is dropped when a cheaper kept one lies within
        ``radius`` frames in both p and q.  0 keeps every local minimum.
    block : int
        Block side in frames.

    Returns
    -------
    p, q : ndarray of shape (M,), int64
    cost : ndarray of shape (M,), float32
        Sorted by cost (then p, then q).
    """
    threshold, radius = _check_minima_args(threshold, radius)
    if isinstance(block, bool) or not isinstance(block, (int, np.integer)) or block < 1:
        raise ValueError(f"block must be a positive integer (frames per block side), got {block!r}")
    pre, (a0, b0), (R0, R1), (C0, C1) = prepared_window(A, valid_a, B, valid_b, N, joint_mask, rows, cols, 1)
    Fa, Fb = a0 + pre.Fa, b0 + pre.Fb  # last frame + 1 held (the motion's end when it matters)
    ps, qs, cs = [], [], []
    for r0 in range(R0, R1, block):
        r1 = min(r0 + block, R1)
        h0, h1 = max(0, r0 - 1), min(Fa, r1 + 1)  # rows with their halo, absolute frames
        # skip blocks without a defined pair (cheap: window validity is known)
        if not pre.wa[h0 - a0 : h1 - a0].any():
            continue
        for c0 in range(C0, C1, block):
            c1 = min(c0 + block, C1)
            g0, g1 = max(0, c0 - 1), min(Fb, c1 + 1)
            if not pre.wb[g0 - b0 : g1 - b0].any():
                continue
            H = np.full((r1 - r0 + 2, c1 - c0 + 2), np.inf, dtype=np.float32)
            H[h0 - r0 + 1 : h1 - r0 + 1, g0 - c0 + 1 : g1 - c0 + 1] = pre.block(h0 - a0, h1 - a0, g0 - b0, g1 - b0)
            m = _minima_mask(H, 1, 1, _NEIGHBOURS)
            if threshold is not None:
                m &= H[1:-1, 1:-1] <= threshold
            i, j = np.nonzero(m)
            ps.append(i.astype(np.int64) + r0)
            qs.append(j.astype(np.int64) + c0)
            cs.append(H[1:-1, 1:-1][i, j])
    return _finish(ps, qs, cs, radius)


def local_minima_band(
    A,
    valid_a,
    N,
    joint_mask=None,
    *,
    min_lag: int,
    max_lag: int,
    threshold: float | None = None,
    radius: int = 0,
    chunk: int = 16384,
):
    """Separated local minima of DistMotion(p, q) within one motion for min_lag <= q - p <= max_lag.

    The self-loop search of long motions: time linear in F, memory O(chunk x lags).  Minima are
    local minima of the whole (p, q) surface (the same rule as ``local_minima_2d``): lags just
    outside the band are computed as a halo so minima on the band's edge are judged correctly.

    Parameters
    ----------
    A : array_like of shape (F, J, 3)
    valid_a : array_like of shape (F,), bool, or None (all valid)
    N : int
        Window half-width, >= 1.
    joint_mask : ndarray of shape (J,), bool, optional
    min_lag, max_lag : int
        Inclusive range of q - p.
    threshold : float, optional
        Keep only minima with cost <= threshold (metres).
    radius : int
        Non-maximum suppression radius in frames (in both p and q); 0 keeps all.
    chunk : int
        Rows (frames p) computed at once.

    Returns
    -------
    p, q : ndarray of shape (M,), int64
    cost : ndarray of shape (M,), float32
        Sorted by cost (then p, then q).
    """
    threshold, radius = _check_minima_args(threshold, radius)
    if isinstance(chunk, bool) or not isinstance(chunk, (int, np.integer)) or chunk < 1:
        raise ValueError(f"chunk must be a positive integer number of frames, got {chunk!r}")
    pre = Prepared(A, valid_a, None, None, N, joint_mask, same=True)
    lo, hi = check_lags(min_lag, max_lag)
    F = pre.Fa
    L = hi - lo + 1
    # band coordinates (p, l) with lag = lo + l; neighbour (dp, dq) sits at (dp, dq - dp)
    offsets = tuple((dp, dq - dp, strict) for dp, dq, strict in _NEIGHBOURS)
    ps, qs, cs = [], [], []
    for r0 in range(0, F, chunk):
        r1 = min(r0 + chunk, F)
        if not pre.wa[max(0, r0 - 1) : r1 + 1].any():
            continue
        H = np.full((r1 - r0 + 2, L + 4), np.inf, dtype=np.float32)
        h0, h1 = max(0, r0 - 1), min(F, r1 + 1)
        H[h0 - r0 + 1 : h1 - r0 + 1] = band_rows(pre, lo - 2, hi + 2, h0, h1)
        m = _minima_mask(H, 1, 2, offsets)
        core = H[1:-1, 2:-2]
        if threshold is not None:
            m &= core <= threshold
        i, l = np.nonzero(m)
        ps.append(i.astype(np.int64) + r0)
        qs.append(i.astype(np.int64) + r0 + lo + l)
        cs.append(core[i, l])
    return _finish(ps, qs, cs, radius)
