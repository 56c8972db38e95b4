"""Load on loopback: 50 concurrent tablet viewers fetch a published package while a capture uploads.

Starts a real ``kinegraph serve`` (SQLite, in-process runner) in a temporary folder, publishes an
animation (full: ``--demo``, the synthetic demo with clouds; quick: the skeleton-only demo),
measures one viewer alone first (the reference of this run), then ``viewers`` viewers at once
while an agent-like client uploads capture chunks with clouds. Figures: errors, package request
latency p50/p95 alone and under load, requests per second, capture chunk p95 and MB/s. ``run``
does it twice, on the blob folder and on a bucket (``s3_store``: moto's S3 server on loopback, or
the S3-compatible server of ``KINEGRAPH_BENCH_S3_ENDPOINT``), and prints them side by side.
"""

from __future__ import annotations

import asyncio
import contextlib
import hashlib
import io
import os
import signal
import subprocess
import sys
import tempfile
import time
import uuid
from collections.abc import Iterator
from pathlib import Path

import numpy as np

from kinegraph.bench.served import free_port, start_server, stop_server

DESCRIPTION = "50 concurrent viewers fetching a package while a capture uploads (loopback), folder store beside a bucket"
ADMIN = "load-bench-admin-token-0123456789"








def _h() -> dict[str, str]:
    return {"Authorization": f"Bearer {ADMIN}"}


def _publish_quick(base: str) -> str:
    import httpx

    from kinegraph.motion.io import save_npz
    from kinegraph.motion.synth.synthetic import demo_motions

    with httpx.Client(base_url=base, headers=_h(), timeout=120) as c:
        ids = []
        for m in demo_motions():
            buf = io.BytesIO()
            save_npz(m, buf)
            ids.append(c.post("/api/v1/motions", files={"file": (f"{m.name}.npz", buf.getvalue())}).json()[0]["id"])
        aid = c.post("/api/v1/animations", json={"name": "load", "motion_ids": ids}).json()["id"]
        job = c.post(f"/api/v1/animations/{aid}/build").json()
        while c.get(f"/api/v1/jobs/{job['id']}").json()["status"] not in ("succeeded", "failed", "cancelled"):
            time.sleep(0.2)
        return c.post("/api/v1/shares", json={"animation_id": aid}).json()["token"]


def _share_token(base: str) -> str:
    import httpx

    shares = httpx.get(f"{base}/api/v1/shares", headers=_h(), timeout=10).json()
    return next(s["token"] for s in shares if s["revoked_at"] is None)


async def _viewer(client, token: str, stop_at: float, lat: list[float], errors: list[str], once: bool) -> None:
    etags: dict[str, str] = {}
    while True:
        files = None
        for path in [f"/api/v1/public/{token}", f"/api/v1/public/{token}/package/manifest.json"]:
            t0 = time.perf_counter()
            try:
                r = await client.get(path, headers={"Accept-Encoding": "gzip"})
                lat.append(time.perf_counter() - t0)
                if r.status_code != 200:
                    errors.append(f"{path}: {r.status_code}")
                elif path.endswith("manifest.json"):
                    files = [b["file"] for b in r.json()["blocks"]]
            except Exception as exc:  # noqa: BLE001 - any failure counts as an error
                errors.append(f"{path}: {type(exc).__name__}")
        for name in files or []:
            path = f"/api/v1/public/{token}/package/{name}"
            hdr = {"Accept-Encoding": "gzip"}
            if path in etags and not once:
                hdr["If-None-Match"] = etags[path]
            t0 = time.perf_counter()
            try:
                r = await client.get(path, headers=hdr)
                lat.append(time.perf_counter() - t0)
                if r.status_code not in (200, 304):
                    errors.append(f"{path}: {r.status_code}")
                elif "etag" in r.headers and len(etags) % 2 == 0:  # half the viewers revalidate (a reload)
                    etags[path] = r.headers["etag"]
            except Exception as exc:  # noqa: BLE001
                errors.append(f"{path}: {type(exc).__name__}")
        if once or time.monotonic() > stop_at:
            return


