"""/healthz and /readyz: each check's state in the JSON, 503 naming what is wrong."""

from __future__ import annotations

import time

import pytest
from fastapi.testclient import TestClient

from factories import make_settings
from s3server import S3_ENV, moto_server, new_bucket


def _ready(client, until_status: int, timeout: float = 30.0):
    deadline = time.monotonic() + timeout
    while True:
        r = client.get("/readyz")
        if r.status_code == until_status or time.monotonic() > deadline:
            return r
        time.sleep(0.05)


def test_the_embedded_server_is_ready_with_its_folder_and_in_process_workers(tmp_path):
    from kinegraph.app import create_app

    with TestClient(create_app(make_settings(tmp_path))) as c:
        assert c.get("/healthz").json() == {"status": "ok"}
        r = _ready(c, 200)
        assert r.status_code == 200, r.text
        body = r.json()
        assert body["status"] == "ready" and r.headers["cache-control"] == "no-store"
        checks = body["checks"]
        assert set(checks) == {"database", "queue", "blobs", "workers"} and all(v["ok"] for v in checks.values())
        assert checks["database"]["dialect"] == "sqlite" and checks["database"]["queued_jobs"] == 0
        assert checks["blobs"]["kind"] == "folder" and checks["workers"]["kind"] == "inprocess"


def test_a_missing_bucket_makes_the_server_not_ready_and_says_so(tmp_path, monkeypatch):
    for k, v in S3_ENV.items():
        monkeypatch.setenv(k, v)
    from kinegraph.app import create_app

    with moto_server(tmp_path) as endpoint:
        bucket = new_bucket(endpoint)
        settings = make_settings(tmp_path, blob_url=f"s3://{bucket}/x", s3_endpoint_url=endpoint)
        with TestClient(create_app(settings, runner="inline")) as c:
            r = c.get("/readyz")
            assert r.status_code == 200 and r.json()["checks"]["blobs"] == {**r.json()["checks"]["blobs"], "ok": True, "kind": "s3"}
            c.app.state.blobs.bucket = "kg-no-such-bucket"
            r = c.get("/readyz")
            assert r.status_code == 503 and r.json()["status"] == "not ready"
            checks = r.json()["checks"]
            assert checks["blobs"]["ok"] is False and checks["database"]["ok"] is True
            assert "kinegraph-test-secret" not in r.text


def test_an_unreachable_object_store_is_reported_within_seconds(tmp_path, monkeypatch):
    for k, v in S3_ENV.items():
        monkeypatch.setenv(k, v)
    import socket

    from kinegraph.app import create_app

    with socket.socket() as s:  # a port nobody listens on
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    settings = make_settings(tmp_path, blob_url="s3://kg-away/x", s3_endpoint_url=f"http://127.0.0.1:{port}")
    with TestClient(create_app(settings, runner="inline")) as c:  # starts (sweeps skipped) and says it is not ready
        t0 = time.monotonic()
        r = c.get("/readyz")
        assert r.status_code == 503 and r.json()["checks"]["blobs"] == {"ok": False, "kind": "s3", "bucket": "kg-away",
                                                                      "error": "EndpointConnectionError"}
        assert time.monotonic() - t0 < 10  # no retry storm: a load balancer's probe gets its answer
