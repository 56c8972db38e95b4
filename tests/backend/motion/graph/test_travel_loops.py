"""Loops for motions that travel: windows compared after floor alignment, the loop carries the
floor transform, and in-place motions keep exactly the loops they had.

Real recordings (../shared/datasets): the Bandai-Namco walks, the CMU 131_01 start-walk-stop and
131_03 hop, UTKinect's walk clip; MSRC-12 and Kinder-Gator for the in-place side. Figures printed
here (run with -s) are the ones reported in backend/docs/method.md ("Loops for motions that travel").
"""

import math

import numpy as np
import pytest
from scipy.signal import find_peaks

from kgtest import dataset_path
from kinegraph.motion.graph.align import Alignment, aligned_dist_motion, aligned_dist_motion_band
from kinegraph.motion.io import load_motions
from kinegraph.motion.graph.loops import find_loop, travel_velocity
from kinegraph.motion.params import preset, with_overrides
from kinegraph.motion.graph.quality import accel_reference, peak_accel, seam_jerk
from kinegraph.motion.resample import resample
from kinegraph.motion.graph.splice import make_splice
from kinegraph.motion.synth.synthetic import synthetic_motion

FPS = 30.0
IN_PLACE = with_overrides(preset("default"), {"loops.travel_min_speed": "inf"})  # loops as before this change


# ---------------------------------------------------------------------------- the band kernel

@pytest.mark.parametrize("up_axis", [1, 2])
def test_aligned_band_equals_aligned_dist_motion_entry_by_entry(up_axis):
    rng = np.random.default_rng(4)
    F, J, N = 90, 20, 4
    X = np.cumsum(rng.normal(scale=0.05, size=(F, J, 3)), axis=0).astype(np.float32) + rng.normal(size=(1, J, 3)).astype(np.float32)
    v = np.ones(F, bool)
    v[[17, 40, 41]] = False
    mask = np.ones(J, bool)
    mask[[3, 7, 11]] = False
    lo, hi = -6, 70  # negative lags, and lags that leave the motion, are undefined or inf alike
    band = aligned_dist_motion_band(X, v, N, mask, min_lag=lo, max_lag=hi, up_axis=up_axis)
    assert band.shape == (F, hi - lo + 1) and band.dtype == np.float64
    D, _, _ = aligned_dist_motion(X, v, X, v, N, mask, np.arange(F), np.arange(F), up_axis=up_axis)
    ref = np.full_like(band, np.inf)
    for p in range(F):
        for lag in range(lo, hi + 1):
            if 0 <= p + lag < F:
                ref[p, lag - lo] = D[p, p + lag]
    np.testing.assert_array_equal(np.isfinite(band), np.isfinite(ref))
    fin = np.isfinite(ref)
    assert fin.sum() > 1000
    np.testing.assert_allclose(band[fin], ref[fin], rtol=1e-10, atol=1e-12)
    print(f"\naligned band, up axis {up_axis}: {fin.sum()} finite entries, largest difference "
          f"{np.abs(band[fin] - ref[fin]).max():.1e} m")


def test_aligned_band_ignores_a_floor_move_between_repeats():
    # a pose sequence that repeats every 20 frames while the whole body turns and shifts each time
    rng = np.random.default_rng(5)
    base = rng.normal(size=(20, 20, 3)).astype(np.float32)
    reps = [Alignment(0.3 * k, (0.5 * k, 0.0, -0.2 * k)).apply(base) for k in range(4)]
    X = np.concatenate(reps)
    band = aligned_dist_motion_band(X, None, 3, None, min_lag=20, max_lag=20)[:, 0]
    inside = np.concatenate([np.arange(20 * k + 2, 20 * k + 17) for k in range(3)])  # windows inside one repeat
    assert np.all(band[inside] < 1e-4)  # the same window 20 frames later, moved (float32 input)
    across = np.setdiff1d(np.arange(2, 57), inside)  # windows across a repeat's edge hold two placements
    assert np.all(band[across] > 0.1)


