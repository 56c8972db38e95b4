"""The scale-out setting of docker-compose: API and a real Celery worker sharing PostgreSQL and Redis."""

from __future__ import annotations

import pytest
from fastapi.testclient import TestClient

from factories import auth, make_settings, need_service, pg_schema, upload_motion
from procs import env_for, start_worker, wait_job

pytestmark = [pytest.mark.redis, pytest.mark.postgres, pytest.mark.slow]
REDIS = "redis://127.0.0.1:6379/14"


def test_build_through_celery_on_postgresql(tmp_path):
    need_service("Redis", 6379)
    import redis

    from kinegraph.app import create_app
    from kinegraph.motion.synth.synthetic import demo_motions

    redis.Redis.from_url(REDIS).flushdb()
    with pg_schema() as url:
        settings = make_settings(tmp_path, url, job_runner="celery", redis_url=REDIS)
        env = env_for(tmp_path, KINEGRAPH_DATABASE_URL=url, KINEGRAPH_REDIS_URL=REDIS, KINEGRAPH_JOB_RUNNER="celery")
        with TestClient(create_app(settings)) as client:
            worker = start_worker(tmp_path, env)
            try:
                ids = [upload_motion(client, m)["id"] for m in demo_motions()[:2]]
                aid = client.post("/api/v1/animations", json={"name": "pg", "motion_ids": ids}, headers=auth()).json()["id"]
                job = client.post(f"/api/v1/animations/{aid}/build", headers=auth()).json()
                done = wait_job(lambda p: client.get(p, headers=auth()), job["id"], {"succeeded", "failed"}, timeout=60)
                assert done["status"] == "succeeded", done
                assert client.get(f"/api/v1/animations/{aid}/graph", headers=auth()).status_code == 200
            finally:
                worker.kill()
    redis.Redis.from_url(REDIS).flushdb()
