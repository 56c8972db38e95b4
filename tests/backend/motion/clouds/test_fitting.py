"""Fit error and exemplar repair (DESIGN.md 4.6) on clouds sampled on capsules around a skeleton."""

from __future__ import annotations

import numpy as np
import pytest

from kinegraph.motion import Motion
from kinegraph.motion.clouds.fit_error import fit_error_pairs, fit_error_to_skeletons, fit_errors
from kinegraph.motion.clouds.fitting import RepairParams, repair_motions
from bodies import BONES, CHILD, arms_skeleton, capsule_motion


def skeleton(phase: float, root=(0.0, 0.9, 2.5), scale=0.8) -> np.ndarray:
    """(20, 3) Kinect v1 skeleton (``bodies.CHILD``, ``scale`` of its size) raising both arms by ``phase`` in [0, 1]:
    from 1.2 rad below the horizontal to 1.0 rad above it."""
    return arms_skeleton(np.pi / 2 - 1.2 + 2.2 * phase, build=CHILD, root=root, scale=scale).astype(np.float32)


def body_motion(F=120, n=600, seed=0, root=(0.0, 0.9, 2.5), period=40, name="arms") -> Motion:
    phases = 0.5 - 0.5 * np.cos(2 * np.pi * np.arange(F) / period)
    return capsule_motion(np.stack([skeleton(p, root) for p in phases]), n, seed, name=name)


def corrupt(m: Motion, share=0.1, seed=1):
    """Corrupt ``share`` of the frames: skeleton slipped sideways, an arm, a knee and the head off."""
    rng = np.random.default_rng(seed)
    bad = np.sort(rng.choice(m.n_frames, size=int(round(share * m.n_frames)), replace=False))
    joints = m.joints.copy()
    for f in bad:
        joints[f, 8:12] = joints[f, 8:12] + np.array([0.0, -0.5, -0.4], np.float32)
        joints[f, 3] += np.array([0.3, 0.0, 0.0], np.float32)
        joints[f, 13:15] += np.array([0.0, 0.0, -0.3], np.float32)
        joints[f] += np.array([0.1, 0.0, 0.0], np.float32)
    mask = np.zeros(m.n_frames, bool)
    mask[bad] = True
    return m.replace(joints=joints), mask


def brute_fit(cloud, sk, bone=False):
    if not bone:
        return np.linalg.norm(cloud[:, None, :] - sk[None], axis=2).min(axis=1).mean()
    a, b = sk[BONES[:, 0]], sk[BONES[:, 1]]
    u = b - a
    s = np.clip(((cloud[:, None] - a[None]) * u[None]).sum(-1) / (u * u).sum(-1)[None], 0, 1)
    d = np.linalg.norm(cloud[:, None] - (a[None] + s[..., None] * u[None]), axis=2)
    return d.min(axis=1).mean()


def test_fit_error_matches_brute_force_for_joints_and_bones():
    m = body_motion(F=6, n=500)
    for bone in (False, True):
        got = fit_errors(m, distance="bone" if bone else "joint", max_points=0)
        want = [brute_fit(m.cloud(f).astype(np.float64), m.joints[f].astype(np.float64), bone) for f in range(6)]
        np.testing.assert_allclose(got, want, rtol=1e-4)
    # bone segments are nearer than joints, and the surface is about a capsule radius from them
    fj, fb = fit_errors(m, max_points=0), fit_errors(m, distance="bone", max_points=0)
    assert (fb < fj).all() and (fb < 0.1).all()
    one = fit_error_to_skeletons(m.cloud(2), m.joints, distance="joint")
    assert np.argmin(one) == 2 or one[np.argmin(one)] == pytest.approx(one[2], abs=2e-3)


def test_subsampled_fit_error_is_within_millimetres_of_exact():
    m = body_motion(F=4, n=6000)
    exact = fit_errors(m, max_points=0)
    approx = fit_errors(m, max_points=1000)
    assert np.abs(exact - approx).max() < 0.004


