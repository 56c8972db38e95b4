"""Every reader on every real recording in ../shared/datasets (via the ``datasets`` fixture)."""

from __future__ import annotations

import numpy as np
import pytest

from kinegraph.motion.io import detect_format, load_motion, load_motions
from kinegraph.motion.joints import KINECT_V1_NAMES

HEAD, HIP, FOOT_L, FOOT_R = 3, 0, 15, 19
SHOULDER_L, SHOULDER_R = 4, 8


def plausible_person(m, *, depth=(1.5, 4.5), height=(1.2, 2.1)):
    """Head above hips above feet, a human size, standing in front of the sensor."""
    j = m.joints[m.valid]
    assert len(j) > 0
    head_hip = np.median(j[:, HEAD, 1] - j[:, HIP, 1])
    hip_foot = np.median(j[:, HIP, 1] - np.minimum(j[:, FOOT_L, 1], j[:, FOOT_R, 1]))
    assert 0.35 < head_hip < 0.8, head_hip
    assert 0.6 < hip_foot < 1.2, hip_foot
    assert height[0] < head_hip + hip_foot < height[1]
    if depth is not None:
        assert depth[0] < np.median(j[:, HIP, 2]) < depth[1]
    # Kinect SDK convention: the person faces the sensor, their left side at smaller x
    assert np.median(j[:, SHOULDER_L, 0] - j[:, SHOULDER_R, 0]) < -0.05
    bones = np.linalg.norm(j[:, 13] - j[:, 12], axis=1)  # thigh
    assert 0.3 < np.median(bones) < 0.7


KINDERGATOR = {  # file stem prefix -> data rows
    "POSE-p565_06": 167, "POSE-p565_10": 170, "POSE-p565_12": 419, "POSE-p565_13": 167,
    "POSE-p565_14": 153, "POSE-p565_15": 155, "POSE-p565_17": 252, "POSE-p565_19": 182,
    "POSE-p565_23": 229, "POSE-p577_06": 169, "POSE-p577_10": 157, "POSE-p577_12": 285,
    "POSE-p577_13": 170, "POSE-p577_14": 169, "POSE-p577_15": 140, "POSE-p577_17": 220,
    "POSE-p577_19": 173, "POSE-p577_23": 242,
}


def test_kindergator_every_file(datasets):
    files = sorted((datasets / "kinect_v1" / "kindergator").glob("POSE-*.csv"))
    assert len(files) == 18
    for f in files:
        assert detect_format(f) == "kindergator"
        m = load_motion(f)
        assert m.n_frames == KINDERGATOR[f.name[:12]], f.name
        assert m.joint_set == "kinect_v1" and m.joint_names == KINECT_V1_NAMES
        assert m.fps == 30.0 and m.valid.all()
        assert m.timestamps_us[0] == 0 and (np.diff(m.timestamps_us) >= 0).all()
        step = np.median(np.diff(m.timestamps_us))
        assert 30_000 < step < 35_000  # ~32 ms, real jitter kept
        assert np.diff(m.timestamps_us).std() > 1000
        assert m.meta["user_id"] in ("565", "577")
        assert m.name == m.meta["action"].replace("-", " ")
        plausible_person(m)


def test_kindergator_values_match_the_text(datasets):
    f = datasets / "kinect_v1" / "kindergator" / "POSE-p565_06-Raise-your-arm-to-one-side-1469182494249.csv"
    m = load_motion(f)
    row = f.read_text().splitlines()[2].split(",")
    assert m.joints[1, 0, 0] == pytest.approx(float(row[1]), abs=1e-6)  # HipCenterX of frame 1
    assert m.joints[1, 19, 2] == pytest.approx(float(row[60]), abs=1e-6)  # FootRightZ
    assert m.timestamps_us[1] == round(float(row[0]) * 1000) - m.meta["start_time_us"]
    assert m.name == "Raise your arm to one side"


