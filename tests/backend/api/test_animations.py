"""Animations end to end with jobs run inline: build, graph.json, quality, health, edits, versions."""

from __future__ import annotations

import pytest

from factories import auth, refused, upload_motion
from kinegraph.motion.synth.synthetic import demo_motions as _demo

_DEMO = _demo()


def demo_motions():
    return list(_DEMO)


@pytest.fixture
def built(client):
    """An animation of two synthetic demo motions, built once."""
    ids = [upload_motion(client, m, f"{m.name}.npz")["id"] for m in demo_motions()[:2]]
    anim = client.post("/api/v1/animations", json={"name": "demo", "motion_ids": ids, "preset": "default"},
                       headers=auth()).json()
    job = client.post(f"/api/v1/animations/{anim['id']}/build", headers=auth())
    assert job.status_code == 202
    return client, anim, job.json()


def test_build_serves_graph_quality_health_and_records_progress(built):
    client, anim, job = built
    j = client.get(f"/api/v1/jobs/{job['id']}", headers=auth()).json()
    assert j["status"] == "succeeded" and j["fraction"] == 1.0 and j["attempts"] == 1, j
    g = client.get(f"/api/v1/animations/{anim['id']}/graph", headers=auth())
    assert g.status_code == 200
    graph = g.json()
    assert graph["format"] == "kinegraph.graph/2" and [m["name"] for m in graph["motions"]] == ["arm raise", "squat"]
    assert all(m["loop"] is None or m["loop"]["start"] < m["loop"]["end"] for m in graph["motions"])
    q = client.get(f"/api/v1/animations/{anim['id']}/quality", headers=auth()).json()
    assert q["version_id"] == j["result_version_id"] and "seam_jerk" in q["quality"]
    h = client.get(f"/api/v1/animations/{anim['id']}/health", headers=auth()).json()
    assert h["health"] is not None
    a = client.get(f"/api/v1/animations/{anim['id']}", headers=auth()).json()
    assert a["current_version_id"] == j["result_version_id"]


def test_graph_before_any_build_is_404_with_advice(client):
    mid = upload_motion(client, demo_motions()[0])["id"]
    anim = client.post("/api/v1/animations", json={"name": "x", "motion_ids": [mid]}, headers=auth()).json()
    r = client.get(f"/api/v1/animations/{anim['id']}/graph", headers=auth())
    assert r.status_code == 404 and "build" in r.json()["detail"]


def test_edit_a_loop_resplices_into_a_new_version_and_keeps_the_rest(built):
    client, anim, job = built
    graph = client.get(f"/api/v1/animations/{anim['id']}/graph", headers=auth()).json()
    m1, m2 = graph["motions"]
    assert m1["loop"] is not None
    new_loop = {"start": m1["loop"]["start"] + 2, "end": m1["loop"]["end"] + 2}
    r = client.post(f"/api/v1/animations/{anim['id']}/edits", json={"loops": {m1["id"]: new_loop}}, headers=auth())
    assert r.status_code == 202, r.text
    j = client.get(f"/api/v1/jobs/{r.json()['id']}", headers=auth()).json()
    assert j["status"] == "succeeded", j
    after = client.get(f"/api/v1/animations/{anim['id']}/graph", headers=auth()).json()
    assert (after["motions"][0]["loop"]["start"], after["motions"][0]["loop"]["end"]) == (new_loop["start"], new_loop["end"])
    assert after["motions"][1]["loop"] == m2["loop"]  # the other motion's loop is untouched
    versions = client.get(f"/api/v1/animations/{anim['id']}/versions", headers=auth()).json()
    assert [v["kind"] for v in versions] == ["edit", "build"] and versions[0]["parent_id"] == versions[1]["id"]


def test_bad_edits_are_422_and_change_nothing(built):
    client, anim, _ = built
    before = client.get(f"/api/v1/animations/{anim['id']}/versions", headers=auth()).json()
    # each refusal names what is wrong (the words its detail must hold)
    for body, named in (
            ({"loops": {"m9": {"start": 1, "end": 50}}}, ["unknown motion id 'm9'", "['m1', 'm2']"]),
            ({"loops": {"m1": {"start": 50, "end": 10}}}, ["loop of m1", "start < end", "start=50, end=10"]),
            ({"transitions": [{"from": "m1", "to": "m2", "from_frame": 99999, "to_frame": 3}]},
             ["transition 0 (m1 -> m2)", "from_frame must be in 0..", "got 99999 and 3"]),
            ({}, ["nothing to change"]),
            # refused by the core's own checks (edit_checks), not only by range: no job is queued
            ({"loops": {"m1": {"start": 100, "end": 102}}}, ["loop of m1", "too short for its splice"]),
            ({"loops": {"m1": {"start": 0, "end": 50}}}, ["loop of m1", "1 <= start", "start=0"]),
            ({"loops": {"m1": {"start": 10.5, "end": 50}}}, ['"loops", "m1", "start"', "valid integer"]),
            ({"transitions": [{"from": "m1", "to": "m1", "from_frame": 60, "to_frame": 61}]},  # a skip to the next frame
             ["transition 0", "next frame 61", "must jump"]),
            ({"transitions": [{"from": "m1", "to": "m2", "from_frame": 10, "to_frame": 0}]},
             ["transition 0 (m1 -> m2)", "to_frame in 1..", "got 10 and 0"]),
            ({"transitions": [{"from": "m1", "to": "m2", "from_frame": 10}]}, ["transition 0 lacks ['to_frame']"]),
            ({"transitions": [7]}, ['"transitions", 0', "valid dictionary"])):
        refused(client.post(f"/api/v1/animations/{anim['id']}/edits", json=body, headers=auth()), 422, *named)
    assert client.get(f"/api/v1/animations/{anim['id']}/versions", headers=auth()).json() == before
    jobs = client.get(f"/api/v1/jobs?animation_id={anim['id']}", headers=auth()).json()
    assert [j["kind"] for j in (jobs["items"] if isinstance(jobs, dict) else jobs)] == ["build"]


