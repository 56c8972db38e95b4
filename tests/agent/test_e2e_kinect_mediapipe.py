"""A whole kiosk take with skeletons from MediaPipe: Kinect v1 (fakenect replaying a dump the test
writes of the photographed person moving sideways) -> MediaPipe tracked asynchronously, frames
between interpolated -> segmentation -> spool -> live upload -> a motion on the server -> a build.
The agent runs in its own environment (``make agent``); the server is ``kinegraph serve``.
"""

from __future__ import annotations

import json
import subprocess
import sys
import time

import httpx
import numpy as np
import pytest

from agent_env import HERE, agent_py  # noqa: F401  (fixture)
from agent_server import finish_ok, motion_frames, no_leftover_agents, run_agent, server  # noqa: F401  (fixtures)
from kinegraph_capture.joints import KINECT_V1_NAMES
from kinegraph_capture.spool import Spool

pytestmark = pytest.mark.slow
FRAMES = 45


@pytest.fixture(scope="module")
def photo_dump(agent_py, tmp_path_factory):  # noqa: F811
    folder = tmp_path_factory.mktemp("kinect") / "dump"
    r = subprocess.run([str(agent_py), str(HERE / "fakenect_dumps.py"), "photo", str(folder), str(FRAMES)],
                       capture_output=True, text=True, timeout=300, cwd=HERE)
    assert r.returncode == 0, r.stderr[-3000:]
    return folder


def test_without_mediapipe_the_kinect_take_is_refused_with_what_to_install(photo_dump, tmp_path):
    # the project's main environment has no MediaPipe (numpy 2): the colour stream cannot be tracked
    r = subprocess.run([sys.executable, "-m", "kinegraph_capture.cli", "record", "--source", f"fakenect:{photo_dump}",
                        "--countdown", "0", "--name", "x", "--no-upload", "--spool", str(tmp_path)],
                       capture_output=True, text=True, timeout=120, stdin=subprocess.DEVNULL)
    assert r.returncode == 2, r.stdout + r.stderr
    assert "MediaPipe is not installed" in r.stderr and "mediapipe==0.10.21" in r.stderr
    assert Spool(tmp_path).takes() == []


def test_kinect_take_with_mediapipe_skeletons_lands_as_a_motion_and_builds(agent_py, photo_dump, server, tmp_path):  # noqa: F811
    devices = subprocess.run([str(agent_py), "-m", "kinegraph_capture.cli", "devices"], capture_output=True,
                             text=True, timeout=120)
    assert "MediaPipe Pose:     available" in devices.stdout, devices.stdout + devices.stderr
    out = finish_ok(run_agent(["record", "--source", f"fakenect:{photo_dump}", "--countdown", "0",
                               "--name", "kinect photo", "--chunk-frames", "15", "--voxel", "0.02"],
                              tmp_path, server, python=agent_py), timeout=300)
    assert "uploaded: motion" in out and "tracked by MediaPipe" in out, out
    (take,) = Spool(tmp_path).takes()
    m = take.manifest
    assert m["sensor"] == "kinect_v1" and m["joint_set"] == "kinect_v1" and m["source"]["kind"] == "fakenect"
    sk = m["skeletons"]
    print(f"take: {m['frames']} frames ({m['dropped_frames']} dropped), skeletons {json.dumps(sk)}")
    assert m["frames"] + m["dropped_frames"] == FRAMES and m["frames"] >= 30
    assert sk["tracked"] >= 5 and sk["tracked"] + sk["interpolated"] + sk["without_skeleton"] == m["frames"]
    got = motion_frames(server, m["motion_id"])
    conf, joints = got["joint_conf"], got["joints"]
    assert len(conf) == m["frames"]
    top = conf.max(axis=1)
    assert (top == 2).sum() == sk["tracked"] and (top == 1).sum() == sk["interpolated"]   # marked as they were made
    assert got["valid"].sum() >= 0.9 * m["frames"]
    # the skeleton is where the person's cloud is, frame by frame, as he moves sideways ~0.4 m
    hip = KINECT_V1_NAMES.index("HipCenter")
    off = got["point_offsets"]
    rows = [i for i in range(len(conf)) if conf[i, hip] > 0 and off[i + 1] > off[i]]
    cx = np.array([np.median(got["points"][off[i]:off[i + 1], 0]) for i in rows])
    hx = joints[rows, hip, 0]
    assert np.ptp(hx) > 0.25 and np.corrcoef(cx, hx)[0, 1] > 0.9, (np.ptp(hx), np.corrcoef(cx, hx)[0, 1])
    assert np.median(np.abs(cx - hx)) < 0.12
    # and the server builds it
    h = server.admin_headers
    aid = httpx.post(f"{server.url}/api/v1/animations", json={"name": "kiosk take", "motion_ids": [m["motion_id"]]},
                     headers=h, timeout=30).json()["id"]
    job = httpx.post(f"{server.url}/api/v1/animations/{aid}/build", headers=h, timeout=30).json()
    deadline = time.monotonic() + 300
    while job["status"] not in ("succeeded", "failed", "cancelled") and time.monotonic() < deadline:
        time.sleep(0.2)
        job = httpx.get(f"{server.url}/api/v1/jobs/{job['id']}", headers=h, timeout=30).json()
    assert job["status"] == "succeeded", job
    graph = httpx.get(f"{server.url}/api/v1/animations/{aid}/graph", headers=h, timeout=30)
    assert graph.status_code == 200, graph.text
    assert [g["name"] for g in graph.json()["motions"]] == ["kinect photo"]
