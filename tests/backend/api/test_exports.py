"""Exports through the API: a job with progress, then a download; bad requests are 4xx and queue nothing."""

from __future__ import annotations

import io
import json
import zipfile

import numpy as np
import pytest
from fastapi.testclient import TestClient

from factories import auth, Deferred, make_settings, refused, swing, upload_motion


@pytest.fixture
def built(tmp_path, db_url):
    """An animation of two small motions with coloured clouds, built inline; then a deferred runner."""
    from kinegraph.app import create_app

    settings = make_settings(tmp_path, db_url)
    app = create_app(settings, runner="inline")
    with TestClient(app) as c:
        ids = [upload_motion(c, swing(120, seed=i, name=f"take {i}", cloud=True), f"t{i}.npz")["id"] for i in range(2)]
        anim = c.post("/api/v1/animations", json={"name": "Museum demo", "motion_ids": ids}, headers=auth()).json()
        job = c.post(f"/api/v1/animations/{anim['id']}/build", headers=auth()).json()
        assert c.get(f"/api/v1/jobs/{job['id']}", headers=auth()).json()["status"] == "succeeded"
        runner = Deferred()
        app.state.runner = runner
        yield c, app, settings, runner, anim["id"]


def _run(app, settings, job_id: str) -> str:
    from kinegraph.jobs.context import JobContext
    from kinegraph.jobs.functions import run_job

    return run_job(JobContext(settings, app.state.session_factory, app.state.blobs), job_id)


def _export(built, body: dict) -> dict:
    c, app, settings, runner, aid = built
    r = c.post(f"/api/v1/animations/{aid}/exports", json=body, headers=auth())
    assert r.status_code == 202, r.text
    e = r.json()
    assert e["status"] == "queued" and e["download"] is None and runner.submitted[-1] == e["id"]
    d = c.get(f"/api/v1/animations/{aid}/exports/{e['id']}/download", headers=auth())
    assert d.status_code == 409 and "still queued" in d.json()["detail"]
    assert _run(app, settings, e["id"]) == "succeeded"
    e = c.get(f"/api/v1/animations/{aid}/exports/{e['id']}", headers=auth()).json()
    assert e["status"] == "succeeded" and e["fraction"] == 1.0 and e["download"], e
    job = c.get(f"/api/v1/jobs/{e['id']}", headers=auth()).json()
    assert job["kind"] == "export" and job["status"] == "succeeded"
    return e


def test_bvh_glb_and_ply_exports_download(built):
    from kinegraph.motion.io import bvh as bvh_reader

    c, app, settings, runner, aid = built
    e = _export(built, {"format": "bvh", "motion": "m1"})
    r = c.get(e["download"], headers=auth())
    assert r.status_code == 200 and r.headers["content-disposition"].endswith('Museum-demo-m1.bvh"')
    back = bvh_reader.read(r.content, source="x.bvh")[0]
    assert back.n_frames == 120 and e["report"]["frames"] == 120

    e = _export(built, {"format": "glb"})
    assert sorted(e["files"]) == ["Museum-demo-graph.glb", "Museum-demo-graph.statemachine.json"]
    glb = c.get(e["download"], headers=auth())
    assert glb.content[:4] == b"glTF" and glb.headers["content-type"] == "model/gltf-binary"
    sm = c.get(e["download"], params={"file": "Museum-demo-graph.statemachine.json"}, headers=auth()).json()
    assert sm["format"] == "kinegraph.statemachine/1" and {s["name"] for s in sm["states"]} >= {"motion_m1", "motion_m2"}
    refused(c.get(e["download"], params={"file": "../graph.json"}, headers=auth()), 404, "../graph.json")

    e = _export(built, {"format": "ply", "route": ["m1", "m2"]})
    z = zipfile.ZipFile(io.BytesIO(c.get(e["download"], headers=auth()).content))
    frames = json.loads(z.read("frames.json"))["frames"]
    assert len(frames) == e["report"]["frames"] and len([n for n in z.namelist() if n.endswith(".ply")]) == len(frames)
    # captured frames carry the stored cloud's point count (the spliced ones the deformed cloud's)
    stored = swing(120, seed=0, cloud=True)
    first = frames[0]
    assert first["motion"] == "m1" and first["points"] == int(np.diff(stored.point_offsets)[first["frame"]])
    listed = c.get(f"/api/v1/animations/{aid}/exports", headers=auth()).json()
    assert [x["format"] for x in listed] == ["ply", "glb", "bvh"]


BAD = [
    ({"format": "fbx"}, 422, "unsupported export format 'fbx'"),
    ({"format": "bvh", "motion": "m7"}, 422, "unknown motion id 'm7'"),
    ({"format": "bvh", "route": []}, 422, "the route is empty"),
    ({"format": "gif", "route": ["m1", "nope"]}, 422, "unknown motion id(s) ['nope']"),
    ({"format": "bvh", "motion": "m1", "route": ["m1"]}, 422, "either motion or route"),
    ({"format": "bvh", "width": 320}, 422, "options of the video formats"),
    ({"format": "bvh", "colour": "red"}, 422, "colour"),
]


def test_bad_export_requests_are_4xx_and_queue_nothing(built):
    c, app, settings, runner, aid = built
    for body, status, words in BAD:
        r = c.post(f"/api/v1/animations/{aid}/exports", json=body, headers=auth())
        assert r.status_code == status and words in json.dumps(r.json()["detail"]), (body, r.text)
    assert runner.submitted == [] and c.get(f"/api/v1/animations/{aid}/exports", headers=auth()).json() == []
    # an animation not built yet has nothing to export; reading needs a token; unknown exports are 404
    mid = upload_motion(c, swing(60, seed=5, name="unbuilt"), "u.npz")["id"]
    other = c.post("/api/v1/animations", json={"name": "unbuilt", "motion_ids": [mid]}, headers=auth()).json()
    r = c.post(f"/api/v1/animations/{other['id']}/exports", json={"format": "bvh"}, headers=auth())
    assert r.status_code == 404 and "not been built" in r.json()["detail"]
    refused(c.post(f"/api/v1/animations/{aid}/exports", json={"format": "bvh"}), 401, "authorization")
    refused(c.get(f"/api/v1/animations/{aid}/exports/nope", headers=auth()), 404, "no export", "nope")
    assert runner.submitted == []