def _chunks(n_chunks: int, frames: int, points: int) -> list[bytes]:
    rng = np.random.default_rng(0)
    out = []
    for k in range(n_chunks):
        t = (np.arange(frames) + k * frames) * 33_333
        j = rng.normal(0, 0.3, (frames, 20, 3)).astype(np.float32) + np.float32(2.0)
        offs = np.linspace(0, points * frames, frames + 1).astype(np.int64)
        buf = io.BytesIO()
        np.savez(buf, timestamps_us=t.astype(np.int64), joints=j, joint_conf=np.full((frames, 20), 2, np.uint8),
                 points=rng.normal(0, 0.5, (points * frames, 3)).astype(np.float32), point_offsets=offs)
        out.append(buf.getvalue())
    return out


async def _uploader(client, chunks: list[bytes], lat: list[float], errors: list[str]) -> float:
    t_start = time.perf_counter()
    r = await client.post("/api/v1/captures", json={"name": "load", "fps": 30}, headers=_h())
    cid = r.json()["id"]
    for seq, data in enumerate(chunks):
        t0 = time.perf_counter()
        r = await client.put(f"/api/v1/captures/{cid}/chunks/{seq}", content=data,
                             headers={**_h(), "X-Chunk-SHA256": hashlib.sha256(data).hexdigest()})
        lat.append(time.perf_counter() - t0)
        if r.status_code != 201:
            errors.append(f"chunk {seq}: {r.status_code} {r.text[:100]}")
    r = await client.post(f"/api/v1/captures/{cid}/finish", json={"last_seq": len(chunks) - 1}, headers=_h())
    if r.status_code != 200:
        errors.append(f"finish: {r.status_code} {r.text[:100]}")
    return time.perf_counter() - t_start


async def _run(base: str, token: str, viewers: int, seconds: float, chunks: list[bytes]) -> dict:
    import httpx

    limits = httpx.Limits(max_connections=viewers + 4, max_keepalive_connections=viewers + 4)
    async with httpx.AsyncClient(base_url=base, timeout=60, limits=limits) as client:
        ref_lat: list[float] = []
        ref_err: list[str] = []
        await _viewer(client, token, 0, ref_lat, ref_err, once=True)
        await _viewer(client, token, 0, ref_lat[:0], ref_err, once=True)  # warm caches, measured again below
        ref_lat.clear()
        await _viewer(client, token, 0, ref_lat, ref_err, once=True)
        lat: list[float] = []
        errors: list[str] = []
        up_lat: list[float] = []
        t0 = time.perf_counter()
        stop_at = time.monotonic() + seconds
        tasks = [_viewer(client, token, stop_at, lat, errors, once=False) for _ in range(viewers)]
        results = await asyncio.gather(_uploader(client, chunks, up_lat, errors), *tasks)
        wall = time.perf_counter() - t0
    mb = sum(map(len, chunks)) / 1e6
    return {
        "viewers": viewers, "errors": len(errors) + len(ref_err), "requests": len(lat),
        "req_per_s": len(lat) / wall,
        "p50_ms_alone": 1000 * float(np.percentile(ref_lat, 50)), "p95_ms_alone": 1000 * float(np.percentile(ref_lat, 95)),
        "p50_ms": 1000 * float(np.percentile(lat, 50)), "p95_ms": 1000 * float(np.percentile(lat, 95)),
        "chunk_p95_ms": 1000 * float(np.percentile(up_lat, 95)), "upload_MB_per_s": mb / results[0],
        "first_errors": "; ".join(errors[:3]) or "-",
    }


