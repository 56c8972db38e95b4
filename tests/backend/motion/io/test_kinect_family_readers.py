"""Kinect v2 CSV dumps, NTU RGB+D ``.skeleton`` and Azure Kinect body-tracking JSON.

No public sample of these three small enough to keep was found, so the files are written here in
each format's documented layout -- from a real Kinect v1 take (Kinder-Gator, ../shared/datasets)
where the motion matters, and from a few hand-made frames for each quirk.  The Kinect v1 joints
go where the same joint sits in the other layout; the others are not tracked (Kinect v2) or
placed off the body (Azure), so a reader that picked a wrong joint would be caught.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from kinegraph.motion.io import ReaderError, detect_format, load_motions, load_motions_bytes
from kinegraph.motion.io.azure_kinect import SDK_NAMES
from kinegraph.motion.io.detect import detect_bytes
from kinegraph.motion.joints import AZURE_KINECT_NAMES, KINECT_V1_NAMES, KINECT_V2_NAMES

V2_OF_V1 = {"HipCenter": "SpineBase", "Spine": "SpineMid", "ShoulderCenter": "SpineShoulder"}
AZ_OF_V1 = {"HipCenter": "Pelvis", "Spine": "SpineNavel", "ShoulderCenter": "Neck"}


@pytest.fixture(scope="module")
def take(datasets_module):
    """A real Kinect v1 take: (joints (F, 20, 3) metres, timestamps µs)."""
    f = sorted((datasets_module / "kinect_v1" / "kindergator").glob("POSE-p565_06*.csv"))[0]
    m = load_motions(f)[0]
    return m.joints.astype(np.float64), m.timestamps_us


@pytest.fixture(scope="module")
def datasets_module():
    from kgtest import dataset_path

    return dataset_path()


def v2_joints(x1: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Kinect v1 joints (F, 20, 3) placed in the Kinect v2 layout (F, 25, 3), with states."""
    F = len(x1)
    x2, st = np.zeros((F, 25, 3)), np.zeros((F, 25), int)
    for k, n in enumerate(KINECT_V1_NAMES):
        j = KINECT_V2_NAMES.index(V2_OF_V1.get(n, n))
        x2[:, j], st[:, j] = x1[:, k], 2
    return x2, st


def kinect_v2_csv(x2, st, t, *, header=True, sep=",", trailing=False, scale=1.0) -> bytes:
    rows = []
    if header:
        rows.append(sep.join(["Time"] + [f"{n}{c}" for n in KINECT_V2_NAMES for c in ("X", "Y", "Z", "State")]))
    for i in range(len(x2)):
        vals = [repr(float(t[i]))]
        for j in range(25):
            vals += [f"{v * scale:.6f}" for v in x2[i, j]] + [str(int(st[i, j]))]
        rows.append(sep.join(vals) + (sep if trailing else ""))
    return ("\n".join(rows) + "\n").encode()


def ntu_text(bodies_per_frame: list[list[tuple[str, np.ndarray, np.ndarray]]]) -> bytes:
    """NTU layout; each frame a list of (bodyID, joints (25, 3), states (25,))."""
    out = [str(len(bodies_per_frame))]
    for bodies in bodies_per_frame:
        out.append(str(len(bodies)))
        for bid, x, st in bodies:
            out.append(f"{bid} 0 1 1 1 1 0 0.01119184 -0.256052 2")
            out.append("25")
            for j in range(25):
                out.append(" ".join([f"{v:.7f}" for v in x[j]] + ["263.5", "212.2", "1012.3", "480.6",
                                                                  "0.1", "0.2", "0.9", "0.3", str(int(st[j]))]))
    return ("\r\n".join(out) + "\r\n").encode()


def azure_json(frames_bodies, t_us, *, names=True, conf=False, shuffle=None) -> bytes:
    """k4abt offline-processor layout; each frame a list of (body_id, joints in metres y up)."""
    order = np.arange(32) if shuffle is None else np.asarray(shuffle)
    frames = []
    for f, bodies in enumerate(frames_bodies):
        bl = []
        for bid, x in bodies:
            mm = np.stack([-x[:, 0], -x[:, 1], x[:, 2]], axis=-1) * 1000.0  # metres y up -> k4abt mm, y down
            b = {"body_id": bid, "joint_positions": mm[order].tolist(), "joint_orientations": [[1, 0, 0, 0]] * 32}
            if conf:
                b["confidence_level"] = [2] * 32
            bl.append(b)
        frames.append({"frame_id": f, "num_bodies": len(bl), "timestamp_usec": int(t_us[f]), "bodies": bl})
    doc = {"k4abt_sdk_version": "1.1.2", "source_file": "take.mkv", "frames": frames}
    if names:
        doc["joint_names"] = [SDK_NAMES[i] for i in order]
    return json.dumps(doc).encode()


