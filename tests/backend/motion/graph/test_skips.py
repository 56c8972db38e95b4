"""Skips over held poses (``transitions.skip_holds``, docs/method.md "Skips"): inside a hold
DistMotion grows smoothly away from the diagonal, so no local minimum lets a skip jump over it;
the hold's far end does."""

import numpy as np

from kinegraph.motion.graph.distance_reference import dist_motion_reference
from kinegraph.motion.graph.transitions import Query, pair_search
from kinegraph.motion.params import preset, with_overrides


def _ramp(a, b, frames):
    """(frames, J, 3): from pose a towards pose b in equal steps, reaching b at the last frame."""
    return a + (b - a) * (np.arange(1, frames + 1) / frames)[:, None, None]


def _held_pose(seed=3):
    """20 joints: a rest pose (frames 0-29), a move to another pose (30-59), that pose held with a
    slow sway of 1 mm a frame (60-119), a move back (120-149) and rest (150-179)."""
    rng = np.random.default_rng(seed)
    rest = rng.normal(0.0, 0.3, (20, 3))
    held = rest + rng.normal(0.0, 0.25, (20, 3))
    X = np.empty((180, 20, 3))
    X[:30] = rest
    X[30:60] = _ramp(rest, held, 30)
    sway = np.zeros(3)
    for f in range(60, 120):
        sway[0] += 0.001
        X[f] = held + sway
    X[120:150] = _ramp(X[119], rest, 30)
    X[150:] = rest
    return X.astype(np.float32)


def _search(X, holds, align="false"):
    P = with_overrides(preset("default"), {"align.enabled": align})
    v = np.ones(len(X), bool)
    mask = np.ones(X.shape[1], bool)
    rows, cols = (60, 100), (60, 170)
    qu = Query(P.splice.n, P.transitions.max_cost_per_joint, rows, cols, holds=holds)
    (found, _), = pair_search(X, v, v, X, v, v, rows, cols, P, mask, X.shape[1], [qu])
    return P, found


def test_a_held_pose_has_no_local_minimum_to_skip_over_it():
    _, found = _search(_held_pose(), holds=False)
    assert not [(p, q) for _, p, q in found if q - p >= 15 and p < 110]


def test_the_far_end_of_each_hold_is_a_candidate_and_matches_the_reference():
    X = _held_pose()
    P, found = _search(X, holds=True)
    D = dist_motion_reference(X, None, X, None, P.window) / X.shape[1]
    ends = {p: q for _, p, q in found if q - p >= 15}
    assert set(range(60, 101)) <= set(ends), "every frame of the hold has a far end"
    for p in (60, 75, 90, 100):
        run = p + 1
        while run + 1 <= 170 and D[p, run + 1] <= P.transitions.max_cost_per_joint:
            run += 1
        assert ends[p] == run, (p, ends[p], run)
        assert D[p, run] <= P.transitions.max_cost_per_joint < D[p, run + 1]
        assert run < 125, "the hold ends where the body starts to move back"
    # with floor alignment (the default) the same holds are found
    _, found_aligned = _search(X, holds=True, align="true")
    ends_aligned = {p: q for _, p, q in found_aligned if q - p >= 15}
    assert set(range(60, 101)) <= set(ends_aligned)
    assert all(abs(ends_aligned[p] - ends[p]) <= 3 for p in range(60, 101))


def _settling(seed=5):
    """A (120 frames) moves from one pose into a rest pose over frames 40-79 and stands still after;
    B (60 frames) stands in that rest pose throughout."""
    rng = np.random.default_rng(seed)
    rest = rng.normal(0.0, 0.3, (20, 3))
    away = rest + rng.normal(0.0, 0.3, (20, 3))
    A = np.empty((120, 20, 3))
    A[:40] = away
    A[40:80] = _ramp(away, rest, 40)
    A[80:] = rest
    B = np.repeat(rest[None], 60, axis=0)
    return A.astype(np.float32), B.astype(np.float32)


def test_early_exits_leave_at_the_start_of_the_run_into_the_best_match():
    A, B = _settling()
    P = with_overrides(preset("default"), {"align.enabled": "false"})
    va, vb = np.ones(len(A), bool), np.ones(len(B), bool)
    mask = np.ones(20, bool)
    rows, cols = (20, 112), (10, 50)
    thr = P.transitions.max_cost_per_joint
    D = dist_motion_reference(A, None, B, None, P.window) / 20

    def search(**kw):
        qu = Query(P.splice.n, thr, rows, cols, **kw)
        (found, _), = pair_search(A, va, va, B, vb, vb, rows, cols, P, mask, 20, [qu])
        return {(p, q) for _, p, q in found}

    minima = search()
    early = search(early=True) - minima
    assert minima and early, "the settled rest matches, and the body comes close enough before it settles"
    for p, q in early:
        assert D[p, q] <= thr < D[p - 1, q], "the first frame of the run under the threshold"
        assert any(q == q2 and p < p2 and (D[p:p2 + 1, q] <= thr).all() for p2, q2 in minima), "leading into a best match"
        assert 60 <= p < 80, "while the body is still settling"
    # a refused frame moves the exit later, to the first frame accepted
    later = search(early=True, accept=lambda p, q: p >= 75) - minima
    assert later and all(p == 75 for p, _ in later)
