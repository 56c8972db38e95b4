"""The scale-out topology as it runs in production: the API and two Celery workers as separate
processes, each with its own data folder (no shared disk), on PostgreSQL, Redis and a real
S3-protocol server (moto's server mode). Capture upload and finish, builds with clouds, an edit,
publishing, package downloads and the heat map all work; a worker killed mid-build and never
started again leaves no job stuck; a deleted animation's objects leave the bucket."""

from __future__ import annotations

import hashlib
import io
import time

import httpx
import numpy as np
import pytest

from factories import ADMIN, auth, chunk_bytes, motion_npz, need_service, pg_schema, swing
from procs import KINEGRAPH, Proc, env_for, free_port, start_server, start_worker, wait_job
from s3server import S3_ENV, bucket_keys, moto_server, new_bucket

pytestmark = [pytest.mark.redis, pytest.mark.postgres, pytest.mark.slow]
REDIS = "redis://127.0.0.1:6379/12"
METRICS = "metrics-token-0123456789abcdef"


def _files(folder) -> list[str]:
    return sorted(str(p.relative_to(folder)) for p in folder.rglob("*") if p.is_file() and p.suffix != ".log")


def _until(fn, what: str, timeout: float = 60.0):
    deadline = time.monotonic() + timeout
    while True:
        got = fn()
        if got:
            return got
        if time.monotonic() > deadline:
            raise AssertionError(f"{what}: not reached in {timeout} s")
        time.sleep(0.1)


@pytest.fixture
def topology(tmp_path):
    need_service("Redis", 6379)
    import redis

    redis.Redis.from_url(REDIS).flushdb()
    with pg_schema() as db_url, moto_server(tmp_path) as endpoint:
        bucket = new_bucket(endpoint)
        common = {**S3_ENV, "KINEGRAPH_DATABASE_URL": db_url, "KINEGRAPH_REDIS_URL": REDIS,
                  "KINEGRAPH_JOB_RUNNER": "celery", "KINEGRAPH_JOB_LEASE_SECONDS": "3",
                  "KINEGRAPH_WORKER_SEEN_SECONDS": "4", "KINEGRAPH_BLOB_URL": f"s3://{bucket}/site",
                  "KINEGRAPH_S3_ENDPOINT_URL": endpoint, "KINEGRAPH_CAPTURE_FINISH_INLINE_BYTES": "0",
                  "KINEGRAPH_SYNTHETIC_BODY_DEFAULT": "false", "KINEGRAPH_METRICS_TOKEN": METRICS,
                  "KINEGRAPH_LOG_FORMAT": "json"}
        folders = {name: tmp_path / name for name in ("api", "w1", "w2")}
        for f in folders.values():
            f.mkdir()
        port = free_port()
        api = start_server(folders["api"], port, env_for(folders["api"], **common))
        procs = [api]
        try:
            workers = {n: start_worker(folders[n], env_for(folders[n], **common)) for n in ("w1", "w2")}
            procs += workers.values()
            yield {"base": f"http://127.0.0.1:{port}", "workers": workers, "folders": folders, "db": db_url,
                   "endpoint": endpoint, "bucket": bucket, "api": api}
        finally:
            for p in procs:
                p.kill()
    redis.Redis.from_url(REDIS).flushdb()


def _job_worker(db_url: str, job_id: str) -> str | None:
    import sqlalchemy as sa

    eng = sa.create_engine(db_url)
    try:
        with eng.connect() as c:
            return c.execute(sa.text("SELECT worker FROM jobs WHERE id = :i"), {"i": job_id}).scalar()
    finally:
        eng.dispose()


