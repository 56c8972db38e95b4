"""End to end into a real server (``kinegraph serve`` subprocess on loopback).

Kills the server during an upload and the agent during a take: after restarts every frame
arrives byte-identical and nothing is duplicated.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import httpx
import numpy as np
import pytest

from agent_server import finish_ok, motion_frames, no_leftover_agents, run_agent, server  # noqa: F401  (fixtures)
from kinegraph_capture.chunks import decode_chunk
from kinegraph_capture.localserver import LocalServer
from kinegraph_capture.spool import Spool

pytestmark = pytest.mark.slow


def _spooled(take) -> dict[str, np.ndarray]:
    chunks = [decode_chunk(take.read_chunk(e.seq)) for e in take.entries()]
    out = {k: np.concatenate([c[k] for c in chunks]) for k in ("timestamps_us", "joints", "joint_conf", "points")}
    sizes = np.concatenate([np.diff(c["point_offsets"]) for c in chunks])
    out["point_offsets"] = np.concatenate([[0], np.cumsum(sizes)])
    return out


def _assert_server_has_exactly(server: LocalServer, take) -> None:
    m = take.manifest
    assert m["uploaded"] and m["motion_id"]
    h = server.admin_headers
    cap = httpx.get(f"{server.url}/api/v1/captures/{m['capture_id']}", headers=h, timeout=30).json()
    n = m["last_seq"] + 1
    assert cap["status"] == "finished" and cap["received"] == list(range(n)) and cap["missing"] == []
    assert cap["frames"] == m["frames"]                                   # nothing twice, nothing lost
    got = motion_frames(server, m["motion_id"])  # a long take's cloud comes in pages
    want = _spooled(take)
    for k in ("timestamps_us", "joints", "joint_conf", "points", "point_offsets"):
        assert got[k].shape == want[k].shape, k
        assert got[k].astype(want[k].dtype).tobytes() == want[k].tobytes(), f"{k} differs"


def test_record_with_live_upload_arrives_byte_identical(server, tmp_path):
    out = finish_ok(run_agent(["record", "--source", "synthetic", "--seconds", "2", "--countdown", "0",
                          "--name", "arm raise", "--chunk-frames", "5"], tmp_path, server))
    assert "uploaded: motion" in out
    (take,) = Spool(tmp_path).takes()
    # how many frames two real-time seconds give depends on the machine's load (12 seen on a busy
    # one): the take is whatever was recorded, in chunks of 5 and a last partial one
    frames = take.manifest["frames"]
    assert frames >= 1 and take.manifest["last_seq"] == (frames - 1) // 5
    _assert_server_has_exactly(server, take)


def test_server_killed_during_upload_then_restarted(server, tmp_path):
    rec = tmp_path / "rec.npz"
    from kinegraph_capture.sources.recorded import write_recording
    from kinegraph_capture.sources.synthetic import SyntheticParams, SyntheticSource
    src = SyntheticSource(1.0, SyntheticParams(width=320, height=240))
    src.open()
    fr = [src.read() for _ in range(30)]
    write_recording(rec, np.stack([f.depth_mm for f in fr]), np.array([f.timestamp_us for f in fr]), src.info.intrinsics,
                    joints=np.stack([f.joints for f in fr]), joint_conf=np.stack([f.joint_conf for f in fr]),
                    joint_set="kinect_v1")
    spool = tmp_path / "spool"
    finish_ok(run_agent(["replay", str(rec), "--name", "server crash", "--chunk-frames", "2", "--no-upload"], spool, server))
    (take,) = Spool(spool).takes()
    assert take.manifest["last_seq"] == 14
    up = run_agent(["upload", "--backoff-max", "0.5"], spool, server)
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:           # wait until the upload is under way
        cid = take.manifest.get("capture_id")
        if cid:
            cap = httpx.get(f"{server.url}/api/v1/captures/{cid}", headers=server.admin_headers, timeout=10).json()
            if len(cap["received"]) >= 2:
                break
        time.sleep(0.05)
    server.kill()
    assert up.poll() is None, "the upload should still be running when the server dies"
    time.sleep(1.0)
    server.start()
    out = finish_ok(up)
    assert "motion" in out and "retrying" in out          # it noticed the crash and carried on
    _assert_server_has_exactly(server, take)


def test_agent_killed_during_a_take_then_uploaded(server, tmp_path):
    agent = run_agent(["record", "--source", "synthetic", "--seconds", "60", "--countdown", "0",
                    "--name", "agent crash", "--chunk-frames", "10"], tmp_path, server)
    deadline = time.monotonic() + 60
    take = None
    while time.monotonic() < deadline:
        takes = Spool(tmp_path).takes()
        if takes and len(takes[0].entries()) >= 4:
            take = takes[0]
            break
        time.sleep(0.05)
    assert take is not None, agent.stderr.read() if agent.poll() is not None else "no chunks spooled"
    os.killpg(agent.pid, signal.SIGKILL)
    agent.wait(timeout=10)
    m = take.manifest
    assert not m["finished"]
    out = finish_ok(run_agent(["upload"], tmp_path, server))
    assert "motion" in out
    m = take.manifest
    assert m["finished"] and m["interrupted"] and m["last_seq"] >= 3
    ts = _spooled(take)["timestamps_us"]
    assert np.all(np.diff(ts) > 0)
    _assert_server_has_exactly(server, take)
    # Uploading again changes nothing on the server.
    finish_ok(run_agent(["reupload", take.id], tmp_path, server))
    _assert_server_has_exactly(server, take)
    st = finish_ok(run_agent(["status"], tmp_path, server))
    assert "agent crash" in st and "interrupted" in st and "uploaded -> motion" in st


def test_a_wrong_token_is_refused_before_the_take(server, tmp_path):
    cmd = [sys.executable, "-m", "kinegraph_capture.cli", "record", "--source", "synthetic", "--seconds", "1",
           "--countdown", "0", "--name", "x", "--spool", str(tmp_path), "--server", server.url, "--token", "kg_wrong"]
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=60, stdin=subprocess.DEVNULL)
    assert r.returncode == 2 and "refused the token" in r.stderr
    assert Spool(tmp_path).takes() == []