@pytest.mark.parametrize("stem,frames", [("P1_1_1_p06", 1027), ("P1_1_1_p19", 1320)])
def test_msrc12(datasets, stem, frames):
    f = datasets / "kinect_v1" / "msrc12" / f"{stem}.csv"
    assert detect_format(f) == "msrc12"
    m = load_motion(f)
    assert m.n_frames == frames and m.fps == 30.0 and m.name == stem
    # the recorder writes 20 all-zero rows before the person is tracked: invalid, not origin poses
    assert m.meta["untracked_frames"] == 20
    assert (~m.valid).sum() == 20 and not m.valid[:20].any() and m.valid[20:].all()
    assert (m.joint_conf[:20] == 0).all() and (m.joint_conf[20:] == 2).all()
    assert (m.joints[~m.valid] == 0).all()
    assert 32_000 < np.median(np.diff(m.timestamps_us)) < 34_000
    plausible_person(m, depth=(2.0, 3.5))


MSR = {"a01_s01_e01": (54, "high arm wave"), "a10_s01_e01": (36, "hand clap"),
       "a11_s01_e01": (44, "two hand wave"), "a11_s02_e01": (40, "two hand wave"),
       "a16_s01_e01": (49, "jogging")}


@pytest.mark.parametrize("clip", sorted(MSR))
def test_msr_action3d(datasets, clip):
    f = datasets / "kinect_v1" / "msr_action3d" / f"{clip}_skeleton3D.txt"
    assert detect_format(f) == "msr_action3d"
    m = load_motion(f)
    frames, action = MSR[clip]
    assert m.n_frames == frames and m.fps == 15.0 and m.name == action
    assert m.meta["subject"] == clip.split("_")[1]
    assert m.valid.all() and (m.joint_conf > 0).all()
    assert np.diff(m.timestamps_us)[0] == pytest.approx(1e6 / 15, abs=1)
    plausible_person(m, depth=(2.3, 3.3))


def test_msr_action3d_reorders_joints(datasets):
    f = datasets / "kinect_v1" / "msr_action3d" / "a01_s01_e01_skeleton3D.txt"
    m = load_motion(f)
    rows = np.loadtxt(f)[:20]
    # MSR row 20 is the head, row 7 the hip centre, row 1 the left shoulder (1-based)
    np.testing.assert_allclose(m.joints[0, 3], rows[19, :3], atol=1e-6)
    np.testing.assert_allclose(m.joints[0, 0], rows[6, :3], atol=1e-6)
    np.testing.assert_allclose(m.joints[0, 4], rows[0, :3], atol=1e-6)
    # the 4th column (confidence in [0, 1]) decides tracked (>= 0.5) vs inferred
    assert m.joint_conf[0, 4] == 2 and m.joint_conf[0, 2] == 1  # c = 1.0 and c = 0.0


def test_msr_action3d_depth_and_skeleton_copy_reads_the_same(datasets):
    a = load_motion(datasets / "kinect_v1" / "msr_action3d" / "a01_s01_e01_skeleton3D.txt")
    b = load_motion(datasets / "depth_and_skeleton" / "msr_action3d_a01_s01_e01" / "a01_s01_e01_skeleton3D.txt")
    np.testing.assert_array_equal(a.joints, b.joints)


UTK = [("walk", 46), ("sitDown", 39), ("standUp", 13), ("pickUp", 37), ("carry", 56), ("throw", 14),
       ("push", 15), ("pull", 12), ("waveHands", 53), ("clapHands", 28)]


def test_utkinect_cut_into_actions(datasets):
    f = datasets / "kinect_v1" / "utkinect" / "joints_s01_e01.txt"
    assert detect_format(f) == "utkinect"
    ms = load_motions(f)  # actionLabel.txt beside the file
    assert [(m.name, m.n_frames) for m in ms] == UTK
    raw = np.loadtxt(f)
    for m in ms:
        a, b = m.meta["frame_range"]
        sel = (raw[:, 0] >= a) & (raw[:, 0] <= b)
        np.testing.assert_allclose(m.joints, raw[sel, 1:].reshape(-1, 20, 3), atol=1e-6)
        assert m.fps == 15.0 and m.meta["sequence"] == "s01_e01"
        # irregular frame indices become irregular timestamps (60 Hz index clock)
        np.testing.assert_array_equal(m.timestamps_us, np.round((raw[sel, 0] - raw[sel, 0][0]) * 1e6 / 60))
    walk = ms[0]
    assert len(np.unique(np.diff(walk.timestamps_us))) > 2
    assert np.median(np.diff(walk.timestamps_us)) == pytest.approx(1e6 / 15, abs=1)
    plausible_person(walk, depth=(1.5, 3.5))
    # the walk moves the person 1.6 m towards/away from the sensor: ~0.7 m/s on this clock
    dist = np.linalg.norm(walk.joints[-1, 0] - walk.joints[0, 0])
    speed = dist / (walk.timestamps_us[-1] / 1e6)
    assert 0.4 < speed < 1.5


