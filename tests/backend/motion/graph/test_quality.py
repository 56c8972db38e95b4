"""Quality figures: accelerations, seam jerk, switch latency by hand."""

import math

import numpy as np

from kinegraph.motion.graph.loops import Loop
from kinegraph.motion.graph.playback import model_of
from kinegraph.motion.graph.transitions import Transition
from kinegraph.motion.graph.quality import peak_accel, seam_jerk, switch_latency
from kinegraph.motion.graph.splice import make_splice


def test_peak_accel_by_hand():
    seq = np.zeros((4, 2, 3))
    seq[3, 1, 0] = 1.0  # joint 1 jumps 1 m at the last frame
    np.testing.assert_allclose(peak_accel(seq), [0.0, 1.0])


def test_seam_jerk_of_a_step_before_and_after_a_linear_splice():
    # A stands at x = 0, B at x = 1: butted together the step gives |a| = 1 m/frame^2; the linear
    # splice from t = -2 (x = 0) to t = 3 (x = 1) leaves kinks of 0.2 at its ends.
    A = np.zeros((20, 1, 3), np.float32)
    B = np.zeros((20, 1, 3), np.float32)
    B[..., 0] = 1.0
    v = np.ones(20, bool)
    sp = make_splice(0, A, v, 10, 1, B, v, 5, 2, "linear")
    before, after = seam_jerk(A, B, sp, reference=0.5)
    assert abs(before - 2.0) < 1e-6 and abs(after - 0.4) < 1e-6


def test_switch_latency_by_hand():
    # m0 loops 10..19 (10 frames at 10 fps, splice n = 2: the idle lap shows captured 12..17 and
    # 4 spliced frames, after which the player stands at 11). One transition m0 -> m1 leaves at
    # p = 15 (its first frame stands in for 14) and lands at 13, inside m1's loop: m1 is reached
    # n = 2 steps after the transition starts. Standing at 12, 13 it waits 2, 1 steps; at 14..17
    # once round the loop, 10, 9, 8, 7; in the loop splice 6, 5, 4, 3.
    loops = [Loop(9, 19, 0.0), Loop(9, 19, 0.0)]
    ts = [Transition(0, 1, 15, 12, 0.0)]
    lat = switch_latency(model_of([40, 40], loops, ts, 2), 10.0)
    waits = np.array([2, 1, 10, 9, 8, 7, 6, 5, 4, 3]) + 2
    assert math.isclose(lat[(0, 1)]["median_s"], np.median(waits) / 10) and lat[(0, 1)]["worst_s"] == 1.2
    assert lat[(0, 1)]["loop_median_s"] == lat[(0, 1)]["median_s"] and lat[(0, 1)]["direct"]
    assert lat[(1, 0)]["median_s"] is None and lat[(1, 0)]["reachable_share"] == 0.0


def test_switch_latency_goes_by_the_fastest_route():
    # m0 -> m1 as above (stands at 14 of m1 three steps after it starts), m1 -> m2 leaves at
    # p = 17 (starts in place of 16: 2 more steps) and reaches m2 two steps later.
    loops = [Loop(9, 19, 0.0)] * 3
    ts = [Transition(0, 1, 15, 12, 0.0), Transition(1, 2, 17, 12, 0.0)]
    lat = switch_latency(model_of([40] * 3, loops, ts, 2), 10.0)
    route = np.array([2, 1, 10, 9, 8, 7, 6, 5, 4, 3]) + 3 + 2 + 2
    assert not lat[(0, 2)]["direct"] and lat[(0, 2)]["via"] == [1]
    assert math.isclose(lat[(0, 2)]["median_s"], np.median(route) / 10)
    assert math.isclose(lat[(0, 2)]["worst_s"], route.max() / 10)


def test_latency_to_the_loop_counts_a_landing_before_it():
    # m1's loop starts at 30; the transition lands at 20: m1's first frame comes 2 steps after the
    # transition starts, its loop 10 frames later
    loops = [Loop(9, 19, 0.0), Loop(29, 49, 0.0)]
    ts = [Transition(0, 1, 15, 19, 0.0)]
    lat = switch_latency(model_of([40, 60], loops, ts, 2), 10.0)[(0, 1)]
    assert math.isclose(lat["loop_median_s"] - lat["median_s"], 1.0) and math.isclose(lat["loop_worst_s"] - lat["worst_s"], 1.0)
