"""Synthetic demo motions: plausible Kinect v1 skeletons, periodic as stated, Kinect-like noise."""

from __future__ import annotations

import numpy as np
import pytest

from kinegraph.motion.joints import KINECT_V1_BONES, KINECT_V1_NAMES
from kinegraph.motion.synth.synthetic import SYNTHETIC_KINDS, SyntheticNoise, demo_motions, synthetic_motion

HIP, HEAD, HAND_L, HAND_R, SHOULDER_R, KNEE_L, KNEE_R, ANKLE_L = 0, 3, 7, 11, 8, 13, 17, 14


def bone_lengths(j):
    return np.stack([np.linalg.norm(j[:, b] - j[:, a], axis=-1) for a, b in KINECT_V1_BONES], axis=1)


@pytest.mark.parametrize("kind", SYNTHETIC_KINDS)
def test_clean_motion_is_periodic_with_idle_head_and_tail(kind):
    m = synthetic_motion(kind, period_s=2.0, reps=3, idle_s=1.0, noise=False)
    P = 60
    a, b = m.meta["active_range"]
    assert (a, b) == (30, 210) and m.meta["period_frames"] == P and m.meta["reps"] == 3
    assert m.n_frames == 240 and m.fps == 30 and m.valid.all() and m.joint_names == KINECT_V1_NAMES
    j = m.joints
    # idle head and tail: exactly the standing pose
    np.testing.assert_allclose(j[:a], np.broadcast_to(j[0], j[:a].shape), atol=1e-6)
    np.testing.assert_allclose(j[b:], np.broadcast_to(j[0], j[b:].shape), atol=1e-6)
    # one period apart the pose repeats (wave: away from the 0.4 s raise and lower)
    lo, hi = (a + 15, b - 15 - P) if kind == "wave" else (a, b - P)
    np.testing.assert_allclose(j[lo:hi], j[lo + P : hi + P], atol=1e-5)
    # half a period apart it does not (somewhere in the first period), and the activity moves the body
    assert np.abs(j[a : a + P] - j[a + P // 2 : a + P + P // 2]).max() > 0.1
    assert np.abs(j[a:b] - j[0]).max() > 0.25


def test_each_exercise_moves_what_it_says():
    s = {k: synthetic_motion(k, noise=False).joints for k in SYNTHETIC_KINDS}
    arm = s["arm raise"]
    assert (arm[:, [HAND_L, HAND_R], 1] > arm[:, [HEAD], 1]).any(axis=0).all()  # hands above the head
    sq = s["squat"]
    assert sq[0, HIP, 1] - sq[:, HIP, 1].min() > 0.3  # hips go down
    np.testing.assert_allclose(sq[:, ANKLE_L], np.broadcast_to(sq[0, ANKLE_L], sq[:, ANKLE_L].shape), atol=1e-6)  # feet planted
    wave = s["wave"]
    assert (wave[:, HAND_R, 1] > wave[:, SHOULDER_R, 1] + 0.2).any()
    assert np.ptp(wave[:, HAND_L], axis=0).max() < 1e-6  # the other arm stays down
    bend = s["side bend"]
    assert np.ptp(bend[:, HEAD, 0]) > 0.3 and np.ptp(bend[:, ANKLE_L], axis=0).max() < 1e-6
    march = s["march in place"]
    up_l = march[:, KNEE_L, 1] - march[0, KNEE_L, 1] > 0.15
    up_r = march[:, KNEE_R, 1] - march[0, KNEE_R, 1] > 0.15
    assert up_l.any() and up_r.any() and not (up_l & up_r).any()  # knees lift in turn


@pytest.mark.parametrize("height", [1.5, 1.7, 1.9])
def test_a_plausible_person_in_camera_space(height):
    m = synthetic_motion("arm raise", noise=False, height=height, position=(0.2, 0.1, 2.5))
    j = m.joints[0]
    np.testing.assert_allclose(j[HIP], [0.2, 0.1, 2.5], atol=1e-6)
    standing = j[HEAD, 1] + 0.07 * height - min(j[15, 1], j[19, 1]) + 0.03 * height
    assert standing == pytest.approx(height, rel=0.08)
    assert j[4, 0] < j[8, 0]  # facing the sensor: left shoulder at smaller x
    assert j[15, 2] < j[14, 2]  # toes point towards the sensor
    L = bone_lengths(m.joints)
    np.testing.assert_allclose(L, np.broadcast_to(L[0], L.shape), atol=1e-5)  # rigid without noise
    thigh = L[0, KINECT_V1_BONES.index((12, 13))]
    assert thigh == pytest.approx(0.274 * height, rel=1e-4)


def test_noise_looks_like_kinect_tracking():
    m = synthetic_motion("squat", reps=6, seed=4)
    clean = synthetic_motion("squat", reps=6, seed=4, noise=False)
    v = m.valid
    assert 0 < (~v).sum() < 0.06 * m.n_frames  # occasional dropouts
    assert (m.joints[~v] == 0).all() and (m.joint_conf[~v] == 0).all()
    assert (m.joint_conf[v] == 1).any() and (m.joint_conf[v] == 2).mean() > 0.95
    err = np.linalg.norm(m.joints[v] - clean.joints[v], axis=-1)
    assert 0.003 < np.median(err) < 0.03
    L = bone_lengths(m.joints[v])
    rel = L.std(axis=0) / L.mean(axis=0)
    assert 0.01 < np.median(rel) < 0.08  # bone lengths vary by a few percent
    dt = np.diff(m.timestamps_us)
    assert (dt >= 0).all() and dt.std() > 500 and np.median(dt) == pytest.approx(1e6 / 30, abs=800)


def test_jitter_grows_with_depth():
    def jitter(z):
        no_bones = SyntheticNoise(bone_sigma=0, sway_m=0, drop_rate=0, inferred_rate=0)
        m = synthetic_motion("arm raise", idle_s=10, reps=1, seed=1, noise=no_bones, position=(0, 0, z))
        idle = m.joints[: m.meta["active_range"][0], HEAD]
        return np.diff(idle, axis=0).std()
    assert jitter(4.0) > 2 * jitter(2.0)


def test_deterministic_by_seed_and_inputs_checked():
    a = synthetic_motion("wave", seed=7)
    b = synthetic_motion("wave", seed=7)
    c = synthetic_motion("wave", seed=8)
    for f in ("joints", "joint_conf", "valid", "timestamps_us"):
        np.testing.assert_array_equal(getattr(a, f), getattr(b, f))
    assert not np.array_equal(a.joints, c.joints)
    assert a.meta == b.meta and a.meta["seed"] == 7 and a.sensor == "synthetic"
    assert synthetic_motion("march_in_place", noise=False).name == "march in place"
    with pytest.raises(ValueError, match="unknown synthetic motion 'jump'; choose one of"):
        synthetic_motion("jump")
    with pytest.raises(ValueError, match="cannot hold .* use more frames"):
        synthetic_motion("squat", frames=50)
    longer = synthetic_motion("squat", frames=500, noise=False)
    assert longer.n_frames == 500 and longer.meta["active_range"] == [45, 315]
    with pytest.raises(ValueError, match="z > 0.5"):
        synthetic_motion("wave", position=(0, 0, -1))
    with pytest.raises(ValueError, match="fewer than 4 frames per repetition"):
        synthetic_motion("wave", period_s=0.05)


def test_demo_motions():
    ms = demo_motions()
    assert [m.name for m in ms] == ["arm raise", "squat", "side bend", "march in place"]
    for m in ms:
        assert 10 <= m.n_frames / m.fps <= 15 and m.fps == 30
        assert m.meta["synthetic"] and m.meta["noise"]
        a, b = m.meta["active_range"]
        assert b - a == round(m.meta["reps"] * m.meta["period_frames"])
    again = demo_motions()
    for x, y in zip(ms, again):
        np.testing.assert_array_equal(x.joints, y.joints)
    other = demo_motions(seed=1)
    assert not np.array_equal(ms[0].joints, other[0].joints)


def test_noisy_motion_still_repeats_each_period():
    m = synthetic_motion("arm raise", reps=4, period_s=2.5, seed=2)
    a, b = m.meta["active_range"]
    P = int(m.meta["period_frames"])
    f = np.arange(a, b - P)
    ok = m.valid[f] & m.valid[f + P] & m.valid[f + P // 2]
    same = np.linalg.norm(m.joints[f + P] - m.joints[f], axis=-1).sum(-1)[ok]
    half = np.linalg.norm(m.joints[f + P // 2] - m.joints[f], axis=-1).sum(-1)[ok]
    assert np.median(same) < 0.25 * np.median(half)
