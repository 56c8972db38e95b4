"""A real `kinegraph serve` killed while its finish_capture job joins a long capture: after the
restart the job runs again and makes exactly one, complete motion."""

from __future__ import annotations

import time

import httpx
import numpy as np
import pytest

from factories import auth, chunk_bytes, sha
from procs import env_for, free_port, start_server, wait_job

pytestmark = pytest.mark.slow


def _take(frames: int = 3000, per_frame: int = 2500, seed: int = 0):
    from kinegraph.motion.types import Motion

    rng = np.random.default_rng(seed)
    joints = (rng.normal(0, 0.3, (1, 20, 3)) + np.sin(np.arange(frames) / 9.0)[:, None, None] * 0.1).astype(np.float32)
    pts = rng.normal(0, 0.5, (frames * per_frame, 3)).astype(np.float32)
    return Motion.from_joints(joints, 30.0, name="long take", points=pts,
                              point_offsets=np.arange(frames + 1, dtype=np.int64) * per_frame,
                              colors=rng.integers(0, 256, pts.shape).astype(np.uint8))


def test_finish_job_killed_midway_is_retried_into_one_motion(tmp_path):
    from kinegraph.services.store import motion_digest

    m = _take()
    bounds = [(a, a + 30) for a in range(0, m.n_frames, 30)]
    port = free_port()
    env = env_for(tmp_path, KINEGRAPH_JOB_LEASE_SECONDS="3", KINEGRAPH_CAPTURE_FINISH_INLINE_BYTES="1000000")
    base = f"http://127.0.0.1:{port}/api/v1"
    server = start_server(tmp_path, port, env)
    try:
        with httpx.Client(base_url=base, headers=auth(), timeout=30) as c:
            cap = c.post("/captures", json={"name": "long take", "fps": 30, "client_capture_id": "t-1"}).json()
            for seq, (a, b) in enumerate(bounds):
                data = chunk_bytes(m, a, b)
                r = c.put(f"/captures/{cap['id']}/chunks/{seq}", content=data, headers={"X-Chunk-SHA256": sha(data)})
                assert r.status_code == 201, r.text
            fin = c.post(f"/captures/{cap['id']}/finish", json={"last_seq": len(bounds) - 1})
            assert fin.status_code == 202, fin.text
            job_id = fin.json()["job_id"]
            get = lambda p: c.get(p.removeprefix("/api/v1"))  # noqa: E731
            wait_job(get, job_id, {"succeeded", "failed"}, timeout=60, pred=lambda j: j["status"] == "running")
            server.kill()  # crash while the chunks are being joined
            server = start_server(tmp_path, port, env)
            seen = []

            def never_half(j):  # polled while the job runs again
                st = c.get(f"/captures/{cap['id']}").json()
                seen.append(st["status"])
                assert st["status"] in ("finishing", "finished")
                assert (st["status"] == "finished") == bool(st["motion_id"])
                return False

            done = wait_job(get, job_id, {"succeeded", "failed", "cancelled"}, timeout=90, pred=never_half)
            assert done["status"] == "succeeded" and done["attempts"] == 2, done
            assert "finishing" in seen
            st = c.get(f"/captures/{cap['id']}").json()
            again = c.post(f"/captures/{cap['id']}/finish", json={"last_seq": len(bounds) - 1})
            assert again.status_code == 200 and again.json()["motion_id"] == st["motion_id"]
            motions = c.get("/motions").json()
            assert motions["total"] == 1
            row = c.get(f"/motions/{st['motion_id']}").json()
            assert row["sha256"] == motion_digest(m.replace(sensor=""))
            assert row["points"] == m.points.shape[0]
    finally:
        server.kill()
    stored = sorted(p.name for p in (tmp_path / "blobs" / "motions").iterdir() if not p.name.startswith("."))
    assert stored == [f"{st['motion_id']}.npz"]  # a killed write leaves at most a hidden .tmp- file
