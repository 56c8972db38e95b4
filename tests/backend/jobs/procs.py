"""Real server and worker processes for the job and restart tests (always cleaned up)."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import httpx

KINEGRAPH = str(Path(sys.executable).with_name("kinegraph"))


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def env_for(tmp: Path, **extra: str) -> dict[str, str]:
    from factories import ADMIN

    env = {**os.environ, "KINEGRAPH_DATA_DIR": str(tmp), "KINEGRAPH_ADMIN_TOKEN": ADMIN,
           "KINEGRAPH_PUBLIC_BASE_URL": "http://127.0.0.1:1", "KINEGRAPH_VIEWER_DIR": str(tmp / "viewer"),
           "KINEGRAPH_FRONTEND_DIR": str(tmp / "frontend"),
           # as make_settings: no synthetic-body job per skeleton-only upload unless a test asks (one render_body
           # job of a 9,000-frame upload would hold the single in-process worker for minutes)
           "KINEGRAPH_SYNTHETIC_BODY_DEFAULT": "false"}
    env.update(extra)
    return env


class Proc:
    """A subprocess in its own process group, with its output in a log file."""

    def __init__(self, args: list[str], env: dict[str, str], log: Path) -> None:
        self.log = log
        self._fh = open(log, "ab")
        self.p = subprocess.Popen(args, env=env, stdout=self._fh, stderr=subprocess.STDOUT, start_new_session=True)

    def kill(self) -> None:
        """SIGKILL the whole group (like a crash), then reap it."""
        if self.p.poll() is None:
            try:
                os.killpg(self.p.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
        self.p.wait(timeout=10)
        self._fh.close()

    def stop(self) -> None:
        """SIGTERM the group, SIGKILL after 10 s."""
        if self.p.poll() is None:
            try:
                os.killpg(self.p.pid, signal.SIGTERM)
                self.p.wait(timeout=10)
            except subprocess.TimeoutExpired:
                pass
            except ProcessLookupError:
                pass
        self.kill()

    def text(self) -> str:
        return self.log.read_text(errors="replace")


def start_server(tmp: Path, port: int, env: dict[str, str], timeout: float = 40) -> Proc:
    from factories import auth

    proc = Proc([KINEGRAPH, "serve", "--host", "127.0.0.1", "--port", str(port), "--data", str(tmp)], env,
                tmp / "server.log")
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if proc.p.poll() is not None:
            raise RuntimeError(f"server exited: {proc.text()[-2000:]}")
        try:
            if httpx.get(f"http://127.0.0.1:{port}/api/v1/tokens/me", headers=auth(), timeout=2).status_code == 200:
                return proc
        except httpx.HTTPError:
            pass
        time.sleep(0.2)
    proc.kill()
    raise RuntimeError(f"server did not start in {timeout} s: {proc.text()[-2000:]}")


def start_worker(tmp: Path, env: dict[str, str], timeout: float = 40) -> Proc:
    proc = Proc([KINEGRAPH, "worker", "--pool", "solo", "--loglevel", "info"], env, tmp / "worker.log")
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if proc.p.poll() is not None:
            raise RuntimeError(f"worker exited: {proc.text()[-2000:]}")
        if "ready." in proc.text():
            return proc
        time.sleep(0.2)
    proc.kill()
    raise RuntimeError(f"worker did not start in {timeout} s: {proc.text()[-2000:]}")


def wait_job(get, job_id: str, until: set[str], timeout: float = 60, pred=None) -> dict:
    """Poll a job (``get(path) -> Response``) until its status is in ``until`` (or ``pred(job)``)."""
    deadline = time.monotonic() + timeout
    j = {}
    while time.monotonic() < deadline:
        j = get(f"/api/v1/jobs/{job_id}").json()
        if j["status"] in until or (pred is not None and pred(j)):
            return j
        time.sleep(0.1)
    raise AssertionError(f"job did not reach {until} in {timeout} s: {j}")


def start_long_build(c, kinds: tuple[str, ...] = ("arm raise", "squat"), frames: int = 9000,
                     headers: dict[str, str] | None = None) -> tuple[str, dict]:
    """Upload long synthetic motions of ``kinds`` through client ``c`` (a server's httpx client or a
    TestClient, with ``headers`` on each request), make an animation of them and start its build;
    wait until the build runs past loading. Returns (animation id, the running job)."""
    from kinegraph.motion.synth.synthetic import synthetic_motion

    from factories import motion_npz

    ids = []
    for i, k in enumerate(kinds):
        data = motion_npz(synthetic_motion(k, frames=frames, seed=i))
        ids.append(c.post("/api/v1/motions", files={"file": (f"{k}.npz", data)}, headers=headers).json()[0]["id"])
    aid = c.post("/api/v1/animations", json={"name": "a", "motion_ids": ids}, headers=headers).json()["id"]
    job = c.post(f"/api/v1/animations/{aid}/build", headers=headers).json()
    running = wait_job(lambda p: c.get(p, headers=headers), job["id"], {"succeeded", "failed"}, timeout=60,
                       pred=lambda j: j["status"] == "running" and j["stage"] not in ("starting", "loading"))
    return aid, running
