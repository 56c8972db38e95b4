"""A real S3-protocol server on loopback for the blob-store tests: moto's server mode (PyPI
``moto[server]``), started as its own process and stopped afterwards."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time
import uuid
from contextlib import contextmanager
from pathlib import Path

#: the credentials the tests give boto3 (moto accepts any); exported so subprocesses use them too
S3_ENV = {"AWS_ACCESS_KEY_ID": "kinegraph-test", "AWS_SECRET_ACCESS_KEY": "kinegraph-test-secret",
          "AWS_DEFAULT_REGION": "us-east-1"}


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@contextmanager
def moto_server(log_dir: Path):
    """Yield the endpoint URL of a fresh moto S3 server (killed on exit)."""
    import httpx

    port = _free_port()
    exe = str(Path(sys.executable).with_name("moto_server"))
    log = open(log_dir / "moto.log", "wb")
    p = subprocess.Popen([exe, "-H", "127.0.0.1", "-p", str(port)], stdout=log, stderr=subprocess.STDOUT,
                         start_new_session=True, env={**os.environ, **S3_ENV})
    url = f"http://127.0.0.1:{port}"
    try:
        deadline = time.monotonic() + 60
        while True:
            if p.poll() is not None:
                raise RuntimeError(f"moto_server exited: {(log_dir / 'moto.log').read_text()[-2000:]}")
            try:
                httpx.get(url, timeout=2)
                break
            except httpx.HTTPError:
                if time.monotonic() > deadline:
                    raise RuntimeError("moto_server did not answer in 60 s") from None
                time.sleep(0.1)
        yield url
    finally:
        if p.poll() is None:
            os.killpg(p.pid, signal.SIGKILL)
        p.wait(timeout=10)
        log.close()


def s3_client(endpoint: str):
    import boto3
    from botocore.config import Config

    return boto3.session.Session(aws_access_key_id=S3_ENV["AWS_ACCESS_KEY_ID"],
                                 aws_secret_access_key=S3_ENV["AWS_SECRET_ACCESS_KEY"],
                                 region_name=S3_ENV["AWS_DEFAULT_REGION"]).client(
        "s3", endpoint_url=endpoint, config=Config(s3={"addressing_style": "path"}))


def new_bucket(endpoint: str) -> str:
    name = f"kg-{uuid.uuid4().hex[:16]}"
    s3_client(endpoint).create_bucket(Bucket=name)
    return name


def bucket_keys(endpoint: str, bucket: str, prefix: str = "") -> list[str]:
    out = []
    for page in s3_client(endpoint).get_paginator("list_objects_v2").paginate(Bucket=bucket, Prefix=prefix):
        out += [o["Key"] for o in page.get("Contents", [])]
    return sorted(out)
