"""Request ids, JSON logs with request id / job id / token name (never a secret), and Prometheus /metrics."""

from __future__ import annotations

import io
import json
import logging
import re

import pytest
from fastapi.testclient import TestClient

from factories import ADMIN, auth, make_settings, refused, swing, upload_motion

METRICS = "metrics-token-0123456789abcdef"


@pytest.fixture
def app_client(tmp_path):
    from kinegraph.app import create_app

    settings = make_settings(tmp_path, metrics_token=METRICS, log_format="json")
    with TestClient(create_app(settings, runner="inline")) as c:
        yield c


@pytest.fixture
def json_lines():
    """JSON lines the kinegraph loggers write during the test (formatted where they are logged)."""
    from kinegraph.logs import JsonFormatter

    buf = io.StringIO()
    h = logging.StreamHandler(buf)
    h.setFormatter(JsonFormatter())
    lg = logging.getLogger("kinegraph")
    old = lg.level
    lg.addHandler(h)
    lg.setLevel(logging.INFO)
    yield lambda: [json.loads(line) for line in buf.getvalue().splitlines()]
    lg.removeHandler(h)
    lg.setLevel(old)


def _metric(text: str, name: str, **labels) -> float | None:
    for line in text.splitlines():
        if not line.startswith(name + "{") and not line.startswith(name + " "):
            continue
        got = dict(re.findall(r'(\w+)="([^"]*)"', line.split("}")[0])) if "{" in line else {}
        if all(got.get(k) == v for k, v in labels.items()):
            return float(line.rsplit(" ", 1)[1])
    return None


def test_request_ids_are_taken_returned_or_made(app_client):
    c = app_client
    assert c.get("/healthz", headers={"X-Request-ID": "kiosk-7.take:42"}).headers["x-request-id"] == "kiosk-7.take:42"
    made = c.get("/healthz").headers["x-request-id"]
    assert re.fullmatch(r"[0-9a-f]{32}", made)
    bad = c.get("/healthz", headers={"X-Request-ID": "no spaces <allowed>"}).headers["x-request-id"]
    assert re.fullmatch(r"[0-9a-f]{32}", bad)


def test_json_logs_carry_request_id_job_id_and_token_name_never_a_secret(app_client, json_lines):
    c = app_client
    mids = [upload_motion(c, swing(90, seed=i, name=f"m{i}"))["id"] for i in range(2)]
    aid = c.post("/api/v1/animations", json={"name": "a", "motion_ids": mids}, headers=auth()).json()["id"]
    r = c.post(f"/api/v1/animations/{aid}/build", headers={**auth(), "X-Request-ID": "build-req-1"})
    job_id = r.json()["id"]
    share = c.post("/api/v1/shares", json={"animation_id": aid}, headers=auth()).json()
    c.get(f"/api/v1/public/{share['token']}/package/manifest.json")
    lines = json_lines()
    req = [d for d in lines if d["msg"] == "request" and d.get("request_id") == "build-req-1"]
    assert len(req) == 1 and req[0]["route"] == "/api/v1/animations/{animation_id}/build" and req[0]["status"] == 202
    assert req[0]["token"] == "admin (KINEGRAPH_ADMIN_TOKEN)" and req[0]["token_kind"] == "admin"
    ended = [d for d in lines if d.get("job_id") == job_id and d["msg"].startswith("job ended")]
    assert ended and ended[0]["status"] == "succeeded" and ended[0]["request_id"] == "build-req-1"
    public = [d for d in lines if d["msg"] == "request" and d["route"].startswith("/api/v1/public/")]
    assert public and public[0]["route"] == "/api/v1/public/{token}/package/{name}" and "token" not in public[0]
    text = "\n".join(map(json.dumps, lines))
    assert ADMIN not in text and share["token"] not in text


def test_metrics_need_their_token_and_report_requests_jobs_uploads_queue_and_viewers(app_client, tmp_path):
    c = app_client
    refused(c.get("/metrics"), 401, "metrics")
    refused(c.get("/metrics", headers=auth("wrong-token-0123456789")), 401, "metrics")
    refused(c.get("/metrics", headers=auth(ADMIN)), 401, "metrics")  # the admin token is not the metrics token
    from factories import motion_npz

    data = motion_npz(swing(90, seed=1))
    mids = [c.post("/api/v1/motions", files={"file": ("a.npz", data)}, headers=auth()).json()[0]["id"] for _ in range(2)]
    aid = c.post("/api/v1/animations", json={"name": "a", "motion_ids": mids}, headers=auth()).json()["id"]
    c.post(f"/api/v1/animations/{aid}/build", headers=auth())
    share = c.post("/api/v1/shares", json={"animation_id": aid}, headers=auth()).json()
    for ua in ("tablet-1", "tablet-2", "tablet-2"):
        assert c.get(f"/api/v1/public/{share['token']}", headers={"User-Agent": ua}).status_code == 200
    text = c.get("/metrics", headers=auth(METRICS)).text
    assert _metric(text, "kinegraph_http_requests_total", method="POST", route="/api/v1/motions", status="201") == 2
    assert _metric(text, "kinegraph_http_request_duration_seconds_count", method="POST", route="/api/v1/motions") == 2
    assert _metric(text, "kinegraph_upload_bytes_total", route="/api/v1/motions") >= 2 * len(data)
    assert _metric(text, "kinegraph_jobs", kind="build", status="succeeded") == 1
    assert _metric(text, "kinegraph_job_duration_seconds_count", kind="build", status="succeeded") == 1
    assert _metric(text, "kinegraph_queue_depth") == 0
    assert _metric(text, "kinegraph_share_viewers_active", share=share["id"]) == 2
    assert share["token"] not in text and ADMIN not in text


def test_metrics_are_off_without_their_setting(sqlite_client):
    r = sqlite_client.get("/metrics", headers=auth())
    assert r.status_code == 404 and "KINEGRAPH_METRICS_TOKEN" in r.json()["detail"]