def test_invalid_frames_and_empty_clouds_have_no_fit_error():
    m = body_motion(F=5, n=200)
    valid = m.valid.copy(); valid[1] = False
    offsets = m.point_offsets.copy()
    pts = np.delete(m.points, np.s_[offsets[3]:offsets[4]], axis=0)
    offsets[4:] -= offsets[4] - offsets[3]
    m2 = m.replace(valid=valid, points=pts, point_offsets=offsets)
    fe = fit_errors(m2)
    assert np.isnan(fe[1]) and np.isnan(fe[3]) and np.isfinite(fe[[0, 2, 4]]).all()


def test_repair_finds_corrupted_frames_and_restores_their_skeletons():
    clean = body_motion(F=160, n=500)
    bad_m, bad = corrupt(clean, 0.1)
    before = bad_m.joints.copy()
    out, rep = repair_motions([bad_m], RepairParams())
    r = rep.motions[0]
    assert np.array_equal(bad_m.joints, before), "input motion was modified"
    suspect = rep.suspect(0)
    assert suspect[bad].all() and not suspect[~bad].any()
    err = np.linalg.norm(out[0].joints - clean.joints, axis=2).mean(axis=1)  # mean joint error (m)
    fixed = (err < 0.05) | r.excluded
    assert fixed[bad].all()
    assert (err[bad] < 0.05).mean() >= 0.9
    assert not r.excluded[~bad].any() and not r.replaced[~bad].any()
    assert np.array_equal(out[0].joints[~bad], clean.joints[~bad])
    assert (r.fit_after[bad] < r.fit_before[bad]).all()
    assert (r.exemplar[bad, 0] == 0).all() and not np.isin(r.exemplar[bad, 1], np.flatnonzero(bad)).any()
    s = rep.summary()
    assert s["suspect_share"] == pytest.approx(0.1) and s["excluded_share"] <= 0.01


def test_frames_without_a_good_exemplar_are_excluded_and_disabled_repair_changes_nothing():
    m = body_motion(F=40, n=300)
    joints = m.joints.copy()
    joints[7] += np.array([0.0, 0.0, 0.6], np.float32)  # whole skeleton far behind the cloud
    pts = m.points.copy()
    a, b = m.point_offsets[10], m.point_offsets[11]
    pts[a:b] += np.array([3.0, 0.0, 0.0], np.float32)  # a cloud no skeleton explains
    m = m.replace(joints=joints, points=pts)
    out, rep = repair_motions([m])
    r = rep.motions[0]
    assert r.replaced[7] and not r.excluded[7]
    assert r.excluded[10] and not r.replaced[10]
    out2, rep2 = repair_motions([m], RepairParams(enabled=False))
    assert out2[0] is m and not rep2.motions[0].excluded.any()
    assert np.isfinite(rep2.motions[0].fit_before).all()


def test_root_alignment_lets_exemplars_from_another_spot_repair_a_motion():
    here = body_motion(F=80, n=300, name="here")
    there = body_motion(F=20, n=300, seed=3, root=(1.5, 0.9, 3.0), period=20, name="there")
    joints = there.joints.copy()
    joints[:, 4:12] += np.array([0.0, -0.4, 0.4], np.float32)  # every arm of "there" is wrong
    there_bad = there.replace(joints=joints)
    _, raw = repair_motions([here, there_bad], RepairParams(exemplar_align="raw"))
    out, rooted = repair_motions([here, there_bad], RepairParams(exemplar_align="root"))
    assert raw.motions[1].fit_after.mean() > rooted.motions[1].fit_after.mean()
    err = np.linalg.norm(out[1].joints - there.joints, axis=2).mean(axis=1)
    assert (err[rooted.motions[1].replaced] < 0.05).mean() > 0.9
    assert rooted.motions[1].replaced.mean() > 0.9


