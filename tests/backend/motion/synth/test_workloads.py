"""Generated workloads: paper-4 (small settings here) and the demo with clouds."""

from __future__ import annotations

import numpy as np
import pytest

from kinegraph.motion.synth import synthetic
from kinegraph.motion.synth.corruption import true_joints_from_meta
from kinegraph.motion.synth.workloads import Paper4Spec, demo_motions_with_clouds, paper4

# the reference exercises, shortened (and at 320x240) so that a test generates them in seconds
SMALL = Paper4Spec(periods_s=(1.0, 0.5, 1.0, 0.6), idle_s=0.2, camera_mode="320x240")


@pytest.fixture(scope="module")
def small(tmp_path_factory):
    cache = tmp_path_factory.mktemp("cache")
    return cache, paper4(seed=1, points_per_frame=400, frames=45, cache_dir=cache, spec=SMALL)


def test_paper4_shape_and_contents(small):
    _, ms = small
    assert len(ms) == 4
    assert len({m.meta["kind"] for m in ms}) == 4          # four different exercises
    for m in ms:
        assert m.n_frames == 45 and m.n_joints == 20 and m.joint_set == "kinect_v1"
        counts = np.diff(m.point_offsets)
        assert (counts[m.valid] == 400).all() and (counts[~m.valid] == 0).all()
        assert m.intrinsics["width"] == 320 and m.meta["workload"] == "paper-4"
        # 10 % of the valid sensor skeletons disagree with the (true) cloud
        n = len(m.meta["corruption"]["frames"])
        assert n == round(0.1 * m.valid.sum())
        truth = true_joints_from_meta(m)
        bad = np.abs(truth - m.joints).max(axis=(1, 2)) > 0.05
        assert bad.sum() == n
        # the cloud surrounds the TRUE skeleton of a corrupted frame
        f = m.meta["corruption"]["frames"][0]["frame"]
        assert np.linalg.norm(m.cloud(f).mean(axis=0)[:2] - truth[f, 1, :2]) < 0.25


def test_paper4_is_cached_and_deterministic(small, tmp_path):
    cache, ms = small
    folders = [p for p in cache.iterdir() if p.name.startswith("paper4-")]
    assert len(folders) == 1 and (folders[0] / "complete.json").is_file()
    again = paper4(seed=1, points_per_frame=400, frames=45, cache_dir=cache, spec=SMALL)
    fresh = paper4(seed=1, points_per_frame=400, frames=45, cache=False, spec=SMALL)
    for a, b, c in zip(ms, again, fresh):
        assert np.array_equal(a.points, b.points) and np.array_equal(a.joints, b.joints)
        assert np.array_equal(a.points, c.points) and np.array_equal(a.joints, c.joints)
        assert a.meta["corruption"] == b.meta["corruption"]
    # other parameters make another cache entry, never a stale hit
    other = paper4(seed=2, points_per_frame=300, frames=45, cache_dir=cache, spec=SMALL)
    assert len([p for p in cache.iterdir() if p.name.startswith("paper4-")]) == 2
    assert np.diff(other[0].point_offsets).max() == 300


def test_incomplete_cache_is_regenerated(small, tmp_path):
    cache, ms = small
    import shutil
    copy = tmp_path / "c"
    shutil.copytree(cache, copy)
    folder = next(p for p in copy.iterdir() if p.name.startswith("paper4-"))
    (folder / "complete.json").unlink()
    (folder / "m0.npz").write_bytes(b"half")
    again = paper4(seed=1, points_per_frame=400, frames=45, cache_dir=copy, spec=SMALL)
    assert np.array_equal(again[0].points, ms[0].points)


def test_damaged_or_unwritable_cache_still_gives_the_workload(small, tmp_path):
    cache, ms = small
    import shutil
    copy = tmp_path / "d"
    shutil.copytree(cache, copy)
    folder = next(p for p in copy.iterdir() if p.name.startswith("paper4-"))
    (folder / "m2.npz").write_bytes(b"not an npz")   # complete.json says done, but a file is damaged
    again = paper4(seed=1, points_per_frame=400, frames=45, cache_dir=copy, spec=SMALL)
    assert np.array_equal(again[2].points, ms[2].points)
    assert np.array_equal(paper4(seed=1, points_per_frame=400, frames=45, cache_dir=copy, spec=SMALL)[2].points, ms[2].points)
    blocked = tmp_path / "file"
    blocked.write_text("a file where the cache folder should be")
    out = paper4(seed=1, points_per_frame=400, frames=45, cache_dir=blocked, spec=SMALL)
    assert np.array_equal(out[0].points, ms[0].points)


def test_paper4_rejects_too_few_frames():
    with pytest.raises(ValueError, match="no room for one"):
        paper4(frames=60, cache=False)


def test_reference_spec_is_four_different_exercises_of_30_s():
    spec = Paper4Spec()
    assert len(set(spec.kinds)) == 4 and set(spec.kinds) <= set(synthetic.SYNTHETIC_KINDS)
    assert spec.fps == 30 and spec.corrupt_share == 0.1 and spec.camera_mode == "640x480"


def test_demo_motions_with_clouds(monkeypatch):
    full = synthetic.demo_motions

    def short(seed=0):
        return [m.replace(joints=m.joints[:20], joint_conf=m.joint_conf[:20], valid=m.valid[:20],
                          timestamps_us=m.timestamps_us[:20]) for m in full(seed)]

    monkeypatch.setattr(synthetic, "demo_motions", short)
    ms = demo_motions_with_clouds(seed=0, points_per_frame=250)
    assert len(ms) == 4
    for m in ms:
        counts = np.diff(m.point_offsets)
        assert (counts[m.valid] == 250).all() and m.colors is not None
        assert m.meta["workload"] == "demo" and len(m.meta["corruption"]["frames"]) == round(0.1 * m.valid.sum())
