"""The API with a bucket as its blob store (moto's S3 server, jobs inline): nothing is written to the
local blob folder, every route that reads stored files works, package files can be presigned
redirects, and deleting removes the objects from the bucket."""

from __future__ import annotations

import io

import httpx
import numpy as np
import pytest
from fastapi.testclient import TestClient

from factories import auth, chunk_bytes, make_settings, open_capture, put_chunk, refused, swing, upload_motion
from s3server import S3_ENV, bucket_keys, moto_server, new_bucket


@pytest.fixture(scope="module")
def endpoint(tmp_path_factory):
    with moto_server(tmp_path_factory.mktemp("moto")) as url:
        yield url


@pytest.fixture
def on_s3(tmp_path, endpoint, monkeypatch):
    for k, v in S3_ENV.items():
        monkeypatch.setenv(k, v)
    from kinegraph.app import create_app

    bucket = new_bucket(endpoint)
    settings = make_settings(tmp_path, blob_url=f"s3://{bucket}/site", s3_endpoint_url=endpoint,
                             blob_presigned_redirects=True)
    with TestClient(create_app(settings, runner="inline")) as c:
        yield c, settings, bucket


def test_capture_build_edit_publish_download_and_delete_on_a_bucket(on_s3, endpoint):
    c, settings, bucket = on_s3
    # a capture in two chunks, finished into a motion; its chunk objects are removed after
    m = swing(90, seed=3, cloud=True, name="wave")
    cap = open_capture(c, name="wave")
    for seq, (a, b) in enumerate([(0, 45), (45, 90)]):
        assert put_chunk(c, cap["id"], seq, chunk_bytes(m, a, b)).status_code == 201
    # the live preview reads the newest chunk's last frame from the bucket by ranged reads
    p = c.get(f"/api/v1/captures/{cap['id']}/preview", params={"points": 10}, headers=auth()).json()
    assert p["seq"] == 1 and p["frame"] == 89 and np.allclose(p["joints"], m.joints[89], atol=1e-4)
    own = m.points[int(m.point_offsets[89]):int(m.point_offsets[90])]
    assert 0 < len(p["points"]) <= 10 and all(np.abs(own - np.array(q)).max(axis=1).min() < 1e-4 for q in p["points"])
    fin = c.post(f"/api/v1/captures/{cap['id']}/finish", json={"last_seq": 1}, headers=auth())
    assert fin.status_code == 200, fin.text
    captured = fin.json()["motion_id"]
    assert not [k for k in bucket_keys(endpoint, bucket) if k.startswith("site/captures/")]
    other = upload_motion(c, swing(120, seed=1, cloud=True, name="swing"))["id"]
    # frames are sliced out of the stored object by ranged reads
    r = c.get(f"/api/v1/motions/{captured}/frames", params={"start": 40, "stop": 50, "format": "json"}, headers=auth())
    assert r.status_code == 200 and np.allclose(r.json()["joints"], m.joints[40:50], atol=1e-6)
    npz = c.get(f"/api/v1/motions/{captured}/frames", params={"start": 0, "stop": 90, "format": "npz"}, headers=auth())
    with np.load(io.BytesIO(npz.content)) as z:
        assert np.array_equal(z["points"], m.points)
    anim = c.post("/api/v1/animations", json={"name": "bucket", "motion_ids": [captured, other]}, headers=auth()).json()
    job = c.post(f"/api/v1/animations/{anim['id']}/build", headers=auth()).json()
    assert c.get(f"/api/v1/jobs/{job['id']}", headers=auth()).json()["status"] == "succeeded"
    graph = c.get(f"/api/v1/animations/{anim['id']}/graph", headers=auth()).json()
    heat = c.get(f"/api/v1/animations/{anim['id']}/distance", params={"a": "m1", "b": "m2", "size": 20}, headers=auth())
    assert heat.status_code == 200 and heat.json()["frames_a"] == 90
    # an edit downloads the stored result, re-splices and writes a new version
    loop = graph["motions"][1]["loop"]
    assert loop is not None, graph["motions"][1]
    r = c.post(f"/api/v1/animations/{anim['id']}/edits",
               json={"loops": {"m2": {"start": loop["start"] + 1, "end": loop["end"]}}}, headers=auth())
    assert r.status_code == 202 and c.get(f"/api/v1/jobs/{r.json()['id']}", headers=auth()).json()["status"] == "succeeded"
    assert len(c.get(f"/api/v1/animations/{anim['id']}/versions", headers=auth()).json()) == 2
    # published: manifest through the API (ETag), blocks by presigned redirect to the bucket
    share = c.post("/api/v1/shares", json={"animation_id": anim["id"]}, headers=auth()).json()
    man = c.get(f"/api/v1/public/{share['token']}/package/manifest.json")
    assert man.status_code == 200 and man.headers["etag"]
    assert c.get(f"/api/v1/public/{share['token']}/package/manifest.json",
                 headers={"If-None-Match": man.headers["etag"]}).status_code == 304
    block = man.json()["blocks"][0]["file"]
    red = c.get(f"/api/v1/public/{share['token']}/package/{block}", follow_redirects=False)
    assert red.status_code == 307 and red.headers["location"].startswith(endpoint)
    direct = httpx.get(red.headers["location"])
    assert direct.status_code == 200 and len(direct.content) > 0
    refused(c.get(f"/api/v1/public/{share['token']}/package/nope.bin", follow_redirects=False), 404, "nope.bin")
    # an export written by its job into the bucket: a presigned redirect, or streamed through the API
    e = c.post(f"/api/v1/animations/{anim['id']}/exports", json={"format": "bvh", "motion": "m1"}, headers=auth()).json()
    e = c.get(f"/api/v1/animations/{anim['id']}/exports/{e['id']}", headers=auth()).json()
    red = c.get(e["download"], headers=auth(), follow_redirects=False)
    assert red.status_code == 307
    direct = httpx.get(red.headers["location"])
    assert direct.content.startswith(b"HIERARCHY") and direct.headers["content-disposition"].startswith("attachment")
    settings.blob_presigned_redirects = False
    d = c.get(e["download"], headers=auth())
    assert d.status_code == 200 and d.content == direct.content and d.headers["content-length"] == str(len(d.content))
    refused(c.get(e["download"] + "?file=nope.bvh", headers=auth()), 404, "nope.bvh")
    assert not (settings.blob_dir).exists() or not any(settings.blob_dir.rglob("*"))  # nothing on local disk
    keys = bucket_keys(endpoint, bucket)
    assert any(k.startswith("site/versions/") for k in keys) and all(k.startswith("site/") for k in keys)
    # deleting the animation removes its versions (graph, result, package, exports) from the bucket
    assert c.delete(f"/api/v1/animations/{anim['id']}", headers=auth()).status_code == 204
    assert not [k for k in bucket_keys(endpoint, bucket) if k.startswith("site/versions/")]
    for mid in (captured, other):
        assert c.delete(f"/api/v1/motions/{mid}", headers=auth()).status_code == 204
    assert bucket_keys(endpoint, bucket) == []
