"""BVH: hierarchy parsing, forward kinematics against an independent reference, units, axes."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from kinegraph.motion.io import ReaderError, load_motion, load_motions_bytes

# A small humanoid in centimetres, y up; names in the Mixamo/CMU style.
LIMBS = [
    ("Spine", "Hips", (0, 10, 0)), ("Neck", "Spine", (0, 30, 0)), ("Head", "Neck", (0, 10, 0)),
    ("LeftArm", "Neck", (15, -5, 0)), ("LeftForeArm", "LeftArm", (28, 0, 0)), ("LeftHand", "LeftForeArm", (25, 0, 0)),
    ("RightArm", "Neck", (-15, -5, 0)), ("RightForeArm", "RightArm", (-28, 0, 0)), ("RightHand", "RightForeArm", (-25, 0, 0)),
    ("LeftUpLeg", "Hips", (10, -5, 0)), ("LeftLeg", "LeftUpLeg", (0, -45, 0)), ("LeftFoot", "LeftLeg", (0, -45, 0)),
    ("LeftToeBase", "LeftFoot", (0, -5, 10)),
    ("RightUpLeg", "Hips", (-10, -5, 0)), ("RightLeg", "RightUpLeg", (0, -45, 0)), ("RightFoot", "RightLeg", (0, -45, 0)),
    ("RightToeBase", "RightFoot", (0, -5, 10)),
]
ORDER = "ZXY"
NAMES = ["Hips"] + [n for n, _, _ in LIMBS]


def make_bvh(frames: np.ndarray, scale: float = 1.0, zup: bool = False, names=None, frame_time=1 / 30) -> bytes:
    """BVH text; ``frames`` (F, 6 + 3 * 17): root position, root rotation, then each joint's rotation."""
    names = names or NAMES
    kids: dict[str, list] = {}
    for (n, parent, off), alias in zip(LIMBS, names[1:]):
        kids.setdefault(parent, []).append((n, alias, off))

    def vec(o):
        o = np.asarray(o, float) * scale
        if zup:
            o = np.array([o[0], -o[2], o[1]])
        return " ".join(f"{x:.6f}" for x in o)

    rot = " ".join(f"{a}rotation" for a in ORDER)
    out = ["HIERARCHY", f"ROOT {names[0]}", "{", "  OFFSET 0 0 0", f"  CHANNELS 6 Xposition Yposition Zposition {rot}"]

    def emit(n, depth):
        for child, alias, off in kids.get(n, []):
            pad = "  " * depth
            out.extend([f"{pad}JOINT {alias}", pad + "{", f"{pad}  OFFSET {vec(off)}", f"{pad}  CHANNELS 3 {rot}"])
            if child in kids:
                emit(child, depth + 1)
            else:
                out.extend([f"{pad}  End Site", pad + "  {", f"{pad}    OFFSET {vec((0, 5, 0))}", pad + "  }"])
            out.append(pad + "}")

    emit("Hips", 1)
    out += ["}", "MOTION", f"Frames: {len(frames)}", f"Frame Time: {frame_time:.7f}"]
    out += [" ".join(f"{v:.6f}" for v in row) for row in frames]
    return ("\r\n".join(out) + "\r\n").encode()


def reference_fk(frames: np.ndarray) -> dict[str, np.ndarray]:
    """World positions (cm) with scipy rotations, intrinsic order ZXY."""
    pos = {}
    for f, row in enumerate(frames):
        R = {"Hips": Rotation.from_euler(ORDER, row[3:6], degrees=True)}
        p = {"Hips": row[:3]}
        for k, (n, parent, off) in enumerate(LIMBS):
            R[n] = R[parent] * Rotation.from_euler(ORDER, row[6 + 3 * k : 9 + 3 * k], degrees=True)
            p[n] = p[parent] + R[parent].apply(off)
        for n in p:
            pos.setdefault(n, []).append(p[n])
    return {n: np.array(v) for n, v in pos.items()}


def random_frames(F=5, seed=0):
    rng = np.random.default_rng(seed)
    frames = rng.uniform(-60, 60, (F, 6 + 3 * len(LIMBS)))
    frames[:, :3] = rng.uniform(-100, 100, (F, 3)) + [0, 95, 0]
    return frames


def test_forward_kinematics_matches_reference():
    frames = random_frames()
    m = load_motions_bytes(make_bvh(frames), "test.bvh", up="y")[0]  # random root turns: no axis guessing
    ref = reference_fk(frames)
    assert m.joint_names == tuple(NAMES) and m.meta["unit"] == "cm"
    for k, n in enumerate(NAMES):
        np.testing.assert_allclose(m.joints[:, k], ref[n] / 100, atol=2e-5, err_msg=n)