# ---------------------------------------------------------------------------- synthetic

def _marching_forward(speed, direction_deg=30.0, seed=2):
    """The synthetic march in place, walked forward at ``speed`` m/s during its activity."""
    m = synthetic_motion("march in place", reps=8, period_s=1.2, fps=FPS, seed=seed)
    a0, a1 = m.meta["active_range"]
    f = np.arange(m.n_frames)
    s = speed / FPS * (np.clip(f, a0, a1) - a0)  # metres walked by frame f
    th = math.radians(direction_deg)
    J = m.joints.copy()
    J[:, :, 2] += (s * math.cos(th))[:, None].astype(np.float32)  # floor axes: z, x
    J[:, :, 0] += (s * math.sin(th))[:, None].astype(np.float32)
    return m, J


def test_a_synthetic_march_that_travels_gets_a_floor_aligned_loop():
    speed = 0.8
    m, J = _marching_forward(speed)
    period = m.meta["period_frames"]
    s = find_loop(J, m.valid, preset("default"))
    assert s.aligned and abs(s.travel_speed - speed) < 0.1
    lp = s.loop
    assert lp is not None and lp.alignment is not None
    k = max(1, round(lp.length / period))
    assert abs(lp.length - k * period) <= 0.15 * period
    al = lp.alignment
    assert abs(al.angle) < math.radians(3)
    # the frames after the junction (p + 1 ...) map onto the frames before it (... q): one loop forward
    walked = speed * lp.length / FPS
    t = np.asarray(al.translation)
    assert t[1] == 0.0
    shift = al.apply(J[lp.p + 1, 0]) - J[lp.p + 1, 0]  # where the hips land after the junction
    assert abs(np.linalg.norm(shift) - walked) < 0.1 * walked
    assert math.degrees(abs(math.atan2(shift[0], shift[2]) - math.radians(30))) < 5
    w = np.arange(1 - 5, 5 + 1)
    err = np.linalg.norm(al.apply(J[lp.p + w]) - J[lp.q + w], axis=2).mean()
    assert err < lp.cost / J.shape[1] + 0.02
    assert abs(lp.cost - aligned_dist_motion(J, m.valid, J, m.valid, 5, np.ones(20, bool), [lp.q], [lp.p])[0][0, 0]) < 1e-6
    # the player's placement: W <- W @ matrix at each pass keeps the figure going forward
    W = np.eye(4)
    for _ in range(3):
        W = W @ al.matrix
    h = np.append(J[lp.p + 1, 0], 1.0)
    np.testing.assert_allclose((W @ h)[:3] - h[:3], 3 * shift, atol=0.1 * walked)
    # the same march in place: compared in place as before, no transform
    s0 = find_loop(m.joints, m.valid, preset("default"))
    assert not s0.aligned and s0.loop is not None and s0.loop.alignment is None
    ref = find_loop(m.joints, m.valid, IN_PLACE)
    assert (s0.loop.p, s0.loop.q, s0.loop.cost) == (ref.loop.p, ref.loop.q, ref.loop.cost)
    # the paper compares in place: a traveling march has no loop there (the frames drift apart)
    paper = find_loop(J, m.valid, preset("paper"))
    assert not paper.aligned and (paper.loop is None or paper.loop.alignment is None)
    print(f"\nsynthetic march walked at {speed} m/s: loop {lp.start}..{lp.end} ({lp.length} frames, period {period}), "
          f"cost {lp.cost / 20:.4f} m/joint, angle {math.degrees(al.angle):.2f} deg, hips shifted {np.linalg.norm(shift):.3f} m "
          f"(walked {walked:.3f} m)")


def test_travel_parameter_paper_value_and_range():
    assert math.isinf(preset("paper").loops.travel_min_speed)
    assert preset("default").loops.travel_min_speed == 0.3
    for bad in ("0", "-1", "nan"):
        with pytest.raises(ValueError, match="loops.travel_min_speed"):
            with_overrides(preset("default"), {"loops.travel_min_speed": bad})
    assert math.isinf(with_overrides(preset("default"), {"loops.travel_min_speed": "inf"}).loops.travel_min_speed)


