"""The native .npz keeps every field of a motion and refuses damaged or foreign archives."""

from __future__ import annotations

import io
import zipfile

import numpy as np
import pytest

from kinegraph.motion import Motion
from kinegraph.motion.io import ReaderError, detect_format, load_motion, load_motions_bytes, load_npz, save_npz


def assert_same(a: Motion, b: Motion) -> None:
    for f in ("name", "fps", "joint_set", "joint_names", "sensor", "intrinsics", "source", "meta"):
        assert getattr(a, f) == getattr(b, f), f
    for f in ("timestamps_us", "joints", "joint_conf", "valid", "points", "point_offsets", "colors"):
        x, y = getattr(a, f), getattr(b, f)
        if x is None:
            assert y is None, f
        else:
            assert x.dtype == y.dtype and x.shape == y.shape, f
            np.testing.assert_array_equal(x, y, err_msg=f)


def sample(cloud: bool, colors: bool = True) -> Motion:
    rng = np.random.default_rng(3)
    F = 7
    joints = rng.normal(0, 0.3, (F, 20, 3)).astype(np.float32) + np.float32([0, 0, 2.5])
    valid = np.ones(F, bool)
    valid[3] = False
    joints[3] = 0
    conf = rng.integers(0, 3, (F, 20)).astype(np.uint8)
    conf[3] = 0
    kw = {}
    if cloud:
        counts = rng.integers(0, 50, F)
        off = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
        kw["points"] = rng.normal(0, 1, (off[-1], 3)).astype(np.float32)
        kw["point_offsets"] = off
        if colors:
            kw["colors"] = rng.integers(0, 256, (off[-1], 3)).astype(np.uint8)
    return Motion(
        name="arm raise ✓", fps=29.97, timestamps_us=np.array([0, 33366, 66733, 100100, 133466, 166833, 200200], np.int64),
        joints=joints, joint_conf=conf, valid=valid, sensor="kinect_v1",
        intrinsics={"fx": 285.63, "fy": 285.63, "cx": 160.0, "cy": 120.0, "width": 320, "height": 240},
        source="capture 42", meta={"labels": ["a", "b"], "nested": {"x": 1.5, "n": None}, "take": 3}, **kw,
    )


@pytest.mark.parametrize("cloud,colors", [(False, False), (True, False), (True, True)])
def test_round_trip_every_field(tmp_path, cloud, colors):
    m = sample(cloud, colors)
    p = tmp_path / "m.npz"
    save_npz(m, p)
    assert detect_format(p) == "npz"
    assert_same(load_npz(p), m)
    assert_same(load_motion(p), m)
    buf = io.BytesIO()
    save_npz(m, buf, compress=True)
    assert_same(load_npz(buf.getvalue()), m)
    assert_same(load_motions_bytes(buf.getvalue(), "up.npz")[0], m)


def test_bvh_joint_set_round_trips(tmp_path):
    names = ("Hips", "Spine", "Neck", "Head", "LeftArm", "LeftForeArm", "LeftHand", "RightArm", "RightForeArm",
             "RightHand", "LeftUpLeg", "LeftLeg", "LeftFoot", "RightUpLeg", "RightLeg", "RightFoot")
    m = Motion.from_joints(np.ones((3, 16, 3)), 120, joint_set="bvh", joint_names=names, meta={"unit": "cm"})
    p = tmp_path / "b.npz"
    save_npz(m, p)
    back = load_npz(p)
    assert_same(back, m)
    assert back.to_kinect_v1().joint_present.sum() == 16


def test_path_is_kept_exactly_and_input_not_changed(tmp_path):
    m = sample(True)
    before = {k: getattr(m, k).copy() for k in ("joints", "points", "timestamps_us")}
    meta = dict(m.meta)
    p = tmp_path / "motion.bin"
    save_npz(m, p)
    assert p.exists() and not (tmp_path / "motion.bin.npz").exists()
    for k, v in before.items():
        np.testing.assert_array_equal(getattr(m, k), v)
    assert m.meta == meta
    loaded = load_npz(p)
    loaded_meta = dict(loaded.meta)
    load_npz(p).meta["extra"] = 1  # a fresh dict per load
    assert load_npz(p).meta == loaded_meta