def test_rest_pose_and_root_translation():
    frames = np.zeros((2, 6 + 3 * len(LIMBS)))
    frames[1, :3] = [100, 90, -50]
    frames[1, 4] = 90  # root X rotation
    m = load_motions_bytes(make_bvh(frames), "t.bvh")[0]
    i = NAMES.index
    np.testing.assert_allclose(m.joints[0, i("LeftUpLeg")], [0.10, -0.05, 0], atol=1e-6)
    np.testing.assert_allclose(m.joints[0, i("Head")], [0, 0.50, 0], atol=1e-6)
    # +90 deg about x takes the up axis to +z: the head ends 0.5 m along z from the root
    np.testing.assert_allclose(m.joints[1, i("Head")] - m.joints[1, 0], [0, 0, 0.5], atol=1e-6)
    np.testing.assert_allclose(m.joints[1, 0], [1.0, 0.9, -0.5], atol=1e-6)


@pytest.mark.parametrize("scale,unit", [(1.0, "cm"), (10.0, "mm"), (0.01, "m"), (1 / 2.54, "inch")])
def test_unit_chosen_from_skeleton_size(scale, unit):
    frames = random_frames(3)
    cm = load_motions_bytes(make_bvh(frames), "cm.bvh", up="y")[0]
    frames2 = frames.copy()
    frames2[:, :3] *= scale
    m = load_motions_bytes(make_bvh(frames2, scale=scale), "x.bvh", up="y")[0]
    assert m.meta["unit"] == unit
    np.testing.assert_allclose(m.joints, cm.joints, atol=2e-4)
    given = load_motions_bytes(make_bvh(frames2, scale=scale), "x.bvh", unit_scale=0.01 / scale, up="y")[0]
    np.testing.assert_allclose(given.joints, cm.joints, atol=2e-4)


def test_z_up_file_is_turned_y_up():
    frames = np.zeros((2, 6 + 3 * len(LIMBS)))
    frames[:, :3] = [0, 0, 95]  # hips 95 cm above the floor, z up
    m = load_motions_bytes(make_bvh(frames, zup=True), "z.bvh")[0]
    assert m.meta["up_axis"] == "z"
    v1 = m.to_kinect_v1().joints
    assert v1[0, 3, 1] - v1[0, 0, 1] == pytest.approx(0.5, abs=1e-5)  # head 50 cm above the hips
    assert v1[0, 0, 1] == pytest.approx(0.95, abs=1e-5)
    assert v1[0, 4, 0] == pytest.approx(0.15, abs=1e-5)  # left arm keeps its side


def test_frame_rate_and_timestamps():
    m = load_motions_bytes(make_bvh(random_frames(4), frame_time=1 / 120), "f.bvh")[0]
    assert m.fps == 120.0
    np.testing.assert_array_equal(m.timestamps_us, np.round(np.arange(4) * round(1e6 / 120, 1)).astype(np.int64))


def test_unknown_skeleton_names_are_refused():
    names = ["base"] + [f"bone{k}" for k in range(len(LIMBS))]
    with pytest.raises(ReaderError, match="only 0 of the 20 Kinect v1 joints .*BVH_ALIASES"):
        load_motions_bytes(make_bvh(random_frames(2), names=names), "robot.bvh")


def test_malformed_bvh_messages():
    good = make_bvh(random_frames(3)).decode()
    bad_channel = good.replace("CHANNELS 3 Zrotation", "CHANNELS 3 Qrotation", 1)
    with pytest.raises(ReaderError, match=r"robot.bvh: line \d+: unknown channel 'Qrotation'"):
        load_motions_bytes(bad_channel.encode(), "robot.bvh")
    extra = good + "1 2 3\r\n"
    with pytest.raises(ReaderError, match="4 frame lines follow but the header declares 3"):
        load_motions_bytes(extra.encode(), "x.bvh")
    lines = good.split("\r\n")
    lines[-2] = lines[-2] + " 7"
    with pytest.raises(ReaderError, match="58 values, expected 57"):
        load_motions_bytes("\r\n".join(lines).encode(), "x.bvh")
    lines = good.split("\r\n")
    lines[-2] = lines[-2].replace(lines[-2].split()[3], "nan", 1)
    with pytest.raises(ReaderError, match="non-finite"):
        load_motions_bytes("\r\n".join(lines).encode(), "x.bvh")
    no_motion = good.split("MOTION")[0]
    with pytest.raises(ReaderError, match="truncated"):
        load_motions_bytes(no_motion.encode(), "x.bvh")


def test_cmu_names_map_to_every_kinect_joint(datasets):
    m = load_motion(datasets / "bvh" / "cmu" / "131_03.bvh")
    v1 = m.to_kinect_v1()
    names = dict(zip(v1.joint_names, (m.joint_names[i] for i in m.joint_set_obj.to_v1)))
    assert names["ShoulderLeft"] == "LeftShoulder" and names["WristLeft"] == "LeftWrist"
    assert names["HandRight"] == "RFingers" and names["Spine"] == "Chest" and names["FootLeft"] == "LeftToe"
    # a hop: the feet leave the floor
    feet = np.minimum(v1.joints[:, 15, 1], v1.joints[:, 19, 1])
    assert feet.max() - np.median(feet) > 0.1
