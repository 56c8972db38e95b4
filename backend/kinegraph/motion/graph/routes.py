"""The route search of the playback model (``playback.PlaybackModel._routes``), compiled: a binary
min-heap of (key, id) pairs and Dijkstra over transitions. Kept apart from the model's rules so
that they read as Python; a shortcut round (``bridges``) plans every target's routes on several
trial graphs, which is why this part is numba.
"""

from __future__ import annotations

import numba
import numpy as np

__all__ = ["dijkstra"]


@numba.njit(cache=True, nogil=True)
def _heap_push(keys, ids, size, key, i):  # pragma: no cover - numba
    """Push (key, i) on the binary min-heap of (key, id) pairs in keys/ids[:size]; the new size."""
    j = size
    keys[j], ids[j] = key, i
    while j > 0:
        up = (j - 1) // 2
        if keys[up] < keys[j] or (keys[up] == keys[j] and ids[up] < ids[j]):
            break
        keys[up], keys[j] = keys[j], keys[up]
        ids[up], ids[j] = ids[j], ids[up]
        j = up
    return size + 1


@numba.njit(cache=True, nogil=True)
def _heap_pop(keys, ids, size):  # pragma: no cover - numba
    """Pop the least (key, id) pair (ties by the lower id, as heapq with tuples); (key, id, size)."""
    key, i = keys[0], ids[0]
    size -= 1
    keys[0], ids[0] = keys[size], ids[size]
    j = 0
    while True:
        a, c = 2 * j + 1, 2 * j + 2
        m = j
        if a < size and (keys[a] < keys[m] or (keys[a] == keys[m] and ids[a] < ids[m])):
            m = a
        if c < size and (keys[c] < keys[m] or (keys[c] == keys[m] and ids[c] < ids[m])):
            m = c
        if m == j:
            break
        keys[m], keys[j] = keys[j], keys[m]
        ids[m], ids[j] = ids[j], ids[m]
        j = m
    return key, i, size


@numba.njit(cache=True, nogil=True)
def dijkstra(T, init, init_g, src, ptr, idx, flat, off, cols, out_pos, span, arrives):  # pragma: no cover - numba
    """``PlaybackModel._routes``'s Dijkstra over transitions (G, next, pop order): from each
    transition i popped at d, every e into i's source that does not arrive at the target gets
    ``span(e) + wait(land(e) -> entry(i)) + d`` if that is less (ties: the lower i). Every wait is
    at least one step, so all of e's minimisers are popped before e."""
    g = np.full(T, np.inf)
    nxt = np.full(T, -1, dtype=np.int64)
    done = np.zeros(T, dtype=np.bool_)
    order = np.empty(T, dtype=np.int64)
    n_order = 0
    cap = len(init) + 1
    for m in range(len(ptr) - 1):
        cap += ptr[m + 1] - ptr[m]
    cap = max(cap * 4, 16)
    keys = np.empty(cap, dtype=np.float64)
    ids = np.empty(cap, dtype=np.int64)
    size = 0
    for j in range(len(init)):
        g[init[j]] = init_g[j]
        size = _heap_push(keys, ids, size, init_g[j], init[j])
    while size > 0:
        d, i, size = _heap_pop(keys, ids, size)
        if done[i]:
            continue
        done[i] = True
        order[n_order] = i
        n_order += 1
        s = src[i]
        for r in range(ptr[s + 1] - ptr[s]):
            e = idx[ptr[s] + r]
            if arrives[e] or done[e]:
                continue
            nd = span[e] + flat[off[s] + r * cols[s] + out_pos[i]] + d
            ge = g[e]
            if nd < ge or (nd == ge and i < nxt[e]):
                if nd < ge:
                    if size == len(keys):  # grow the heap
                        k2 = np.empty(2 * size, dtype=np.float64)
                        i2 = np.empty(2 * size, dtype=np.int64)
                        k2[:size] = keys[:size]
                        i2[:size] = ids[:size]
                        keys, ids = k2, i2
                    size = _heap_push(keys, ids, size, nd, e)
                g[e] = nd
                nxt[e] = i
    return g, nxt, order[:n_order]
