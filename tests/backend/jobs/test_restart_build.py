"""A real `kinegraph serve` killed mid-build: after the restart the job runs again and completes,
and no half-written result is ever served."""

from __future__ import annotations

import time

import httpx
import pytest

from factories import auth
from procs import env_for, free_port, start_long_build, start_server, wait_job

pytestmark = pytest.mark.slow


def test_build_interrupted_by_a_server_kill_completes_after_restart(tmp_path):
    port, env = free_port(), env_for(tmp_path, KINEGRAPH_JOB_LEASE_SECONDS="3")
    base = f"http://127.0.0.1:{port}"
    server = start_server(tmp_path, port, env)
    try:
        with httpx.Client(base_url=base, headers=auth(), timeout=30) as c:
            get = lambda p: c.get(p)  # noqa: E731
            aid, job = start_long_build(c)
            server.kill()
            t0 = time.monotonic()
            server = start_server(tmp_path, port, env)
            seen = []

            def graph_is_whole_or_absent(j):  # polled while the job runs again
                r = c.get(f"/api/v1/animations/{aid}/graph")
                seen.append(r.status_code)
                assert r.status_code == 404 or len(r.json()["motions"]) == 2, r.text
                return False

            done = wait_job(get, job["id"], {"succeeded", "failed", "cancelled"}, timeout=90, pred=graph_is_whole_or_absent)
            assert 404 in seen
            assert done["status"] == "succeeded" and done["attempts"] == 2, done
            assert time.monotonic() - t0 < 90
            assert len(c.get(f"/api/v1/animations/{aid}/versions").json()) == 1
            assert c.get(f"/api/v1/animations/{aid}/graph").status_code == 200
    finally:
        server.kill()
