"""The viewer package packed on threads: the bytes of packing the blocks one at a time (encoder ``workers``)."""

from __future__ import annotations

import threading
import time
import zlib

import pytest

from kinegraph.motion.io.npz import open_npz_mapped, save_npz
from kinegraph.motion.io.viewer_package import PackageParams, encode_graph
from kinegraph.motion.io.viewer_package import encoder

from test_viewer_package import actor, splices_for, two_motion_graph

# small blocks: many of them, so an out-of-order block would show
PARAMS = PackageParams(frames_per_block=4, first_block_frames=2)


@pytest.fixture(scope="module")
def inputs():
    graph = two_motion_graph()
    motions = [actor(120, 300, 0.0, 1), actor(120, 250, 1.0, 2)]
    return graph, motions, splices_for(graph, motions)


def test_threads_write_the_bytes_of_one_block_at_a_time(inputs, monkeypatch):
    graph, motions, splices = inputs
    one = encode_graph(motions, graph, splices, params=PARAMS, workers=1)
    assert len(one) > 40  # manifest + many blocks
    real = encoder.pack_frames
    where: set[str] = set()

    def uneven(joints, clouds, colors, params):
        # blocks take uneven times, so later blocks often finish before earlier ones
        time.sleep((zlib.crc32(joints.tobytes()) % 4) * 0.002)
        where.add(threading.current_thread().name)
        return real(joints, clouds, colors, params)

    monkeypatch.setattr(encoder, "pack_frames", uneven)
    for workers in (2, 3):
        where.clear()
        many = encode_graph(motions, graph, splices, params=PARAMS, workers=workers)
        assert list(many) == list(one)  # the same files, in the same order
        assert many == one  # the same bytes (the manifest too)
        assert where and all(name.startswith("viewer-package") for name in where)  # packed on the pool


def test_threads_with_mapped_clouds(inputs, tmp_path):
    # release() of a mapped motion while another thread reads its next block: pages come back from the file
    graph, motions, splices = inputs
    for k, m in enumerate(motions):
        save_npz(m, tmp_path / f"m{k}.npz")
    mapped = [open_npz_mapped(tmp_path / f"m{k}.npz") for k in range(len(motions))]
    assert encode_graph(mapped, graph, splices, params=PARAMS, workers=2) == encode_graph(motions, graph, splices, params=PARAMS, workers=1)


def test_workers_must_be_positive(inputs):
    graph, motions, splices = inputs
    with pytest.raises(ValueError, match="workers"):
        encode_graph(motions, graph, splices, workers=0)