def test_motions_without_clouds_pass_and_lend_their_skeletons():
    m = body_motion(F=30, n=300)
    bare = Motion.from_joints(m.joints, 30, name="bare")
    out, rep = repair_motions([bare, m])
    assert out[0] is bare and rep.motions[0] is None
    assert rep.to_json()["motions"][0] is None and rep.to_json()["motions"][1]["frames"] == 30
    with pytest.raises(ValueError, match="no point cloud"):
        fit_errors(bare)


def test_bad_parameters_and_inputs_say_how_to_fix_them():
    with pytest.raises(ValueError, match="distance"):
        RepairParams(distance="surface")
    with pytest.raises(ValueError, match="exemplar_align"):
        RepairParams(exemplar_align="icp")
    with pytest.raises(ValueError, match="threshold"):
        RepairParams(threshold=-1)
    m = body_motion(F=3, n=50)
    nite = Motion.from_joints(np.zeros((3, 15, 3), np.float32) + 1, 30, joint_set="nite")
    with pytest.raises(ValueError, match="to_kinect_v1"):
        repair_motions([m, nite])
    with pytest.raises(ValueError, match="frames must be"):
        fit_error_pairs(m, np.array([5]), m.joints[:1])


def test_relative_threshold_follows_the_pose_and_small_gains_do_not_replace():
    clean = body_motion(F=120, n=400)
    # the fit of a correct skeleton drifts with the pose: the second half's cloud is puffier
    pts = clean.points.copy()
    half = clean.point_offsets[60]
    centre = np.repeat(clean.joints[:, 1], np.diff(clean.point_offsets), axis=0)
    pts[half:] = centre[half:] + 1.3 * (pts[half:] - centre[half:])
    drift = clean.replace(points=pts)
    bad_m, bad = corrupt(drift, 0.1, seed=4)
    whole = RepairParams(distance="bone", threshold_mode="relative", relative_factor=1.08)
    local = RepairParams(distance="bone", threshold_mode="relative", relative_factor=1.08, relative_window=21, min_improvement=0.05)
    _, rw = repair_motions([bad_m], whole)
    out, rl = repair_motions([bad_m], local)
    assert rw.motions[0].suspect[~bad].sum() > 5  # a whole-motion median flags the puffier half
    assert rl.motions[0].suspect[~bad].sum() <= 1 and rl.motions[0].suspect[bad].mean() >= 0.8
    assert not rl.motions[0].replaced[~bad].any()
    assert np.ndim(rl.motions[0].threshold) == 1 and rl.to_json()["motions"][0]["threshold"] > 0
    with pytest.raises(ValueError, match="min_improvement"):
        RepairParams(min_improvement=1.0)
    with pytest.raises(ValueError, match="relative_window"):
        RepairParams(relative_window=-3)


def test_short_glitches_are_bridged_by_interpolating_good_neighbours():
    F = 90
    joints = np.stack([skeleton(p) for p in np.linspace(0.0, 1.0, F)])  # one slow lift: no pose repeats
    truth = capsule_motion(joints, 500, seed=5)
    bad_m, bad = corrupt(truth, 0.1, seed=2)
    base = RepairParams(distance="bone", threshold_mode="relative", relative_factor=1.1)
    out0, r0 = repair_motions([bad_m], base)
    out1, r1 = repair_motions([bad_m], RepairParams(**{**base.__dict__, "temporal_gap": 4, "temporal_tolerance": 0.3}))
    err0 = np.linalg.norm(out0[0].joints - truth.joints, axis=2).mean(axis=1)
    err1 = np.linalg.norm(out1[0].joints - truth.joints, axis=2).mean(axis=1)
    fixed = r1.motions[0].replaced & bad
    assert r1.motions[0].interpolated[bad].mean() > 0.5 and not r1.motions[0].interpolated[~bad].any()
    assert (r1.motions[0].exemplar[r1.motions[0].interpolated] == -1).all()
    assert err1[fixed].mean() < 0.5 * err0[fixed].mean()
    assert r0.motions[0].interpolated is not None and not r0.motions[0].interpolated.any()