# ---------------------------------------------------------------------------- real walks

def _load(*parts, index=0):
    m = load_motions(dataset_path(*parts))[index].to_kinect_v1()
    return resample(m, FPS) if abs(m.fps - FPS) > 1e-6 else m


def _smooth(x, w):
    return np.convolve(np.pad(x, w // 2, mode="edge"), np.ones(w) / w, mode="valid")


def _walk_direction(m, s):
    vz, vx = travel_velocity(m.joints, m.valid, s.activity.active, FPS, joint_mask=m.joint_present)
    d = np.array([vx, 0.0, vz])
    return d / np.linalg.norm(d)


def _gait_period(m, direction):
    """Frames per gait cycle (two steps), from the ankles alone, independent of the loop search:
    the median interval between successive forward-most positions of the same ankle relative to
    the hips, over the part where the hips walk (floor speed at least half its 95th percentile)."""
    X = m.joints.astype(np.float64)
    hip = X[:, 0]
    step = np.linalg.norm(np.diff(hip[:, [0, 2]], axis=0, prepend=hip[:1, [0, 2]]), axis=1) * FPS
    speed = _smooth(step, int(FPS) | 1)
    walking = speed >= 0.5 * np.percentile(speed, 95)
    intervals = []
    for ankle in (14, 18):
        peaks, _ = find_peaks(_smooth((X[:, ankle] - hip) @ direction, 5), prominence=0.15)
        intervals += [b - a for a, b in zip(peaks[:-1], peaks[1:]) if walking[a] and walking[b]]
    assert intervals
    return float(np.median(intervals))


def _seam(m, lp):
    """Seam jerk before/after of the loop's own splice, and the capture's own peak over the same
    shown frames had it simply played on past q (1.0 = the capture's 95th percentile)."""
    ref = accel_reference([m.joints], [m.valid], m.joint_present[None])
    sp = make_splice(0, m.joints, m.valid, lp.end, 0, m.joints, m.valid, lp.start, 2, "cubic", lp.alignment)
    before, after = seam_jerk(m.joints, m.joints, sp, ref, m.joint_present)
    own = float(peak_accel(m.joints[lp.end - 3 : lp.end + 5], m.joint_present).max()) / ref
    return before, after, own


def _check_walk_loop(m, lp, direction, gait):
    J = int(m.joint_present.sum())
    al = lp.alignment
    assert al is not None
    cycles = lp.length / gait
    k = max(1, round(cycles))
    assert cycles >= 0.9 and abs(lp.length - k * gait) <= 0.15 * k * gait  # whole gait cycles, at least one
    t = np.asarray(al.translation)
    walked = float(np.linalg.norm((m.joints[lp.q, 0] - m.joints[lp.p, 0])[[0, 2]]))  # the hips over the loop
    shift = al.apply(m.joints[lp.start, 0]) - m.joints[lp.start, 0]  # where the hips land after the junction
    assert abs(math.degrees(al.angle)) < 5  # mostly a translation ...
    assert float(shift @ direction) > 0.95 * np.linalg.norm(shift)  # ... along the walking direction ...
    assert abs(np.linalg.norm(shift) - walked) < 0.15 * walked  # ... of the distance walked over the loop
    before, after, own = _seam(m, lp)
    # as smooth as the capture (loops.max_seam_jerk: of the best candidates the first that splices
    # under 1.0 is taken; the active walk's very best one sat on a heel strike, 1.004)
    assert after <= 1.0
    return dict(J=J, cycles=cycles, t=t, shift=shift, walked=walked, before=before, after=after, own=own)


def _print_walk(name, m, s, lp, gait, f):
    al = lp.alignment
    print(f"\n{name}: travels {s.travel_speed:.2f} m/s; gait cycle {gait:.1f} frames (ankles); loop {lp.start}..{lp.end} "
          f"= {lp.length} frames = {f['cycles']:.2f} cycles, cost {lp.cost:.3f} m ({lp.cost / f['J']:.4f} m/joint); "
          f"alignment {math.degrees(al.angle):+.1f} deg, t = ({f['t'][0]:+.2f}, 0, {f['t'][2]:+.2f}) m, hips shifted "
          f"{np.linalg.norm(f['shift']):.2f} m (walked {f['walked']:.2f} m over the loop); seam jerk {f['before']:.2f} -> {f['after']:.3f} (capture there {f['own']:.2f}); "
          f"{s.candidates} candidates")


@pytest.mark.parametrize("take", ["dataset-1_walk_normal_001.bvh", "dataset-1_walk_active_001.bvh"])
def test_bandai_namco_walks_loop_a_whole_gait_cycle_walking_forward(take):
    m = _load("bvh", "bandai_namco", take)
    s = find_loop(m.joints, m.valid, preset("default"), joint_mask=m.joint_present)
    assert s.aligned and s.travel_speed > 1.0
    lp = s.loop
    assert lp is not None
    d = _walk_direction(m, s)
    gait = _gait_period(m, d)
    assert 25 <= gait <= 40
    f = _check_walk_loop(m, lp, d, gait)
    assert lp.cost / f["J"] <= 0.02
    _print_walk(take, m, s, lp, gait, f)
    # in place (as before this change) the walk has no loop at all
    assert find_loop(m.joints, m.valid, IN_PLACE, joint_mask=m.joint_present).loop is None


@pytest.mark.parametrize("parts, index, limit", [
    (("bvh", "cmu", "131_01.bvh"), 0, 0.1),
    (("kinect_v1", "utkinect", "joints_s01_e01.txt"), 0, 0.15),
])
def test_walks_whose_cycles_do_not_repeat_under_the_cost_limit(parts, index, limit):
    # CMU 131_01 walks only about 2.5 gait cycles between its start and its stop, speeding up
    # through one and slowing down through the last; UTKinect's walk is 2.3 s of Kinect v1 joints
    # seen from the side (the far leg occluded). Both travel and are compared after alignment, but
    # no gait cycle matches another within loops.max_cost_per_joint = 0.08 m; with a looser limit
    # the best one is a single whole cycle walking forward, and its splice stays smooth.
    m = _load(*parts, index=index)
    s = find_loop(m.joints, m.valid, preset("default"), joint_mask=m.joint_present)
    assert s.aligned and s.loop is None and "floor alignment" in s.reason
    loose = find_loop(m.joints, m.valid, with_overrides(preset("default"), {"loops.max_cost_per_joint": str(limit)}),
                      joint_mask=m.joint_present)
    lp = loose.loop
    assert lp is not None
    d = _walk_direction(m, s)
    gait = _gait_period(m, d)
    f = _check_walk_loop(m, lp, d, gait)
    assert 0.08 < lp.cost / f["J"] <= limit
    _print_walk(f"{parts[-1]} ({m.name}), no loop at 0.08 m/joint; with loops.max_cost_per_joint={limit}", m, loose, lp, gait, f)


def test_cmu_hop_gets_one_loop_over_the_hop():
    m = _load("bvh", "cmu", "131_03.bvh")
    s = find_loop(m.joints, m.valid, preset("default"), joint_mask=m.joint_present)
    assert s.aligned
    lp = s.loop
    assert lp is not None and lp.alignment is not None
    J = int(m.joint_present.sum())
    hip_y = m.joints[:, 0, 1]
    hop = int(np.argmax(hip_y))  # the hop: the hips' highest point
    assert lp.start <= hop <= lp.end
    before, after, own = _seam(m, lp)
    assert after <= 1.0
    t = np.asarray(lp.alignment.translation)
    print(f"\n131_03 (hop): travels {s.travel_speed:.2f} m/s, period (autocorr.) {s.activity.period}; loop {lp.start}..{lp.end} "
          f"({lp.length} frames = {lp.length / FPS:.1f} s, holds the hop at frame {hop}), cost {lp.cost / J:.3f} m/joint; "
          f"alignment {math.degrees(lp.alignment.angle):+.1f} deg, |t| {np.linalg.norm(t):.2f} m; seam jerk {before:.2f} -> {after:.2f}")


# ---------------------------------------------------------------------------- in-place motions keep their loops

def _in_place_takes():
    takes = [dataset_path("kinect_v1", "msrc12", f"P1_1_1_{p}.csv") for p in ("p06", "p19")]
    takes += sorted(dataset_path("kinect_v1", "kindergator").glob("POSE-*.csv"))
    return takes


def test_in_place_takes_do_not_travel_and_keep_exactly_their_loops():
    P = preset("default")
    rows = []
    for path in _in_place_takes():
        for m in load_motions(path):
            s = find_loop(m.joints, m.valid, P, joint_mask=m.joint_present)
            old = find_loop(m.joints, m.valid, IN_PLACE, joint_mask=m.joint_present)
            assert not s.aligned and s.travel_speed < P.loops.travel_min_speed / 3, (path.name, s.travel_speed)
            a = None if s.loop is None else (s.loop.p, s.loop.q, s.loop.cost, s.loop.alignment)
            b = None if old.loop is None else (old.loop.p, old.loop.q, old.loop.cost, old.loop.alignment)
            assert a == b and s.candidates == old.candidates, path.name
            rows.append(s.travel_speed)
    print(f"\n{len(rows)} in-place takes (MSRC-12, Kinder-Gator): floor speed at most {max(rows):.3f} m/s "
          f"(median {np.median(rows):.3f}); threshold {P.loops.travel_min_speed} m/s; loops unchanged")


def test_utkinect_in_place_clips_and_what_travels():
    P = preset("default")
    out = []
    for m in load_motions(dataset_path("kinect_v1", "utkinect", "joints_s01_e01.txt")):
        m = resample(m.to_kinect_v1(), FPS)
        s = find_loop(m.joints, m.valid, P, joint_mask=m.joint_present)
        old = find_loop(m.joints, m.valid, IN_PLACE, joint_mask=m.joint_present)
        if not s.aligned:
            assert (s.loop is None and old.loop is None) or (s.loop.p, s.loop.q, s.loop.cost) == (old.loop.p, old.loop.q, old.loop.cost)
        out.append(f"{m.name} {s.travel_speed:.2f}{'*' if s.aligned else ''}{' loop' if s.loop else ''}")
    assert any(o.startswith("walk") and "*" in o for o in out)
    print("\nUTKinect clips, floor speed m/s (* = compared after alignment): " + ", ".join(out))


# ---------------------------------------------------------------------------- the build

def test_build_splices_a_walk_loop_with_its_floor_transform():
    from kinegraph.motion.pipeline import build_graph

    m = load_motions(dataset_path("bvh", "bandai_namco", "dataset-1_walk_normal_001.bvh"))[0]
    r = build_graph([m], preset("default"))
    lp, sp = r.loops[0], r.loop_splices[0]
    assert lp is not None and lp.alignment is not None
    assert sp.alignment == lp.alignment
    q = r.loop_quality[0]
    assert q["seam_jerk_after"] <= 1.0 and q["seam_jerk_after"] < q["seam_jerk_before"]
    # spliced frames stay in the walk's own coordinates: the two after the junction sit at the
    # loop start, not a stride pair further on
    X = r.motions[0].joints
    n = sp.n
    assert np.linalg.norm(sp.joints[n:, 0] - X[lp.start : lp.start + n, 0], axis=1).max() < 0.1
    print(f"\nbuild of the normal walk: loop {lp.start}..{lp.end}, seam jerk {q['seam_jerk_before']:.2f} -> {q['seam_jerk_after']:.2f}")
