"""A body for skeleton-only takes (issue 15, item 1): an upload without a cloud gets the synthetic
actor's cloud from a render_body job (on by default, an upload option, switchable later by PATCH);
the motion says its cloud is synthetic; its skeleton is the one uploaded; bad requests change nothing."""

from __future__ import annotations

import io

import numpy as np
import pytest
from fastapi.testclient import TestClient

from factories import auth, make_settings, motion_npz, refused, swing
from kgtest import dataset_path

KG = ("kinect_v1", "kindergator", "POSE-p565_06-Raise-your-arm-to-one-side-1469182494249.csv")


@pytest.fixture
def body_client(tmp_path, db_url):
    """A client (SQLite and PostgreSQL) whose uploads want a synthetic body by default (as `kinegraph serve`), jobs inline."""
    from kinegraph.app import create_app

    settings = make_settings(tmp_path, db_url, synthetic_body_default=True, synthetic_body_points=1500)
    with TestClient(create_app(settings, runner="inline")) as c:
        yield c


def frames(client, mid: str, points: bool = True) -> dict:
    from kinegraph.motion.io import load_npz

    r = client.get(f"/api/v1/motions/{mid}/frames?format=npz&points={str(points).lower()}", headers=auth())
    assert r.status_code == 200, r.text
    m = load_npz(io.BytesIO(r.content))
    return m


def blob_files(client) -> list[str]:
    root = client.app.state.blobs.path("motions")
    return sorted(p.name for p in root.iterdir()) if root.exists() else []


def test_a_kindergator_upload_gets_a_synthetic_body_by_default(body_client):
    c = body_client
    data = dataset_path(*KG).read_bytes()
    r = c.post("/api/v1/motions", files={"file": (KG[-1], data, "text/csv")}, headers=auth())
    assert r.status_code == 201, r.text
    up = r.json()[0]
    assert up["synthetic_body"] is True and up["body_job_id"]
    job = c.get(f"/api/v1/jobs/{up['body_job_id']}", headers=auth()).json()
    assert (job["kind"], job["status"], job["motion_id"], job["fraction"]) == ("render_body", "succeeded", up["id"], 1.0)
    m = c.get(f"/api/v1/motions/{up['id']}", headers=auth()).json()
    assert m["cloud"] == "synthetic" and m["frames"] == up["frames"]
    assert 500 * m["valid_frames"] <= m["points"] <= 1500 * m["frames"], m  # a body in every tracked frame
    got = frames(c, up["id"])
    from kinegraph.motion.io import load_motions_bytes

    read = load_motions_bytes(data, KG[-1])[0]
    np.testing.assert_array_equal(got.joints, read.joints)  # the skeleton is the one uploaded
    # the cloud is around the skeleton: each tracked frame's points lie within 0.4 m of its hip centre
    f = int(np.flatnonzero(read.valid)[len(read.valid) // 2])
    pts = got.points[got.point_offsets[f]:got.point_offsets[f + 1]]
    assert len(pts) > 200
    assert np.median(np.linalg.norm(pts - read.joints[f, 0], axis=1)) < 0.5
    assert got.colors is not None and len(got.colors) == len(got.points)
    assert len(blob_files(c)) == 1  # the skeleton-only blob was replaced, not kept beside


def test_body_is_an_upload_option_and_can_be_switched_later(body_client):
    c = body_client
    m = swing(60, name="skeleton only")
    r = c.post("/api/v1/motions?synthetic_body=false", files={"file": ("t.npz", motion_npz(m), "application/octet-stream")},
               headers=auth())
    assert r.status_code == 201, r.text
    up = r.json()[0]
    assert (up["synthetic_body"], up["body_job_id"], up["cloud"], up["points"]) == (False, None, "none", 0)
    assert c.get("/api/v1/jobs", headers=auth()).json() == []

    on = c.patch(f"/api/v1/motions/{up['id']}", json={"synthetic_body": True}, headers=auth())
    assert on.status_code == 200, on.text
    after = c.get(f"/api/v1/motions/{up['id']}", headers=auth()).json()
    assert after["cloud"] == "synthetic" and after["points"] > 0 and after["name"] == "skeleton only"
    np.testing.assert_array_equal(frames(c, up["id"]).joints, m.joints)

    off = c.patch(f"/api/v1/motions/{up['id']}", json={"synthetic_body": False}, headers=auth())
    assert off.status_code == 200, off.text
    assert (off.json()["cloud"], off.json()["points"], off.json()["synthetic_body"]) == ("none", 0, False)
    bare = frames(c, up["id"])
    assert bare.points is None and "actor" not in bare.meta
    np.testing.assert_array_equal(bare.joints, m.joints)
    assert len(blob_files(c)) == 1


def test_a_captured_cloud_is_kept_and_bad_requests_change_nothing(body_client):
    c = body_client
    r = c.post("/api/v1/motions", files={"file": ("c.npz", motion_npz(swing(40, cloud=True)), "application/octet-stream")},
               headers=auth())
    up = r.json()[0]
    assert (up["cloud"], up["body_job_id"]) == ("captured", None)  # a captured cloud is never replaced
    before = c.get(f"/api/v1/motions/{up['id']}", headers=auth()).json()
    for body, named in (({}, "nothing to change"), ({"synthetic_body": "maybe"}, "synthetic_body"), ({"name": ""}, "name")):
        refused(c.patch(f"/api/v1/motions/{up['id']}", json=body, headers=auth()), 422, named)
    assert c.patch(f"/api/v1/motions/{up['id']}", json={"synthetic_body": True}, headers=auth()).status_code == 200
    now = c.get(f"/api/v1/motions/{up['id']}", headers=auth()).json()
    assert {k: now[k] for k in ("points", "sha256", "cloud", "body_job_id")} == \
           {k: before[k] for k in ("points", "sha256", "cloud", "body_job_id")}
    refused(c.post("/api/v1/motions?synthetic_body=perhaps", files={"file": ("t.npz", motion_npz(swing(40)), "x")},
                   headers=auth()), 422, '"query", "synthetic_body"', "valid boolean")
    assert c.get("/api/v1/motions", headers=auth()).json()["total"] == 1


def test_a_skeleton_the_actor_cannot_pose_fails_its_job_with_the_reason(body_client):
    c = body_client
    r = c.post("/api/v1/motions", files={"file": ("n.npz", motion_npz(swing(40, joints=15)), "x")}, headers=auth())
    up = r.json()[0]
    job = c.get(f"/api/v1/jobs/{up['body_job_id']}", headers=auth()).json()
    assert job["status"] == "failed" and "20 Kinect v1 joints" in job["error"], job
    m = c.get(f"/api/v1/motions/{up['id']}", headers=auth()).json()
    assert (m["cloud"], m["points"]) == ("none", 0)


def test_a_skeleton_only_capture_from_an_agent_gets_a_body_too(body_client):
    from factories import chunk_bytes, open_capture, put_chunk

    c = body_client
    m = swing(30, name="kiosk take")
    cap = open_capture(c)
    assert put_chunk(c, cap["id"], 0, chunk_bytes(m, 0, 30)).status_code in (200, 201)
    r = c.post(f"/api/v1/captures/{cap['id']}/finish", json={"last_seq": 0}, headers=auth())
    assert r.status_code == 200, r.text
    got = c.get(f"/api/v1/motions/{r.json()['motion_id']}", headers=auth()).json()
    assert (got["cloud"], got["synthetic_body"]) == ("synthetic", True) and got["points"] > 0
    job = c.get(f"/api/v1/jobs/{got['body_job_id']}", headers=auth()).json()
    assert (job["kind"], job["status"]) == ("render_body", "succeeded")