def az_joints(x1: np.ndarray) -> np.ndarray:
    """Kinect v1 joints (F, 20, 3) in the Azure layout (F, 32, 3); the other joints 1 m off to the side."""
    x = np.tile(x1[:, :1] + [1.0, 0, 0], (1, 32, 1))
    for k, n in enumerate(KINECT_V1_NAMES):
        x[:, AZURE_KINECT_NAMES.index(AZ_OF_V1.get(n, n))] = x1[:, k]
    return x


def assert_adult_upright(m):
    v1 = m.to_kinect_v1().joints[m.valid]
    assert np.median(v1[:, 3, 1] - v1[:, 0, 1]) > 0.3  # head above hips
    assert np.median(v1[:, 0, 1] - (v1[:, 14, 1] + v1[:, 18, 1]) / 2) > 0.4  # hips above ankles
    h = float(np.median(np.ptp(v1[..., 1], axis=1)))
    assert 1.2 <= h <= 2.1, h


# ------------------------------------------------------------------------------ Kinect v2 CSV


@pytest.mark.parametrize("unit,to_us", [("ms", 1e-3), ("us", 1.0), ("ticks", 10.0), ("s", 1e-6)])
def test_kinect_v2_csv_of_a_real_take_reads_back_its_joints(take, unit, to_us):
    x1, t = take
    x2, st = v2_joints(x1)
    data = kinect_v2_csv(x2, st, t * to_us)
    assert detect_bytes(data, "body.csv") == "kinect_v2_csv"
    (m,) = load_motions_bytes(data, "body.csv")
    assert m.joint_set == "kinect_v2" and m.meta["time_unit"] == unit and m.meta["unit"] == "m"
    np.testing.assert_allclose(m.to_kinect_v1().joints, x1, atol=2e-6)
    np.testing.assert_allclose(m.timestamps_us, t, atol=1)
    assert m.fps == 30.0
    assert_adult_upright(m)
    # states kept: joints only Kinect v2 has are not tracked
    assert (m.joint_conf[:, KINECT_V2_NAMES.index("ThumbLeft")] == 0).all()
    assert (m.joint_conf[:, KINECT_V2_NAMES.index("Head")] == 2).all()


def test_kinect_v2_csv_variants_millimetres_whitespace_trailing_comma(take):
    x1, t = take
    x2, st = v2_joints(x1[:40])
    for data in (kinect_v2_csv(x2, st, t[:40], scale=1000.0, header=False),
                 kinect_v2_csv(x2, st, t[:40], sep=" ", header=False),
                 kinect_v2_csv(x2, st, t[:40], trailing=True)):
        (m,) = load_motions_bytes(data, "dump.csv")
        np.testing.assert_allclose(m.to_kinect_v1().joints, x1[:40], atol=2e-5)
    (m,) = load_motions_bytes(kinect_v2_csv(x2, st, t[:40], scale=1000.0), "mm.csv")
    assert m.meta["unit"] == "mm" and m.meta["unit_inference"]["by"] == "skeleton"
    # the unit given wins, by name or number; a bad one is refused naming the option
    (g,) = load_motions_bytes(kinect_v2_csv(x2, st, t[:40], scale=1000.0), "mm.csv", unit_scale="0.001")
    np.testing.assert_allclose(g.joints, m.joints, atol=1e-6)
    with pytest.raises(ValueError, match="unit_scale: 'metres' is neither a unit"):
        load_motions_bytes(kinect_v2_csv(x2, st, t[:40]), "x.csv", unit_scale="metres")
    with pytest.raises(ValueError, match="time_unit: 'hours' is not one of s, ms, us, ticks"):
        load_motions_bytes(kinect_v2_csv(x2, st, t[:40]), "x.csv", time_unit="hours")


