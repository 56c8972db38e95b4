"""Which transition candidates a pair of motions keeps (``transitions.pair_search``).

* ``local_minima``: the entries of a DistMotion block under the threshold that no entry within
  +-r undercuts (the paper's local minima);
* ``select``: the paper's greedy, cheapest first, each at least ``sep`` source frames from those
  kept; ``select_latency``: the product's greedy, the candidate that most lowers the mean wait
  of a tap at the source's tap moments (``tap_frames``: one pass of its loop, or the frames a
  take without a loop is played through) until the target is reached, ties by cost.
"""

from __future__ import annotations

import numba
import numpy as np
from scipy.ndimage import minimum_filter

from kinegraph.motion.graph.loops import Loop
from kinegraph.motion.graph.playback import Edge, PlaybackModel

__all__ = ["local_minima", "select", "select_latency", "tap_frames"]


@numba.njit(cache=True, nogil=True)
def _sparse_minima(D, ii, jj, r, out):  # pragma: no cover - numba
    R, C = D.shape
    for k in range(ii.shape[0]):
        i, j = ii[k], jj[k]
        d = D[i, j]
        ok = True
        for a in range(max(0, i - r), min(R, i + r + 1)):
            for b in range(max(0, j - r), min(C, j + r + 1)):
                if D[a, b] < d:
                    ok = False
                    break
            if not ok:
                break
        out[i, j] = ok


def local_minima(D: np.ndarray, r: int, limit: float = np.inf) -> np.ndarray:
    """Entries at most ``limit`` that no entry within +-r (in both directions) undercuts; outside
    the matrix counts as +inf (``minimum_filter`` with a constant +inf border, on the few
    entries under the limit only)."""
    cand = D <= limit
    if r <= 0:
        return cand & np.isfinite(D)
    ii, jj = np.nonzero(cand)
    out = np.zeros(D.shape, dtype=bool)
    if len(ii) * (2 * r + 1) ** 2 > 4 * D.size:  # dense: the separable filter is cheaper
        return (minimum_filter(D, size=2 * r + 1, mode="constant", cval=np.inf) >= D) & cand & np.isfinite(D)
    _sparse_minima(np.ascontiguousarray(D, dtype=np.float64), ii.astype(np.int64), jj.astype(np.int64), int(r), out)
    return out


def select(cands: list[tuple[float, int, int]], k: int, sep: int) -> list[tuple[float, int, int]]:
    """Greedy: cheapest first, each at least ``sep`` source frames from those kept."""
    out: list[tuple[float, int, int]] = []
    for c in sorted(cands):
        if all(abs(c[1] - o[1]) >= sep for o in out):
            out.append(c)
            if len(out) == k:
                break
    return out


def select_latency(cands, k: int, sep: int, F_a: int, loop_a: Loop | None, F_b: int, loop_b: Loop | None, n: int, n_loop: int,
                    taps: list[tuple[int, int]]) -> list[tuple[float, int, int]]:
    """Greedy: the candidate that most lowers the mean wait of the source's tap moments for the
    target (to its loop), then the next, each at least ``sep`` source frames from those kept."""
    if not cands or not taps:
        return select(cands, k, sep)
    la = None if loop_a is None else Edge(0, loop_a.end, 0, loop_a.start, n_loop)
    src = PlaybackModel([F_a], [la], [], start=(0, 0))
    f = np.array([t[0] for t in taps], dtype=np.int64)
    r = np.array([t[1] for t in taps], dtype=np.float64)
    P = np.array([c[1] for c in cands], dtype=np.int64)
    Q1 = np.array([c[2] + 1 for c in cands], dtype=np.int64)
    goal = np.full(len(cands), float(n))
    if loop_b is not None:
        goal += np.where(Q1 < loop_b.start, loop_b.start - Q1, 0)
        goal += np.where(Q1 > loop_b.end, F_b - Q1, 0)
    W = np.stack([r + src.waits(0, f, int(x)) for x in P - n + 1]) + goal[:, None]  # (candidates, taps)
    big = 10.0 * (F_a + F_b) + 1.0  # a tap no candidate answers counts as a very long wait
    W = np.where(np.isfinite(W), W, big)
    cost = np.array([c[0] for c in cands])
    cur = np.full(len(taps), big)
    chosen: list[int] = []
    free = np.ones(len(cands), dtype=bool)
    while len(chosen) < k and free.any():
        gain = cur.mean() - np.minimum(cur[None, :], W).mean(axis=1)
        gain = np.where(free, gain, -np.inf)
        best = np.flatnonzero(gain >= gain.max() - 1e-9)
        if gain.max() <= 1e-9 and chosen:
            break
        c = int(best[np.argmin(cost[best])])
        chosen.append(c)
        cur = np.minimum(cur, W[c])
        free &= np.abs(P - P[c]) >= sep
    return [cands[c] for c in chosen]


def tap_frames(F: int, loop: Loop | None, leave: tuple[int, int], land: tuple[int, int], n_loop: int) -> list[tuple[int, int]]:
    """The source's tap moments as the playback model has them: one pass of its loop, or (no
    loop) the frames from its first landing to its last exit."""
    if loop is not None:
        lp = Edge(0, loop.end, 0, loop.start, n_loop)
        return [(f, 0) for f in range(lp.q1 + lp.n, lp.p - lp.n + 1)] + [(lp.land, lp.span - k) for k in range(2 * lp.n)]
    return [(f, 0) for f in range(max(0, land[0]), min(F - 1, leave[1]) + 1)]
