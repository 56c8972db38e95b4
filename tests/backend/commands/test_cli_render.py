"""``kinegraph render``: clouds for skeleton files, from the command line."""

from __future__ import annotations

import numpy as np
import pytest

from kinegraph.cli import main
from kinegraph.motion.io import load_npz, save_npz
from kinegraph.motion.synth.synthetic import synthetic_motion


@pytest.fixture
def skeleton_file(tmp_path):
    m = synthetic_motion("wave", frames=20, reps=1, period_s=0.5, idle_s=0.1, seed=0)
    path = tmp_path / "wave.npz"
    save_npz(m, path)
    return m, path


def test_render_a_skeleton_file_with_corruption(skeleton_file, tmp_path, capsys):
    m, path = skeleton_file
    out = tmp_path / "wave-cloud.npz"
    assert main(["render", str(path), "-o", str(out), "--points", "300", "--mode", "320x240", "--corrupt", "0.2"]) == 0
    r = load_npz(out)
    assert r.n_frames == m.n_frames and r.has_cloud and r.intrinsics["width"] == 320
    assert (np.diff(r.point_offsets)[r.valid] == 300).all()
    assert len(r.meta["corruption"]["frames"]) == round(0.2 * m.valid.sum())
    assert "20 frames" in capsys.readouterr().out


def test_render_several_files_into_a_folder(skeleton_file, tmp_path):
    _, path = skeleton_file
    out = tmp_path / "clouds"
    assert main(["render", str(path), str(path), "-o", str(out), "--points", "50", "--mode", "320x240"]) == 0
    assert sorted(p.name for p in out.iterdir()) == ["wave-2.npz", "wave.npz"]


@pytest.mark.parametrize("extra, message", [
    (["--workload", "demo"], "not both"),
    (["--corrupt", "2"], "share"),
    (["--points", "0"], "at least 1"),
])
def test_render_rejects_bad_arguments(skeleton_file, tmp_path, capsys, extra, message):
    _, path = skeleton_file
    assert main(["render", str(path), "-o", str(tmp_path / "x.npz"), *extra]) == 2
    assert message in capsys.readouterr().err


def test_render_needs_inputs_or_a_workload(tmp_path, capsys):
    assert main(["render", "-o", str(tmp_path / "x.npz")]) == 2
    assert "no MOTION files" in capsys.readouterr().err


def test_a_mocap_take_is_rendered_where_the_camera_sees_it(tmp_path):
    from kgtest import dataset_path
    from kinegraph.motion.synth.actor import stage_before_camera
    from kinegraph.motion.io import load_motion

    bvh = dataset_path("bvh", "cmu", "131_01.bvh")  # studio frame: floor at y = 0, around z = 0
    take = load_motion(bvh)
    before = take.joints.copy()
    staged = stage_before_camera(take)
    assert np.array_equal(take.joints, before) and "staged_shift_m" not in take.meta  # the input is not changed
    root = staged.joints[:, 0]
    assert abs(root[:, 2].mean() - 2.5) < 1e-3 and abs(root[:, 0].mean()) < 1e-3
    assert abs(np.percentile(staged.joints[..., 1], 1) + 0.9) < 0.01  # the floor 0.9 m below the sensor
    out = tmp_path / "walk.npz"
    assert main(["render", str(bvh), "-o", str(out), "--points", "500", "--mode", "320x240"]) == 0
    n = np.diff(load_npz(out).point_offsets)
    assert np.median(n) == 500 and (n > 0).mean() > 0.95  # was 19 points per frame: the person stood at the lens