def test_kinect_v2_csv_untracked_rows_are_invalid_and_bad_states_refused(take):
    x1, t = take
    x2, st = v2_joints(x1[:30])
    st[5:8] = 0  # nobody tracked
    x2[10] = 0
    (m,) = load_motions_bytes(kinect_v2_csv(x2, st, t[:30]), "gaps.csv")
    assert m.valid.sum() == 26 and not m.valid[5:8].any() and not m.valid[10]
    assert m.meta["untracked_frames"] == 4
    st[3, 7] = 3
    with pytest.raises(ReaderError, match=r"gaps.csv: line 5: tracking state 3 of joint HandLeft is not 0, 1 or 2"):
        load_motions_bytes(kinect_v2_csv(x2, st, t[:30]), "gaps.csv", format="kinect_v2_csv")
    short = kinect_v2_csv(x2[:3], np.full((3, 25), 2), t[:3]).decode().rsplit(",", 4)[0] + "\n"
    with pytest.raises(ReaderError, match="97 columns, expected 101 .*truncated"):
        load_motions_bytes(short.encode(), "cut.csv", format="kinect_v2_csv")


# ------------------------------------------------------------------------------ NTU RGB+D


def test_ntu_single_body_of_a_real_take(take, tmp_path):
    x1, _ = take
    x2, st = v2_joints(x1)
    data = ntu_text([[("72057594037931101", x2[f], st[f])] for f in range(len(x2))])
    p = tmp_path / "S001C001P001R001A023.skeleton"
    p.write_bytes(data)
    assert detect_format(p) == "ntu"
    (m,) = load_motions(p)
    assert m.name == "S001C001P001R001A023" and m.fps == 30.0 and m.joint_set == "kinect_v2"
    np.testing.assert_allclose(m.to_kinect_v1().joints, x1, atol=1e-6)
    assert m.meta["body_id"] == "72057594037931101" and m.meta["bodies"]["bodies"][0]["frames"] == len(x1)
    assert_adult_upright(m)


def two_bodies(x1, still_extra=True):
    """Frames of two people: 'a' the real take, 'b' the same body 1 m aside standing still, and a
    short-lived spurious body 'c' (5 frames)."""
    x2, st = v2_joints(x1)
    still = np.repeat(x2[:1], len(x2), axis=0) + [1.0, 0, 0]
    frames = []
    for f in range(len(x2)):
        fb = [("111", still[f], st[f]), ("222", x2[f], st[f])]
        if 10 <= f < 15 and still_extra:
            fb.append(("333", x2[f] + [-1.0, 0, 0.5], st[f]))
        frames.append(fb)
    return frames


def test_ntu_main_actor_is_the_long_tracked_body_that_moves(take):
    x1, _ = take
    data = ntu_text(two_bodies(x1[:60]))
    (m,) = load_motions_bytes(data, "S001C001P001R001A050.skeleton")
    assert m.meta["body_id"] == "222" and m.meta["body_index"] == 1
    np.testing.assert_allclose(m.to_kinect_v1().joints, x1[:60], atol=1e-6)
    ev = m.meta["bodies"]
    assert [b["id"] for b in ev["bodies"]] == ["111", "222", "333"] and "main actor" in ev["rule"]
    every = load_motions_bytes(data, "S001C001P001R001A050.skeleton", body="all")
    assert [x.name for x in every] == [f"S001C001P001R001A050: body {k}" for k in range(3)]
    assert every[2].n_frames == 5 and every[2].meta["first_frame"] == 10
    (b0,) = load_motions_bytes(data, "a.skeleton", body="0")
    assert b0.meta["body_id"] == "111"
    with pytest.raises(ReaderError, match=r"body: 7 asked for, but the file tracks 3 bodies \(0..2\)"):
        load_motions_bytes(data, "a.skeleton", body=7)
    with pytest.raises(ValueError, match="body: 'second' is not 'main', 'all' or a body number"):
        load_motions_bytes(data, "a.skeleton", body="second")


