"""The spool is the truth: chunks are on disk before upload, and a crash never corrupts a take."""

from __future__ import annotations

import json
import os

import numpy as np
import pytest

from agent_helpers import frames, make_take
from kinegraph_capture.chunks import decode_chunk, encode_chunk, sha256_hex
from kinegraph_capture.spool import Spool, TakeLocked


def test_chunks_round_trip_and_encoding_leaves_frames_untouched(tmp_path):
    fr = frames(4)
    before = [(f.joints.copy(), f.points.copy()) for f in fr]
    data = encode_chunk(fr)
    for f, (j, p) in zip(fr, before):
        assert np.array_equal(f.joints, j) and np.array_equal(f.points, p)
    a = decode_chunk(data)
    assert a["joints"].shape == (4, 20, 3) and a["joints"].dtype == np.float32
    assert a["timestamps_us"].dtype == np.int64 and a["joint_conf"].dtype == np.uint8
    assert a["point_offsets"].tolist() == [0, 50, 101, 153, 206]
    assert np.array_equal(a["points"][50:101], fr[1].points)
    assert np.array_equal(a["colors"][101:153], fr[2].colors)


def test_take_log_manifest_and_checksums(tmp_path):
    spool = Spool(tmp_path)
    take, blobs = make_take(spool, 3)
    m = take.manifest
    assert m["last_seq"] == 2 and m["frames"] == 15 and m["finished"] and len(m["client_capture_id"]) == 32
    es = take.entries()
    assert [e.seq for e in es] == [0, 1, 2]
    assert [e.sha256 for e in es] == [sha256_hex(b) for b in blobs]
    assert [take.read_chunk(i) for i in range(3)] == blobs
    assert take.verify() == []
    assert spool.find(take.id).folder == take.folder and spool.find("arm raise").folder == take.folder


def test_torn_log_line_and_truncated_chunk_are_repaired(tmp_path):
    spool = Spool(tmp_path)
    take, blobs = make_take(spool, 4, finish=False)
    take.unlock()
    # Power cut: chunk 3's file lost its tail and its log line was torn half-way.
    p3 = take.chunk_path(3)
    p3.write_bytes(p3.read_bytes()[: len(blobs[3]) // 2])
    log = take.folder / "chunks.log"
    log.write_bytes(log.read_bytes()[:-20])
    (take.folder / "chunks" / "00000004.npz.123.tmp").write_bytes(b"partial")
    assert [e.seq for e in take.entries()] == [0, 1, 2]          # torn line ignored
    report = spool.recover(take)
    assert report["kept"] == 3 and report["damaged"] == ["00000003.npz"] and report["removed_tmp"] == 1
    m = take.manifest
    assert m["last_seq"] == 2 and m["frames"] == 15 and m["finished"] and m["interrupted"]
    assert [take.read_chunk(i) for i in range(3)] == blobs[:3] and take.verify() == []
    assert (take.folder / "damaged" / "00000003.npz").exists()   # moved aside, never deleted


def test_chunk_whose_log_line_was_lost_is_adopted(tmp_path):
    spool = Spool(tmp_path)
    take, blobs = make_take(spool, 2, finish=False)
    take.unlock()
    extra = encode_chunk(frames(5, start=10))
    take.chunk_path(2).write_bytes(extra)      # renamed into place, then killed before the log line
    report = spool.recover(take)
    assert report["adopted"] == 1 and take.manifest["last_seq"] == 2
    assert take.entries()[2].sha256 == sha256_hex(extra)


def test_live_recording_is_locked_and_not_recovered(tmp_path):
    spool = Spool(tmp_path)
    take, _ = make_take(spool, 1, finish=False)    # still locked by this "recorder"
    other = spool.find(take.id)
    assert other.is_recording()
    with pytest.raises(TakeLocked):
        other.lock()
    assert spool.recover(other) is None and not other.manifest["finished"]
    take.unlock()
    assert not other.is_recording()
    assert spool.recover(other) is not None and other.manifest["interrupted"]


def test_manifest_is_replaced_atomically(tmp_path):
    spool = Spool(tmp_path)
    take, _ = make_take(spool, 1)
    take.update_manifest(capture_id="c9")
    assert json.loads((take.folder / "manifest.json").read_text())["capture_id"] == "c9"
    assert not [p for p in os.listdir(take.folder) if p.endswith(".tmp")]


def test_threads_updating_one_manifest_lose_nothing(tmp_path):
    """The recorder and the live uploader update one take's manifest from two threads: every field
    either writes lands, and no write fails on the other's temporary file (CI saw 'No such file'
    renaming manifest.json.<pid>.tmp when both wrote at once)."""
    import threading

    take, _ = make_take(Spool(tmp_path), 1)
    errors: list[BaseException] = []
    start = threading.Barrier(6)

    def writer(k: int) -> None:
        try:
            start.wait()
            for i in range(40):
                take.update_manifest(**{f"w{k}": i})
        except BaseException as exc:  # noqa: BLE001 - reported below
            errors.append(exc)

    threads = [threading.Thread(target=writer, args=(k,)) for k in range(6)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert not errors, errors[:3]
    m = take.manifest
    assert all(m[f"w{k}"] == 39 for k in range(6)), {k: v for k, v in m.items() if k.startswith("w")}
    assert not list(take.folder.glob("*.tmp"))


from hypothesis import HealthCheck, given, settings, strategies as st


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(log_cut=st.integers(0, 400), chunk_cut=st.one_of(st.none(), st.integers(0, 4000)), victim=st.integers(0, 3))
def test_any_torn_log_or_truncated_chunk_repairs_to_a_verified_prefix(tmp_path_factory, log_cut, chunk_cut, victim):
    spool = Spool(tmp_path_factory.mktemp("spool"))
    take, blobs = make_take(spool, 4, chunk_frames=2, finish=False)
    take.unlock()
    log = take.folder / "chunks.log"
    data = log.read_bytes()
    log.write_bytes(data[: max(len(data) - log_cut, 0)])
    if chunk_cut is not None:
        p = take.chunk_path(victim)
        p.write_bytes(p.read_bytes()[: max(len(blobs[victim]) - chunk_cut - 1, 0)])
    spool.recover(take)
    n = take.manifest["last_seq"] + 1
    assert take.verify() == [] and [take.read_chunk(i) for i in range(n)] == blobs[:n]
    if chunk_cut is not None:
        assert n <= victim                       # nothing from the damaged chunk on is kept
    assert take.manifest["frames"] == 2 * n and take.manifest["finished"]
