"""Depth PNG sequences: the real MSR Action3D pair, round trips, and bad input."""

from __future__ import annotations

import shutil

import numpy as np
import pytest
from PIL import Image

from kgtest import dataset_path
from kinegraph.motion import Motion
from kinegraph.motion.camera import DepthCamera
from kinegraph.motion.io import ReaderError, load_motions
from kinegraph.motion.io.depth_png import read_depth_png
from kinegraph.motion.io.depth_sequence import load_depth_sequence

MSR = ("depth_and_skeleton", "msr_action3d_a01_s01_e01")


@pytest.fixture(scope="module")
def msr() -> Motion:
    return load_depth_sequence(dataset_path(*MSR, "depth_png"))


def _save16(path, a):
    Image.fromarray(np.asarray(a, dtype=np.uint16)).save(path)


def test_msr_pair_reads_54_frames_with_clouds_and_skeleton(msr):
    assert msr.n_frames == 54 and msr.valid.all()
    assert msr.meta["action"] == "high arm wave"
    counts = np.diff(msr.point_offsets)
    assert (counts > 5000).all()
    assert msr.intrinsics["width"] == 320 and msr.intrinsics["height"] == 240


def test_msr_fitted_camera_reprojects_joints_to_their_pixels(msr):
    cf = msr.meta["depth_fit"]["camera_fit"]
    print(f"\nMSR camera fit: fx={cf['fx']:.2f} fy={cf['fy']:.2f} cx={cf['cx']:.2f} cy={cf['cy']:.2f} "
          f"rms={cf['rms_px']:.3f}px max={cf['max_px']:.3f}px over {cf['n']} joints")
    assert cf["n"] == 1080
    assert cf["rms_px"] < 1.0 and cf["max_px"] < 2.0   # the screen file rounds u, v to whole pixels
    assert 280 < cf["fx"] < 292 and 280 < cf["fy"] < 292
    assert abs(cf["cx"] - 160) < 2 and abs(cf["cy"] - 120) < 2
    # the screen file's depth column is z in units of 4 mm: 250 units per metre
    assert cf["depth_units_per_m"] == pytest.approx(250, rel=0.01)


def test_msr_cloud_encloses_the_joints(msr):
    info = msr.meta["depth_fit"]
    res = info["depth_fit_residuals"]
    behind = info["joint_minus_surface_m"]
    print(f"\nMSR depth fit: z = {info['depth_scale'] * 1000:.3f} mm x value + {info['depth_offset']:.3f} m; "
          f"crop_x={info['crop_x']} crop_y={info['crop_y']}; joints inside silhouette "
          f"{info['joints_inside_silhouette']:.1%}; residual median {res['median_abs_m'] * 100:.1f} cm, "
          f"p90 {res['p90_abs_m'] * 100:.1f} cm, rms {res['rms_m'] * 100:.1f} cm over {res['n']} tracked joints, "
          f"{res['behind_share']:.1%} of them behind the surface; all joints: median {behind['median'] * 100:.1f} cm "
          "behind")
    # the silhouettes hold most joints (the raised hand is cut out of some frames)
    assert info["joints_inside_silhouette"] > 0.85
    # joints lie a few centimetres behind the surface they project to
    assert 0.0 < behind["median"] < 0.10
    assert res["joints_used"] == "tracked"
    assert res["behind_share"] > 0.85 and res["median_abs_m"] < 0.04 and res["p90_abs_m"] < 0.12
    # the cloud and the skeleton share one space: per frame, the torso joints lie inside the cloud's box
    for f in range(0, 54, 6):
        pts = msr.cloud(f)
        lo, hi = pts.min(axis=0), pts.max(axis=0)
        for j in (0, 1, 2, 3):  # hip centre, spine, shoulder centre, head
            x, y, _ = msr.joints[f, j]
            assert lo[0] < x < hi[0] and lo[1] < y < hi[1]
        assert np.median(pts[:, 2]) < np.median(msr.joints[f, :, 2]) + 0.05


def test_msr_fitted_crop_beats_the_guessed_one(msr):
    """The README's guess (columns 80..239) leaves far fewer joints inside the silhouette."""
    assert 55 <= msr.meta["depth_fit"]["crop_x"] <= 66
    guess = load_depth_sequence(dataset_path(*MSR, "depth_png"), crop_x=80)
    assert guess.meta["depth_fit"]["crop_x"] == 80
    assert guess.meta["depth_fit"]["joints_inside_silhouette"] < msr.meta["depth_fit"]["joints_inside_silhouette"] - 0.3


def test_given_mapping_is_used_and_recorded():
    m = load_depth_sequence(dataset_path(*MSR, "depth_png"), crop_x=60, crop_y=0, depth_scale=0.005, depth_offset=0.0)
    info = m.meta["depth_fit"]
    assert (info["depth_scale"], info["depth_offset"], info["crop_x"]) == (0.005, 0.0, 60)
    raw = read_depth_png(dataset_path(*MSR, "depth_png", "001.png"))
    assert np.isclose(np.sort(m.cloud(0)[:, 2]), np.sort(raw[raw > 0] * 0.005), atol=1e-5).all()


def test_io_dispatches_a_folder_of_depth_pngs():
    [m] = load_motions(dataset_path(*MSR, "depth_png"))
    assert m.n_frames == 54 and m.has_cloud