def test_a_failing_edit_job_records_the_error_text(built):
    client, anim, _ = built
    # a loop starting at frame 1 passes the frame checks, but DistMotion's window leaves the motion there
    r = client.post(f"/api/v1/animations/{anim['id']}/edits", json={"loops": {"m1": {"start": 1, "end": 50}}},
                    headers=auth())
    assert r.status_code == 202, r.text
    j = client.get(f"/api/v1/jobs/{r.json()['id']}", headers=auth()).json()
    assert j["status"] == "failed" and "not defined" in j["error"]
    assert len(client.get(f"/api/v1/animations/{anim['id']}/versions", headers=auth()).json()) == 1


def test_bad_preset_or_override_is_422(client):
    mid = upload_motion(client, demo_motions()[0])["id"]
    for body, named in (({"preset": "fastest"}, ["unknown preset 'fastest'", "'default'"]),
                        ({"overrides": {"loops.no_such_knob": 1}}, ["unknown parameter 'loops.no_such_knob'"]),
                        ({"overrides": {"window": "wide"}}, ["parameter window wants a whole number", "'wide'"]),
                        ({"motion_ids": ["nope"]}, ["unknown motion id(s) ['nope']"])):
        r = client.post("/api/v1/animations", json={"name": "x", "motion_ids": [mid], **body}, headers=auth())
        refused(r, 422, *named)


def test_cancel_a_queued_job_and_cancel_twice_is_409(client):
    from kinegraph.jobs.rows import new_job

    mid = upload_motion(client, demo_motions()[0])["id"]
    anim = client.post("/api/v1/animations", json={"name": "x", "motion_ids": [mid]}, headers=auth()).json()
    with client.app.state.session_factory() as s:  # queue a job without a runner picking it up
        jid = new_job(s, "build", anim["id"]).id
        s.commit()
    r = client.post(f"/api/v1/jobs/{jid}/cancel", headers=auth())
    assert r.status_code == 200 and r.json()["status"] == "cancelled"
    refused(client.post(f"/api/v1/jobs/{jid}/cancel", headers=auth()), 409, "already ended", "cancelled")
    events = client.get(f"/api/v1/jobs/{jid}/events", headers=auth())
    assert events.headers["content-type"].startswith("text/event-stream")
    assert '"status": "cancelled"' in events.text


def test_motion_in_use_cannot_be_deleted(built):
    client, anim, _ = built
    r = client.delete(f"/api/v1/motions/{anim['motion_ids'][0]}", headers=auth())
    assert r.status_code == 409 and "demo" in r.json()["detail"]
    assert client.delete(f"/api/v1/animations/{anim['id']}", headers=auth()).status_code == 204
    assert client.delete(f"/api/v1/motions/{anim['motion_ids'][0]}", headers=auth()).status_code == 204


def test_a_build_publishes_a_viewer_package_the_tablet_can_decode(built):
    from kinegraph.motion.io.viewer_package import decode_package

    client, anim, job = built
    j = client.get(f"/api/v1/jobs/{job['id']}", headers=auth()).json()
    assert j["error"] is None, j["error"]
    share = client.post("/api/v1/shares", json={"animation_id": anim["id"]}, headers=auth()).json()
    pub = client.get(f"/api/v1/public/{share['token']}").json()
    manifest = client.get(pub["manifest_url"])
    assert manifest.status_code == 200
    files = {"manifest.json": manifest.content}
    for b in manifest.json()["blocks"]:
        r = client.get(f"/api/v1/public/{share['token']}/package/{b['file']}")
        assert r.status_code == 200 and len(r.content) == b["bytes"]
        files[b["file"]] = r.content
    decoded = decode_package(files)
    assert len(decoded["blocks"]) == len(manifest.json()["blocks"])
    assert [m["name"] for m in pub["motions"]] == ["arm raise", "squat"]
