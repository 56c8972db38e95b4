"""DistPose / DistMotion kernels (DESIGN.md section 4, Eqs. 1-2)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from kgtest import dataset_path
from kinegraph.motion.graph.distance import dist_motion, dist_motion_band, dist_motion_blocks, dist_pose
from kinegraph.motion.graph.distance_inputs import window_valid
from kinegraph.motion.graph.distance_minima import local_minima_2d, local_minima_band
from kinegraph.motion.graph.distance_reference import dist_motion_reference

INF = np.inf


def walk(F: int, J: int, seed: int, scale: float = 0.02) -> np.ndarray:
    """A smooth random joint trajectory around a Kinect-like position, float32 (F, J, 3)."""
    rng = np.random.default_rng(seed)
    base = rng.normal(scale=0.3, size=(1, J, 3)) + np.array([0.0, 0.5, 2.5])
    return (base + np.cumsum(rng.normal(scale=scale, size=(F, J, 3)), axis=0)).astype(np.float32)


def pendulum(F: int, J: int, period: float, seed: int) -> np.ndarray:
    """A periodic movement with a little noise, float32 (F, J, 3)."""
    rng = np.random.default_rng(seed)
    t = np.arange(F)[:, None, None]
    phase = rng.uniform(0, 2 * np.pi, size=(1, J, 3))
    X = 0.3 * np.sin(2 * np.pi * t / period + phase) + rng.normal(scale=0.005, size=(F, J, 3))
    return X.astype(np.float32)


def assert_close_to_reference(D: np.ndarray, R: np.ndarray) -> None:
    assert D.dtype == np.float32
    fin = np.isfinite(R)
    np.testing.assert_array_equal(np.isfinite(D), fin)
    assert np.isposinf(D[~fin]).all()
    np.testing.assert_allclose(D[fin], R[fin], rtol=1e-5, atol=1e-6)


def brute_minima(S: np.ndarray, lags: tuple[int, int] | None = None) -> set[tuple[int, int]]:
    """Local minima of a whole surface by the documented rule, one pair at a time (only pairs
    with lags[0] <= j - i <= lags[1] when lags is given)."""
    H = np.pad(S, 1, constant_values=np.inf)
    found = set()
    cand = np.isfinite(S)
    if lags is not None:
        d = np.subtract.outer(np.arange(S.shape[0]), np.arange(S.shape[1]))
        cand &= (-d >= lags[0]) & (-d <= lags[1])
    for i, j in zip(*np.nonzero(cand)):
        v = S[i, j]
        ok = True
        for di in (-1, 0, 1):
            for dj in (-1, 0, 1):
                if (di, dj) == (0, 0):
                    continue
                nb = H[i + 1 + di, j + 1 + dj]
                ok &= bool(v < nb) if (di, dj) < (0, 0) else bool(v <= nb)
        if ok:
            found.add((int(i), int(j)))
    return found


# ---------------------------------------------------------------------------- DistPose
def test_dist_pose_is_sum_of_euclidean_joint_distances():
    a = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0]])
    b = np.array([[3.0, 4.0, 0.0], [1.0, 0.0, 2.0]])
    assert dist_pose(a, b) == pytest.approx(5.0 + 2.0)
    assert dist_pose(a, b, joint_mask=np.array([True, False])) == pytest.approx(5.0)
    assert dist_pose(b, a) == pytest.approx(7.0)


def test_dist_pose_broadcasts_leading_axes():
    A = walk(4, 3, seed=1)
    B = walk(6, 3, seed=2)
    D = dist_pose(A[:, None], B[None, :])
    assert D.shape == (4, 6)
    assert D[2, 5] == pytest.approx(np.linalg.norm(B[5] - A[2], axis=-1).sum(), rel=1e-6)
    np.testing.assert_allclose(dist_pose(A, B[0]), D[:, 0])


def test_dist_pose_rejects_mismatched_joints():
    with pytest.raises(ValueError, match="joints"):
        dist_pose(np.zeros((3, 3)), np.zeros((4, 3)))
    with pytest.raises(ValueError, match="J, 3"):
        dist_pose(np.zeros((3, 2)), np.zeros((3, 2)))
    with pytest.raises(ValueError, match="NaN"):
        dist_pose(np.zeros((3, 3)), np.full((3, 3), np.nan))


# ---------------------------------------------------------------------------- window validity
def test_window_valid_by_hand():
    v = np.array([1, 1, 0, 1, 1, 1, 1], dtype=bool)
    # N = 1: window p .. p+1
    np.testing.assert_array_equal(window_valid(v, 1), [1, 0, 0, 1, 1, 1, 0])
    # N = 2: window p-1 .. p+2
    np.testing.assert_array_equal(window_valid(v, 2), [0, 0, 0, 0, 1, 0, 0])
    assert not window_valid(np.ones(3, bool), 2).any()  # too short for any window


# ---------------------------------------------------------------------------- hand-computed DistMotion
def line_motion(xs) -> np.ndarray:
    """One joint moving along x."""
    X = np.zeros((len(xs), 1, 3), dtype=np.float32)
    X[:, 0, 0] = xs
    return X


@pytest.mark.parametrize("fn", [dist_motion, dist_motion_reference])
def test_dist_motion_by_hand_N1(fn):
    A = line_motion([0, 1, 3])
    B = line_motion([0, 2, 7])
    # N = 1: DistMotion(p, q) = (DistPose(p, q) + DistPose(p+1, q+1)) / 2
    expected = np.array([[0.5, 4.0, INF], [1.0, 2.5, INF], [INF, INF, INF]])
    np.testing.assert_allclose(fn(A, None, B, None, 1), expected)


def two_joint_pair():
    # A: joint 0 at the origin, joint 1 at (0, 0, t); B: joint 0 at (3, 4, 0), joint 1 at (0, 0, s_q)
    A = np.zeros((4, 2, 3), dtype=np.float32)
    A[:, 1, 2] = [0, 1, 2, 3]
    B = np.zeros((5, 2, 3), dtype=np.float32)
    B[:, 0] = [3, 4, 0]
    B[:, 1, 2] = [0, 0, 1, 1, 5]
    return A, B


@pytest.mark.parametrize("fn", [dist_motion, dist_motion_reference])
def test_dist_motion_by_hand_N2_masks_and_invalid_frames(fn):
    A, B = two_joint_pair()
    # N = 2: window p-1 .. p+2, so only p = 1 (of 4) and q = 1, 2 (of 5) are defined.
    # (1,1): joint 0 gives 5 four times, joint 1 |0-0|+|1-0|+|2-1|+|3-1| = 4 -> 24/4
    # (1,2): joint 1 |0-0|+|1-1|+|2-1|+|3-5| = 3 -> 23/4
    D = fn(A, None, B, None, 2)
    expected = np.full((4, 5), INF)
    expected[1, 1], expected[1, 2] = 6.0, 5.75
    np.testing.assert_allclose(D, expected)
    D = fn(A, None, B, None, 2, joint_mask=np.array([False, True]))
    assert D[1, 1] == pytest.approx(1.0) and D[1, 2] == pytest.approx(0.75)
    D = fn(A, None, B, None, 2, joint_mask=np.array([True, False]))
    assert D[1, 1] == pytest.approx(5.0) and D[1, 2] == pytest.approx(5.0)
    # an invalid frame makes every pair whose window holds it undefined
    vb = np.array([1, 1, 1, 1, 0], dtype=bool)
    D = fn(A, None, B, vb, 2)
    assert D[1, 1] == pytest.approx(6.0) and D[1, 2] == INF


def test_window_too_long_leaves_everything_undefined():
    A = walk(5, 2, seed=3)
    assert np.isposinf(dist_motion(A, None, A, None, 3)).all()
    assert np.isposinf(dist_motion_reference(A, None, A, None, 3)).all()
    assert np.isposinf(dist_motion_band(A, None, 3, min_lag=0, max_lag=2)).all()


# ---------------------------------------------------------------------------- fast == reference
@pytest.mark.parametrize(
    "Fa,Fb,J,N,seed",
    [(23, 31, 3, 1, 0), (60, 45, 20, 2, 1), (90, 120, 15, 5, 2), (50, 70, 25, 7, 3), (17, 1100, 4, 3, 4)],
)
def test_fast_equals_reference_with_invalid_frames_and_masks(Fa, Fb, J, N, seed):
    rng = np.random.default_rng(seed)
    A = walk(Fa, J, seed)
    B = walk(Fb, J, seed + 100)
    va = rng.random(Fa) > 0.05
    vb = rng.random(Fb) > 0.05
    A[~va] = np.nan  # invalid frames may hold anything; they take part in no distance
    mask = rng.random(J) > 0.3
    mask[0] = True
    R = dist_motion_reference(A, va, B, vb, N, joint_mask=mask)
    assert R.dtype == np.float64 and R.shape == (Fa, Fb)
    assert_close_to_reference(dist_motion(A, va, B, vb, N, joint_mask=mask), R)
    # defined exactly where both windows are inside and valid
    np.testing.assert_array_equal(np.isfinite(R), np.outer(window_valid(va, N), window_valid(vb, N)))


@settings(max_examples=40, deadline=None)
@given(
    Fa=st.integers(1, 40),
    Fb=st.integers(1, 40),
    J=st.integers(1, 4),
    N=st.integers(1, 6),
    seed=st.integers(0, 2**31),
    data=st.data(),
)
def test_fast_equals_reference_on_any_shape(Fa, Fb, J, N, seed, data):
    rng = np.random.default_rng(seed)
    A, B = walk(Fa, J, seed), walk(Fb, J, seed + 1)
    va, vb = rng.random(Fa) > 0.1, rng.random(Fb) > 0.1
    r0 = data.draw(st.integers(0, Fa))
    r1 = data.draw(st.integers(r0, Fa))
    c0 = data.draw(st.integers(0, Fb))
    c1 = data.draw(st.integers(c0, Fb))
    R = dist_motion_reference(A, va, B, vb, N)
    assert_close_to_reference(dist_motion(A, va, B, vb, N), R)
    assert_close_to_reference(dist_motion(A, va, B, vb, N, rows=(r0, r1), cols=(c0, c1)), R[r0:r1, c0:c1])
    lo = data.draw(st.integers(-Fa, Fa))
    hi = data.draw(st.integers(lo, lo + 12))
    band = dist_motion_band(A, va, N, min_lag=lo, max_lag=hi)
    RA = dist_motion_reference(A, va, A, va, N)
    p = np.arange(Fa)[:, None]
    q = p + np.arange(lo, hi + 1)[None, :]
    inside = (q >= 0) & (q < Fa)
    expected = np.where(inside, RA[p, np.clip(q, 0, Fa - 1)], np.inf)
    assert_close_to_reference(band, expected)


def test_fast_equals_reference_on_self_pairs_and_far_from_origin():
    A = walk(80, 20, seed=5).astype(np.float64) + np.array([40.0, -3.0, 120.0])
    R = dist_motion_reference(A, None, A, None, 4)
    D = dist_motion(A, None, A, None, 4)
    assert_close_to_reference(D, R)
    d = np.diagonal(D)[np.isfinite(np.diagonal(D))]
    np.testing.assert_array_equal(d, 0)  # a pose is at distance 0 from itself


def test_block_of_rows_and_cols_equals_whole():
    A = walk(70, 6, seed=6)
    B = walk(1200, 6, seed=7)  # more columns than one tile of the kernel
    va = np.ones(70, bool)
    va[30] = False
    whole = dist_motion(A, va, B, None, 3)
    for rows, cols in [((0, 70), (0, 1200)), ((5, 9), (1000, 1100)), ((29, 33), (0, 7)), ((10, 10), (3, 8))]:
        part = dist_motion(A, va, B, None, 3, rows=rows, cols=cols)
        assert part.shape == (rows[1] - rows[0], cols[1] - cols[0])
        np.testing.assert_allclose(part, whole[rows[0] : rows[1], cols[0] : cols[1]], rtol=1e-6)


def test_blocks_reassemble_the_whole_matrix():
    A = walk(75, 5, seed=8)
    B = walk(52, 5, seed=9)
    vb = np.ones(52, bool)
    vb[[0, 20, 21]] = False
    whole = dist_motion(A, None, B, vb, 2)
    got = np.full_like(whole, np.nan)
    seen = []
    for r0, c0, blk in dist_motion_blocks(A, None, B, vb, 2, block=16):
        assert blk.dtype == np.float32 and max(blk.shape) <= 16
        assert np.isnan(got[r0 : r0 + blk.shape[0], c0 : c0 + blk.shape[1]]).all()  # no overlap
        got[r0 : r0 + blk.shape[0], c0 : c0 + blk.shape[1]] = blk
        seen.append((r0, c0))
    assert seen == sorted(seen)  # row-major
    np.testing.assert_allclose(got, whole, rtol=1e-6)


def test_band_equals_diagonals_of_the_whole_matrix():
    A = walk(150, 8, seed=10)
    v = np.ones(150, bool)
    v[[40, 41, 97]] = False
    N = 3
    whole = dist_motion_reference(A, v, A, v, N)
    band = dist_motion_band(A, v, N, min_lag=-4, max_lag=60)
    assert band.shape == (150, 65) and band.dtype == np.float32
    p = np.arange(150)
    for l, lag in enumerate(range(-4, 61)):
        q = p + lag
        inside = (q >= 0) & (q < 150)
        expected = np.full(150, np.inf)
        expected[inside] = whole[p[inside], q[inside]]
        assert_close_to_reference(band[:, l], expected)


def test_band_of_a_long_motion_is_split_into_row_chunks_consistently():
    A = walk(3000, 4, seed=11)  # many row chunks in the kernel
    band = dist_motion_band(A, None, 5, min_lag=10, max_lag=20)
    for p in (4, 1000, 1499, 1500, 2969):
        for l in (0, 10):
            q = p + 10 + l
            assert band[p, l] == pytest.approx(dist_motion_reference(A[p - 4 : p + 6], None, A[q - 4 : q + 6], None, 5)[4, 4], rel=1e-5)


# ---------------------------------------------------------------------------- local minima
def wells_pair():
    """A and B whose DistMotion has exactly four local minima, near (30,20), (30,90), (80,20), (80,90).

    A's only joint moves along x with |x| = distance to the nearer of frames 30.2 and 80.3; B's
    moves along y with |y| = distance to the nearer of 20.1 and 90.4.  DistPose = sqrt(x^2 + y^2)
    is a convex well around each pair of centres.
    """
    i = np.arange(110)
    j = np.arange(115)
    A = np.zeros((110, 1, 3), np.float32)
    B = np.zeros((115, 1, 3), np.float32)
    A[:, 0, 0] = np.minimum(abs(i - 30.2), abs(i - 80.3)) * 0.01
    B[:, 0, 1] = np.minimum(abs(j - 20.1), abs(j - 90.4)) * 0.01 * np.where(j > 55, 1.5, 1.0)
    return A, B


@pytest.mark.parametrize("block", [2048, 30, 31, 17])
def test_local_minima_2d_of_constructed_wells_across_block_edges(block):
    A, B = wells_pair()
    p, q, c = local_minima_2d(A, None, B, None, 2, block=block)
    assert len(p) == 4
    # window p-1 .. p+2 is centred on p + 0.5, so the minimum sits on the frame just below the centre
    assert sorted(zip(p.tolist(), q.tolist())) == [(30, 20), (30, 90), (80, 20), (80, 90)]
    assert np.all(np.diff(c) >= 0)  # sorted by cost
    R = dist_motion_reference(A, None, B, None, 2)
    np.testing.assert_allclose(c, R[p, q], rtol=1e-5)
    # threshold keeps the cheaper ones; radius suppresses the ones near a cheaper kept minimum
    p2, q2, _ = local_minima_2d(A, None, B, None, 2, threshold=float(c[1]), block=block)
    assert list(zip(p2, q2)) == list(zip(p[:2], q[:2]))
    p3, q3, _ = local_minima_2d(A, None, B, None, 2, radius=60, block=block)
    assert (p3[0], q3[0]) == (p[0], q[0])
    kept = list(zip(p3.tolist(), q3.tolist()))
    for a in range(len(kept)):
        for b in range(a):
            assert max(abs(kept[a][0] - kept[b][0]), abs(kept[a][1] - kept[b][1])) > 60


def test_local_minima_2d_matches_brute_force_on_every_block_size():
    A = pendulum(130, 6, period=37, seed=12)
    B = pendulum(110, 6, period=29, seed=13)
    va = np.ones(130, bool)
    va[[50, 51]] = False
    S = dist_motion(A, va, B, None, 3)
    expected = brute_minima(S)
    assert len(expected) > 5
    for block in (2048, 40, 13):
        p, q, c = local_minima_2d(A, va, B, None, 3, block=block)
        assert set(zip(p.tolist(), q.tolist())) == expected
        np.testing.assert_array_equal(c, S[p, q])
    # a sub-block reports the minima of the whole surface that lie inside it
    p, q, _ = local_minima_2d(A, va, B, None, 3, rows=(20, 77), cols=(33, 90), block=25)
    assert set(zip(p.tolist(), q.tolist())) == {(i, j) for i, j in expected if 20 <= i < 77 and 33 <= j < 90}


def test_a_flat_valley_gives_one_minimum_not_a_line_of_them():
    # B is A from frame 10 on: DistMotion(p, p - 10) is exactly 0 all along that diagonal
    A = walk(90, 4, seed=20)
    B = A[10:].copy()
    S = dist_motion(A, None, B, None, 3)
    line = [(p, p - 10) for p in range(12, 86)]
    assert all(S[p, q] == 0 for p, q in line)
    p, q, c = local_minima_2d(A, None, B, None, 3, block=25)
    zero = [(i, j) for i, j, v in zip(p.tolist(), q.tolist(), c.tolist()) if v == 0]
    assert zero == [(12, 2)]  # the first pair of the valley in raster order
    # within one motion: frames 50..79 repeat frames 20..49, so DistMotion(p, p + 30) = 0 for p = 22..46
    R = np.concatenate([A[:50], A[20:50]])
    p, q, c = local_minima_band(R, None, 3, min_lag=20, max_lag=40, chunk=9)
    zero = [(i, j) for i, j, v in zip(p.tolist(), q.tolist(), c.tolist()) if v == 0]
    assert zero == [(22, 52)]


def test_non_maximum_suppression_is_greedy_by_cost():
    A = pendulum(160, 5, period=23, seed=14)
    p0, q0, c0 = local_minima_2d(A, None, A, None, 2)
    r = 8
    p, q, c = local_minima_2d(A, None, A, None, 2, radius=r)
    kept: list[int] = []
    for i in range(len(p0)):  # by cost, drop what lies within r frames (in p and in q) of a kept one
        if all(max(abs(p0[i] - p0[k]), abs(q0[i] - q0[k])) > r for k in kept):
            kept.append(i)
    np.testing.assert_array_equal(p, p0[kept])
    np.testing.assert_array_equal(q, q0[kept])
    assert len(p) < len(p0)


def test_local_minima_band_matches_the_whole_surface_within_the_lags():
    A = pendulum(400, 6, period=41, seed=15)
    v = np.ones(400, bool)
    v[[200, 201, 202]] = False
    N = 4
    S = dist_motion(A, v, A, v, N)
    expected = brute_minima(S, lags=(6, 90))
    assert len(expected) > 10
    for chunk in (16384, 64, 33):
        p, q, c = local_minima_band(A, v, N, min_lag=6, max_lag=90, chunk=chunk)
        assert set(zip(p.tolist(), q.tolist())) == expected
        np.testing.assert_allclose(c, S[p, q], rtol=1e-6)
        assert np.all(np.diff(c) >= 0)
    # the self-loop of a pendulum: the cheapest minima are about one period apart
    p, q, _ = local_minima_band(A, v, N, min_lag=20, max_lag=60, radius=10)
    assert abs(int(q[0] - p[0]) - 41) <= 1


# ---------------------------------------------------------------------------- purity and input checks
def test_inputs_are_not_mutated():
    A = walk(40, 4, seed=16)
    B = walk(35, 4, seed=17)
    va = np.ones(40, bool)
    va[3] = False
    A[3] = np.nan
    vb = np.ones(35, bool)
    mask = np.array([True, True, False, True])
    arrays = (A, B, va, vb, mask)
    copies = [x.copy() for x in arrays]
    for x in arrays:
        x.flags.writeable = False  # any write would raise
    dist_pose(B, B[::-1], mask)
    window_valid(va, 2)
    dist_motion_reference(A, va, B, vb, 2, mask)
    dist_motion(A, va, B, vb, 2, mask, rows=(1, 30), cols=(2, 20))
    list(dist_motion_blocks(A, va, B, vb, 2, mask, block=8))
    dist_motion_band(A, va, 2, mask, min_lag=1, max_lag=9)
    local_minima_2d(A, va, B, vb, 2, mask, radius=2, block=9)
    local_minima_band(A, va, 2, mask, min_lag=1, max_lag=9, radius=2, chunk=7)
    for x, c in zip(arrays, copies):
        np.testing.assert_array_equal(x, c)


@pytest.mark.parametrize(
    "kwargs,error,match",
    [
        (dict(A=np.zeros((10, 4))), ValueError, r"\(F, J, 3\)"),
        (dict(A=np.zeros((10, 4, 2))), ValueError, r"\(F, J, 3\)"),
        (dict(B=np.zeros((10, 5, 3))), ValueError, "joint set"),
        (dict(N=0), ValueError, "N"),
        (dict(N=2.0), TypeError, "integer"),
        (dict(valid_a=np.ones(9, bool)), ValueError, "valid_a"),
        (dict(valid_b=np.full(10, 0.5)), TypeError, "bool"),
        (dict(joint_mask=np.ones(3, bool)), ValueError, "joint_mask"),
        (dict(joint_mask=np.zeros(4, bool)), ValueError, "no joint"),
        (dict(joint_mask=np.ones(4)), ValueError, "bool"),
        (dict(A=np.full((10, 4, 3), np.nan)), ValueError, "NaN"),
        (dict(B=np.full((10, 4, 3), np.inf)), ValueError, "valid frame"),
        (dict(A=np.full((10, 4, 3), "a")), TypeError, "real numbers"),
    ],
)
def test_bad_inputs_are_rejected_with_a_reason(kwargs, error, match):
    args = dict(A=np.zeros((10, 4, 3)), valid_a=None, B=np.zeros((10, 4, 3)), valid_b=None, N=2, joint_mask=None)
    args.update(kwargs)
    for fn in (dist_motion, dist_motion_reference, local_minima_2d):
        with pytest.raises(error, match=match):
            fn(**args)
    with pytest.raises(error, match=match):
        dist_motion_blocks(**args)  # checked when the iterator is made, not on first use


def test_nan_in_an_invalid_frame_is_ignored():
    A = walk(30, 3, seed=18)
    v = np.ones(30, bool)
    v[12] = False
    A_nan = A.copy()
    A_nan[12] = np.nan
    np.testing.assert_array_equal(dist_motion(A_nan, v, A_nan, v, 2), dist_motion(A, v, A, v, 2))


def test_bad_ranges_and_parameters_are_rejected():
    A = walk(20, 3, seed=19)
    with pytest.raises(ValueError, match="rows"):
        dist_motion(A, None, A, None, 2, rows=(5, 25))
    with pytest.raises(ValueError, match="cols"):
        dist_motion(A, None, A, None, 2, cols=(6, 5))
    with pytest.raises(ValueError, match="min_lag"):
        dist_motion_band(A, None, 2, min_lag=5, max_lag=4)
    with pytest.raises(TypeError, match="max_lag"):
        dist_motion_band(A, None, 2, min_lag=1, max_lag=4.5)
    with pytest.raises(ValueError, match="block"):
        dist_motion_blocks(A, None, A, None, 2, block=0)
    with pytest.raises(ValueError, match="radius"):
        local_minima_2d(A, None, A, None, 2, radius=-1)
    with pytest.raises(ValueError, match="threshold"):
        local_minima_band(A, None, 2, min_lag=1, max_lag=4, threshold=float("nan"))
    with pytest.raises(ValueError, match="chunk"):
        local_minima_band(A, None, 2, min_lag=1, max_lag=4, chunk=0)


def test_nan_message_names_the_frame_of_the_whole_motion():
    A = walk(300, 3, seed=21)
    A[250, 1] = np.nan
    with pytest.raises(ValueError, match=r"valid frame\(s\) \[250\]"):
        dist_motion(A, None, A, None, 2, rows=(240, 260), cols=(0, 10))
    with pytest.raises(ValueError, match=r"valid frame\(s\) \[250\]"):
        local_minima_2d(A, None, A, None, 2, rows=(0, 10), cols=(200, 300))


# ---------------------------------------------------------------------------- real Kinect data
def msrc12_arm_lifts():
    from kinegraph.motion.io import load_motion

    m = load_motion(dataset_path("kinect_v1", "msrc12", "P1_1_1_p06.csv"))
    assert (~m.valid).sum() > 0  # the take starts without a skeleton: real dropouts
    return m.joints, m.valid


def test_fast_equals_reference_on_a_real_kinect_take():
    X, v = msrc12_arm_lifts()
    rows = (0, 160)  # includes the 20 untracked frames at the start
    R = dist_motion_reference(X[: rows[1] + 5], v[: rows[1] + 5], X, v, 5)[: rows[1]]
    assert_close_to_reference(dist_motion(X, v, X, v, 5, rows=rows), R)


def test_self_loop_minima_of_real_arm_lifts_are_about_one_period_long():
    # ten arm lifts, period about 88 frames (DESIGN.md section 4): most of the cheapest separated
    # minima along lags 40..150 are one period long (a few lie in rest phases, as the design notes)
    X, v = msrc12_arm_lifts()
    p, q, c = local_minima_band(X, v, 5, min_lag=40, max_lag=150, radius=20)
    lags = (q - p)[:15]
    assert 80 <= np.median(lags) <= 100
    assert np.mean((lags >= 75) & (lags <= 100)) >= 0.5
