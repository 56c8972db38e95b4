"""A small graph of two real takes (MSRC-12 P1_1_1_p06 and a Kinder-Gator exercise), built once."""

from __future__ import annotations

import os
import shutil

import pytest

from bodies import capsule_cloud
from kgtest import dataset_path

KG_TAKE = "POSE-p565_06-Raise-your-arm-to-one-side-1469182494249.csv"


def need_tool(name: str) -> str:
    """Path of a program the export tests drive; skip without it (fail under CI, where
    ``make setup`` installs it from the Makefile's APT_PACKAGES)."""
    path = shutil.which(name)
    if path is None:
        msg = f"{name} is not installed (Debian package; the Makefile's APT_PACKAGES installs it)"
        if os.environ.get("CI") == "true":
            pytest.fail(msg)
        pytest.skip(msg)
    return path


@pytest.fixture(scope="session")
def blender() -> str:
    return need_tool("blender")


@pytest.fixture(scope="session")
def ffprobe() -> str:
    need_tool("ffmpeg")
    return need_tool("ffprobe")


@pytest.fixture(scope="session")
def real_graph_dir(tmp_path_factory):
    from kinegraph.motion.io import load_motions
    from kinegraph.motion.params import preset
    from kinegraph.motion.pipeline import build_graph

    motions = load_motions(dataset_path("kinect_v1", "msrc12", "P1_1_1_p06.csv"))
    motions += load_motions(dataset_path("kinect_v1", "kindergator", KG_TAKE))
    d = tmp_path_factory.mktemp("graph")
    build_graph(motions, preset("default")).save(d)
    return d


@pytest.fixture(scope="session")
def cloud_graph(tmp_path_factory):
    """The two real takes with coloured capsule clouds around their skeletons, built (repair and
    Embedded Deformation of the spliced frames included): (graph dir, the stored motions)."""
    import numpy as np

    from kinegraph.motion.io import load_motions
    from kinegraph.motion.params import preset
    from kinegraph.motion.pipeline import build_graph

    rng = np.random.default_rng(0)
    stored = []
    for m in load_motions(dataset_path("kinect_v1", "msrc12", "P1_1_1_p06.csv")) + \
            load_motions(dataset_path("kinect_v1", "kindergator", KG_TAKE)):
        m = m.to_kinect_v1()
        pts = [capsule_cloud(m.joints[f], 300, rng) if m.valid[f] else np.zeros((0, 3), np.float32) for f in range(m.n_frames)]
        offs = np.concatenate([[0], np.cumsum([len(p) for p in pts])]).astype(np.int64)
        P = np.concatenate(pts)
        stored.append(m.replace(points=P, point_offsets=offs, colors=np.clip(128 + 100 * np.sin(7 * P), 0, 255).astype(np.uint8)))
    d = tmp_path_factory.mktemp("cloud-graph")
    build_graph(stored, preset("default")).save(d)
    return d, stored
