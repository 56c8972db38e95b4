"""The compiled parts of the playback model (``routes.wait_grid``, ``routes.figures``) and the
edge cache of ``playback.model_of``: each gives what the plain rule gives."""

from __future__ import annotations

import math

import numpy as np

from kinegraph.motion.graph.align import Alignment
from kinegraph.motion.graph.loops import Loop
from kinegraph.motion.graph.playback import Edge, PlaybackModel, model_of
from kinegraph.motion.graph.routes import figures
from kinegraph.motion.graph.transitions import Transition


def _model() -> PlaybackModel:
    loops = [Edge(0, 49, 0, 10, 2), None, Edge(2, 69, 2, 20, 2)]
    trans = [Edge(0, 30, 1, 5, 2), Edge(1, 76, 2, 40, 2), Edge(2, 50, 0, 20, 2), Edge(1, 20, 0, 15, 3)]
    return PlaybackModel([60, 90, 80], loops, trans)


def test_wait_grid_is_the_scalar_rule_everywhere():
    md = _model()
    f = np.arange(0, 90, dtype=np.int64)
    x = np.arange(-2, 92, 3, dtype=np.int64)
    for m in range(md.M):
        grid = md._wait_grid(m, f[: md.F[m]], x)
        want = np.array([[md.wait(m, int(fi), int(xj)) for xj in x] for fi in f[: md.F[m]]])
        assert grid.shape == want.shape and np.array_equal(grid, want)
        assert np.array_equal(md.waits(m, f[: md.F[m]], 41), [md.wait(m, int(fi), 41) for fi in f[: md.F[m]]])


def test_figures_are_numpys_median_and_max_of_the_finite_waits():
    rng = np.random.default_rng(3)
    for n in range(0, 40):
        v = rng.integers(1, 400, n).astype(np.float64) / rng.choice([1.0, 3.0, 7.0])
        v[rng.random(n) < 0.2] = np.inf
        k, med, worst = figures(v)
        ok = np.isfinite(v)
        assert k == ok.sum()
        if k:
            assert repr(float(med)) == repr(float(np.median(v[ok]))) and float(worst) == float(v[ok].max())
        else:
            assert math.isinf(med) and math.isinf(worst)


def test_model_of_with_an_edge_cache_is_the_uncached_model():
    al = Alignment(0.3, (0.1, 0.0, -0.2))
    loops = [Loop(9, 49, 0.1), None, Loop(19, 69, 0.2)]  # frames 10..49 and 20..69
    ts = [Transition(0, 1, 30, 4, 0.5, al), Transition(1, 2, 76, 39, 0.4), Transition(2, 0, 50, 19, 0.3, n=3)]
    edges: dict = {}
    for trial in (ts, ts[:2], ts + [Transition(1, 0, 20, 14, 0.2, al, n=4)]):
        got = model_of([60, 90, 80], loops, trial, 2, edges=edges)
        want = model_of([60, 90, 80], loops, trial, 2)
        assert got.trans == want.trans
        assert all(np.array_equal(got.tap_waits(a, b)[1], want.tap_waits(a, b)[1]) for a in range(3) for b in range(3) if a != b)
    # an entry is used only for the very object it was made for (ids of dead objects are reused)
    other = Transition(0, 1, 31, 4, 0.5, al)
    edges[id(other)] = (ts[0], edges[id(ts[0])][1])
    assert model_of([60, 90, 80], loops, [other], 2, edges=edges).trans[0].p == 31


def _random_graph(rng, M: int, T: int):
    F = [int(rng.integers(40, 90)) for _ in range(M)]
    loops = [None if rng.random() < 0.3 else Edge(i, F[i] - 5 - int(rng.integers(0, 10)), i, 5 + int(rng.integers(0, 10)), 2)
             for i in range(M)]
    trans = []
    while len(trans) < T:
        a, b = int(rng.integers(0, M)), int(rng.integers(0, M))
        p, q1 = int(rng.integers(3, F[a])), int(rng.integers(0, F[b] - 3))
        if a == b and q1 == p + 1:
            continue
        trans.append(Edge(a, p, b, q1, int(rng.choice([0, 1, 2, 3]))))
    return F, loops, trans


def test_routes_from_a_graph_with_one_transition_less_are_the_full_search():
    rng = np.random.default_rng(7)
    derived = 0
    for case in range(200):
        F, loops, trans = _random_graph(rng, int(rng.integers(2, 6)), int(rng.integers(2, 40)))
        base = PlaybackModel(F, loops, trans[:-1])
        for b in range(len(F)):
            base.G(b)
        full = PlaybackModel(F, loops, trans)
        inc = PlaybackModel(F, loops, trans).routes_from(base)
        derived += getattr(inc, "_base", None) is not None  # else the new transition moved a lo or hi
        for b in range(len(F)):
            assert np.array_equal(inc.G(b), full.G(b)), (case, b)
            assert np.array_equal(inc._next[b], full._next[b]), (case, b)
            assert np.array_equal(inc.loop_G(b), full.loop_G(b)), (case, b)
            for a in range(len(F)):
                if a != b:
                    assert all(np.array_equal(x, y) for x, y in zip(inc.tap_waits(a, b), full.tap_waits(a, b)))
    assert derived >= 40
