"""The route search of the playback model (``playback.PlaybackModel._routes``), compiled: a binary
min-heap of (key, id) pairs and Dijkstra over transitions (``dijkstra_added``: the same result for
a graph with one transition more, from the routes of the graph without it), the steps along the routes found
(``loop_steps``), the first transition of every tap moment (``tap_choice``), the waits of many
standing frames and entries at once (``wait_grid``) and a pair's median and worst wait
(``figures``). Kept apart from the model's rules so
that they read as Python; a shortcut round (``bridges``) plans every target's routes on several
trial graphs, which is why this part is numba.
"""

from __future__ import annotations

import numba
import numpy as np

__all__ = ["dijkstra", "dijkstra_added", "loop_steps", "tap_choice", "wait_grid", "figures"]


@numba.njit(cache=True, nogil=True)
def _heap_push(keys, ids, size, key, i):  # pragma: no cover - numba
    """Push (key, i) on the binary min-heap of (key, id) pairs in keys/ids[:size], the arrays
    doubled first when full; the (maybe new) arrays and the new size."""
    if size == len(keys):
        k2 = np.empty(max(2 * size, 16), dtype=np.float64)
        i2 = np.empty(max(2 * size, 16), dtype=np.int64)
        k2[:size] = keys[:size]
        i2[:size] = ids[:size]
        keys, ids = k2, i2
    j = size
    keys[j], ids[j] = key, i
    while j > 0:
        up = (j - 1) // 2
        if keys[up] < keys[j] or (keys[up] == keys[j] and ids[up] < ids[j]):
            break
        keys[up], keys[j] = keys[j], keys[up]
        ids[up], ids[j] = ids[j], ids[up]
        j = up
    return keys, ids, size + 1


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
        keys, ids, size = _heap_push(keys, ids, size, init_g[j], init[j])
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
                    keys, ids, size = _heap_push(keys, ids, size, nd, e)
                g[e] = nd
                nxt[e] = i
    return g, nxt, order[:n_order]



@numba.njit(cache=True, nogil=True)
def _next_of(e, g, ptr, flat, off, cols, out_pos, span, target, in_pos, first_out, out_list):  # pragma: no cover - numba
    """The lowest-index transition i out of e's target with span(e) + wait + g[i] == g[e]."""
    m, s = target[e], in_pos[e]  # e's row among the transitions into its target
    best = -1
    for j in range(first_out[m + 1] - first_out[m]):
        i = out_list[first_out[m] + j]
        nd = span[e] + flat[off[m] + s * cols[m] + out_pos[i]] + g[i]
        if nd == g[e] and (best < 0 or i < best):
            best = i
    return best


@numba.njit(cache=True, nogil=True)
def dijkstra_added(T, g0, nxt0, t, t_arrives, t_init, src, ptr, idx, flat, off, cols, out_pos, span, arrives, target,
                   in_pos, first_out, out_list):  # pragma: no cover - numba
    """``dijkstra``'s (G, next) for a graph whose last transition t is new, from the graph
    without it (g0, nxt0 of its T - 1 transitions; the others keep their indices).

    Every G is a whole number of steps (spans, waits and half-widths are), so sums are exact in
    any order and G is the graph's least time; a transition's next is then the lowest-index
    minimiser, however it was found. Only transitions whose route now runs through t get less:
    t's own G (from the old G after it), then decreases spread backwards in order of the new G;
    ``next`` is found anew for every transition into the source of a changed one."""
    g = np.full(T, np.inf)
    g[: T - 1] = g0
    nxt = np.full(T, -1, dtype=np.int64)
    nxt[: T - 1] = nxt0
    if t_arrives:
        g[t] = t_init
    else:
        c = target[t]
        r = in_pos[t]
        for j in range(first_out[c + 1] - first_out[c]):
            i = out_list[first_out[c] + j]
            if i != t:
                nd = span[t] + flat[off[c] + r * cols[c] + out_pos[i]] + g[i]
                if nd < g[t]:
                    g[t] = nd
    changed = np.zeros(T, dtype=np.bool_)
    if not np.isfinite(g[t]):
        return g, nxt
    keys = np.empty(16, dtype=np.float64)
    ids = np.empty(16, dtype=np.int64)
    keys, ids, size = _heap_push(keys, ids, 0, g[t], t)
    while size > 0:
        d, i, size = _heap_pop(keys, ids, size)
        if changed[i] or d > g[i]:
            continue
        changed[i] = True
        s = src[i]
        for r in range(ptr[s + 1] - ptr[s]):
            e = idx[ptr[s] + r]
            if arrives[e]:
                continue
            nd = span[e] + flat[off[s] + r * cols[s] + out_pos[i]] + d
            if nd < g[e]:
                g[e] = nd
                keys, ids, size = _heap_push(keys, ids, size, nd, e)
    redo = np.zeros(T, dtype=np.bool_)
    for i in range(T):
        if changed[i]:
            s = src[i]
            for r in range(ptr[s + 1] - ptr[s]):
                redo[idx[ptr[s] + r]] = True
    redo[t] = True
    for e in range(T):
        if redo[e] and not arrives[e] and np.isfinite(g[e]):
            nxt[e] = _next_of(e, g, ptr, flat, off, cols, out_pos, span, target, in_pos, first_out, out_list)
    return g, nxt