def test_real_oni_frame_in_millimetres_uses_the_kinect_camera(tmp_path):
    shutil.copy(dataset_path("depth_oni", "frame000_depth_mm.png"), tmp_path / "000.png")
    m = load_depth_sequence(tmp_path)
    assert not m.valid.any() and m.n_frames == 1
    assert m.intrinsics["width"] == 320
    raw = read_depth_png(tmp_path / "000.png")
    pts = m.cloud(0)
    centre = np.argmin(np.abs(pts[:, 0]) + np.abs(pts[:, 1]))
    assert raw[120, 160] == 2767 and pts[centre, 2] == pytest.approx(2.767, abs=0.01)


def test_round_trip_of_a_cropped_millimetre_sequence(tmp_path):
    cam = DepthCamera.kinect_v1("320x240")
    rng = np.random.default_rng(0)
    full = np.zeros((3, 240, 320), np.uint16)
    full[:, 60:200, 120:180] = rng.integers(1500, 3000, size=(3, 140, 60))
    for f in range(3):
        _save16(tmp_path / f"{f + 1}.png", full[f, :, 100:260])   # crop columns 100..259
    m = load_depth_sequence(tmp_path, skeleton=False, intrinsics=cam.intrinsics, crop_x=100)
    for f in range(3):
        ref, _ = cam.deproject(full[f] * 0.001)
        assert np.allclose(m.cloud(f), ref, atol=1e-5)


def test_natural_frame_order(tmp_path):
    for i in (1, 2, 10):
        _save16(tmp_path / f"{i}.png", np.full((240, 320), 1000 * i))
    m = load_depth_sequence(tmp_path, skeleton=False)
    assert m.meta["depth_fit"]["frames"] == ["1.png", "2.png", "10.png"]
    assert m.cloud(2)[0, 2] == pytest.approx(10.0)


def test_bad_folders_and_pngs_are_rejected(tmp_path):
    with pytest.raises(FileNotFoundError):
        load_depth_sequence(tmp_path / "nope")
    with pytest.raises(ReaderError, match="no .png"):
        load_depth_sequence(tmp_path)
    eight = tmp_path / "eight"
    eight.mkdir()
    Image.fromarray(np.zeros((240, 320), np.uint8)).save(eight / "1.png")
    with pytest.raises(ReaderError, match="16-bit"):
        load_depth_sequence(eight)
    broken = tmp_path / "broken"
    broken.mkdir()
    _save16(broken / "1.png", np.ones((240, 320)))
    data = (broken / "1.png").read_bytes()
    (broken / "2.png").write_bytes(data[: len(data) // 2])
    with pytest.raises(ReaderError, match="damaged"):
        load_depth_sequence(broken)
    sizes = tmp_path / "sizes"
    sizes.mkdir()
    _save16(sizes / "1.png", np.ones((240, 320)))
    _save16(sizes / "2.png", np.ones((240, 160)))
    with pytest.raises(ReaderError, match="same size"):
        load_depth_sequence(sizes)
    crop = tmp_path / "crop"
    crop.mkdir()
    _save16(crop / "1.png", np.ones((240, 160)))
    with pytest.raises(ValueError, match="intrinsics"):
        load_depth_sequence(crop)
    with pytest.raises(ValueError, match="outside the 320x240 frame"):
        load_depth_sequence(crop, intrinsics=DepthCamera.kinect_v1("320x240").intrinsics, crop_x=200)


def test_skeleton_of_another_length_is_rejected(tmp_path):
    for i in range(3):
        _save16(tmp_path / f"{i}.png", np.ones((240, 320)))
    sk = dataset_path(*MSR, "a01_s01_e01_skeleton3D.txt")
    with pytest.raises(ReaderError, match="54 skeleton frames for 3 PNG frames"):
        load_depth_sequence(tmp_path, skeleton=sk)
    two = Motion.from_joints(np.ones((2, 20, 3), np.float32), 30.0)
    with pytest.raises(ValueError, match="2 frames"):
        load_depth_sequence(tmp_path, skeleton=two)


def test_a_given_skeleton_motion_is_not_modified(tmp_path):
    for i in range(2):
        _save16(tmp_path / f"{i}.png", np.full((240, 320), 2000))
    sk = Motion.from_joints(np.full((2, 20, 3), 0.1, np.float32) + [0, 0, 2], 30.0)
    before = sk.joints.copy()
    m = load_depth_sequence(tmp_path, skeleton=sk, depth_scale=0.001, depth_offset=0.0)
    assert np.array_equal(sk.joints, before) and sk.points is None
    assert m.valid.all() and m.has_cloud


def test_skeleton_beside_the_pngs_is_found(tmp_path):
    """The layout of an uploaded zip: frames and skeleton files flattened into one folder."""
    src = dataset_path(*MSR)
    for f in sorted((src / "depth_png").glob("*.png")):
        shutil.copy(f, tmp_path / f.name)
    for name in ("a01_s01_e01_skeleton3D.txt", "a01_s01_e01_skeleton.txt"):
        shutil.copy(src / name, tmp_path / name)
    m = load_depth_sequence(tmp_path)
    assert m.valid.all() and m.meta["depth_fit"]["camera_fit"]["rms_px"] < 1.0
    assert 55 <= m.meta["depth_fit"]["crop_x"] <= 66


def test_unrelated_skeleton_in_the_parent_folder_is_ignored(tmp_path):
    shutil.copy(dataset_path(*MSR, "a01_s01_e01_skeleton3D.txt"), tmp_path / "other_skeleton3D.txt")
    frames = tmp_path / "frames"
    frames.mkdir()
    for i in range(3):
        _save16(frames / f"{i}.png", np.full((240, 320), 2500))
    m = load_depth_sequence(frames)
    assert not m.valid.any() and m.meta["depth_fit"]["skeleton"] is None
