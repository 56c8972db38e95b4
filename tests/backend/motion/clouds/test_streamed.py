"""Clouds mapped from their files (motion/clouds/streamed.py, io.npz.open_npz_mapped; issue 16, item 1)."""

from __future__ import annotations

import json
import sys

import numpy as np
import pytest

from kinegraph.motion.io import load_npz, save_npz
from kinegraph.motion.io.npz import open_npz_mapped
from kinegraph.motion.params import RepairParams, preset
from kinegraph.motion.pipeline import build_graph
from kinegraph.motion.clouds.streamed import is_mapped, mapped_bytes, release
from kinegraph.motion.types import Motion


def _cloud_motion(frames: int = 40, per: int = 5000, seed: int = 0) -> Motion:
    rng = np.random.default_rng(seed)
    joints = rng.normal(0, 0.3, size=(frames, 20, 3)).astype(np.float32) + np.array([0, 0, 2.5], np.float32)
    pts = rng.normal(0, 0.3, size=(frames * per, 3)).astype(np.float32)
    cols = rng.integers(0, 255, size=(frames * per, 3), dtype=np.uint8)
    off = (np.arange(frames + 1) * per).astype(np.int64)
    return Motion.from_joints(joints, 30, name="m", points=pts, point_offsets=off, colors=cols)


def test_mapped_motion_has_the_same_arrays_and_stays_in_its_file(tmp_path):
    m = _cloud_motion()
    save_npz(m, tmp_path / "m.npz")
    a, b = load_npz(tmp_path / "m.npz"), open_npz_mapped(tmp_path / "m.npz")
    assert not is_mapped(a) and is_mapped(b)
    assert mapped_bytes(b) == m.points.nbytes + m.colors.nbytes and mapped_bytes(a) == 0
    for k in ("joints", "joint_conf", "valid", "timestamps_us", "points", "point_offsets", "colors"):
        assert np.array_equal(getattr(a, k), getattr(b, k)), k
    assert not b.points.flags.writeable
    release(b)  # pages given back; the values are read again from the file
    assert np.array_equal(b.cloud(7), m.cloud(7)) and np.array_equal(b.cloud_colors(3), m.cloud_colors(3))
    release(a)  # an in-memory cloud: nothing happens
    assert np.array_equal(a.cloud(7), m.cloud(7))


def test_a_compressed_file_is_loaded_whole(tmp_path):
    m = _cloud_motion(frames=20, per=100)
    save_npz(m, tmp_path / "c.npz", compress=True)
    b = open_npz_mapped(tmp_path / "c.npz")
    assert not is_mapped(b) and np.array_equal(b.points, m.points)


def test_bad_offsets_of_a_mapped_file_are_refused(tmp_path):
    from kinegraph.motion.io.errors import ReaderError

    m = _cloud_motion(frames=10, per=50)
    off = m.point_offsets.copy()
    off[3] = off[4] + 1  # decreasing
    arrays = {k: v for k, v in np.load(_saved(m, tmp_path)).items()}
    arrays["point_offsets"] = off
    np.savez(tmp_path / "bad.npz", **arrays)
    with pytest.raises(ReaderError, match="point_offsets"):
        open_npz_mapped(tmp_path / "bad.npz")


def _saved(m: Motion, d) -> str:
    save_npz(m, d / "ok.npz")
    return str(d / "ok.npz")


def _rss_kb() -> int:
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1])
    raise AssertionError("no VmRSS")


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="resident size read from /proc")
def test_release_gives_the_pages_of_a_read_cloud_back(tmp_path):
    m = _cloud_motion(frames=40, per=100_000)  # 48 MB of points, 12 MB of colours
    save_npz(m, tmp_path / "big.npz")
    del m
    b = open_npz_mapped(tmp_path / "big.npz")
    r0 = _rss_kb()
    total = float(b.points[:, 0].astype(np.float64).sum())
    r1 = _rss_kb()
    assert np.isfinite(total)
    assert r1 - r0 > 30_000  # the read pages are resident (the float64 copy is freed already)
    release(b)
    r2 = _rss_kb()
    assert r1 - r2 > 30_000


@pytest.fixture(scope="module")
def small_session():
    """The demo exercises with cheap clouds (points scattered about the true joints) and both
    arms thrown 58 cm off in every 20th frame, so repair has suspects; no actor render (fast)."""
    from kinegraph.motion.synth.synthetic import demo_motions

    out = []
    for i, m in enumerate(demo_motions(0)):
        rng = np.random.default_rng(i)
        F, per = m.n_frames, 200
        pts = (m.joints[np.repeat(np.arange(F), per), rng.integers(0, 20, F * per)]
               + rng.normal(0, 0.03, (F * per, 3))).astype(np.float32)
        joints = m.joints.copy()
        joints[::20, 4:12] += np.float32([0.5, 0.3, 0.0])
        out.append(m.replace(joints=joints, points=pts, point_offsets=(np.arange(F + 1) * per).astype(np.int64)))
    return out


def test_a_build_from_mapped_clouds_is_the_build_from_loaded_ones(tmp_path, small_session):
    ms = small_session
    for i, m in enumerate(ms):
        save_npz(m, tmp_path / f"m{i}.npz")
    loaded = [load_npz(tmp_path / f"m{i}.npz") for i in range(len(ms))]
    mapped = [open_npz_mapped(tmp_path / f"m{i}.npz") for i in range(len(ms))]
    p = preset("default")
    a, b = build_graph(loaded, p), build_graph(mapped, p)
    assert json.dumps(a.to_json(), sort_keys=True) == json.dumps(b.to_json(), sort_keys=True)
    for x, y in zip(a.spliced_clouds, b.spliced_clouds):
        assert (x is None) == (y is None)
        if x is not None:
            assert np.array_equal(x.points, y.points)


def test_a_bounded_exemplar_pool_still_repairs_and_a_large_bound_changes_nothing(small_session):
    from kinegraph.motion.clouds.fitting import _bounded, repair_motions

    assert list(_bounded(10, 0)) == list(range(10)) and list(_bounded(10, 20)) == list(range(10))
    k = _bounded(1000, 100)
    assert len(k) == 100 and k[0] == 0 and np.all(np.diff(k) == 10)
    ms = [m.to_kinect_v1() for m in small_session]
    full, rep_full = repair_motions(ms, RepairParams())
    big, rep_big = repair_motions(ms, RepairParams(pool_max=10_000_000))
    assert all(np.array_equal(x.joints, y.joints) for x, y in zip(full, big))
    small, rep_small = repair_motions(ms, RepairParams(pool_max=200))
    assert rep_small.summary()["replaced_share"] > 0
    ex = np.concatenate([r.exemplar[r.replaced & (r.exemplar[:, 0] >= 0)] for r in rep_small.motions if r is not None])
    pool = {(int(a), int(b)) for a, b in ex}
    assert len(pool) <= 200


def test_pool_max_must_not_be_negative():
    with pytest.raises(ValueError, match="pool_max"):
        RepairParams(pool_max=-1)