@contextlib.contextmanager
def s3_store(tmp: Path) -> Iterator[dict[str, str]]:
    """Settings (environment) of a fresh bucket for the server: on the S3-compatible server named by
    ``KINEGRAPH_BENCH_S3_ENDPOINT`` (e.g. MinIO, credentials from the usual ``AWS_*`` variables), or
    else on moto's S3 server started here on loopback (``moto[server]``, requirements-dev.txt).
    The bucket is emptied and removed afterwards."""
    import boto3
    import httpx
    from botocore.config import Config

    endpoint, moto, env = os.environ.get("KINEGRAPH_BENCH_S3_ENDPOINT", ""), None, {}
    if not endpoint:
        port = free_port()
        env = {"AWS_ACCESS_KEY_ID": "bench", "AWS_SECRET_ACCESS_KEY": "bench-secret", "AWS_DEFAULT_REGION": "us-east-1"}
        log = open(tmp / "moto.log", "wb")
        moto = subprocess.Popen([str(Path(sys.executable).with_name("moto_server")), "-H", "127.0.0.1", "-p", str(port)],
                                stdout=log, stderr=subprocess.STDOUT, start_new_session=True, env={**os.environ, **env})
        endpoint = f"http://127.0.0.1:{port}"
        deadline = time.monotonic() + 60
        while True:
            try:
                httpx.get(endpoint, timeout=2)
                break
            except httpx.HTTPError:
                if moto.poll() is not None or time.monotonic() > deadline:
                    raise RuntimeError("moto_server did not start; install requirements-dev.txt or set "
                                       "KINEGRAPH_BENCH_S3_ENDPOINT") from None
                time.sleep(0.1)
    session = boto3.session.Session(**({"aws_access_key_id": env["AWS_ACCESS_KEY_ID"],
                                        "aws_secret_access_key": env["AWS_SECRET_ACCESS_KEY"],
                                        "region_name": env["AWS_DEFAULT_REGION"]} if env else {}))
    c = session.client("s3", endpoint_url=endpoint, config=Config(s3={"addressing_style": "path"}))
    bucket = f"kinegraph-bench-{uuid.uuid4().hex[:12]}"
    c.create_bucket(Bucket=bucket)
    try:
        yield {**env, "KINEGRAPH_BLOB_URL": f"s3://{bucket}/bench", "KINEGRAPH_S3_ENDPOINT_URL": endpoint}
    finally:
        try:
            for page in c.get_paginator("list_objects_v2").paginate(Bucket=bucket):
                keys = [{"Key": o["Key"]} for o in page.get("Contents", [])]
                if keys:
                    c.delete_objects(Bucket=bucket, Delete={"Objects": keys, "Quiet": True})
            c.delete_bucket(Bucket=bucket)
        finally:
            if moto is not None:
                os.killpg(moto.pid, signal.SIGKILL)
                moto.wait(timeout=10)


def measure(viewers: int = 50, seconds: float = 10.0, demo: bool = True, chunks: int = 10, store: str = "folder") -> dict:
    """Run the load on loopback and return its figures (the server is always stopped).

    ``store``: ``folder`` (the embedded default) or ``s3`` (a bucket, ``s3_store``)."""
    with tempfile.TemporaryDirectory(prefix="kinegraph-load-") as tmp, contextlib.ExitStack() as stack:
        env = stack.enter_context(s3_store(Path(tmp))) if store == "s3" else {}
        port = free_port()
        base = f"http://127.0.0.1:{port}"
        proc = start_server(Path(tmp), port, ADMIN, demo=demo, env=env)
        try:
            token = _share_token(base) if demo else _publish_quick(base)
            data = _chunks(chunks, 30, 5000)
            return asyncio.run(_run(base, token, viewers, seconds, data))
        finally:
            stop_server(proc)


#: the figures printed for each store, side by side
SIDE_BY_SIDE = ("errors", "p50_ms_alone", "p95_ms_alone", "p50_ms", "p95_ms", "req_per_s", "chunk_p95_ms", "upload_MB_per_s")


def run(quick: bool) -> dict:
    """``kinegraph bench load``: the same load on the folder store and on a bucket, side by side.

    quick = skeleton-only demo, 3 s; full = demo with clouds, 10 s. 50 viewers each."""
    kw = dict(viewers=50, seconds=3.0 if quick else 10.0, demo=not quick, chunks=4 if quick else 10)
    folder, s3 = measure(**kw, store="folder"), measure(**kw, store="s3")
    out: dict = {"viewers": kw["viewers"]}
    for k in SIDE_BY_SIDE:
        out[f"{k}_folder"], out[f"{k}_s3"] = folder[k], s3[k]
    out["first_errors"] = folder["first_errors"] if folder["first_errors"] != "-" else s3["first_errors"]
    return out
