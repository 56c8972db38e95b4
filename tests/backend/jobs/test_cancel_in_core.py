"""A cancel that arrives while the core is deep in its work (cloud deformation) ends the job
``cancelled`` with nothing stored, through the core's one cancellation exception."""

from __future__ import annotations

import threading
import time

import pytest
from fastapi.testclient import TestClient

from factories import Deferred, auth, make_settings, refused, swing, upload_motion


@pytest.fixture
def app_client(tmp_path):
    from kinegraph.app import create_app

    settings = make_settings(tmp_path)
    app = create_app(settings, runner="inline")
    with TestClient(app) as client:
        app.state.runner = Deferred()
        yield app, client, settings


def test_a_cancel_during_cloud_deformation_ends_cancelled_and_stores_nothing(app_client, monkeypatch):
    import kinegraph.motion.clouds.deform_splices as deform_splices
    from kinegraph.db.models import Job
    from kinegraph.jobs.context import JobContext, JobHandle
    from kinegraph.jobs.functions import run_job
    from kinegraph.jobs.rows import request_cancel

    app, client, settings = app_client
    ids = [upload_motion(client, swing(160, period=40, seed=s, cloud=True, name=f"swing {s}"))["id"] for s in (1, 2)]
    aid = client.post("/api/v1/animations", json={"name": "a", "motion_ids": ids}, headers=auth()).json()["id"]
    job_id = client.post(f"/api/v1/animations/{aid}/build", headers=auth()).json()["id"]

    handles: list[JobHandle] = []
    real_cancelled = JobHandle.cancelled

    def cancelled(self):  # the real check on the job row; the test only learns which handle runs
        if self not in handles:
            handles.append(self)
        return real_cancelled(self)

    monkeypatch.setattr(JobHandle, "cancelled", cancelled)
    real_frame = deform_splices.deform_frame_cloud_to  # one captured frame, deformed for each splice replacing it
    deformed: list[int] = []
    first = threading.Lock()

    def frame(*a, **kw):
        with first:
            deformed.append(1)
            if len(deformed) == 1:  # the first captured frame: cancel as the API does, wait until the job sees it
                with app.state.session_factory() as s:
                    request_cancel(s, s.get(Job, job_id))
                deadline = time.monotonic() + 60
                while not any(real_cancelled(h) for h in handles):
                    assert time.monotonic() < deadline, "the job never saw its cancel"
                    time.sleep(0.05)
        return real_frame(*a, **kw)

    monkeypatch.setattr(deform_splices, "deform_frame_cloud_to", frame)
    assert run_job(JobContext(settings, app.state.session_factory, app.state.blobs), job_id) == "cancelled"
    assert deformed, "the build reached cloud deformation"
    job = client.get(f"/api/v1/jobs/{job_id}", headers=auth()).json()
    assert job["status"] == "cancelled", job
    assert "internal error" not in (job["error"] or "")
    assert job["fraction"] < 1.0
    refused(client.get(f"/api/v1/animations/{aid}/graph", headers=auth()), 404, "not been built")
    assert client.get(f"/api/v1/animations/{aid}/versions", headers=auth()).json() == []
    root = app.state.blobs.root
    assert [p for p in root.rglob("*") if p.name.startswith((".tmp-", ".old-"))] == []
    assert app.state.blobs.list("versions") == []
