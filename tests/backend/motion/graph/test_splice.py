"""Skeleton splice (paper 4.3): frame indices, spline values, validity checks."""

import numpy as np
import pytest

from kinegraph.motion.graph.align import Alignment
from kinegraph.motion.graph.splice import junction_frames, junction_ok, make_splice, spline_junction


def test_junction_frames_n2_match_the_paper():
    ca, ra, rb, cb = junction_frames(10, 21, 2)  # p = 10, q + 1 = 21
    assert ca.tolist() == [6, 7, 8]  # A[p-4 .. p-2]
    assert ra.tolist() == [9, 10]  # A[p-1], A[p]
    assert rb.tolist() == [21, 22]  # B[q+1], B[q+2]
    assert cb.tolist() == [23, 24, 25]  # B[q+3 .. q+5]


def test_cubic_spline_reproduces_a_quadratic_by_hand():
    # control values t^2 at t = -4, -3, -2 and 3, 4, 5; the replaced times are -1, 0, 1, 2
    before = np.array([16.0, 9.0, 4.0])
    after = np.array([9.0, 16.0, 25.0])
    np.testing.assert_allclose(spline_junction(before, after, 2), [1.0, 0.0, 1.0, 4.0], atol=1e-9)


def test_linear_spline_by_hand():
    # straight line from value 0 at t = -2 to 5 at t = 3
    before, after = np.array([0.0, 0.0, 0.0]), np.array([5.0, 5.0, 5.0])
    np.testing.assert_allclose(spline_junction(before, after, 2, "linear"), [1.0, 2.0, 3.0, 4.0])


def _motion(F, offset=0.0, seed=0):
    rng = np.random.default_rng(seed)
    t = np.arange(F)[:, None, None]
    return (np.sin(t / 5.0 + rng.normal(size=(1, 20, 3))) + offset).astype(np.float32)


def test_make_splice_records_replaced_frames_and_leaves_inputs_alone():
    A, B = _motion(40), _motion(50, 1.0, 1)
    va, vb = np.ones(40, bool), np.ones(50, bool)
    A0, B0 = A.copy(), B.copy()
    sp = make_splice(0, A, va, 20, 1, B, vb, 11, 2)
    assert sp.replaced.tolist() == [[0, 19], [0, 20], [1, 11], [1, 12]]
    assert sp.joints.shape == (4, 20, 3) and sp.joints.dtype == np.float32
    expect = spline_junction(A[16:19].astype(float), B[13:16].astype(float), 2)
    np.testing.assert_allclose(sp.joints, expect, atol=1e-5)
    np.testing.assert_array_equal(A, A0)
    np.testing.assert_array_equal(B, B0)


def test_aligned_splice_stores_target_frames_in_target_coordinates():
    A = _motion(40)
    al = Alignment(0.3, (0.5, 0.0, -0.2))
    B = al.inverse().apply(A)  # B is A standing elsewhere
    v = np.ones(40, bool)
    sp = make_splice(0, A, v, 20, 1, B, v, 21, 2, alignment=al)
    plain = make_splice(0, A, v, 20, 0, A, v, 21, 2)
    np.testing.assert_allclose(sp.joints[:2], plain.joints[:2], atol=1e-5)
    np.testing.assert_allclose(al.apply(sp.joints[2:]), plain.joints[2:], atol=1e-5)


def test_junction_needs_existing_tracked_frames():
    v = np.ones(30, bool)
    assert junction_ok(v, 4, v, 10, 2) and not junction_ok(v, 3, v, 10, 2)
    assert junction_ok(v, 10, v, 25, 2) and not junction_ok(v, 10, v, 26, 2)
    v2 = v.copy()
    v2[8] = False
    assert not junction_ok(v2, 10, v, 10, 2)
    with pytest.raises(ValueError, match="cannot splice"):
        make_splice(0, _motion(30), v2, 10, 1, _motion(30), v, 10, 2)