def test_utkinect_labels_option_and_whole_take(datasets, tmp_path):
    src = datasets / "kinect_v1" / "utkinect"
    alone = tmp_path / "joints_s01_e01.txt"
    alone.write_bytes((src / "joints_s01_e01.txt").read_bytes())
    whole = load_motions(alone)  # no labels beside: the whole take
    assert len(whole) == 1 and whole[0].n_frames == 560
    ms = load_motions(alone, labels=src / "actionLabel.txt")
    assert [m.name for m in ms] == [n for n, _ in UTK]
    ms = load_motions(alone, labels=(src / "actionLabel.txt").read_text(), name="s1")
    assert ms[0].name == "s1: walk"
    assert len(load_motions(src / "joints_s01_e01.txt", labels=False)) == 1


CMU = {"131_01": 994, "131_03": 1102}
BANDAI = {"dataset-1_walk_normal_001": 195, "dataset-1_walk_active_001": 146}


@pytest.mark.parametrize("stem", sorted(CMU) + sorted(BANDAI))
def test_bvh_real_files(datasets, stem):
    sub = "cmu" if stem in CMU else "bandai_namco"
    f = datasets / "bvh" / sub / f"{stem}.bvh"
    assert detect_format(f) == "bvh"
    m = load_motion(f)
    assert m.n_frames == {**CMU, **BANDAI}[stem]
    assert m.fps == (120.0 if sub == "cmu" else 30.0)
    assert m.joint_set == "bvh" and m.meta["unit"] == ("cmu" if sub == "cmu" else "cm")
    v1 = m.to_kinect_v1()
    present = v1.joint_present
    assert present.sum() == (20 if sub == "cmu" else 18)  # Bandai has no hand beyond the wrist
    j = v1.joints
    head_hip = np.median(j[:, 3, 1] - j[:, 0, 1])
    hip_floor = np.median(j[:, 0, 1] - np.minimum(j[:, 15, 1], j[:, 19, 1]))
    assert 0.3 < head_hip < 0.7 and 0.7 < hip_floor < 1.1
    assert abs(np.median(np.minimum(j[:, 15, 1], j[:, 19, 1]))) < 0.15  # feet on the mocap floor (y = 0)
    thigh = np.median(np.linalg.norm(j[:, 13] - j[:, 12], axis=1))
    assert 0.35 < thigh < 0.5
    # the bone lengths of mocap do not vary (rigid skeleton)
    shank = np.linalg.norm(j[:, 14] - j[:, 13], axis=1)
    assert shank.std() < 1e-3


def test_bvh_walks_cover_ground(datasets):
    m = load_motion(datasets / "bvh" / "bandai_namco" / "dataset-1_walk_normal_001.bvh")
    hips = m.to_kinect_v1().joints[:, 0]
    speed = np.linalg.norm(hips[-1, [0, 2]] - hips[0, [0, 2]]) / (m.timestamps_us[-1] / 1e6)
    assert 0.8 < speed < 2.0  # a normal walk, metres per second


def test_utkinect_take_and_labels_in_one_zip_are_cut_into_actions(datasets, tmp_path):
    import zipfile

    from kinegraph.motion.io import load_motions_bytes

    src = datasets / "kinect_v1" / "utkinect"
    z = tmp_path / "take.zip"
    with zipfile.ZipFile(z, "w") as zf:  # how a script uploads a take with its labels (one file)
        zf.write(src / "joints_s01_e01.txt", "s01/joints_s01_e01.txt")
        zf.write(src / "actionLabel.txt", "s01/actionLabel.txt")
    for ms in (load_motions(z), load_motions_bytes(z.read_bytes(), "take.zip")):
        assert [m.name for m in ms] == [n for n, _ in UTK]
        assert [m.n_frames for m in ms] == [m.n_frames for m in load_motions(src / "joints_s01_e01.txt")]
    assert len(load_motions_bytes(z.read_bytes(), "take.zip", labels=False)) == 1  # labels=False: the whole take