def test_capture_build_edit_publish_and_a_killed_worker_with_no_shared_disk(topology):
    t = topology
    c = httpx.Client(base_url=t["base"], headers=auth(), timeout=60)
    get = lambda path: c.get(path)  # noqa: E731
    # ready: database, queue, bucket, and both workers seen
    ready = _until(lambda: (r := c.get("/readyz")).status_code == 200 and r.json()["checks"]["workers"]["count"] == 2 and r,
                   "both workers seen")
    assert ready.json()["checks"]["blobs"]["kind"] == "s3" and ready.json()["checks"]["database"]["dialect"] == "postgresql"

    # a capture uploaded in chunks and finished by a worker (from the chunk objects in the bucket)
    take = swing(120, seed=5, cloud=True, name="wave")
    cap = c.post("/api/v1/captures", json={"name": "wave", "fps": 30, "joint_set": "kinect_v1"}).json()
    for seq, (a, b) in enumerate([(0, 60), (60, 120)]):
        data = chunk_bytes(take, a, b)
        r = c.put(f"/api/v1/captures/{cap['id']}/chunks/{seq}", content=data,
                  headers={"X-Chunk-SHA256": hashlib.sha256(data).hexdigest(), "Content-Type": "application/octet-stream"})
        assert r.status_code == 201, r.text
    fin = c.post(f"/api/v1/captures/{cap['id']}/finish", json={"last_seq": 1})
    assert fin.status_code == 202, fin.text
    assert wait_job(get, fin.json()["job_id"], {"succeeded", "failed"})["status"] == "succeeded"
    captured = c.get(f"/api/v1/captures/{cap['id']}").json()["motion_id"]
    assert captured and not [k for k in bucket_keys(t["endpoint"], t["bucket"]) if k.startswith("site/captures/")]
    other = c.post("/api/v1/motions", files={"file": ("swing.npz", motion_npz(swing(150, seed=2, cloud=True)))}).json()[0]["id"]

    # build with clouds, edit, heat map, publish, package download (ETag, gzip)
    anim = c.post("/api/v1/animations", json={"name": "museum", "motion_ids": [captured, other]}).json()["id"]
    job = c.post(f"/api/v1/animations/{anim}/build").json()
    assert wait_job(get, job["id"], {"succeeded", "failed"}, timeout=90)["status"] == "succeeded"
    graph = c.get(f"/api/v1/animations/{anim}/graph").json()
    loop = graph["motions"][0]["loop"]
    edit = c.post(f"/api/v1/animations/{anim}/edits", json={"loops": {"m1": {"start": loop["start"] + 1, "end": loop["end"]}}})
    assert edit.status_code == 202 and wait_job(get, edit.json()["id"], {"succeeded", "failed"}, timeout=90)["status"] == "succeeded"
    heat = c.get(f"/api/v1/animations/{anim}/distance", params={"a": "m1", "b": "m2", "size": 30})
    assert heat.status_code == 200 and heat.json()["frames_a"] == 120
    token = c.post("/api/v1/shares", json={"animation_id": anim}).json()["token"]
    viewer = httpx.Client(base_url=t["base"], timeout=60)
    man = viewer.get(f"/api/v1/public/{token}/package/manifest.json")
    assert man.status_code == 200
    for block in man.json()["blocks"]:
        r = viewer.get(f"/api/v1/public/{token}/package/{block['file']}", headers={"Accept-Encoding": "gzip"})
        assert r.status_code == 200 and r.headers["etag"] and len(r.content) > 0
        assert viewer.get(f"/api/v1/public/{token}/package/{block['file']}",
                          headers={"If-None-Match": r.headers["etag"]}).status_code == 304

    # metrics of the whole topology (jobs of every worker come from the job table)
    m = c.get("/metrics", headers={"Authorization": f"Bearer {METRICS}"})
    assert m.status_code == 200, m.text
    assert 'kinegraph_jobs{kind="build",status="succeeded"} 1.0' in m.text and "kinegraph_workers_seen 2.0" in m.text
    assert 'kinegraph_job_duration_seconds_count{kind="finish_capture",status="succeeded"} 1.0' in m.text
    assert "kinegraph_queue_depth " in m.text and token not in m.text

    # a long build; the worker running it is killed and never comes back: the other one finishes it
    from kinegraph.motion.synth.synthetic import synthetic_motion

    big = [c.post("/api/v1/motions", files={"file": (f"{k}.npz", motion_npz(synthetic_motion(k, frames=7000, seed=i)))}).json()[0]["id"]
           for i, k in enumerate(["arm raise", "squat"])]
    anim2 = c.post("/api/v1/animations", json={"name": "long", "motion_ids": big}).json()["id"]
    job2 = c.post(f"/api/v1/animations/{anim2}/build").json()
    running = wait_job(get, job2["id"], {"succeeded", "failed"}, timeout=60,
                       pred=lambda j: j["status"] == "running" and j["stage"] not in ("starting", "loading"))
    assert running["status"] == "running", running
    holder = _job_worker(t["db"], job2["id"])
    victim = next(n for n, w in t["workers"].items() if holder and holder.split(":")[1] == str(w.p.pid))
    t["workers"][victim].kill()
    survivor = next(n for n in t["workers"] if n != victim)
    done = wait_job(get, job2["id"], {"succeeded", "failed", "cancelled"}, timeout=120)
    assert done["status"] == "succeeded" and done["attempts"] == 2, done
    assert len(c.get(f"/api/v1/animations/{anim2}/versions").json()) == 1
    _until(lambda: c.get("/readyz").json()["checks"]["workers"]["count"] == 1, "the killed worker drops out of /readyz")
    jobs = c.get("/api/v1/jobs").json()
    assert not [j for j in jobs if j["status"] in ("queued", "running")], jobs

    # no shared disk: nothing of the animation's files on any local folder, the bucket has them
    for name, folder in t["folders"].items():
        assert not (folder / "blobs").exists() and _files(folder) == [], (name, _files(folder))
    keys = bucket_keys(t["endpoint"], t["bucket"], "site/versions/")
    assert keys
    # deleting the animations removes every object of their versions from the bucket
    for a in (anim, anim2):
        assert c.delete(f"/api/v1/animations/{a}").status_code == 204
    assert bucket_keys(t["endpoint"], t["bucket"], "site/versions/") == []
    # JSON logs: the API's request lines carry request ids, the workers' lines the job id
    import json

    def lines(proc):
        return [json.loads(x) for x in proc.text().splitlines() if x.startswith("{")]
    api_lines = lines(t["api"])
    assert any(d.get("msg") == "request" and d.get("request_id") and d.get("route") == "/api/v1/animations/{animation_id}/build"
               and d.get("token") for d in api_lines)
    ended = [d for d in lines(t["workers"][survivor]) if d.get("job_id") == job2["id"] and d["msg"].startswith("job ended")]
    assert ended and ended[-1]["status"] == "succeeded"
    assert ADMIN not in t["api"].text() and token not in t["api"].text()
    # the last worker stops: not ready, and it says the workers are missing
    t["workers"][survivor].stop()
    r = _until(lambda: (r := c.get("/readyz")).status_code == 503 and r, "not ready without workers")
    assert r.json()["checks"]["workers"]["ok"] is False and r.json()["checks"]["blobs"]["ok"] is True
