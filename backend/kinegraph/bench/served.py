"""A ``kinegraph serve`` subprocess on loopback for the benchmarks that talk HTTP (load, soak)."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path


def free_port() -> int:
    """A free TCP port of 127.0.0.1."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def start_server(data: Path, port: int, admin: str, *, demo: bool = False, env: dict[str, str] | None = None,
                 start_timeout_s: float = 300.0) -> subprocess.Popen:
    """Start ``kinegraph serve`` on ``data`` with admin token ``admin``; returns once it answers.

    Its log goes to ``data/server.log``; raises ``RuntimeError`` with the log's tail when the
    server exits or does not answer within ``start_timeout_s``.
    """
    import httpx

    exe = str(Path(sys.executable).with_name("kinegraph"))
    full_env = {**os.environ, "KINEGRAPH_ADMIN_TOKEN": admin, "KINEGRAPH_PUBLIC_BASE_URL": f"http://127.0.0.1:{port}",
                **(env or {})}
    args = [exe, "serve", "--host", "127.0.0.1", "--port", str(port), "--data", str(data)] + (["--demo"] if demo else [])
    log = open(data / "server.log", "wb")
    p = subprocess.Popen(args, env=full_env, stdout=log, stderr=subprocess.STDOUT, start_new_session=True)
    deadline = time.monotonic() + start_timeout_s
    while time.monotonic() < deadline:
        if p.poll() is not None:
            raise RuntimeError((data / "server.log").read_text()[-2000:])
        try:
            r = httpx.get(f"http://127.0.0.1:{port}/api/v1/tokens/me", headers={"Authorization": f"Bearer {admin}"}, timeout=2)
            if r.status_code == 200:
                return p
        except httpx.HTTPError:
            pass
        time.sleep(0.3)
    stop_server(p)
    raise RuntimeError("server did not start")


def stop_server(p: subprocess.Popen, grace_s: float = 20.0) -> None:
    """SIGTERM the server's process group, SIGKILL after ``grace_s``."""
    if p.poll() is None:
        os.killpg(p.pid, signal.SIGTERM)
        try:
            p.wait(timeout=grace_s)
        except subprocess.TimeoutExpired:
            os.killpg(p.pid, signal.SIGKILL)
            p.wait(timeout=10)
