"""Floor alignment: closed form recovers a known transform; aligned DistMotion."""

import math

import numpy as np

from kinegraph.motion.graph.align import Alignment, aligned_dist_motion, fit_alignment
from kinegraph.motion.graph.distance_reference import dist_motion_reference


def test_rotation_is_right_handed_about_y():
    a = Alignment(math.pi / 2, (0.0, 0.0, 0.0))
    np.testing.assert_allclose(a.apply(np.array([1.0, 0.0, 0.0])), [0.0, 0.0, -1.0], atol=1e-6)
    np.testing.assert_allclose(a.apply(np.array([0.0, 2.0, 0.0])), [0.0, 2.0, 0.0], atol=1e-6)


def test_fit_recovers_a_known_floor_transform():
    rng = np.random.default_rng(1)
    src = rng.normal(size=(10, 20, 3))
    true = Alignment(0.7, (0.4, 0.0, -1.2))
    tgt = true.inverse().apply(src)  # target = source moved away
    got = fit_alignment(src, tgt)
    assert abs(got.angle - 0.7) < 1e-6
    np.testing.assert_allclose(got.translation, (0.4, 0.0, -1.2), atol=1e-5)
    np.testing.assert_allclose(got.apply(tgt), src, atol=1e-5)
    np.testing.assert_allclose(got.inverse().apply(got.apply(tgt)), tgt, atol=1e-5)
    back = Alignment.from_json(got.to_json())
    assert abs(back.angle - got.angle) < 1e-6


def test_aligned_distance_ignores_a_floor_move_but_not_a_pose_change():
    rng = np.random.default_rng(2)
    A = rng.normal(size=(30, 20, 3)).astype(np.float32)
    B = Alignment(-0.5, (1.0, 0.0, 2.0)).apply(A)
    va = np.ones(30, bool)
    mask = np.ones(20, bool)
    rows = cols = np.arange(30)
    D, T, planes = aligned_dist_motion(A, va, B, va, 3, mask, rows, cols)
    assert np.all(np.diag(D)[2:-3] < 1e-4)  # same frames: zero after alignment
    raw = dist_motion_reference(A, va, B, va, 3)
    assert np.all(np.diag(raw)[2:-3] > 1.0)  # but far apart in camera space
    # a different pair is compared exactly as the reference does after applying its transform
    p, q = 10, 17
    al = Alignment(float(T[p, q, 0]), (0.0, 0.0, 0.0))
    t = [0.0, 0.0, 0.0]
    t[planes[0]], t[planes[1]] = T[p, q, 1], T[p, q, 2]
    al = Alignment(al.angle, tuple(t))
    ref = dist_motion_reference(A, va, al.apply(B), va, 3)
    assert abs(D[p, q] - ref[p, q]) < 1e-4
    assert np.isinf(D[0, 5]) and np.isinf(D[29, 5])  # window leaves the motion