def test_loads_without_pickle_only():
    buf = io.BytesIO()
    np.savez(buf, timestamps_us=np.zeros(2, np.int64), joints=np.zeros((2, 20, 3), np.float32),
             joint_conf=np.zeros((2, 20), np.uint8), fps=np.array(30.0), meta=np.array([{"a": 1}], dtype=object))
    with pytest.raises(ReaderError, match="object arrays are refused"):
        load_npz(buf.getvalue(), source="evil.npz")


def test_meta_must_be_json():
    m = sample(False).replace(meta={"array": np.zeros(3)})
    with pytest.raises(TypeError, match="JSON-serialisable.*tolist"):
        save_npz(m, io.BytesIO())


def test_wire_format_chunk_needs_fps():
    buf = io.BytesIO()
    conf = np.full((4, 20), 2, np.uint8)
    conf[1] = 0
    np.savez(buf, timestamps_us=np.arange(4, dtype=np.int64) * 33333, joints=np.ones((4, 20, 3), np.float32), joint_conf=conf)
    with pytest.raises(ReaderError, match="no 'fps' array .* pass fps="):
        load_npz(buf.getvalue(), source="chunk0.npz")
    m = load_npz(buf.getvalue(), source="chunk0.npz", fps=30)
    assert m.fps == 30 and m.name == "chunk0" and m.valid.tolist() == [True, False, True, True]


@pytest.mark.parametrize("damage,match", [
    (lambda d: d[: len(d) // 2], "truncated"),
    (lambda d: d[:2] + b"\x00" * 40 + d[42:], "npz|zip|header"),
    (lambda d: b"", "empty"),
])
def test_damaged_archives(damage, match):
    buf = io.BytesIO()
    save_npz(sample(True), buf)
    data = damage(buf.getvalue())
    with pytest.raises(ReaderError, match=match):
        load_motions_bytes(data, "x.npz", format="npz") if data else load_motions_bytes(data, "x.npz")


def test_bad_arrays_are_refused():
    def make(**over):
        arrays = dict(timestamps_us=np.arange(3, dtype=np.int64), joints=np.zeros((3, 20, 3), np.float32),
                      joint_conf=np.zeros((3, 20), np.uint8), fps=np.array(30.0))
        arrays.update(over)
        arrays = {k: v for k, v in arrays.items() if v is not None}
        buf = io.BytesIO()
        np.savez(buf, **arrays)
        return buf.getvalue()

    cases = [
        (make(joints=np.full((3, 20, 3), np.nan, np.float32)), "NaN"),
        (make(joints=np.zeros((3, 20, 2), np.float32)), "shape"),
        (make(joint_conf=None), "'joint_conf' is missing"),
        (make(timestamps_us=np.array([0, 2, 1], np.int64)), "must not decrease"),
        (make(joints=np.zeros((3, 20, 3), "U3")), "'joints' has dtype <U3"),
        (make(joint_conf=np.full((3, 20), 300, np.int64)), "outside the range of uint8"),
        (make(fps=np.array("fast")), "'fps' must be a number"),
    ]
    for data, match in cases:
        with pytest.raises(ReaderError, match=match):
            load_npz(data, source="bad.npz")


def test_absurd_sizes_refused_from_the_header():
    # a header announcing 10**9 frames is refused before any data is read
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w") as z:
        hdr = io.BytesIO()
        np.lib.format.write_array_header_1_0(hdr, {"descr": "<f4", "fortran_order": False, "shape": (10**9, 20, 3)})
        z.writestr("joints.npy", hdr.getvalue())  # magic + header, no data
    with pytest.raises(ReaderError, match="larger than any motion accepted"):
        load_npz(buf.getvalue(), source="huge.npz")


def test_a_recorded_depth_sequence_is_named_as_one(datasets):
    from kinegraph.motion.io import ReaderError, load_motions

    with pytest.raises(ReaderError, match=r"a recorded depth sequence \(depth_mm\), not a motion: replay it with `kinegraph-capture"):
        load_motions(datasets / "depth_oni" / "kinect1_person_standing_depth_mm_320x240x40.npz")