@numba.njit(cache=True, nogil=True)
def loop_steps(T, order, nxt, g, goal, arrives):  # pragma: no cover - numba
    """Per transition, steps until the target's loop along the routes ``dijkstra`` found (inf
    where none): ``goal`` for one that arrives, else ``g[i] - g[next] + loop[next]``, in pop order
    (a transition's next one was popped before it)."""
    loop = np.full(T, np.inf)
    for j in range(len(order)):
        i = order[j]
        if arrives[i]:
            loop[i] = goal[i]
        else:
            loop[i] = g[i] - g[nxt[i]] + loop[nxt[i]]
    return loop


@numba.njit(cache=True, nogil=True)
def tap_choice(RW, outs, g, g1):  # pragma: no cover - numba
    """``PlaybackModel.tap_waits`` from the tap grid RW (transitions out of a x tap moments): per
    tap moment the least ``RW[k] + g[outs[k]]`` over the usable rows (finite g; the first minimum
    on ties), and (until the loop, until the first frame, first transition; inf/-1 where none)."""
    n_taps = RW.shape[1]
    frame = np.full(n_taps, np.inf)
    first = np.full(n_taps, -1, dtype=np.int64)
    loop = np.full(n_taps, np.inf)
    rows = np.empty(len(outs), dtype=np.int64)
    n_rows = 0
    for k in range(len(outs)):
        if np.isfinite(g[outs[k]]):
            rows[n_rows] = k
            n_rows += 1
    if n_rows == 0:
        return loop, frame, first
    for c in range(n_taps):
        best = RW[rows[0], c] + g[outs[rows[0]]]
        kb = 0
        for r in range(1, n_rows):
            v = RW[rows[r], c] + g[outs[rows[r]]]
            if v < best:
                best, kb = v, r
        frame[c] = best
        if np.isfinite(best):
            u = outs[rows[kb]]
            first[c] = u
            loop[c] = best - g[u] + g1[u]
    return loop, frame, first


@numba.njit(cache=True, nogil=True)
def wait_grid(f, x, has_loop, entry, land, p, q1, cut, hi):  # pragma: no cover - numba
    """``PlaybackModel.wait`` of one motion for every standing frame f[i] (rows) and entry x[j]
    (columns), float64, inf where never; the motion's loop (``has_loop``: its entry, land, p and
    q1), its cut frame (loop start, else lo) and hi."""
    out = np.full((len(f), len(x)), np.inf)
    for i in range(len(f)):
        fi = f[i]
        for j in range(len(x)):
            xj = x[j]
            if xj >= fi + 1:
                out[i, j] = float(xj - fi)
            elif has_loop and fi + 1 <= entry:
                if xj >= land + 1:
                    out[i, j] = float(xj - fi + p - q1 + 1)
            elif xj >= cut + 1:
                out[i, j] = float(max(hi, fi) - fi + 1 + xj - cut)
    return out


@numba.njit(cache=True, nogil=True)
def figures(frame):  # pragma: no cover - numba
    """(number finite, median, max) of the finite values of ``frame``, as ``np.median`` and
    ``max`` give them (an even count: the mean of the two middle values); 0, inf, inf when none."""
    vals = frame[np.isfinite(frame)]
    k = len(vals)
    if k == 0:
        return 0, np.inf, np.inf
    vals = np.sort(vals)
    med = vals[k // 2] if k % 2 else (vals[k // 2 - 1] + vals[k // 2]) / 2.0
    return k, med, vals[k - 1]
