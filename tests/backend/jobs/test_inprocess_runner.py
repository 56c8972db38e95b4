"""The embedded runner: a real process pool, progress over server-sent events, stale jobs re-queued."""

from __future__ import annotations

import json

from fastapi.testclient import TestClient

from factories import auth, make_settings, refused, upload_motion


def test_build_runs_in_the_pool_and_streams_progress_then_stale_jobs_are_requeued_at_start(tmp_path):
    from kinegraph.app import create_app
    from kinegraph.db.models import Job
    from kinegraph.motion.synth.synthetic import demo_motions

    settings = make_settings(tmp_path, job_lease_seconds=2)
    with TestClient(create_app(settings)) as client:
        ids = [upload_motion(client, m)["id"] for m in demo_motions()[:2]]
        aid = client.post("/api/v1/animations", json={"name": "a", "motion_ids": ids}, headers=auth()).json()["id"]
        job = client.post(f"/api/v1/animations/{aid}/build", headers=auth()).json()
        assert job["status"] == "queued"
        events = []
        with client.stream("GET", f"/api/v1/jobs/{job['id']}/events", headers=auth(), timeout=60) as r:
            for line in r.iter_lines():
                if line.startswith("data: "):
                    events.append(json.loads(line[6:]))
        assert events[-1]["status"] == "succeeded" and events[-1]["fraction"] == 1.0
        fractions = [e["fraction"] for e in events]
        assert fractions == sorted(fractions) and len(events) >= 2
        with client.app.state.session_factory() as s:  # a job a dead process left "running"
            s.add(Job(id="0" * 32, kind="build", animation_id=aid, status="running", worker="gone-host:1:x",
                      attempts=1, lease_until=None))
            s.commit()
    with TestClient(create_app(settings)) as client:  # restart: the stale job is re-queued and runs
        from procs import wait_job

        done = wait_job(lambda p: client.get(p, headers=auth()), "0" * 32, {"succeeded", "failed"}, timeout=60)
        assert done["status"] == "succeeded" and done["attempts"] == 2
        assert len(client.get(f"/api/v1/animations/{aid}/versions", headers=auth()).json()) == 2


def test_a_killed_pool_process_is_replaced_and_its_job_runs_again(tmp_path):
    import os
    import signal

    from kinegraph.app import create_app
    from procs import start_long_build, wait_job

    settings = make_settings(tmp_path, job_lease_seconds=2)
    with TestClient(create_app(settings)) as client:
        get = lambda p: client.get(p, headers=auth())  # noqa: E731
        aid, job = start_long_build(client, ("arm raise", "squat"), frames=7000, headers=auth())
        with client.app.state.session_factory() as s:
            from kinegraph.db.models import Job

            worker = s.get(Job, job["id"]).worker
        os.kill(int(worker.split(":")[1]), signal.SIGKILL)  # like the out-of-memory killer
        done = wait_job(get, job["id"], {"succeeded", "failed", "cancelled"}, timeout=90)
        assert done["status"] == "succeeded" and done["attempts"] == 2, done
        assert len(client.get(f"/api/v1/animations/{aid}/versions", headers=auth()).json()) == 1


def test_cancel_a_running_build_in_the_pool(tmp_path):
    from kinegraph.app import create_app
    from procs import start_long_build, wait_job

    with TestClient(create_app(make_settings(tmp_path))) as client:
        get = lambda p: client.get(p, headers=auth())  # noqa: E731
        aid, job = start_long_build(client, ("wave", "squat"), frames=7000, headers=auth())
        assert client.post(f"/api/v1/jobs/{job['id']}/cancel", headers=auth()).status_code == 200
        done = wait_job(get, job["id"], {"succeeded", "failed", "cancelled"}, timeout=60)
        assert done["status"] == "cancelled", done
        assert done["fraction"] < 0.9  # stopped inside the core's work, not at the end
        refused(client.get(f"/api/v1/animations/{aid}/graph", headers=auth()), 404, "not been built")