def test_ntu_gaps_frames_without_bodies_and_malformed_files(take):
    x1, _ = take
    x2, st = v2_joints(x1[:20])
    frames = [[("5", x2[f], st[f])] if not 4 <= f < 7 else [] for f in range(20)]
    frames[0] = []  # the body appears at frame 1
    (m,) = load_motions_bytes(ntu_text(frames), "gap.skeleton")
    assert m.n_frames == 19 and m.valid.sum() == 16 and not m.valid[3:6].any()
    np.testing.assert_allclose(m.to_kinect_v1().joints[m.valid], x1[1:20][m.valid], atol=1e-6)
    text = ntu_text(frames).decode()
    with pytest.raises(ReaderError, match="gap.skeleton: the file ends where joint .* should be — truncated"):
        load_motions_bytes(text[: len(text) // 2].rsplit("\r\n", 2)[0].encode(), "gap.skeleton", format="ntu")
    lines = text.split("\r\n")
    lines[5] = "1.0 2.0"
    with pytest.raises(ReaderError, match=r"line 6: 2 fields, expected 12 \(joint SpineBase of frame 1"):
        load_motions_bytes("\r\n".join(lines).encode(), "gap.skeleton", format="ntu")
    with pytest.raises(ReaderError, match="no body is tracked in any frame"):
        load_motions_bytes(ntu_text([[], []]), "empty.skeleton", format="ntu")


# ------------------------------------------------------------------------------ Azure Kinect


def test_azure_kinect_json_of_a_real_take(take):
    x1, t = take
    data = azure_json([[(1, x)] for x in az_joints(x1)], t + 5_000_000)
    assert detect_bytes(data, "bt.json") == "azure_kinect"
    (m,) = load_motions_bytes(data, "bt.json")
    assert m.joint_set == "azure_kinect" and m.n_joints == 32 and m.meta["unit"] == "mm"
    np.testing.assert_allclose(m.to_kinect_v1().joints, x1, atol=2e-6)  # metres, y up, left stays left
    np.testing.assert_array_equal(m.timestamps_us, t - t[0])
    assert_adult_upright(m)


def test_azure_kinect_joint_names_order_confidence_and_bodies(take):
    x1, t = take
    x = az_joints(x1[:30])
    perm = np.random.default_rng(3).permutation(32)
    data = azure_json([[(7, x[f]), (9, x[f] + [0.8, 0, 0])] for f in range(30)], t[:30], shuffle=perm, conf=True)
    (m,) = load_motions_bytes(data, "two.json")  # the second body stands still: body 7 is the main actor
    assert m.meta["body_id"] == "7"
    np.testing.assert_allclose(m.to_kinect_v1().joints, x1[:30], atol=2e-6)
    assert (m.joint_conf == 2).all()
    assert len(load_motions_bytes(data, "two.json", body="all")) == 2
    doc = json.loads(azure_json([[(1, x[0])]], t[:1]))
    doc["joint_names"] = doc["joint_names"][:20]
    with pytest.raises(ReaderError, match="'joint_names' lists 20 joints; the Azure Kinect body tracker has 32"):
        load_motions_bytes(json.dumps(doc).encode(), "bad.json", format="azure_kinect")
    doc = json.loads(azure_json([[(1, x[0])]], t[:1]))
    doc["frames"][0]["bodies"][0]["joint_positions"] = [[0, 0]] * 32
    with pytest.raises(ReaderError, match=r"frame 0: body 1: 'joint_positions' has shape \(32, 2\), expected \(32, 3\)"):
        load_motions_bytes(json.dumps(doc).encode(), "bad.json", format="azure_kinect")
    with pytest.raises(ReaderError, match="not valid JSON"):
        load_motions_bytes(b'{"frames": [', "bad.json", format="azure_kinect")


def test_options_a_format_does_not_take_are_refused_naming_them(take):
    x1, t = take
    data = azure_json([[(1, x)] for x in az_joints(x1[:5])], t[:5])
    with pytest.raises(TypeError, match="format 'azure_kinect' has no option unit_scale; its options: body"):
        load_motions_bytes(data, "a.json", unit_scale="cm")


def test_other_json_and_near_miss_csv_are_unknown_formats_with_a_hint(take):
    with pytest.raises(ReaderError, match=r"unknown format .*the name ends in '.json' but the content is not Azure Kinect body tracking JSON"):
        load_motions_bytes(b'{"people": [{"pose_keypoints_2d": [1, 2, 0.9]}]}\n', "openpose.json")
    x1, t = take
    x2, st = v2_joints(x1[:5])
    three = "\n".join(",".join([str(t[i])] + [f"{v:.4f}" for v in x2[i].ravel()]) for i in range(5)) + "\n"
    with pytest.raises(ReaderError, match="unknown format \\(first line has 76 fields"):
        load_motions_bytes(three.encode(), "no_states.csv")
