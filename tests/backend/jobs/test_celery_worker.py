"""The Celery runner with a REAL worker process on the machine's Redis: build, crash, resume, cancel."""

from __future__ import annotations

import pytest
from fastapi.testclient import TestClient

from factories import auth, make_settings, need_service, upload_motion
from procs import env_for, start_worker, wait_job

pytestmark = [pytest.mark.redis, pytest.mark.slow]
REDIS = "redis://127.0.0.1:6379/13"


@pytest.fixture
def setup(tmp_path):
    need_service("Redis", 6379)
    import redis

    redis.Redis.from_url(REDIS).flushdb()
    from kinegraph.app import create_app

    settings = make_settings(tmp_path, job_runner="celery", redis_url=REDIS, job_lease_seconds=3)
    env = env_for(tmp_path, KINEGRAPH_REDIS_URL=REDIS, KINEGRAPH_JOB_RUNNER="celery", KINEGRAPH_JOB_LEASE_SECONDS="3")
    workers = []
    with TestClient(create_app(settings)) as client:
        def worker():
            w = start_worker(tmp_path, env)
            workers.append(w)
            return w
        try:
            yield client, worker
        finally:
            for w in workers:
                w.kill()
    redis.Redis.from_url(REDIS).flushdb()


def _animation(client, frames: int) -> str:
    from kinegraph.motion.synth.synthetic import synthetic_motion

    ids = [upload_motion(client, synthetic_motion(k, frames=frames, seed=i))["id"] for i, k in enumerate(["arm raise", "squat"])]
    return client.post("/api/v1/animations", json={"name": "big", "motion_ids": ids}, headers=auth()).json()["id"]


def _get(client):
    return lambda path: client.get(path, headers=auth())


def test_killed_worker_mid_build_the_job_completes_after_restart_and_nothing_half_is_served(setup):
    client, worker = setup
    aid = _animation(client, 7000)
    w = worker()
    job = client.post(f"/api/v1/animations/{aid}/build", headers=auth()).json()
    running = wait_job(_get(client), job["id"], {"succeeded", "failed"}, timeout=60,
                       pred=lambda j: j["status"] == "running" and j["stage"] not in ("starting", "loading"))
    assert running["status"] == "running", running
    w.kill()
    assert client.get(f"/api/v1/animations/{aid}/graph", headers=auth()).status_code == 404
    assert client.get(f"/api/v1/animations/{aid}/versions", headers=auth()).json() == []
    worker()
    done = wait_job(_get(client), job["id"], {"succeeded", "failed", "cancelled"}, timeout=90)
    assert done["status"] == "succeeded" and done["attempts"] == 2, done
    versions = client.get(f"/api/v1/animations/{aid}/versions", headers=auth()).json()
    assert len(versions) == 1 and versions[0]["id"] == done["result_version_id"]
    graph = client.get(f"/api/v1/animations/{aid}/graph", headers=auth())
    assert graph.status_code == 200 and len(graph.json()["motions"]) == 2


def test_cancel_a_running_celery_job(setup):
    client, worker = setup
    aid = _animation(client, 7000)
    worker()
    job = client.post(f"/api/v1/animations/{aid}/build", headers=auth()).json()
    wait_job(_get(client), job["id"], {"succeeded", "failed"}, timeout=60, pred=lambda j: j["status"] == "running")
    r = client.post(f"/api/v1/jobs/{job['id']}/cancel", headers=auth())
    assert r.status_code == 200 and r.json()["cancel_requested"]
    done = wait_job(_get(client), job["id"], {"succeeded", "failed", "cancelled"}, timeout=60)
    assert done["status"] == "cancelled" and done["fraction"] < 0.9, done  # stopped inside the core's work
    assert client.get(f"/api/v1/animations/{aid}/versions", headers=auth()).json() == []
