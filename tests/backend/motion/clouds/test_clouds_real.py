"""Repair and deformation on Kinect-like and real clouds (DESIGN.md 4.6-4.7, docs/clouds.md).

* the synthetic actor (ray-cast capsule body, Kinect v1 noise) with 10 % of its sensor
  skeletons corrupted (``corruption.corrupt_skeletons``): what repair finds and fixes;
* the real MSR Action3D a01_s01_e01 depth + skeleton pair: the fit error distribution, what
  repair does, and deformation between real frames.
"""

from __future__ import annotations

import numpy as np
import pytest

from kgtest import dataset_path
from kinegraph.motion.synth.actor import render_motion
from kinegraph.motion.synth.corruption import corrupt_skeletons
from kinegraph.motion.camera import DepthCamera
from kinegraph.motion.clouds.cloud_metrics import chamfer
from kinegraph.motion.clouds.deform_splices import deform_frame_cloud
from kinegraph.motion.clouds.fit_error import fit_errors
from kinegraph.motion.clouds.fitting import repair_motions
from kinegraph.motion.params import DeformParams, preset
from kinegraph.motion.synth.synthetic import synthetic_motion

CLOSE_M = 0.05  # a repaired skeleton is "close" when its mean joint error is below 5 cm


@pytest.fixture(scope="module")
def corrupted_actor():
    base = synthetic_motion("arm raise", frames=300, reps=3, period_s=2.5, idle_s=1.5, fps=30, seed=3)
    rendered = render_motion(base, camera=DepthCamera.kinect_v1("320x240"), points_per_frame=1200, seed=0)
    motion, bad, true = corrupt_skeletons(rendered, 0.1, seed=1)
    kinds = np.array([""] * motion.n_frames, dtype=object)
    for rec in motion.meta["corruption"]["frames"]:
        kinds[rec["frame"]] = rec["kind"]
    return motion, bad, true, kinds


def _outcome(motion, true, params):
    out, rep = repair_motions([motion], params)
    r = rep.motions[0]
    close = np.linalg.norm(out[0].joints - true, axis=2).mean(axis=1) < CLOSE_M
    return r, close


def test_default_repair_fixes_visible_corruptions_and_leaves_clean_frames_alone(corrupted_actor):
    motion, bad, true, kinds = corrupted_actor
    r, close = _outcome(motion, true, preset("default").repair)
    clean = ~bad & motion.valid
    visible = bad & (kinds != "swap")  # a left/right swap explains the cloud as well as the truth
    assert bad.sum() == 30
    assert (close | r.excluded)[visible].mean() >= 0.85
    assert (close | r.excluded)[bad & (kinds == "collapse")].mean() >= 0.8
    assert r.excluded[clean].mean() <= 0.02 and r.replaced[clean].mean() <= 0.02
    assert close[clean].all()


def test_the_papers_absolute_threshold_excludes_most_clean_frames_of_the_actor(corrupted_actor):
    motion, bad, true, _ = corrupted_actor
    r, close = _outcome(motion, true, preset("paper").repair)
    clean = ~bad & motion.valid
    assert r.suspect[clean].mean() > 0.9  # nearest-joint fit of a correct skeleton is above 0.1 m
    assert (close | r.excluded)[bad].mean() >= 0.9
    assert r.excluded[clean].mean() > 0.3  # "about half the frames stayed valid" in the paper


@pytest.fixture(scope="module")
def msr_depth():
    from kinegraph.motion.io.depth_sequence import load_depth_sequence

    folder = dataset_path("depth_and_skeleton", "msr_action3d_a01_s01_e01")
    m = load_depth_sequence(folder)
    return m[0] if isinstance(m, list) else m


def test_real_depth_fit_errors_and_repair(msr_depth):
    m = msr_depth
    assert m.has_cloud and m.n_frames == 54
    joint = fit_errors(m, distance="joint", max_points=0)
    bone = fit_errors(m, distance="bone", max_points=0)
    assert (joint > 0.1).mean() > 0.9  # the paper's 0.1 m to the nearest joint flags (nearly) every frame
    assert np.median(bone) < 0.1 and (bone < joint).all()
    out, rep = repair_motions([m], preset("default").repair)
    r = rep.motions[0]
    assert 0 < r.suspect.mean() <= 0.3
    assert r.replaced.any() and (r.fit_after[r.replaced] < r.fit_before[r.replaced]).all()
    assert r.excluded.mean() <= 0.2
    assert np.array_equal(out[0].points, m.points)  # repair changes skeletons, never clouds
    # the high-fit frames come in one run (the arm at the top of the wave), not as outliers:
    # a running median follows them and flags nothing
    from dataclasses import replace

    _, local = repair_motions([m], replace(preset("default").repair, relative_window=31))
    assert local.motions[0].suspect.mean() < 0.05


def test_real_cloud_deformed_to_a_later_skeleton_comes_closer_to_the_later_cloud(msr_depth):
    m = msr_depth
    for f, k in ((30, 3), (40, 5)):  # the arm wave moves the skeleton 4-7 cm on average
        out, rep = deform_frame_cloud(m.cloud(f), m.joints[f], m.joints[f + k], DeformParams())
        assert rep.handle_shift_mean > 0.03
        assert rep.handle_residual_mean < 0.02
        assert rep.edge_distortion_mean < 0.1
        assert chamfer(out, m.cloud(f + k)) < 0.85 * chamfer(m.cloud(f), m.cloud(f + k))
