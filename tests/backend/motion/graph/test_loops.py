"""Self-loops: Eq. 3 by hand, the default preset's activity rules, candidate masks."""

import numpy as np

from kinegraph.motion.graph.distance_reference import dist_motion_reference
from kinegraph.motion.graph.loops import find_loop
from kinegraph.motion.params import preset, with_overrides
from kinegraph.motion.synth.synthetic import synthetic_motion


def _sawtooth(F=40, T=12):
    f = np.arange(F, dtype=np.float64)
    x = (f % T) + 0.01 * f  # repeats every T frames, drifting 0.01 per frame
    J = np.zeros((F, 1, 3), np.float32)
    J[:, 0, 0] = x
    return J


def test_eq3_argmin_by_hand():
    # One joint. Frames T = 12 apart differ by exactly 0.12 m in every window (the drift), any
    # other lag by at least 0.88 m; with W = (lag / F)^2 the pair 12 apart wins: cost 0.12.
    J = _sawtooth()
    P = with_overrides(preset("paper"), {"fps": "10", "window": "2"})  # min length 1 s = 10 frames
    s = find_loop(J, np.ones(40, bool), P)
    assert s.loop is not None
    assert s.loop.length == 12
    assert abs(s.loop.cost - 0.12) < 1e-5
    assert s.loop.start == s.loop.p + 1 and s.loop.end == s.loop.q
    D = dist_motion_reference(J, None, J, None, 2)
    assert abs(D[s.loop.p, s.loop.q] - s.loop.cost) < 1e-5


def test_paper_loop_hugs_the_minimum_length_and_default_holds_the_activity():
    m = synthetic_motion("arm raise", reps=4, period_s=2.5, idle_s=2.0, fps=30, seed=3)
    period = m.meta["period_frames"]
    a0, a1 = m.meta["active_range"]
    paper = find_loop(m.joints, m.valid, preset("paper")).loop
    assert paper.length == 30  # literally the shortest loop allowed (1 s)
    s = find_loop(m.joints, m.valid, preset("default"))
    lp = s.loop
    k = max(1, round(lp.length / period))
    assert abs(lp.length - k * period) <= 0.15 * period
    assert a0 <= lp.start and lp.end < a1
    assert s.activity.period is not None and abs(s.activity.period - period) <= 0.15 * period


def test_loop_ends_respect_the_candidate_mask_and_inputs_stay_unchanged():
    m = synthetic_motion("squat", reps=3, period_s=3.0, fps=30, seed=1)
    J0, v0 = m.joints.copy(), m.valid.copy()
    first = find_loop(m.joints, m.valid, preset("default")).loop
    cand = m.valid.copy()
    cand[first.p - 3 : first.p + 4] = False
    cand[first.q - 3 : first.q + 4] = False
    second = find_loop(m.joints, m.valid, preset("default"), candidate=cand).loop
    assert second is not None and cand[second.p] and cand[second.q]
    np.testing.assert_array_equal(m.joints, J0)
    np.testing.assert_array_equal(m.valid, v0)


def test_no_loop_in_a_motion_that_stands_still():
    m = synthetic_motion("arm raise", reps=1, period_s=2.0, idle_s=0.5, fps=30, seed=0, noise=False)
    still = np.repeat(m.joints[:1], 200, axis=0)
    s = find_loop(still, np.ones(200, bool), preset("default"))
    assert s.loop is None and "no frame pair" in s.reason


def test_default_loop_avoids_long_tracking_dropouts():
    m = synthetic_motion("squat", reps=3, period_s=3.0, fps=30, seed=1)
    first = find_loop(m.joints, m.valid, preset("default")).loop
    valid = m.valid.copy()
    valid[first.start + 10 : first.start + 20] = False  # a 10-frame drop-out inside that loop
    lp = find_loop(m.joints, valid, preset("default")).loop
    assert lp is not None
    assert (~valid[lp.start : lp.end + 1]).sum() <= 0.05 * lp.length


def test_row_chunks_find_the_same_loop(monkeypatch):
    import kinegraph.motion.graph.loops as loops_mod

    m = synthetic_motion("march in place", reps=8, period_s=1.25, fps=30, seed=4)
    whole = find_loop(m.joints, m.valid, preset("default"))
    monkeypatch.setattr(loops_mod, "_BAND_BUDGET", 150_000)  # a few hundred rows per chunk
    monkeypatch.setattr(loops_mod, "_MIN_CHUNK", 64)
    chunked = find_loop(m.joints, m.valid, preset("default"))
    assert (chunked.loop.p, chunked.loop.q) == (whole.loop.p, whole.loop.q)
    assert chunked.candidates == whole.candidates
