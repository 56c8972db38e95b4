"""Embedded Deformation (DESIGN.md 4.7) of clouds sampled on capsules around a skeleton."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from scipy.spatial import cKDTree

from kinegraph.motion.clouds.deform import DeformParams, edge_distortion, embedded_deform, skeleton_handles
from bodies import BONES, arms_skeleton
from bodies import capsule_cloud as _capsule_cloud


def skeleton(arm: float, elbow: float = 0.0) -> np.ndarray:
    """(20, 3) Kinect v1 skeleton (``bodies.ADULT``); ``arm`` lifts both arms (radians from hanging), ``elbow`` bends the right."""
    return arms_skeleton(arm, elbow)


def capsule_cloud(sk: np.ndarray, n: int, seed: int = 0) -> np.ndarray:
    return _capsule_cloud(sk, n, np.random.default_rng(seed))


def chamfer(a, b):
    return 0.5 * (cKDTree(b).query(a)[0].mean() + cKDTree(a).query(b)[0].mean())


def test_handles_reach_their_targets_and_the_cloud_takes_the_new_pose():
    src, dst = skeleton(0.6), skeleton(0.9, elbow=0.5)
    cloud = capsule_cloud(src, 4000)
    truth = capsule_cloud(dst, 4000, seed=1)  # the same body really in the target pose
    floor = chamfer(capsule_cloud(dst, 4000, seed=2), truth)  # sampling noise between two clouds of one pose
    hs, hd = skeleton_handles(src, dst)
    before = cloud.copy()
    out, rep = embedded_deform(cloud, hs, hd)
    assert np.array_equal(cloud, before), "input cloud was modified"
    assert out.shape == cloud.shape and out.dtype == np.float32
    assert rep.handle_shift_mean > 0.03
    assert rep.handle_residual_mean < 0.005 and rep.handle_residual_max < 0.03
    # the gap left above the sampling floor is a small part of the gap before deformation
    assert chamfer(out, truth) - floor < 0.25 * (chamfer(cloud, truth) - floor)
    assert rep.edge_distortion_mean < 0.03 and rep.edge_distortion_p95 < 0.12
    assert 50 <= rep.n_nodes <= 150 and 1 <= rep.iterations <= DeformParams().iterations


def test_a_rigid_handle_motion_moves_the_cloud_rigidly():
    src = skeleton(0.4)
    cloud = capsule_cloud(src, 3000)
    ang = 0.25
    R = np.array([[np.cos(ang), 0, np.sin(ang)], [0, 1, 0], [-np.sin(ang), 0, np.cos(ang)]])
    c = src.mean(axis=0)
    move = lambda x: (x - c) @ R.T + c + np.array([0.1, 0.02, -0.05])
    hs, hd = skeleton_handles(src, move(src))
    out, rep = embedded_deform(cloud, hs, hd)
    assert np.abs(out - move(cloud.astype(np.float64))).max() < 0.003
    assert rep.edge_distortion_mean < 0.003 and rep.e_rot < 1e-5


def test_unmoved_handles_leave_the_cloud_in_place():
    src = skeleton(0.2)
    cloud = capsule_cloud(src, 2000)
    hs, hd = skeleton_handles(src, src)
    out, rep = embedded_deform(cloud, hs, hd)
    assert np.abs(out - cloud).max() < 1e-5 and rep.handle_residual_max < 1e-5


def test_higher_regularisation_trades_handle_accuracy_for_shape():
    src, dst = skeleton(0.2), skeleton(0.9, elbow=0.8)
    cloud = capsule_cloud(src, 3000)
    hs, hd = skeleton_handles(src, dst)
    _, soft = embedded_deform(cloud, hs, hd, DeformParams(w_reg=10.0))
    _, stiff = embedded_deform(cloud, hs, hd, DeformParams(w_reg=1000.0))
    assert stiff.handle_residual_mean > soft.handle_residual_mean
    assert stiff.edge_distortion_mean < soft.edge_distortion_mean


def test_skeleton_handles_sample_the_same_places_on_both_skeletons():
    a, b = skeleton(0.1), skeleton(0.7)
    hs, hd = skeleton_handles(a, b, per_bone=3)
    assert hs.shape == hd.shape == (20 + 19 * 3, 3)
    np.testing.assert_allclose(hs[:20], a)
    # a sample a quarter of the way along the right upper arm (bone index 7: 2->8? bones 8->9 is index 8)
    k = 20 + 8 * 3
    np.testing.assert_allclose(hd[k], b[8] + 0.25 * (b[9] - b[8]))
    mask = np.ones(20, bool); mask[11] = False
    hs2, _ = skeleton_handles(a, b, mask=mask)
    assert len(hs2) == 19 + 18 * 3


def test_edge_distortion_is_zero_for_rigid_and_positive_for_stretch():
    rng = np.random.default_rng(0)
    x = rng.normal(size=(500, 3))
    assert edge_distortion(x, x + 1.0).max() < 1e-12
    stretched = x * np.array([1.2, 1.0, 1.0])
    d = edge_distortion(x, stretched)
    assert 0.01 < d.mean() < 0.2


def test_bad_inputs_say_what_is_wrong():
    src = skeleton(0.2)
    cloud = capsule_cloud(src, 300)
    hs, hd = skeleton_handles(src, src)
    with pytest.raises(ValueError, match="handles_src and handles_dst"):
        embedded_deform(cloud, hs, hd[:-1])
    with pytest.raises(ValueError, match="points must have shape"):
        embedded_deform(cloud[:, :2], hs, hd)
    bad = cloud.copy(); bad[3, 1] = np.nan
    with pytest.raises(ValueError, match="finite"):
        embedded_deform(bad, hs, hd)
    with pytest.raises(ValueError, match="at least one handle"):
        embedded_deform(cloud, hs[:0], hd[:0])
    with pytest.raises(ValueError, match="w_con"):
        DeformParams(w_con=0)
    with pytest.raises(ValueError, match="n_nodes"):
        DeformParams(n_nodes=1)
    with pytest.raises(TypeError, match="DeformParams"):
        embedded_deform(cloud, hs, hd, params={"n_nodes": 10})
    with pytest.raises(ValueError, match="bones"):
        skeleton_handles(src[:5], src[:5])


def test_skeleton_aware_neighbours_keep_an_arm_beside_the_torso_from_dragging_it():
    src, dst = skeleton(0.15), skeleton(0.6, elbow=0.5)  # the arm starts hanging against the torso
    cloud = capsule_cloud(src, 4000)
    truth = capsule_cloud(dst, 4000, seed=1)
    floor = chamfer(capsule_cloud(dst, 4000, seed=2), truth)
    hs, hd = skeleton_handles(src, dst)
    plain, rp = embedded_deform(cloud, hs, hd, DeformParams(skeleton_aware=False), skeleton=(src, BONES))
    aware, ra = embedded_deform(cloud, hs, hd, DeformParams(skeleton_aware=True), skeleton=(src, BONES))
    assert ra.handle_residual_mean < 0.5 * rp.handle_residual_mean
    assert ra.edge_distortion_mean < 0.5 * rp.edge_distortion_mean
    assert chamfer(aware, truth) - floor < 0.5 * (chamfer(plain, truth) - floor)


# ------------------------------------------------------------------ the paper's ED and the product's
def test_paper_preset_deforms_as_sumner_et_al():
    from kinegraph.motion.params import preset

    p = preset("paper").deform
    assert not p.skeleton_aware  # Euclidean neighbourhoods
    assert p.point_neighbors == 4 and (p.w_rot, p.w_reg, p.w_con) == (1.0, 10.0, 100.0)
    # run to convergence: a point-movement tolerance, no relative-energy shortcut, a cap far above
    # the 1-480 iterations real spliced frames need (docs/clouds.md)
    assert 0 < p.step_tolerance <= 1e-5 and p.tolerance == 0 and p.iterations >= 1000


def test_default_preset_stays_skeleton_aware_and_capped_at_three_iterations():
    from kinegraph.motion.params import preset

    d = preset("default").deform
    assert d.skeleton_aware and d.iterations == 3 and d.step_tolerance == 0 and d == DeformParams()
    src, dst = skeleton(0.6), skeleton(0.9, elbow=0.5)
    hs, hd = skeleton_handles(src, dst)
    _, rep = embedded_deform(capsule_cloud(src, 3000), hs, hd, d, skeleton=(src, BONES))
    assert rep.iterations <= 3 and rep.stop in ("iterations", "energy")


def _further(cloud, hs, hd, p, rep, skel):
    """The same deformation given one more Gauss-Newton iteration (no tolerance can stop it earlier)."""
    more = dataclasses.replace(p, iterations=rep.iterations + 1, tolerance=0.0, step_tolerance=0.0)
    return embedded_deform(cloud, hs, hd, more, skeleton=skel)


def test_paper_preset_result_is_converged():
    from kinegraph.motion.params import preset

    p = preset("paper").deform
    src, dst = skeleton(0.6), skeleton(0.9, elbow=0.5)
    cloud = capsule_cloud(src, 3000)
    hs, hd = skeleton_handles(src, dst)
    out, rep = embedded_deform(cloud, hs, hd, p, skeleton=(src, BONES))
    assert rep.converged and rep.stop == "step" and rep.iterations < p.iterations
    more, _ = _further(cloud, hs, hd, p, rep, (src, BONES))
    assert np.abs(more - out).max() < 1e-5  # one more iteration moves no point by 10 um
    # the Newton finish is a faster way to Gauss-Newton's own minimum, not another result
    gn, rg = embedded_deform(cloud, hs, hd, dataclasses.replace(p, newton_below=0.0), skeleton=(src, BONES))
    assert rg.converged and rg.iterations >= rep.iterations
    assert np.abs(gn - out).max() < 1e-5
    # the product's cap of 3 iterations stops short of that minimum
    capped, rc = embedded_deform(cloud, hs, hd, dataclasses.replace(p, iterations=3, tolerance=1e-3, step_tolerance=0.0),
                                 skeleton=(src, BONES))
    assert not rc.converged and rc.last_step > 1e-4
    assert np.linalg.norm(capped - out, axis=1).max() > 1e-4


def test_last_step_bounds_how_far_the_last_iteration_moved_the_points():
    src, dst = skeleton(0.2), skeleton(0.9, elbow=0.8)
    cloud = capsule_cloud(src, 3000)
    hs, hd = skeleton_handles(src, dst)
    for aware in (False, True):
        p = DeformParams(skeleton_aware=aware, tolerance=0.0)
        for k in (1, 2, 4):
            a, _ = embedded_deform(cloud, hs, hd, dataclasses.replace(p, iterations=k), skeleton=(src, BONES))
            b, rb = embedded_deform(cloud, hs, hd, dataclasses.replace(p, iterations=k + 1), skeleton=(src, BONES))
            moved = np.linalg.norm(b.astype(np.float64) - a, axis=1).max()
            assert rb.last_step > 0 and moved <= rb.last_step + 1e-6  # + float32 rounding of the clouds


def test_real_frame_paper_preset_converges_where_three_iterations_fall_short():
    from kinegraph.motion.clouds.deform_splices import deform_frame_cloud
    from kinegraph.motion.io.depth_sequence import load_depth_sequence
    from kinegraph.motion.params import preset
    from kgtest import dataset_path

    m = load_depth_sequence(dataset_path("depth_and_skeleton", "msr_action3d_a01_s01_e01"))
    m = m[0] if isinstance(m, list) else m
    f, k = 35, 3  # the arm at the top of the wave: handles move 7.6 cm on average
    p = preset("paper").deform
    out, rep = deform_frame_cloud(m.cloud(f), m.joints[f], m.joints[f + k], p)
    assert rep.handle_shift_mean > 0.05
    assert rep.converged and rep.iterations < p.iterations
    gn, rg = deform_frame_cloud(m.cloud(f), m.joints[f], m.joints[f + k], dataclasses.replace(p, newton_below=0.0))
    assert rg.converged and np.abs(gn - out).max() < 1e-5  # Gauss-Newton alone: the same minimum
    cap, rc = deform_frame_cloud(m.cloud(f), m.joints[f], m.joints[f + k], dataclasses.replace(p, iterations=3, tolerance=1e-3, step_tolerance=0.0))
    aware, ra = deform_frame_cloud(m.cloud(f), m.joints[f], m.joints[f + k], DeformParams())
    aware_conv, rac = deform_frame_cloud(m.cloud(f), m.joints[f], m.joints[f + k], dataclasses.replace(DeformParams(), iterations=2000, tolerance=0.0, step_tolerance=1e-6))
    plain_gap = np.linalg.norm(cap - out, axis=1).max()
    aware_gap = np.linalg.norm(aware - aware_conv, axis=1).max()
    print(f"\nMSR a01 frame {f} -> {f + k}: plain ED {rep.iterations} iterations to converge ({rg.iterations} by "
          f"Gauss-Newton alone), 3 iterations "
          f"{plain_gap * 1000:.1f} mm short; skeleton-aware {rac.iterations} iterations, 3 {aware_gap * 1000:.1f} mm short")
    assert plain_gap > 0.002 and aware_gap > 0.002  # both variants' capped results are mm from their minimum
    assert not rc.converged and not ra.converged


def test_step_tolerance_and_newton_below_must_be_finite_numbers():
    for name in ("step_tolerance", "newton_below"):
        for bad in (-1e-6, float("nan"), float("inf")):
            with pytest.raises(ValueError, match=name):
                DeformParams(**{name: bad})
