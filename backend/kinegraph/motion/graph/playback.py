"""The playback model of a motion graph (format ``kinegraph.graph/2``; docs/graph-json.md "Playback").

A motion graph in the sense of Kovar, Gleicher and Pighin (2002): a motion's own continuation
(frame f -> f + 1) is an edge like any other, the loop and the transitions are the others. A
player loops unless it is heading for a transition later in the motion, lands wherever a
transition lands and plays forward from there, and plans routes by least time. This module is
the one Python implementation of those rules; the switch latency (``quality``), the graph health
(``health``) and the viewer-package encoder use it, and ``viewer/src/player.js`` implements the
same rules for the tablet. Golden cases from real builds (``tests/golden/playback_cases.json``)
keep the two identical.

Symbols: an edge E goes from frame p of motion a to frame q1 of motion b with splice half-width n:

- ``entry(E) = p - n + 1``: the source frame its first shown frame stands in for;
- ``land(E) = q1 + n - 1`` (n = 0: q1): where the player stands when the edge's frames are done;
- ``span(E) = max(2n - 1, 0)``: steps from its first shown frame until then.

"Standing at (m, f)" means the player has just shown motion m's frame f (or the last frame of an
edge that lands there); every step shows one frame. All waits are whole numbers of steps.

Pure: numbers in, numbers out; no numpy arrays of frames, no I/O. The route search (Dijkstra over
transitions, ``routes.dijkstra``), the waits of many frames at once and the choice at every tap
moment are compiled with numba (``routes.py``): a shortcut round plans every target's routes on
several trial graphs. A trial graph is its round's graph with one transition appended;
``PlaybackModel.routes_from`` then finds its routes from the round's (the same result).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Mapping, Sequence

import numpy as np

from kinegraph.motion.graph.routes import dijkstra, dijkstra_added, loop_steps, tap_choice, wait_grid

__all__ = ["Edge", "PlaybackModel", "model_of", "model_from_graph_json", "INF"]

INF = math.inf


@dataclass(frozen=True)
class Edge:
    """A loop or a transition: after frame ``p`` of ``source`` comes frame ``q1`` of ``target``.

    ``n`` is the splice half-width (0: a cut); ``matrix`` the 4x4 row-major floor transform
    (target coordinates into source coordinates) or None for the identity.
    """

    source: int
    p: int
    target: int
    q1: int
    n: int
    matrix: tuple[tuple[float, ...], ...] | None = None

    @property
    def entry(self) -> int:
        return self.p - self.n + 1

    @property
    def land(self) -> int:
        return self.q1 + self.n - 1 if self.n > 0 else self.q1

    @property
    def span(self) -> int:
        return max(2 * self.n - 1, 0)


class PlaybackModel:
    """Waits, plans and routes of the /2 playback rules for one graph.

    Parameters
    ----------
    n_frames : sequence of int, length M
    loops : sequence of (Edge or None), length M
        Each motion's loop edge (source = target = the motion, p = loop end, q1 = loop start).
    transitions : sequence of Edge
        In graph.json order; indices into this list are the transition indices.
    start : (int, int), optional
        (motion, frame) the player starts at; default the loop start of the first motion with a
        loop, else frame 0 of motion 0.
    """

    def __init__(self, n_frames: Sequence[int], loops: Sequence[Edge | None], transitions: Sequence[Edge],
                 start: tuple[int, int] | None = None) -> None:
        self.F = [int(f) for f in n_frames]
        self.M = len(self.F)
        if len(loops) != self.M:
            raise ValueError(f"{len(loops)} loops for {self.M} motions; give one (or None) per motion")
        self.loops = list(loops)
        self.trans = list(transitions)
        for i, lp in enumerate(self.loops):
            if lp is not None and not (lp.source == lp.target == i and 0 <= lp.q1 < lp.p < self.F[i]):
                raise ValueError(f"loop of motion {i} must go from its end back to its start inside the motion, got {lp}")
        for k, t in enumerate(self.trans):
            if not (0 <= t.source < self.M and 0 <= t.target < self.M):
                raise ValueError(f"transition {k} joins motions {t.source} -> {t.target}, not of the graph")
            if t.source == t.target and t.q1 == t.p + 1:
                raise ValueError(f"transition {k} of motion {t.source} goes from frame {t.p} to the next one: a skip must jump")
            if not (0 <= t.p < self.F[t.source] and 0 <= t.q1 < self.F[t.target]):
                raise ValueError(f"transition {k} frames {t.p} -> {t.q1} lie outside the motions")
        self.out: list[list[int]] = [[] for _ in range(self.M)]
        self.into: list[list[int]] = [[] for _ in range(self.M)]
        for k, t in enumerate(self.trans):
            self.out[t.source].append(k)
            self.into[t.target].append(k)
        # transitions that reach a motion from another one (a skip stays in its motion)
        self.arrive: list[list[int]] = [[k for k in v if self.trans[k].source != m] for m, v in enumerate(self.into)]
        if start is None:
            looped = [i for i in range(self.M) if self.loops[i] is not None]
            start = (looped[0], self.loops[looped[0]].q1) if looped else (0, 0)
        self.start = (int(start[0]), int(start[1]))
        self.lo, self.hi = self._ranges()
        self._entry = np.array([t.entry for t in self.trans], dtype=np.int64)
        self._land = np.array([t.land for t in self.trans], dtype=np.int64)
        self._span = np.array([t.span for t in self.trans], dtype=np.float64)
        self._into = [np.array(v, dtype=np.int64) for v in self.into]
        self._outa = [np.array(v, dtype=np.int64) for v in self.out]
        self._G: dict[int, np.ndarray] = {}
        self._next: dict[int, np.ndarray] = {}
        self._loop: dict[int, np.ndarray] = {}
        self._lw: dict[int, np.ndarray] = {}
        self._tap_grid: dict[int, np.ndarray] = {}
        self._target = np.array([t.target for t in self.trans], dtype=np.int64)
        self._arrives = {}
        for b in range(self.M):
            v = np.zeros(len(self.trans), dtype=bool)
            v[self.arrive[b]] = True
            self._arrives[b] = v
        self._out_pos = np.zeros(len(self.trans), dtype=np.int64)
        for v in self.out:
            for pos, k in enumerate(v):
                self._out_pos[k] = pos
        self._taps: dict[tuple[int, int], tuple[np.ndarray, np.ndarray, np.ndarray]] = {}

    # ------------------------------------------------------------------ ranges
    def _ranges(self) -> tuple[list[int], list[int]]:
        lo: list[list[int]] = [[] for _ in range(self.M)]
        hi: list[list[int]] = [[] for _ in range(self.M)]
        for i, lp in enumerate(self.loops):
            if lp is not None:
                lo[i].append(lp.q1)
                hi[i].append(lp.p)
        for t in self.trans:
            lo[t.target].append(t.q1)
            hi[t.source].append(t.entry - 1)
            hi[t.target].append(t.land)
        m0, f0 = self.start
        lo[m0].append(f0)
        hi[m0].append(f0)
        return ([min(v) if v else 0 for v in lo], [min(max(v), self.F[i] - 1) if v else self.F[i] - 1 for i, v in enumerate(hi)])

    def has_loop(self, m: int) -> bool:
        return self.loops[m] is not None

    def is_skip(self, k: int) -> bool:
        """Whether transition k jumps within its motion (a skip) rather than to another one."""
        return self.trans[k].source == self.trans[k].target

    # ------------------------------------------------------------------ waiting
    def wait(self, m: int, f: int, x: int) -> float:
        """Steps from standing at (m, f) until an edge with entry x in m shows its first frame."""
        if x >= f + 1:
            return float(x - f)
        lp = self.loops[m]
        if lp is not None and f + 1 <= lp.entry:
            # the player takes the loop before it could reach anything else
            return float(x - f + lp.p - lp.q1 + 1) if x >= lp.land + 1 else INF
        cut = lp.q1 if lp is not None else self.lo[m]  # rule 4: on to hi, then a cut
        if x >= cut + 1:
            return float(max(self.hi[m], f) - f + 1 + x - cut)
        return INF

    def waits(self, m: int, f: np.ndarray, x: int) -> np.ndarray:
        """``wait`` for many standing frames ``f`` at once (float64 array, inf where never)."""
        return self._wait_grid(m, np.asarray(f, dtype=np.int64), np.array([x], dtype=np.int64))[:, 0]

    def _wait_grid(self, m: int, f: np.ndarray, x: np.ndarray) -> np.ndarray:
        """``wait`` for every standing frame f (rows) and entry x (columns): 1-d int arrays in,
        (len(f), len(x)) float64 out (compiled, ``routes.wait_grid``)."""
        lp = self.loops[m]
        if lp is None:
            return wait_grid(f, x, False, 0, 0, 0, 0, self.lo[m], self.hi[m])
        return wait_grid(f, x, True, lp.entry, lp.land, lp.p, lp.q1, lp.q1, self.hi[m])

    def goal(self, k: int) -> float:
        """Steps from transition k's first shown frame until its target's loop is reached (its
        first frame when it has none): the player lands and plays forward into the loop."""
        t = self.trans[k]
        lp = self.loops[t.target]
        g = t.n
        if lp is not None:
            if t.q1 < lp.q1:
                g += lp.q1 - t.q1
            elif t.q1 > lp.p:
                g += self.hi[t.target] - t.q1 + 1
        return float(g)

    # ------------------------------------------------------------------ routes
    def G(self, b: int) -> np.ndarray:
        """Per transition: least steps from its first shown frame until motion b is reached (the
        first frame of b: the n-th spliced frame of the route's last transition)."""
        if b not in self._G:
            self._routes(b)
        return self._G[b]

    def _land_waits(self, m: int) -> np.ndarray:
        """(transitions into m, transitions out of m): ``wait`` from standing where each one into
        m lands until each one out of m shows its first frame (cached per model)."""
        if m not in self._lw:
            self._lw[m] = self._wait_grid(m, self._land[self._into[m]], self._entry[self._outa[m]])
        return self._lw[m]

    def _graph_arrays(self) -> tuple[np.ndarray, ...]:
        """The transitions into each motion (CSR) and every motion's landing-to-exit waits, flat,
        for ``routes.dijkstra`` (once per model)."""
        if not hasattr(self, "_csr"):
            T = len(self.trans)
            ptr = np.zeros(self.M + 1, dtype=np.int64)
            for m in range(self.M):
                ptr[m + 1] = ptr[m] + len(self._into[m])
            idx = np.concatenate(self._into) if T else np.zeros(0, dtype=np.int64)
            grids = [self._land_waits(m).ravel() for m in range(self.M)]
            off = np.zeros(self.M + 1, dtype=np.int64)
            for m in range(self.M):
                off[m + 1] = off[m] + len(grids[m])
            cols = np.array([len(v) for v in self._outa], dtype=np.int64)
            flat = np.concatenate(grids) if off[-1] else np.zeros(0)
            src = np.array([t.source for t in self.trans], dtype=np.int64)
            self._csr = (src, ptr, idx.astype(np.int64), flat.astype(np.float64), off, cols)
        return self._csr

    def routes_from(self, base: "PlaybackModel") -> "PlaybackModel":
        """Find this model's routes from ``base``'s (``routes.dijkstra_added``) when this model is
        base's graph with one transition appended that moves no motion's lo or hi (so every wait
        between base's transitions is as in base); else (nothing to gain) by the full search.
        Returns self."""
        if self.F != base.F or self.loops != base.loops or self.start != base.start or self.trans[:-1] != base.trans:
            raise ValueError("routes_from needs the base graph with one transition appended")
        if self.lo == base.lo and self.hi == base.hi:
            self._base = base
        return self

    def _route_index(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        if not hasattr(self, "_ri"):
            in_pos = np.zeros(len(self.trans), dtype=np.int64)
            for v in self.into:
                in_pos[v] = np.arange(len(v))
            first_out = np.cumsum([0] + [len(v) for v in self.out]).astype(np.int64)
            out_list = np.concatenate(self._outa).astype(np.int64) if self.trans else np.zeros(0, dtype=np.int64)
            self._ri = (in_pos, first_out, out_list)
        return self._ri

    def _routes(self, b: int) -> None:
        """Dijkstra backwards from the transitions into b: G, the route's next transition (the
        lowest-index minimiser, as a plan made at the end of the transition chooses) and the
        steps until b's loop along that route."""
        T = len(self.trans)
        src, ptr, idx, flat, off, cols = self._graph_arrays()
        init = np.array(self.arrive[b], dtype=np.int64)
        init_g = np.array([float(self.trans[k].n) for k in self.arrive[b]], dtype=np.float64)
        base = getattr(self, "_base", None)
        if base is not None:  # one transition more than base, the others' waits the same: from base's routes
            in_pos, first_out, out_list = self._route_index()
            k = T - 1
            g, nxt = dijkstra_added(T, base.G(b), base._next[b], k, bool(self._arrives[b][k]), float(self.trans[k].n), src, ptr, idx,
                                    flat, off, cols, self._out_pos, self._span, self._arrives[b], self._target, in_pos, first_out, out_list)
            order = np.argsort(g, kind="stable")[: int(np.isfinite(g).sum())]  # G grows along every route
        else:
            g, nxt, order = dijkstra(T, init, init_g, src, ptr, idx, flat, off, cols, self._out_pos, self._span, self._arrives[b])
        if not hasattr(self, "_goal"):
            self._goal = np.array([self.goal(k) for k in range(T)], dtype=np.float64)
        loop = loop_steps(T, order, nxt, g, self._goal, self._arrives[b])  # along the routes, in pop order
        self._G[b], self._next[b], self._loop[b] = g, nxt, loop

    def loop_G(self, b: int) -> np.ndarray:
        """Per transition: steps from its first shown frame until b's loop, along the route ``G``
        chooses (routes go by the time until b's first frame, what a visitor sees)."""
        if b not in self._loop:
            self._routes(b)
        return self._loop[b]

    def _best(self, b: int, m: int, f: int, r: float, available=None) -> tuple[int, float]:
        """The transition out of m (lowest index on ties) minimising r + wait + G_b, and that sum;
        with ``available``, only among those whose whole route can be played."""
        g = self.G(b)
        best, total = -1, INF
        for u in self.out[m]:
            if not math.isfinite(g[u]) or (available is not None and not self.route_available(b, u, available)):
                continue
            s = r + self.wait(m, f, self.trans[u].entry) + g[u]
            if s < total:
                best, total = u, s
        return best, total

    def route_available(self, b: int, k: int, available) -> bool:
        """Whether every transition of the route to b that starts with k can be played
        (``available(transition)``: a player's blocks still loading)."""
        for e in self.route(b, k):
            if not available(e):
                return False
        return True

    def next_on_route(self, b: int, k: int) -> int:
        """After transition k (not into b), the next transition of the route to b (-1: none)."""
        if b not in self._next:
            self._routes(b)
        return int(self._next[b][k])

    def route(self, b: int, k: int) -> list[int]:
        """Transitions of the route to b that starts with transition k."""
        out = [k]
        while not (self.trans[out[-1]].target == b and self.trans[out[-1]].source != b):
            nxt = self.next_on_route(b, out[-1])
            if nxt < 0 or len(out) > len(self.trans):
                raise RuntimeError(f"route to motion {b} broken after transition {out[-1]}")
            out.append(nxt)
        return out

    def plan(self, b: int, m: int, f: int, r: int = 0, available=None) -> dict[str, Any] | None:
        """The plan of a request for motion b made standing at (m, f) r steps ahead.

        Returns None when b cannot be reached from there, else ``{transition, wait, first_wait,
        frame_wait, route}``: the first transition, steps until b's loop (its first frame without
        a loop) along the route, steps until that transition's first frame, steps until b's first
        frame (what the plan minimises), and the transition indices of the route.
        """
        u, total = self._best(b, m, f, r, available)
        if u < 0:
            return None
        return {
            "transition": u,
            "wait": total - self.G(b)[u] + self.loop_G(b)[u],
            "first_wait": r + self.wait(m, f, self.trans[u].entry),
            "frame_wait": total,
            "route": self.route(b, u),
        }

    # ------------------------------------------------------------------ taps
    def taps(self, a: int) -> list[tuple[int, int]]:
        """(frame, r) of every tap moment of motion a's idle playing (one loop pass, or lo..hi)."""
        lp = self.loops[a]
        if lp is None:
            return [(f, 0) for f in range(self.lo[a], self.hi[a] + 1)]
        out = [(f, 0) for f in range(lp.q1 + lp.n, lp.p - lp.n + 1)]
        out += [(lp.land, lp.span - k) for k in range(2 * lp.n)]
        return out

    def tap_waits(self, a: int, b: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """For every tap moment of a: steps until b's loop, until b's first frame, and the first
        transition (-1 where b cannot be reached)."""
        if (a, b) in self._taps:
            return self._taps[(a, b)]
        if a not in self._tap_grid:
            tp = self.taps(a)
            f = np.array([x[0] for x in tp], dtype=np.int64)
            r = np.array([x[1] for x in tp], dtype=np.float64)
            # r + wait from every tap moment (columns) until each transition out of a (rows)
            self._tap_grid[a] = r[None, :] + self._wait_grid(a, f, self._entry[self._outa[a]]).T
        # per tap moment the least r + wait + G_b over a's exits (the first minimum: the lowest
        # transition index on ties), compiled (``routes.tap_choice``)
        loop, frame, first = tap_choice(self._tap_grid[a], self._outa[a], self.G(b), self.loop_G(b))
        self._taps[(a, b)] = (loop, frame, first)
        return loop, frame, first

    # ------------------------------------------------------------------ figures
    def latency(self, fps: float) -> dict[tuple[int, int], dict[str, Any]]:
        """Switch latency per ordered pair (docs/graph-json.md "Switch latency"), seconds."""
        out: dict[tuple[int, int], dict[str, Any]] = {}
        for a in range(self.M):
            for b in range(self.M):
                if a == b:
                    continue
                total, frame, first = self.tap_waits(a, b)  # total: until b's loop
                ok = np.isfinite(frame)
                looped = self.loops[b] is not None
                via: list[int] = []
                if ok.any():
                    idx = np.flatnonzero(ok)
                    med_i = int(idx[np.argsort(frame[idx], kind="stable")[(len(idx) - 1) // 2]])
                    via = [self.trans[k].target for k in self.route(b, int(first[med_i]))[:-1] if not self.is_skip(k)]
                out[(a, b)] = {
                    "median_s": float(np.median(frame[ok])) / fps if ok.any() else None,
                    "worst_s": float(frame[ok].max()) / fps if ok.any() else None,
                    "loop_median_s": float(np.median(total[ok])) / fps if ok.any() and looped else None,
                    "loop_worst_s": float(total[ok].max()) / fps if ok.any() and looped else None,
                    "direct": any(self.trans[k].target == b for k in self.out[a]),  # a skip of a stays in a
                    "reachable_share": float(ok.mean()) if len(ok) else 0.0,
                    "via": via,
                }
        return out

    def reach(self) -> np.ndarray:
        """(M, M) bool: some tap moment of a can reach b (the diagonal is True)."""
        R = np.eye(self.M, dtype=bool)
        for a in range(self.M):
            for b in range(self.M):
                if a != b:
                    R[a, b] = bool(np.isfinite(self.tap_waits(a, b)[0]).any())
        return R

    def usable(self, k: int) -> bool:
        """Whether any way into transition k's source (a loop pass, a landing, the start) can
        wait for its entry."""
        t = self.trans[k]
        a = t.source
        anchors = [self.trans[e].land for e in self.into[a]]
        lp = self.loops[a]
        if lp is not None:
            anchors += [lp.land] + list(range(lp.q1 + lp.n, lp.p - lp.n + 1))
        if self.start[0] == a:
            anchors.append(self.start[1])
        return any(math.isfinite(self.wait(a, f, t.entry)) for f in anchors)


def _matrix(al: Any) -> tuple[tuple[float, ...], ...] | None:
    if not al:
        return None
    m = al.get("matrix") if isinstance(al, Mapping) else None
    if m is None:
        return None
    return tuple(tuple(float(v) for v in row) for row in m)


def _alignment_matrix(al: Any) -> tuple[tuple[float, ...], ...] | None:
    if al is None:
        return None
    if hasattr(al, "matrix_rows"):  # align.Alignment: the same floats, without numpy
        return al.matrix_rows()
    m = np.asarray(al.matrix, dtype=np.float64)
    return tuple(tuple(float(v) for v in row) for row in m)


def _edge(t: Any, n: int) -> Edge:
    return Edge(t.source, t.from_frame, t.target, t.to_frame, int(n if t.n is None else t.n), _alignment_matrix(t.alignment))


def model_of(n_frames: Sequence[int], loops: Sequence[Any], transitions: Sequence[Any], n: int,
             start: tuple[int, int] | None = None, edges: dict | None = None) -> PlaybackModel:
    """The playback model of the core's objects: ``loops.Loop`` (or None) per motion, spliced
    with half-width n, and ``transitions.Transition`` (their own ``n``, n when None).

    ``edges``: a dict the caller keeps while it builds models of many graphs sharing transitions
    (and the same n): each transition object's Edge is made once (keyed by identity)."""
    le = [None if lp is None else Edge(i, lp.end, i, lp.start, int(n), _alignment_matrix(getattr(lp, "alignment", None)))
          for i, lp in enumerate(loops)]
    if edges is None:
        te = [_edge(t, n) for t in transitions]
    else:
        te = []
        for t in transitions:
            hit = edges.get(id(t))
            if hit is None or hit[0] is not t:
                hit = edges[id(t)] = (t, _edge(t, n))  # the object is kept, so its id is not reused
            te.append(hit[1])
    return PlaybackModel(n_frames, le, te, start)


def model_from_graph_json(graph: Mapping[str, Any]) -> PlaybackModel:
    """The playback model of a graph.json document (format /2, or /1 read as /2)."""
    gm = list(graph["motions"])
    ids = [m["id"] for m in gm]
    index = {mid: i for i, mid in enumerate(ids)}
    n_default = int((graph.get("splices") or {}).get("n", 0) or 0)
    items = (graph.get("splices") or {}).get("items") or []

    def edge_n(entry: Mapping[str, Any]) -> int:
        if entry.get("n") is not None:
            return int(entry["n"])
        sp = entry.get("splice")
        if sp is None:
            return 0
        if isinstance(sp, int) and 0 <= sp < len(items) and items[sp].get("n") is not None:
            return int(items[sp]["n"])
        return n_default

    loops: list[Edge | None] = []
    for i, m in enumerate(gm):
        lp = m.get("loop")
        loops.append(None if not lp else Edge(i, int(lp["end"]), i, int(lp["start"]), edge_n(lp), _matrix(lp.get("alignment"))))
    trans = [Edge(index[t["from"]], int(t["from_frame"]), index[t["to"]], int(t["to_frame"]), edge_n(t), _matrix(t.get("alignment")))
             for t in graph.get("transitions", [])]
    st = graph.get("start")
    start = (index[st["motion"]], int(st["frame"])) if st else None
    return PlaybackModel([int(m["frames"]) for m in gm], loops, trans, start)
