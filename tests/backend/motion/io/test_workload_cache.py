"""The workloads' file cache (``io.workload_cache``): where it lives, and an entry written a motion at a time."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from kinegraph.motion.io import save_npz
from kinegraph.motion.io.workload_cache import (
    atomic_write,
    cache_folder,
    datasets_dir,
    default_cache_dir,
    mark_complete,
    missing_motion_files,
    open_mapped_motions,
    real_take_files,
)
from kinegraph.motion.types import Motion


def test_the_cache_lives_under_kinegraph_cache_or_the_home_cache(monkeypatch, tmp_path):
    monkeypatch.setenv("KINEGRAPH_CACHE", str(tmp_path / "c"))
    assert default_cache_dir() == tmp_path / "c"
    monkeypatch.delenv("KINEGRAPH_CACHE")
    assert default_cache_dir() == Path.home() / ".cache" / "kinegraph"


def test_the_real_takes_are_found_beside_the_repository_without_kinegraph_datasets(monkeypatch):
    # the benchmarks' default (session-20, hour): ../shared/datasets beside the checkout, as the tests read it
    from kgtest import REPO, dataset_path

    monkeypatch.delenv("KINEGRAPH_DATASETS", raising=False)
    assert datasets_dir() == REPO.parent / "shared" / "datasets"
    dataset_path("kinect_v1", "kindergator")
    takes = real_take_files()
    assert len(takes) >= 20, f"session-20 needs 20 real takes, found {len(takes)} under {datasets_dir()}"
    monkeypatch.setenv("KINEGRAPH_DATASETS", "/nowhere")
    assert datasets_dir() == Path("/nowhere") and real_take_files() == []


def test_an_entry_written_a_motion_at_a_time_resumes_and_is_read_back(tmp_path):
    rng = np.random.default_rng(0)
    motions = [Motion.from_joints(rng.normal(size=(12, 20, 3)).astype(np.float32), 30.0, name=f"m{i}") for i in range(3)]
    folder = cache_folder(tmp_path, "session20-x")
    assert folder == tmp_path / "session20-x" and folder.is_dir()
    assert [i for i, _ in missing_motion_files(folder, 3)] == [0, 1, 2]
    atomic_write(folder / "m1.npz", lambda tmp: save_npz(motions[1], tmp))
    left = missing_motion_files(folder, 3)
    assert left == [(0, folder / "m0.npz"), (2, folder / "m2.npz")]  # an interrupted run makes only these
    for i, path in left:
        atomic_write(path, lambda tmp, i=i: save_npz(motions[i], tmp))
    mark_complete(folder, {"workload": "x"}, 3)
    assert json.loads((folder / "complete.json").read_text()) == {"workload": "x", "motions": 3}
    assert sorted(p.name for p in folder.iterdir()) == ["complete.json", "m0.npz", "m1.npz", "m2.npz"]  # no .part left
    back = open_mapped_motions(folder, 3)
    assert [m.name for m in back] == ["m0", "m1", "m2"]
    np.testing.assert_array_equal(back[2].joints, motions[2].joints)
