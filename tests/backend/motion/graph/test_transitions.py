"""Transitions: a hand-computed pair, the search ranges of the playback model, several per pair, alignment."""

import numpy as np

from kinegraph.motion.graph.distance_reference import dist_motion_reference
from kinegraph.motion.graph.loops import Loop, find_loop
from kinegraph.motion.params import preset, with_overrides
from kinegraph.motion.synth.synthetic import synthetic_motion
from kinegraph.motion.graph.transitions import find_transitions, search_ranges


def _pair():
    # One joint on x. A moves 1 m per frame (x = f). B sits far away (x = 100 + g) except for
    # frames 7..10, a copy of A's frames 3..6 shifted by 0.05 m: the only window (N = 2, frames
    # q-1 .. q+2) that matches is q = 8 against p = 4, at DistMotion 0.05 m; any other pair
    # differs by at least 0.95 m in some frame of the window.
    A = np.zeros((20, 1, 3), np.float32)
    A[:, 0, 0] = np.arange(20)
    B = np.zeros((24, 1, 3), np.float32)
    B[:, 0, 0] = 100 + np.arange(24)
    B[7:11, 0, 0] = A[3:7, 0, 0] + 0.05
    return A, B


def test_transition_pair_by_hand():
    A, B = _pair()
    P = with_overrides(preset("paper"), {"window": "2", "transitions.max_cost_per_joint": "1"})
    v = [np.ones(20, bool), np.ones(24, bool)]
    ts = find_transitions([A, B], v, v, [None, None], np.ones((2, 1), bool), P)
    ab = [t for t in ts if (t.source, t.target) == (0, 1)]
    assert len(ab) == 1
    t = ab[0]
    assert (t.p, t.q) == (4, 8)
    assert abs(t.cost - 0.05) < 1e-5
    assert t.from_frame == 4 and t.to_frame == 9  # after A's frame 4 the player shows B's frame 9
    D = dist_motion_reference(A, None, B, None, 2)
    assert np.unravel_index(np.argmin(D), D.shape) == (4, 8)


def test_threshold_removes_costly_pairs():
    A, B = _pair()
    P = with_overrides(preset("paper"), {"window": "2", "transitions.max_cost_per_joint": "0.04"})
    v = [np.ones(20, bool), np.ones(24, bool)]
    ts = find_transitions([A, B], v, v, [None, None], np.ones((2, 1), bool), P)
    assert not [t for t in ts if (t.source, t.target) == (0, 1)]


def test_default_transitions_lie_in_the_search_ranges_and_are_separated():
    ms = [synthetic_motion("march in place", reps=8, period_s=1.25, fps=30, seed=1),
          synthetic_motion("march in place", reps=8, period_s=1.25, fps=30, seed=2)]
    P = preset("default")
    loops = [find_loop(m.joints, m.valid, P).loop for m in ms]
    assert all(lp is not None for lp in loops)
    v = [m.valid for m in ms]
    ts = find_transitions([m.joints for m in ms], v, v, loops, np.ones((2, 20), bool), P)
    assert ts
    sep = round(P.transitions.min_separation_s * P.fps)
    for a in (0, 1):
        mine = [t for t in ts if t.source == a]
        assert 1 <= len(mine) <= P.transitions.max_per_pair
        (l0, l1), _ = search_ranges(ms[a].n_frames, loops[a], 2, P)
        _, (d0, d1) = search_ranges(ms[1 - a].n_frames, loops[1 - a], 2, P)
        for t in mine:
            assert l0 <= t.from_frame <= l1 and d0 <= t.to_frame <= d1
            assert t.n == 2 and not t.synthesized
        ps = sorted(t.p for t in mine)
        assert all(b - a_ >= sep for a_, b in zip(ps, ps[1:]))
        # the same movement in both: the quickest answer to a tap is inside both loops
        la, lb = loops[a], loops[1 - a]
        assert any(la.start <= t.from_frame <= la.end and lb.start <= t.to_frame <= lb.end for t in mine)
    # the paper keeps one per ordered pair
    paper = find_transitions([m.joints for m in ms], v, v, loops, np.ones((2, 20), bool), preset("paper"))
    assert len(paper) == 2


def test_search_ranges_follow_the_playback_model():
    lp = Loop(49, 120, 0.0)  # loop 50..120, its splice n = 2 replaces 119, 120, 50, 51
    P = preset("default")
    # leave after the loop splice's frames (entry p - n + 1 >= 52), up to 4 s past the loop end;
    # land from 4 s before the loop start so that the player still takes the loop (land + 1 <= 119)
    assert search_ranges(400, lp, 2, P) == ((53, 240), (0, 117))
    assert search_ranges(200, lp, 2, P) == ((53, 199), (0, 117))
    # a bridge's longer splice (n = 7) keeps further from the loop's own frames
    assert search_ranges(400, lp, 7, P) == ((58, 240), (0, 112))
    # without the lead-in and lead-out: inside the loop, as format /1 had it
    P1 = with_overrides(P, {"transitions.leave_after_loop_s": "0", "transitions.land_before_loop_s": "0"})
    assert search_ranges(200, lp, 2, P1) == ((53, 120), (50, 117))
    # a motion without a loop: land while half its movement is ahead, leave after 90 % of it
    cum = np.linspace(0.0, 1.0, 101)
    assert search_ranges(101, None, 2, P, cumulative=cum) == ((90, 100), (0, 50))
    # the paper: every frame
    assert search_ranges(80, lp, 2, preset("paper")) == ((0, 79), (0, 79))


def test_alignment_finds_a_motion_captured_a_step_away():
    a = synthetic_motion("squat", reps=3, period_s=3.0, fps=30, seed=1)
    b = synthetic_motion("squat", reps=3, period_s=3.0, fps=30, seed=2, position=(0.5, 0.0, 3.1))
    ms = [a, b]
    v = [m.valid for m in ms]
    J = [m.joints for m in ms]
    plain = find_transitions(J, v, v, [None, None], np.ones((2, 20), bool), with_overrides(preset("default"), {"align.enabled": "false"}))
    P = preset("default")  # floor alignment is on by default
    aligned = find_transitions(J, v, v, [None, None], np.ones((2, 20), bool), P)
    assert not plain
    assert aligned
    t = [t for t in aligned if t.source == 0][0]
    assert t.alignment is not None
    tx, ty, tz = t.alignment.translation
    assert abs(tx + 0.5) < 0.1 and abs(tz + 0.6) < 0.1 and ty == 0.0
