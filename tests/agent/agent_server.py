"""A real ``kinegraph serve`` on loopback for the agent's end-to-end tests, and agent subprocesses."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest

from kinegraph_capture.localserver import LocalServer, kinegraph_command


def _have_serve() -> bool:
    try:
        cmd = kinegraph_command()
    except RuntimeError:
        return False
    r = subprocess.run(cmd + ["serve", "--help"], capture_output=True, text=True, timeout=60)
    return r.returncode == 0


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    if not _have_serve():
        msg = "`kinegraph serve` is not available yet (backend/kinegraph/commands/serve.py)"
        if os.environ.get("CI") == "true":
            pytest.fail(msg)
        pytest.skip(msg)
    srv = LocalServer(tmp_path_factory.mktemp("server") / "data")
    srv.start()
    srv.token = srv.agent_token("test kiosk")
    yield srv
    srv.stop()


_started: list[subprocess.Popen] = []


@pytest.fixture(autouse=True)
def no_leftover_agents():
    """Kill agents a failed test left running (only the ones this module started)."""
    yield
    while _started:
        p = _started.pop()
        if p.poll() is None:
            os.killpg(p.pid, signal.SIGKILL)
            p.wait(timeout=10)


def run_agent(args: list[str], spool: Path, server: LocalServer, python: str | os.PathLike | None = None,
              **kw) -> subprocess.Popen:
    """An agent subprocess (``python``: another environment's, e.g. the agent's own with MediaPipe)."""
    cmd = [str(python or sys.executable), "-m", "kinegraph_capture.cli", *args, "--spool", str(spool)]
    if args[0] in ("record", "replay", "upload", "reupload", "kiosk"):
        cmd += ["--server", server.url, "--token", server.token]
    p = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, stdin=subprocess.DEVNULL,
                         start_new_session=True, **kw)
    _started.append(p)
    return p


def finish_ok(p: subprocess.Popen, timeout: float = 90) -> str:
    """stdout + stderr of an agent that must succeed."""
    out, err = p.communicate(timeout=timeout)
    assert p.returncode == 0, f"agent failed ({p.returncode}):\n{out}\n{err}"
    return out + err




def motion_frames(server: LocalServer, motion_id: str) -> dict:
    """A stored motion's arrays as ``GET /motions/{id}/frames`` gives them, following its pages
    (an answer ends at ``max_points_per_request`` cloud points and names the next start)."""
    import io

    import httpx
    import numpy as np

    parts, start = [], 0
    while start is not None:
        r = httpx.get(f"{server.url}/api/v1/motions/{motion_id}/frames", params={"start": start},
                      headers=server.admin_headers, timeout=60)
        r.raise_for_status()
        with np.load(io.BytesIO(r.content), allow_pickle=False) as z:
            parts.append({k: z[k] for k in z.files})
        nxt = r.headers.get("X-Kinegraph-Next-Start")
        start = int(nxt) if nxt is not None else None
    out = {k: np.concatenate([p[k] for p in parts]) for k in ("timestamps_us", "joints", "joint_conf", "valid")
           if k in parts[0]}
    for k in ("points", "colors"):
        if k in parts[0]:
            out[k] = np.concatenate([p[k] for p in parts])
    if "point_offsets" in parts[0]:
        sizes = np.concatenate([np.diff(p["point_offsets"]) for p in parts])
        out["point_offsets"] = np.concatenate([[0], np.cumsum(sizes)]).astype(parts[0]["point_offsets"].dtype)
    out["pages"] = len(parts)
    return out
